//! Gripper and sensor traits that the skills drive, simulated or real.
//!
//! - [`Gripper`]: one squeezing device (a parallel gripper, or an arm pressing a force sensor on
//!   the table): position its jaws, squeeze once while streaming [`RawSample`]s, open.
//! - [`SqueezeCommand`] (speed + [`StopCondition`] + optional known thickness) in,
//!   [`SqueezeReport`] (sample count, duration, [`StopReason`], peak values) out.
//! - [`GripperError`]: what went wrong, with the offending field and value.
//!
//! A squeeze is one compression/release cycle: close at the commanded speed from the current
//! width until the stop condition holds (or the device's own limit), then open at the same speed
//! back to the width the squeeze started from. Devices without a release curve (the RG6) open
//! without streaming. Sample times are seconds since the start of the squeeze.

use super::{Device, RawSample};

/// When to stop compressing (the first condition that holds wins; at least one must be set).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopCondition {
    /// Engineering strain (L0 - width) / L0 at which to stop, in (0, 1).
    pub target_strain: Option<f64>,
    /// Calibrated force (N) at which to stop, > 0.
    pub force_limit_n: Option<f64>,
}

/// One squeeze command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SqueezeCommand {
    /// Jaw (or press) speed in mm/s; each device maps it to its own command (2F-85: percent).
    pub speed_mm_s: f64,
    pub stop: StopCondition,
    /// The object's initial thickness L0 when known (the conveyor/vision gives it); otherwise
    /// the device takes the width at first contact as L0 for the strain stop.
    pub thickness_mm: Option<f64>,
}

/// Why the compression ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StopReason {
    /// The target strain was reached.
    TargetStrain,
    /// The commanded force limit was reached.
    ForceLimit,
    /// The device's own limit: 2F-85 grip force, RG6 end of the threshold ramp, FT300 range.
    DeviceLimit,
    /// The jaws closed completely (nothing, or nothing stiff, between them).
    FullyClosed,
}

/// What a finished squeeze did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SqueezeReport {
    /// Number of samples streamed.
    pub samples: usize,
    /// Duration of the whole cycle (compression and release), seconds.
    pub duration_s: f64,
    pub stop: StopReason,
    /// Smallest width reached (mm) and the largest calibrated force measured (N).
    pub min_width_mm: f64,
    pub peak_force_n: f64,
}

/// A squeeze or move that the device refused or could not do.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GripperError {
    #[error("{device:?}: command field `{field}` = {value} is invalid: {reason}")]
    InvalidCommand {
        device: Device,
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("{device:?}: width {width_mm} mm is outside the jaw range 0..={max_mm} mm")]
    WidthOutOfRange {
        device: Device,
        width_mm: f64,
        max_mm: f64,
    },
}

/// A squeezing device the skills drive.
pub trait Gripper {
    /// Which device this is (also the unit of [`RawSample::effort`]).
    fn device(&self) -> Device;
    /// The current jaw gap (for the FT300: sensor face to table), mm.
    fn width_mm(&self) -> f64;
    /// Moves the jaws to a width without squeezing (e.g. just above the object's thickness).
    fn move_to_width(&mut self, width_mm: f64) -> Result<(), GripperError>;
    /// Opens fully.
    fn open(&mut self) -> Result<(), GripperError>;
    /// One compression/release cycle from the current width; every sample goes to `on_sample`
    /// as it is taken. Ends back at the starting width.
    fn squeeze(
        &mut self,
        cmd: &SqueezeCommand,
        on_sample: &mut dyn FnMut(RawSample),
    ) -> Result<SqueezeReport, GripperError>;
}

impl SqueezeCommand {
    /// Checks the fields every device needs: positive finite speed, a stop condition, strain in
    /// (0, 1), positive force limit and thickness. Devices add their own range checks.
    pub fn validate(&self, device: Device) -> Result<(), GripperError> {
        let bad = |field, value, reason| {
            Err(GripperError::InvalidCommand {
                device,
                field,
                value,
                reason,
            })
        };
        if !(self.speed_mm_s.is_finite() && self.speed_mm_s > 0.0) {
            return bad("speed_mm_s", self.speed_mm_s, "must be finite and > 0");
        }
        match (self.stop.target_strain, self.stop.force_limit_n) {
            (None, None) => {
                return bad(
                    "stop",
                    f64::NAN,
                    "needs a target strain, a force limit or both",
                )
            }
            (Some(s), _) if !(s > 0.0 && s < 1.0) => {
                return bad("stop.target_strain", s, "must be in (0, 1)")
            }
            (_, Some(f)) if !(f.is_finite() && f > 0.0) => {
                return bad("stop.force_limit_n", f, "must be finite and > 0")
            }
            _ => {}
        }
        if let Some(l0) = self.thickness_mm {
            if !(l0.is_finite() && l0 > 0.0) {
                return bad("thickness_mm", l0, "must be finite and > 0");
            }
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn cmd(speed: f64, strain: Option<f64>, force: Option<f64>) -> SqueezeCommand {
        SqueezeCommand {
            speed_mm_s: speed,
            stop: StopCondition {
                target_strain: strain,
                force_limit_n: force,
            },
            thickness_mm: None,
        }
    }

    #[test]
    fn validation_names_the_bad_field() {
        let d = Device::Robotiq2F85;
        assert!(cmd(1.6, Some(0.5), None).validate(d).is_ok());
        assert!(cmd(1.6, None, Some(40.0)).validate(d).is_ok());
        let field = |c: SqueezeCommand| match c.validate(d) {
            Err(GripperError::InvalidCommand { field, .. }) => field,
            other => panic!("expected an invalid command, got {other:?}"),
        };
        assert_eq!(field(cmd(0.0, Some(0.5), None)), "speed_mm_s");
        assert_eq!(field(cmd(f64::NAN, Some(0.5), None)), "speed_mm_s");
        assert_eq!(field(cmd(1.6, None, None)), "stop");
        assert_eq!(field(cmd(1.6, Some(1.0), None)), "stop.target_strain");
        assert_eq!(field(cmd(1.6, None, Some(-1.0))), "stop.force_limit_n");
        let mut c = cmd(1.6, Some(0.5), None);
        c.thickness_mm = Some(0.0);
        assert_eq!(field(c), "thickness_mm");
    }
}
