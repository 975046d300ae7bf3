//! The squeezing device the skills drive, simulated or real.
//!
//! - [`Gripper`]: one squeezing device: a parallel gripper (2F-85, RG6), or an arm pressing a
//!   force sensor onto an object on the table (the UR10 + FT300 press, see below). Position its
//!   jaws, squeeze once while streaming [`RawSample`]s, open; read its width and its own
//!   object-detected flag.
//! - [`SqueezeCommand`] (speed, [`SqueezeProfile`], [`StopCondition`], optional known thickness)
//!   in, [`SqueezeReport`] (sample count, duration, [`StopReason`], peak values) out.
//! - [`SqueezeProfile`]: changes of the closing speed part-way through the compression (a
//!   device follows them by re-commanding its speed); [`SqueezeControl`]: what the caller of
//!   [`Gripper::squeeze_controlled`] answers each sample (go on, or release now).
//! - [`JawMove`]: what a position move took.
//!
//! A squeeze is one compression/release cycle: close at the commanded speed from the current
//! width until the stop condition holds (or the device's own limit), then open at the same speed
//! back to the width the squeeze started from. Devices without a release curve (the RG6) open
//! without streaming. Sample times are seconds since the start of the squeeze.
//!
//! The FT300 press path: the FT300 is a force sensor on the UR10 flange, not a gripper. The
//! press is the arm lowering the sensor onto the object at the press speed (30 mm/s in the
//! study) while the sensor streams, then lifting it back; `width_mm` is the sensor-face-to-table
//! gap (flange height less the fixed offsets). Seen from the skills it is one [`Gripper`] whose
//! effort is calibrated force; it is built from a [`RobotArm`](super::arm::RobotArm) and a
//! [`ForceSensor`](super::force_sensor::ForceSensor) (the simulator models it as one device).
//!
//! Errors are [`DeviceError`]s; a command that fails validation moves nothing.

use super::error::DeviceError;
use super::{Device, RawSample};
use std::ops::RangeInclusive;

/// When to stop compressing (the first condition that holds wins; at least one must be set).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopCondition {
    /// Engineering strain (L0 - width) / L0 at which to stop, in (0, 1).
    pub target_strain: Option<f64>,
    /// Calibrated force (N) at which to stop, > 0.
    pub force_limit_n: Option<f64>,
    /// Jaw gap (mm) at which to stop, >= 0.
    pub target_width_mm: Option<f64>,
}

impl StopCondition {
    /// Stop at `target_strain` or `force_limit_n`, whichever comes first.
    pub fn strain_or_force(target_strain: f64, force_limit_n: f64) -> StopCondition {
        StopCondition {
            target_strain: Some(target_strain),
            force_limit_n: Some(force_limit_n),
            target_width_mm: None,
        }
    }
}

/// Most speed changes one [`SqueezeProfile`] holds.
pub const MAX_SPEED_CHANGES: usize = 2;

/// How a force trigger follows the starting speed in [`SqueezeProfile::scaled`]: times the
/// speed factor to this power. At a given strain the force is strain^n x area x (K + eta x
/// rate): for a damped item (eta x rate 1-4 x K at the 2F-85's 131 mm/s) it falls with the
/// speed, but more slowly than the speed, so a trigger scaled with the speed itself comes at a
/// smaller strain and leaves a short fast piece across few of the 2F-85's current counts (a
/// big box started at 30 mm/s changed at 8 % strain and its eta came out up to 55 % off; with
/// 0.7 it changes at 16 %, up to 16 % off). Chosen on the waste set (7 items x 30 grasps, the
/// 2F-85's counts, 30-131 mm/s starts): 0.7 did best of 0.3, 0.5, 0.6, 0.7, 0.8 and 1.0.
pub const FORCE_TRIGGER_SPEED_EXPONENT: f64 = 0.7;

/// A change of the closing speed part-way through a compression.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedChange {
    /// From the sample at which the engineering strain (on the known thickness, else the width
    /// at contact) reaches this ...
    pub at_strain: Option<f64>,
    /// ... or the calibrated force reaches this (N), whichever comes first, but not before the
    /// strain reaches `not_before_strain` (a fast start long enough for the device's sampling:
    /// at full speed the 2F-85 samples every 0.7 mm, and a stiff item reaches its force trigger
    /// within a few samples) ...
    pub at_force_n: Option<f64>,
    pub not_before_strain: Option<f64>,
    /// ... the jaws close at this speed, mm/s.
    pub speed_mm_s: f64,
}

/// How the closing speed varies over one compression: the command's speed from the start, then
/// each change in turn once its strain or force is reached (unused slots `None`, after the used
/// ones); a change applies from the sample after the one that reached it. The jaws open at the
/// fastest speed of the profile. With no change ([`SqueezeProfile::CONSTANT`]) this is the
/// constant-speed squeeze of the study. A profile with a change makes the Hunt-Crossley `K` and
/// `eta` separable within one compression: at the same strain the stress changes with the rate
/// by `eta` times the change. A force trigger ends a fast start before the force limit on
/// stiff or damped items (at 131 mm/s an aluminium can reaches 50 N at 11 % strain).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SqueezeProfile {
    pub changes: [Option<SpeedChange>; MAX_SPEED_CHANGES],
}

impl SqueezeProfile {
    /// No speed change: close and open at the command's speed.
    pub const CONSTANT: SqueezeProfile = SqueezeProfile {
        changes: [None; MAX_SPEED_CHANGES],
    };

    /// The profile of these changes (at most [`MAX_SPEED_CHANGES`]; `None` for more).
    pub fn with_changes(changes: &[SpeedChange]) -> Option<SqueezeProfile> {
        let mut profile = SqueezeProfile::CONSTANT;
        if changes.len() > MAX_SPEED_CHANGES {
            return None;
        }
        for (slot, change) in profile.changes.iter_mut().zip(changes) {
            *slot = Some(*change);
        }
        Some(profile)
    }

    /// The changes in order.
    pub fn changes(&self) -> impl Iterator<Item = SpeedChange> + '_ {
        self.changes.iter().map_while(|c| *c)
    }

    /// Whether the speed never changes.
    pub fn is_constant(&self) -> bool {
        self.changes().next().is_none()
    }

    /// Every closing speed of the profile, the initial one first.
    pub fn speeds_mm_s(&self, initial_mm_s: f64) -> impl Iterator<Item = f64> + '_ {
        std::iter::once(initial_mm_s).chain(self.changes().map(|c| c.speed_mm_s))
    }

    /// The opening speed: the fastest of the profile.
    pub fn opening_speed_mm_s(&self, initial_mm_s: f64) -> f64 {
        self.speeds_mm_s(initial_mm_s).fold(0.0, f64::max)
    }

    /// This profile for a squeeze started `factor` times as fast: every change's speed times
    /// `factor` (within `speeds_mm_s`, the device's range), every force trigger times
    /// `factor` ^ [`FORCE_TRIGGER_SPEED_EXPONENT`], strains as they are (they do not depend on
    /// the speed).
    pub fn scaled(&self, factor: f64, speeds_mm_s: &RangeInclusive<f64>) -> SqueezeProfile {
        let mut scaled = *self;
        for c in scaled.changes.iter_mut().flatten() {
            c.speed_mm_s = (c.speed_mm_s * factor).clamp(*speeds_mm_s.start(), *speeds_mm_s.end());
            c.at_force_n = c
                .at_force_n
                .map(|f| f * factor.powf(FORCE_TRIGGER_SPEED_EXPONENT));
        }
        scaled
    }

    /// Checks the changes (see the type doc); `device` names the device in the error.
    pub fn validate(&self, device: &str) -> Result<(), DeviceError> {
        let bad =
            |field, value, reason: &str| Err(DeviceError::invalid(device, field, value, reason));
        let mut ended = false;
        for change in &self.changes {
            let Some(c) = change else {
                ended = true;
                continue;
            };
            if ended {
                return bad(
                    "profile.changes",
                    c.speed_mm_s,
                    "a change after an empty slot",
                );
            }
            if !(c.speed_mm_s.is_finite() && c.speed_mm_s > 0.0) {
                return bad("profile.speed_mm_s", c.speed_mm_s, "must be finite and > 0");
            }
            match (c.at_strain, c.at_force_n) {
                (None, None) => {
                    return bad("profile.at_strain", f64::NAN, "needs a strain or a force");
                }
                (Some(e), _) if !(0.0..1.0).contains(&e) => {
                    return bad("profile.at_strain", e, "must be in [0, 1)");
                }
                (_, Some(f)) if !(f.is_finite() && f > 0.0) => {
                    return bad("profile.at_force_n", f, "must be finite and > 0");
                }
                _ => {}
            }
            if let Some(e) = c.not_before_strain.filter(|e| !(0.0..1.0).contains(e)) {
                return bad("profile.not_before_strain", e, "must be in [0, 1)");
            }
        }
        Ok(())
    }
}

/// Which speed of a profile the jaws close at, sample by sample (for the devices that follow
/// one: the simulator and drivers that re-command the speed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProfileFollower {
    profile: SqueezeProfile,
    speed_mm_s: f64,
    applied: usize,
}

impl ProfileFollower {
    /// At the start: the command's speed.
    pub fn new(initial_mm_s: f64, profile: SqueezeProfile) -> ProfileFollower {
        ProfileFollower {
            profile,
            speed_mm_s: initial_mm_s,
            applied: 0,
        }
    }

    /// The closing speed now (mm/s).
    pub fn speed_mm_s(&self) -> f64 {
        self.speed_mm_s
    }

    /// After a sample at `strain` (`None`: not known yet) and calibrated `force_n`: applies the
    /// next changes that these reach, and returns the closing speed from here on.
    pub fn update(&mut self, strain: Option<f64>, force_n: f64) -> f64 {
        while let Some(Some(next)) = self.profile.changes.get(self.applied) {
            let by_strain = matches!((next.at_strain, strain), (Some(at), Some(e)) if e >= at);
            let by_force = next.at_force_n.is_some_and(|at| force_n >= at);
            let too_soon = next
                .not_before_strain
                .is_some_and(|min| !matches!(strain, Some(e) if e >= min));
            if !(by_strain || by_force) || too_soon {
                break;
            }
            self.speed_mm_s = next.speed_mm_s;
            self.applied += 1;
        }
        self.speed_mm_s
    }
}

/// What the caller of [`Gripper::squeeze_controlled`] answers after each sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SqueezeControl {
    /// Go on with the squeeze.
    Continue,
    /// End the compression now and open (the squeeze's stop becomes [`StopReason::Released`]).
    Release,
}

/// One squeeze command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SqueezeCommand {
    /// Jaw (or press) speed in mm/s at the start; each device maps it to its own command (2F-85:
    /// percent).
    pub speed_mm_s: f64,
    /// Speed changes part-way through the compression ([`SqueezeProfile::CONSTANT`]: none).
    pub profile: SqueezeProfile,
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
    /// The commanded width was reached.
    TargetWidth,
    /// The device's own limit: 2F-85 grip force, RG6 end of the threshold ramp, FT300 range.
    DeviceLimit,
    /// The jaws closed completely (nothing, or nothing stiff, between them).
    FullyClosed,
    /// The caller asked for the release ([`SqueezeControl::Release`]).
    Released,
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

/// What a position move of the jaws took.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JawMove {
    /// Seconds (simulated time for a simulated device).
    pub duration_s: f64,
}

/// A squeezing device the skills drive.
pub trait Gripper {
    /// The device's name in errors and logs (`"2f85"`, `"rg6 at 127.0.0.3:502"`).
    fn name(&self) -> &str;
    /// Which device this is (also the unit of [`RawSample::effort`]).
    fn device(&self) -> Device;
    /// The widest gap the jaws open to, mm.
    fn max_width_mm(&self) -> f64;
    /// The current jaw gap (for the FT300 press: sensor face to table), mm.
    fn width_mm(&mut self) -> Result<f64, DeviceError>;
    /// Moves the jaws to a width without squeezing (e.g. just above the object's thickness).
    fn move_to_width(&mut self, width_mm: f64) -> Result<JawMove, DeviceError>;
    /// Opens fully (releases what the jaws hold).
    fn open(&mut self) -> Result<JawMove, DeviceError> {
        let max_mm = self.max_width_mm();
        self.move_to_width(max_mm)
    }
    /// One compression/release cycle from the current width; every sample goes to `on_sample`
    /// as it is taken. Ends back at the starting width.
    fn squeeze(
        &mut self,
        cmd: &SqueezeCommand,
        on_sample: &mut dyn FnMut(RawSample),
    ) -> Result<SqueezeReport, DeviceError>;
    /// As [`Gripper::squeeze`], and after each sample `on_sample` may ask for the release: the
    /// compression ends there and the jaws open ([`StopReason::Released`]). The default, for
    /// devices that cannot be stopped part-way, runs the whole squeeze and never releases early
    /// (the report's stop then tells).
    fn squeeze_controlled(
        &mut self,
        cmd: &SqueezeCommand,
        on_sample: &mut dyn FnMut(RawSample) -> SqueezeControl,
    ) -> Result<SqueezeReport, DeviceError> {
        self.squeeze(cmd, &mut |s| {
            on_sample(s);
        })
    }
    /// The device's own object-detected flag: the jaws are stopped on an object (the 2F-85's
    /// gOBJ, the RG6's grip-detected bit, the press's contact force).
    fn object_detected(&mut self) -> Result<bool, DeviceError>;
}

impl<T: Gripper + ?Sized> Gripper for &mut T {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn device(&self) -> Device {
        (**self).device()
    }
    fn max_width_mm(&self) -> f64 {
        (**self).max_width_mm()
    }
    fn width_mm(&mut self) -> Result<f64, DeviceError> {
        (**self).width_mm()
    }
    fn move_to_width(&mut self, width_mm: f64) -> Result<JawMove, DeviceError> {
        (**self).move_to_width(width_mm)
    }
    fn open(&mut self) -> Result<JawMove, DeviceError> {
        (**self).open()
    }
    fn squeeze(
        &mut self,
        cmd: &SqueezeCommand,
        on_sample: &mut dyn FnMut(RawSample),
    ) -> Result<SqueezeReport, DeviceError> {
        (**self).squeeze(cmd, on_sample)
    }
    fn squeeze_controlled(
        &mut self,
        cmd: &SqueezeCommand,
        on_sample: &mut dyn FnMut(RawSample) -> SqueezeControl,
    ) -> Result<SqueezeReport, DeviceError> {
        (**self).squeeze_controlled(cmd, on_sample)
    }
    fn object_detected(&mut self) -> Result<bool, DeviceError> {
        (**self).object_detected()
    }
}

/// `on_sample` as a watch that never asks for the release: a device whose
/// [`Gripper::squeeze`] is its [`Gripper::squeeze_controlled`] without early release.
pub fn never_release(
    on_sample: &mut dyn FnMut(RawSample),
) -> impl FnMut(RawSample) -> SqueezeControl + '_ {
    move |s| {
        on_sample(s);
        SqueezeControl::Continue
    }
}

impl SqueezeCommand {
    /// Checks the fields every device needs: positive finite speed, a stop condition, strain in
    /// (0, 1), positive force limit, non-negative width, positive thickness. `device` names the
    /// device in the error; devices add their own range checks.
    pub fn validate(&self, device: &str) -> Result<(), DeviceError> {
        let bad =
            |field, value, reason: &str| Err(DeviceError::invalid(device, field, value, reason));
        if !(self.speed_mm_s.is_finite() && self.speed_mm_s > 0.0) {
            return bad("speed_mm_s", self.speed_mm_s, "must be finite and > 0");
        }
        let stop = &self.stop;
        if stop.target_strain.is_none()
            && stop.force_limit_n.is_none()
            && stop.target_width_mm.is_none()
        {
            return bad(
                "stop",
                f64::NAN,
                "needs a target strain, a force limit or a target width",
            );
        }
        if let Some(s) = stop.target_strain.filter(|s| !(*s > 0.0 && *s < 1.0)) {
            return bad("stop.target_strain", s, "must be in (0, 1)");
        }
        if let Some(f) = stop.force_limit_n.filter(|f| !(f.is_finite() && *f > 0.0)) {
            return bad("stop.force_limit_n", f, "must be finite and > 0");
        }
        if let Some(w) = stop
            .target_width_mm
            .filter(|w| !(w.is_finite() && *w >= 0.0))
        {
            return bad("stop.target_width_mm", w, "must be finite and >= 0");
        }
        if let Some(l0) = self
            .thickness_mm
            .filter(|l0| !(l0.is_finite() && *l0 > 0.0))
        {
            return bad("thickness_mm", l0, "must be finite and > 0");
        }
        self.profile.validate(device)
    }

    /// Refuses a profile with speed changes, for devices that cannot follow one.
    pub fn require_constant_speed(&self, device: &str) -> Result<(), DeviceError> {
        match self.profile.changes().next() {
            None => Ok(()),
            Some(c) => Err(DeviceError::invalid(
                device,
                "profile",
                c.speed_mm_s,
                "this device closes at one speed only",
            )),
        }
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
                target_width_mm: None,
            },
            thickness_mm: None,
            profile: SqueezeProfile::CONSTANT,
        }
    }

    fn change(at_strain: f64, speed_mm_s: f64) -> SpeedChange {
        SpeedChange {
            at_strain: Some(at_strain),
            at_force_n: None,
            not_before_strain: None,
            speed_mm_s,
        }
    }

    #[test]
    fn a_profile_changes_speed_at_its_strain_or_force_and_opens_at_its_fastest() {
        let by_force = SpeedChange {
            at_strain: Some(0.5),
            at_force_n: Some(30.0),
            not_before_strain: None,
            speed_mm_s: 20.0,
        };
        let p = SqueezeProfile::with_changes(&[change(0.0, 80.0), by_force]).unwrap();
        let mut f = ProfileFollower::new(131.0, p);
        assert_eq!(f.update(None, 0.0), 131.0);
        assert_eq!(f.update(Some(-0.1), 0.0), 131.0);
        assert_eq!(f.update(Some(0.0), 0.0), 80.0);
        assert_eq!(f.update(Some(0.29), 29.0), 80.0);
        assert_eq!(f.update(Some(0.3), 30.0), 20.0);
        // Once applied a change stays.
        assert_eq!(f.update(Some(0.3), 0.0), 20.0);
        assert_eq!(f.speed_mm_s(), 20.0);
        // A force trigger that comes too soon waits for its strain.
        let later = SpeedChange {
            at_strain: None,
            at_force_n: Some(32.0),
            not_before_strain: Some(0.06),
            speed_mm_s: 40.0,
        };
        let q = SqueezeProfile::with_changes(&[later]).unwrap();
        let mut f = ProfileFollower::new(131.0, q);
        assert_eq!(f.update(None, 35.0), 131.0);
        assert_eq!(f.update(Some(0.04), 35.0), 131.0);
        assert_eq!(f.update(Some(0.06), 38.0), 40.0);
        let mut f = ProfileFollower::new(131.0, q);
        assert_eq!(f.update(Some(0.2), 31.0), 131.0);
        assert_eq!(f.update(Some(0.3), 32.0), 40.0);
        // By strain, and both at one sample.
        let mut f = ProfileFollower::new(131.0, p);
        assert_eq!(f.update(Some(0.6), 0.0), 20.0);
        assert_eq!(p.opening_speed_mm_s(10.0), 80.0);
        assert!(!p.is_constant() && SqueezeProfile::CONSTANT.is_constant());
        assert_eq!(SqueezeProfile::CONSTANT.opening_speed_mm_s(1.6), 1.6);
        assert!(SqueezeProfile::with_changes(&[change(0.1, 1.0); 3]).is_none());
        let mut c = cmd(131.0, Some(0.8), None);
        c.profile = p;
        assert!(c.validate("2f85").is_ok());
        assert!(c.require_constant_speed("rg6").is_err());
        assert!(cmd(1.6, Some(0.8), None)
            .require_constant_speed("rg6")
            .is_ok());
    }

    #[test]
    fn a_scaled_profile_scales_speeds_within_the_range_and_forces_less_than_the_speed() {
        let profile = SqueezeProfile::with_changes(&[SpeedChange {
            at_strain: Some(0.55),
            at_force_n: Some(32.0),
            not_before_strain: Some(0.08),
            speed_mm_s: 40.0,
        }])
        .unwrap();
        let factor: f64 = 30.0 / 131.33;
        let c = profile.scaled(factor, &(1.6..=131.33)).changes[0].unwrap();
        assert!((c.speed_mm_s - 40.0 * factor).abs() < 1e-12);
        // 32 N x 0.228^0.7 = 11.38 N: between the speed-scaled 7.3 N and the unscaled 32 N.
        assert!((c.at_force_n.unwrap() - 11.38).abs() < 0.01, "{c:?}");
        assert_eq!((c.at_strain, c.not_before_strain), (Some(0.55), Some(0.08)));
        let slow = profile.scaled(0.01, &(1.6..=131.33)).changes[0].unwrap();
        assert_eq!(slow.speed_mm_s, 1.6, "clamped to the range");
        assert_eq!(profile.scaled(1.0, &(1.6..=131.33)), profile);
    }

    #[test]
    fn a_bad_profile_is_refused() {
        let field = |changes: [Option<SpeedChange>; MAX_SPEED_CHANGES]| {
            let mut c = cmd(30.0, Some(0.8), None);
            c.profile = SqueezeProfile { changes };
            match c.validate("2f85") {
                Err(DeviceError::InvalidCommand { field, .. }) => field,
                other => panic!("{other:?}"),
            }
        };
        assert_eq!(field([Some(change(0.2, 0.0)), None]), "profile.speed_mm_s");
        assert_eq!(field([Some(change(1.0, 5.0)), None]), "profile.at_strain");
        let neither = SpeedChange {
            at_strain: None,
            at_force_n: None,
            not_before_strain: None,
            speed_mm_s: 5.0,
        };
        assert_eq!(field([Some(neither), None]), "profile.at_strain");
        let negative = SpeedChange {
            at_force_n: Some(-1.0),
            ..neither
        };
        assert_eq!(field([Some(negative), None]), "profile.at_force_n");
        let too_late = SpeedChange {
            at_force_n: Some(30.0),
            not_before_strain: Some(1.0),
            ..neither
        };
        assert_eq!(field([Some(too_late), None]), "profile.not_before_strain");
        assert_eq!(field([None, Some(change(0.3, 5.0))]), "profile.changes");
    }

    #[test]
    fn validation_names_the_bad_field() {
        assert!(cmd(1.6, Some(0.5), None).validate("2f85").is_ok());
        assert!(cmd(1.6, None, Some(40.0)).validate("2f85").is_ok());
        let field = |c: SqueezeCommand| match c.validate("2f85") {
            Err(DeviceError::InvalidCommand { field, device, .. }) => {
                assert_eq!(device, "2f85");
                field
            }
            other => panic!("expected an invalid command, got {other:?}"),
        };
        assert_eq!(field(cmd(0.0, Some(0.5), None)), "speed_mm_s");
        assert_eq!(field(cmd(f64::NAN, Some(0.5), None)), "speed_mm_s");
        assert_eq!(field(cmd(1.6, None, None)), "stop");
        assert_eq!(field(cmd(1.6, Some(1.0), None)), "stop.target_strain");
        assert_eq!(field(cmd(1.6, None, Some(-1.0))), "stop.force_limit_n");
        let mut c = cmd(1.6, None, None);
        c.stop.target_width_mm = Some(f64::INFINITY);
        assert_eq!(field(c), "stop.target_width_mm");
        c.stop.target_width_mm = Some(10.0);
        assert!(c.validate("2f85").is_ok());
        let mut c = cmd(1.6, Some(0.5), None);
        c.thickness_mm = Some(0.0);
        assert_eq!(field(c), "thickness_mm");
    }
}
