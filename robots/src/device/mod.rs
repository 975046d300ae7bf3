//! The devices of the cell: their facts, and the one seam where a simulated or a real device
//! plugs in.
//!
//! Facts (published by the manufacturers and the study; see `docs/devices.md`):
//! - [`Device`]: which device produced a recording; knows its effort calibration and default pad.
//! - [`RawSample`]: one reading as the device reports it (time, jaw gap, raw effort).
//! - [`robotiq_2f85`], [`onrobot_rg6`], [`robotiq_ft300`]: each device's published facts.
//!
//! Traits (implemented by `robots::sim` now and by the real-protocol drivers):
//! - [`arm::RobotArm`]: joint state, TCP pose, moves within limits, stop.
//! - [`gripper::Gripper`]: open, move, squeeze while streaming samples, object detected (also
//!   the FT300 press path, see there).
//! - [`force_sensor::ForceSensor`]: the FT300's wrench readings.
//! - [`conveyor::ObjectSource`]: the next object at the pick pose and what is known of it.
//! - [`clock::CellClock`]: the time the devices run on.
//! - [`error::DeviceError`]: what a real device can do to a caller.
//! - [`conformance`]: the behaviour every implementation of the traits must show, written once.

pub mod arm;
pub mod clock;
pub mod conformance;
pub mod conveyor;
pub mod error;
pub mod force_sensor;
pub mod gripper;
pub mod onrobot_rg6;
pub mod robotiq_2f85;
pub mod robotiq_ft300;

pub use arm::{JointState, MotionLimits, MoveReport, RobotArm};
pub use clock::{CellClock, MonotonicClock};
pub use conveyor::{ObjectInfo, ObjectSource};
pub use error::DeviceError;
pub use force_sensor::{ForceSensor, Wrench};
pub use gripper::{
    never_release, Gripper, JawMove, ProfileFollower, SpeedChange, SqueezeCommand, SqueezeControl,
    SqueezeProfile, SqueezeReport, StopCondition, StopReason, FORCE_TRIGGER_SPEED_EXPONENT,
    MAX_SPEED_CHANGES,
};

/// One reading of a squeeze as the device reports it.
///
/// `effort` is in the device's own unit: newtons for [`Device::Force`] and
/// [`Device::RobotiqFt300`], amperes of motor current for [`Device::Robotiq2F85`], raw
/// (uncalibrated) threshold newtons for [`Device::OnRobotRg6`]. `width_mm` is the gap between the
/// two compressing surfaces (for the FT300, the flange-to-table distance less fixed offsets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawSample {
    pub time_s: f64,
    pub width_mm: f64,
    pub effort: f64,
}

/// The device that produced a recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Device {
    /// Already-calibrated force in newtons, from any device.
    Force,
    /// Robotiq 2F-85 on the Kinova Gen3: motor current in amperes.
    Robotiq2F85,
    /// OnRobot RG6 on the UR10: raw force threshold in newtons, stepwise closing, no rate.
    OnRobotRg6,
    /// Robotiq FT300 on the UR10 flange: calibrated force in newtons, flange height as width.
    RobotiqFt300,
}

impl Device {
    /// Every device, in CLI order.
    pub const ALL: [Device; 4] = [
        Device::Force,
        Device::Robotiq2F85,
        Device::OnRobotRg6,
        Device::RobotiqFt300,
    ];

    /// The short name used on the command line and in JSON (`force`, `2f85`, `rg6`, `ft300`).
    pub fn name(self) -> &'static str {
        match self {
            Device::Force => "force",
            Device::Robotiq2F85 => "2f85",
            Device::OnRobotRg6 => "rg6",
            Device::RobotiqFt300 => "ft300",
        }
    }

    /// Parses a short name (see [`Device::name`]).
    pub fn from_name(name: &str) -> Option<Device> {
        Device::ALL.into_iter().find(|d| d.name() == name)
    }

    /// Name of the effort column in the CSV schema (`force_n` or `current_a`).
    pub fn effort_column(self) -> &'static str {
        match self {
            Device::Robotiq2F85 => "current_a",
            Device::Force | Device::OnRobotRg6 | Device::RobotiqFt300 => "force_n",
        }
    }

    /// Converts the device's raw effort reading to calibrated force in newtons.
    #[inline]
    pub fn effort_to_force_n(self, effort: f64) -> f64 {
        match self {
            Device::Force | Device::RobotiqFt300 => effort,
            Device::Robotiq2F85 => robotiq_2f85::current_to_force_n(effort),
            Device::OnRobotRg6 => onrobot_rg6::raw_to_force_n(effort),
        }
    }

    /// The default contact pad area in mm², used when the caller gives none.
    ///
    /// The 2F-85 fingertip is 37.5 x 22 mm; the RG6 fingertip 866 mm²; the FT300 presses with its
    /// flange face. `Force` recordings default to the 2F-85 pad, the gripper the study streamed
    /// calibrated force from.
    pub fn default_pad_area_mm2(self) -> f64 {
        match self {
            Device::Force | Device::Robotiq2F85 => robotiq_2f85::PAD_AREA_MM2,
            Device::OnRobotRg6 => onrobot_rg6::PAD_AREA_MM2,
            Device::RobotiqFt300 => robotiq_ft300::FLANGE_AREA_MM2,
        }
    }

    /// The full scale of the effort reading, where the device has one: a reading at or beyond it
    /// is saturated (2F-85: 1 A of motor current; FT300: 300 N). RG6 thresholds stop at 120 N
    /// by design, and calibrated `force` recordings have no fixed range.
    #[inline]
    pub fn effort_full_scale(self) -> Option<f64> {
        match self {
            Device::Robotiq2F85 => Some(robotiq_2f85::MAX_CURRENT_A),
            Device::RobotiqFt300 => Some(robotiq_ft300::MAX_FORCE_N),
            Device::Force | Device::OnRobotRg6 => None,
        }
    }

    /// The squeeze speeds (mm/s) the device runs at, so that a config or a command line is
    /// checked before any object is squeezed:
    /// - 2F-85 (and its calibrated `force`): the ends of the calibrated speed table, 1.6 to
    ///   131.33 mm/s (outside it the velocity command clamps, so the jaws would not move at the
    ///   speed asked for).
    /// - FT300 press: [`robotiq_ft300::MIN_PRESS_SPEED_MM_S`] to
    ///   [`robotiq_ft300::MAX_PRESS_SPEED_MM_S`] (see there why).
    /// - RG6: it closes in 1 mm steps at its own pace and uses no speed; the press's range is
    ///   accepted, so that a typo (`1e300`) is still caught.
    pub fn speed_range_mm_s(self) -> std::ops::RangeInclusive<f64> {
        match self {
            Device::Force | Device::Robotiq2F85 => {
                robotiq_2f85::SPEED_TABLE[0].1..=robotiq_2f85::SPEED_TABLE[3].1
            }
            Device::OnRobotRg6 | Device::RobotiqFt300 => {
                robotiq_ft300::MIN_PRESS_SPEED_MM_S..=robotiq_ft300::MAX_PRESS_SPEED_MM_S
            }
        }
    }

    /// The force limits (N, calibrated) a squeeze may stop at: from 1 N (below it the noise
    /// of every device triggers it) to the largest force the device reads, since a limit it
    /// cannot read would never stop the squeeze: the 2F-85's calibrated 1 A of motor current
    /// (63.2 N), the RG6's last threshold (120 N raw, 102 N calibrated), the FT300's 300 N.
    pub fn force_limit_range_n(self) -> std::ops::RangeInclusive<f64> {
        let max_n = match self {
            Device::Force | Device::Robotiq2F85 => {
                robotiq_2f85::current_to_force_n(robotiq_2f85::MAX_CURRENT_A)
            }
            Device::OnRobotRg6 => onrobot_rg6::raw_to_force_n(onrobot_rg6::THRESHOLD_END_N),
            Device::RobotiqFt300 => robotiq_ft300::MAX_FORCE_N,
        };
        1.0..=max_n
    }

    /// Whether the device closes continuously, so that the recording has a usable strain rate
    /// (and so viscoelastic parameters). The RG6 closes in steps and reports no rate.
    pub fn has_rate(self) -> bool {
        !matches!(self, Device::OnRobotRg6)
    }
}

/// The contact area in mm²: the smaller of the pad and the object face facing it, when given.
pub fn contact_area_mm2(pad_area_mm2: f64, object_face_mm: Option<(f64, f64)>) -> f64 {
    match object_face_mm {
        Some((w_mm, h_mm)) => pad_area_mm2.min(w_mm * h_mm),
        None => pad_area_mm2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for d in Device::ALL {
            assert_eq!(Device::from_name(d.name()), Some(d));
        }
        assert_eq!(Device::from_name("robotiq"), None);
    }

    #[test]
    fn default_areas_are_the_published_pads() {
        assert_eq!(Device::Robotiq2F85.default_pad_area_mm2(), 37.5 * 22.0);
        assert_eq!(Device::OnRobotRg6.default_pad_area_mm2(), 866.0);
    }

    #[test]
    fn contact_area_is_the_smaller_of_pad_and_face() {
        assert_eq!(contact_area_mm2(825.0, None), 825.0);
        assert_eq!(contact_area_mm2(825.0, Some((20.0, 30.0))), 600.0);
        assert_eq!(contact_area_mm2(825.0, Some((100.0, 100.0))), 825.0);
    }

    #[test]
    fn effort_conversion_dispatches_per_device() {
        assert_eq!(Device::Force.effort_to_force_n(12.5), 12.5);
        assert_eq!(Device::RobotiqFt300.effort_to_force_n(-3.0), -3.0);
        assert!((Device::OnRobotRg6.effort_to_force_n(100.0) - (86.78 - 2.13)).abs() < 1e-12);
        assert!((Device::Robotiq2F85.effort_to_force_n(0.0) - 0.18).abs() < 1e-12);
    }

    #[test]
    fn the_study_settings_lie_inside_the_device_ranges_and_typos_do_not() {
        let speeds = Device::Robotiq2F85.speed_range_mm_s();
        assert!(speeds.contains(&1.6) && speeds.contains(&131.33) && !speeds.contains(&1e-6));
        let press = Device::RobotiqFt300.speed_range_mm_s();
        assert!(press.contains(&robotiq_ft300::PRESS_SPEED_MM_S) && !press.contains(&1e300));
        let force = Device::Robotiq2F85.force_limit_range_n();
        assert!((force.end() - 63.18).abs() < 1e-9, "{force:?}");
        assert!(force.contains(&50.0) && !force.contains(&100.0));
        assert!(Device::OnRobotRg6.force_limit_range_n().contains(&100.0));
        assert!(Device::RobotiqFt300.force_limit_range_n().contains(&250.0));
    }
}
