//! Simulated Robotiq 2F-85 on the Kinova Gen3.
//!
//! [`Gripper2F85`] closes at a velocity command in percent (the calibrated speed table of
//! [`robotiq_2f85`]), re-commanded where the squeeze's profile changes the speed, samples at a
//! period chosen per speed (a profile: the shortest of its speeds' periods), stops at the target
//! strain, the force limit, its grip force or when the caller releases, then opens at the
//! profile's fastest speed back to where it started (recording until the jaws are back there,
//! so past the point where they leave the object).
//!
//! Readouts ([`Readout`]): the motor current through the inverse calibration cubic, in whole
//! counts of [`robotiq_2f85::CURRENT_RESOLUTION_A`] (clamped to 0..=1 A), the position in whole
//! counts of the 0-255 register over 85 mm (count 0 open, 255 closed); or, as the study's
//! calibrated-force recordings (`Device::Force`), the force with 0.05 N noise and the width with
//! 0.01 mm noise. The current sees the same 0.05 N force noise before quantisation.
//!
//! Sample period: the study got about 500 / 300 / 100 / 50 samples per compression at 1.6 / 30 /
//! 80 / 131.33 mm/s. The period is chosen so that a typical compression of
//! [`TYPICAL_COMPRESSION_MM`] gives those counts (interpolated linearly in speed between them):
//! period = 35 mm / (speed * count): 43.75 ms at 1.6 mm/s, 3.9 ms at 30, 4.4 ms at 80, 5.3 ms at
//! 131.33 mm/s.

use crate::device::gripper::{Gripper, JawMove, SqueezeCommand, SqueezeControl, SqueezeReport};
use crate::device::DeviceError;
use crate::device::{robotiq_2f85, Device, RawSample};

use super::jaws::Jaws;
use super::noise::{FORCE_NOISE_N, WIDTH_NOISE_MM};
use super::squeeze::ContinuousCycle;

/// The compression the sample period is sized for: a 50 mm item squeezed to 70 % strain.
pub const TYPICAL_COMPRESSION_MM: f64 = 35.0;
/// Samples per compression at the calibrated speeds (mm/s, count), from the study.
pub const SAMPLES_PER_COMPRESSION: [(f64, f64); 4] =
    [(1.6, 500.0), (30.0, 300.0), (80.0, 100.0), (131.33, 50.0)];
/// Steps of the position register over the jaw range.
pub use crate::device::robotiq_2f85::POSITION_COUNTS;

/// What the simulated gripper streams as `effort`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Readout {
    /// Motor current (A), whole counts; position in whole register counts (`Device::Robotiq2F85`).
    Current,
    /// Calibrated force (N) with noise; width with noise (`Device::Force`).
    Force,
}

/// Samples per compression at `speed_mm_s` (linear between the study's points, clamped).
pub fn samples_per_compression(speed_mm_s: f64) -> f64 {
    let t = SAMPLES_PER_COMPRESSION;
    if speed_mm_s <= t[0].0 {
        return t[0].1;
    }
    for pair in t.windows(2) {
        let ((v0, n0), (v1, n1)) = (pair[0], pair[1]);
        if speed_mm_s <= v1 {
            return n0 + (speed_mm_s - v0) / (v1 - v0) * (n1 - n0);
        }
    }
    t[t.len() - 1].1
}

/// The sample period (s) at `speed_mm_s` (see the module doc).
pub fn sample_period_s(speed_mm_s: f64) -> f64 {
    TYPICAL_COMPRESSION_MM / (speed_mm_s * samples_per_compression(speed_mm_s))
}

/// The width (mm) the position register reports for a jaw gap: whole counts of 85/255 mm.
pub fn reported_width_mm(gap_mm: f64) -> f64 {
    let max = robotiq_2f85::MAX_WIDTH_MM;
    let count = ((max - gap_mm) / max * POSITION_COUNTS)
        .round()
        .clamp(0.0, POSITION_COUNTS);
    max - count * max / POSITION_COUNTS
}

/// The current (A) the readout reports for a force: inverse cubic, whole counts, 0..=1 A.
pub fn reported_current_a(force_n: f64) -> f64 {
    let res = robotiq_2f85::CURRENT_RESOLUTION_A;
    let counts = (robotiq_2f85::force_to_current_a(force_n) / res).round();
    (counts * res).clamp(0.0, robotiq_2f85::MAX_CURRENT_A)
}

/// A simulated 2F-85 with an optional object between its jaws.
#[derive(Clone, Debug)]
pub struct Gripper2F85 {
    readout: Readout,
    grip_force_n: f64,
    pad_area_mm2: f64,
    pub(super) jaws: Jaws,
}

impl Gripper2F85 {
    /// Open, empty, maximum grip force, bare fingertips; measurement noise deterministic for
    /// `seed`.
    pub fn new(readout: Readout, seed: u64) -> Gripper2F85 {
        Gripper2F85 {
            readout,
            grip_force_n: robotiq_2f85::MAX_GRIP_FORCE_N,
            pad_area_mm2: robotiq_2f85::PAD_AREA_MM2,
            jaws: Jaws::open(robotiq_2f85::MAX_WIDTH_MM, seed),
        }
    }

    /// The same gripper with pads of `pad_area_mm2` on its fingertips (the study also squeezed
    /// with 59 x 59 mm pads): the contact area becomes the smaller of the pad and the object's
    /// face, so the same stress pushes back with more force (more current counts).
    pub fn with_pad_area_mm2(mut self, pad_area_mm2: f64) -> Result<Gripper2F85, DeviceError> {
        if !(pad_area_mm2.is_finite() && pad_area_mm2 > 0.0) {
            return Err(DeviceError::invalid(
                self.device().name(),
                "pad_area_mm2",
                pad_area_mm2,
                "must be finite and > 0",
            ));
        }
        self.pad_area_mm2 = pad_area_mm2;
        Ok(self)
    }

    /// The area (mm²) of the surfaces that touch the object.
    pub fn pad_area_mm2(&self) -> f64 {
        self.pad_area_mm2
    }

    /// Sets the grip force (N) at which the gripper stops closing by itself (20-235 N).
    pub fn set_grip_force_n(&mut self, grip_force_n: f64) -> Result<(), DeviceError> {
        let range = robotiq_2f85::MIN_GRIP_FORCE_N..=robotiq_2f85::MAX_GRIP_FORCE_N;
        if !range.contains(&grip_force_n) {
            return Err(DeviceError::invalid(
                self.device().name(),
                "grip_force_n",
                grip_force_n,
                "must be in 20..=235 N",
            ));
        }
        self.grip_force_n = grip_force_n;
        Ok(())
    }
}

impl Gripper for Gripper2F85 {
    fn name(&self) -> &str {
        self.device().name()
    }

    fn device(&self) -> Device {
        match self.readout {
            Readout::Current => Device::Robotiq2F85,
            Readout::Force => Device::Force,
        }
    }

    fn max_width_mm(&self) -> f64 {
        robotiq_2f85::MAX_WIDTH_MM
    }

    fn width_mm(&mut self) -> Result<f64, DeviceError> {
        Ok(self.jaws.gap_mm)
    }

    fn move_to_width(&mut self, width_mm: f64) -> Result<JawMove, DeviceError> {
        let device = self.device();
        self.jaws.move_to(device.name(), width_mm)
    }

    fn squeeze(
        &mut self,
        cmd: &SqueezeCommand,
        on_sample: &mut dyn FnMut(RawSample),
    ) -> Result<SqueezeReport, DeviceError> {
        self.squeeze_controlled(cmd, &mut crate::device::never_release(on_sample))
    }

    fn squeeze_controlled(
        &mut self,
        cmd: &SqueezeCommand,
        on_sample: &mut dyn FnMut(RawSample) -> SqueezeControl,
    ) -> Result<SqueezeReport, DeviceError> {
        let device = self.device();
        cmd.validate(device.name())?;
        let (v_min, v_max) = (
            robotiq_2f85::SPEED_TABLE[0].1,
            robotiq_2f85::SPEED_TABLE[3].1,
        );
        let fields = std::iter::once(("speed_mm_s", cmd.speed_mm_s)).chain(
            cmd.profile
                .changes()
                .map(|c| ("profile.speed_mm_s", c.speed_mm_s)),
        );
        for (field, speed) in fields {
            if !(v_min..=v_max).contains(&speed) {
                return Err(DeviceError::invalid(
                    device.name(),
                    field,
                    speed,
                    "outside the calibrated 1.6..=131.33 mm/s",
                ));
            }
        }
        // The device is commanded in percent; the jaws move at the calibrated speed of it.
        let calibrated = |speed_mm_s: f64| {
            robotiq_2f85::speed_mm_s_from_percent(robotiq_2f85::percent_from_speed_mm_s(speed_mm_s))
        };
        let mut profile = cmd.profile;
        for c in profile.changes.iter_mut().flatten() {
            c.speed_mm_s = calibrated(c.speed_mm_s);
        }
        let speed_mm_s = calibrated(cmd.speed_mm_s);
        // The device streams as fast as at the fastest-sampled speed of the profile.
        let period_s = profile
            .speeds_mm_s(speed_mm_s)
            .map(sample_period_s)
            .fold(f64::INFINITY, f64::min);
        let cycle = ContinuousCycle {
            speed_mm_s,
            profile,
            period_s,
            pad_area_mm2: self.pad_area_mm2,
            device_force_limit_n: self.grip_force_n,
        };
        let readout = self.readout;
        let Jaws {
            gap_mm: width_mm,
            object,
            noise,
            ..
        } = &mut self.jaws;
        let mut measure = |time_s: f64, gap_mm: f64, force_n: f64| {
            let noisy_n = force_n + noise.gaussian(FORCE_NOISE_N);
            match readout {
                Readout::Current => {
                    let current_a = reported_current_a(noisy_n);
                    let sample = RawSample {
                        time_s,
                        width_mm: reported_width_mm(gap_mm),
                        effort: current_a,
                    };
                    (sample, robotiq_2f85::current_to_force_n(current_a))
                }
                Readout::Force => {
                    let sample = RawSample {
                        time_s,
                        width_mm: gap_mm + noise.gaussian(WIDTH_NOISE_MM),
                        effort: noisy_n,
                    };
                    (sample, noisy_n)
                }
            }
        };
        Ok(cycle.run(object.as_mut(), *width_mm, cmd, &mut measure, on_sample))
    }

    fn object_detected(&mut self) -> Result<bool, DeviceError> {
        Ok(self.jaws.object_detected())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::device::gripper::{StopCondition, StopReason};
    use crate::sim::material::{HuntCrossley, Law, Material, Spread};
    use crate::sim::object::SimObject;

    fn foam(thickness_mm: f64) -> Material {
        Material {
            name: "foam".into(),
            class: None,
            law: Law::HuntCrossley(HuntCrossley {
                k_pa: 20000.0,
                eta_pa_s: 3000.0,
                n: 1.0,
            }),
            thickness_mm,
            face_mm: None,
            spread: Spread::NONE,
            elastic_limit_strain: None,
            recovery_mm_s: None,
        }
    }

    fn squeeze(
        readout: Readout,
        l0: f64,
        speed: f64,
        strain: f64,
    ) -> (Vec<RawSample>, SqueezeReport) {
        let mut g = Gripper2F85::new(readout, 11);
        g.jaws.place(SimObject::nominal(&foam(l0)));
        g.move_to_width(l0 + 5.0).unwrap();
        let cmd = SqueezeCommand {
            speed_mm_s: speed,
            stop: StopCondition {
                target_strain: Some(strain),
                force_limit_n: None,
                target_width_mm: None,
            },
            thickness_mm: Some(l0),
            profile: Default::default(),
        };
        let mut samples = Vec::new();
        let report = g.squeeze(&cmd, &mut |s| samples.push(s)).unwrap();
        (samples, report)
    }

    #[test]
    fn sample_counts_per_compression_at_the_calibrated_speeds() {
        for (speed, count) in SAMPLES_PER_COMPRESSION {
            // A typical compression: 50 mm squeezed by 35 mm.
            let (samples, report) = squeeze(Readout::Force, 50.0, speed, 0.7);
            assert_eq!(report.stop, StopReason::TargetStrain);
            let i_stop = samples
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.width_mm.total_cmp(&b.1.width_mm))
                .unwrap()
                .0;
            let in_compression = samples[..=i_stop]
                .iter()
                .filter(|s| s.width_mm < 50.0)
                .count();
            assert!(
                (in_compression as f64 - count).abs() <= 2.0,
                "{speed}: {in_compression} vs {count}"
            );
            assert_eq!(report.samples, samples.len());
        }
    }

    #[test]
    fn pads_push_back_with_the_stress_times_the_pad_area() {
        // The foam's face is unbounded: the contact area is the pad's.
        let peak = |g: Gripper2F85| {
            let mut g = g;
            g.jaws.place(SimObject::nominal(&foam(40.0)));
            g.move_to_width(45.0).unwrap();
            let cmd = SqueezeCommand {
                speed_mm_s: 1.6,
                stop: StopCondition {
                    target_strain: Some(0.5),
                    force_limit_n: None,
                    target_width_mm: None,
                },
                thickness_mm: Some(40.0),
                profile: Default::default(),
            };
            g.squeeze(&cmd, &mut |_| {}).unwrap().peak_force_n
        };
        let bare = Gripper2F85::new(Readout::Force, 3).without_noise_for_test();
        assert_eq!(bare.pad_area_mm2(), robotiq_2f85::PAD_AREA_MM2);
        let padded = bare.clone().with_pad_area_mm2(59.0 * 59.0).unwrap();
        let ratio = peak(padded) / peak(bare);
        assert!((ratio - 59.0 * 59.0 / 825.0).abs() < 1e-9, "{ratio}");
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(Gripper2F85::new(Readout::Force, 3)
                .with_pad_area_mm2(bad)
                .is_err());
        }
    }

    impl Gripper2F85 {
        fn without_noise_for_test(mut self) -> Gripper2F85 {
            self.jaws.silence();
            self
        }
    }

    #[test]
    fn current_and_position_are_whole_counts() {
        let (samples, _) = squeeze(Readout::Current, 50.0, 30.0, 0.7);
        let res = robotiq_2f85::CURRENT_RESOLUTION_A;
        let step = robotiq_2f85::MAX_WIDTH_MM / POSITION_COUNTS;
        assert!(samples.iter().any(|s| s.effort > 5.0 * res));
        for s in &samples {
            let counts = s.effort / res;
            assert!((counts - counts.round()).abs() < 1e-9, "{}", s.effort);
            assert!((0.0..=1.0).contains(&s.effort));
            let pos = (robotiq_2f85::MAX_WIDTH_MM - s.width_mm) / step;
            assert!((pos - pos.round()).abs() < 1e-9, "{}", s.width_mm);
        }
    }

    #[test]
    fn current_readout_inverts_the_calibration() {
        // Through the readout the calibrated force comes back within one count of current.
        for f in [2.0, 10.0, 25.0, 50.0] {
            let back = robotiq_2f85::current_to_force_n(reported_current_a(f));
            let per_count =
                robotiq_2f85::current_to_force_n(robotiq_2f85::force_to_current_a(f) + 0.01) - f;
            assert!((back - f).abs() <= 0.5 * per_count + 1e-9, "{f} -> {back}");
        }
        assert_eq!(reported_current_a(0.0), 0.0);
        assert_eq!(reported_current_a(1e4), 1.0);
    }

    #[test]
    fn cycle_closes_at_speed_and_releases_back_to_the_start() {
        let (samples, report) = squeeze(Readout::Force, 40.0, 80.0, 0.5);
        let first = samples[0];
        let last = samples[samples.len() - 1];
        assert_eq!(first.time_s, 0.0);
        assert!((first.width_mm - 45.0).abs() < 0.05 && (last.width_mm - 45.0).abs() < 0.05);
        assert!(
            (report.min_width_mm - 20.0).abs() < 0.6,
            "{}",
            report.min_width_mm
        );
        // 25 mm down and 25 mm up at 80 mm/s.
        assert!(
            (report.duration_s - 50.0 / 80.0).abs() < 0.02,
            "{}",
            report.duration_s
        );
        // Force at the turn (strain 0.5, rate 80/40 /s) matches the law within one step.
        let law = 0.5 * (20000.0 + 3000.0 * 2.0) * 825e-6;
        assert!(
            (report.peak_force_n - law).abs() < 1.0,
            "{}",
            report.peak_force_n
        );
        assert!(last.effort.abs() < 0.3);
    }

    #[test]
    fn stops_at_force_limit_and_at_grip_force_and_rejects_bad_commands() {
        let mut g = Gripper2F85::new(Readout::Current, 1);
        let stiff = Law::HuntCrossley(HuntCrossley {
            k_pa: 60000.0,
            eta_pa_s: 3000.0,
            n: 1.0,
        });
        g.jaws.place(SimObject::nominal(&Material {
            law: stiff,
            ..foam(50.0)
        }));
        g.move_to_width(55.0).unwrap();
        let mut cmd = SqueezeCommand {
            speed_mm_s: 30.0,
            stop: StopCondition {
                target_strain: Some(0.9),
                force_limit_n: Some(10.0),
                target_width_mm: None,
            },
            thickness_mm: None,
            profile: Default::default(),
        };
        let r = g.squeeze(&cmd, &mut |_| {}).unwrap();
        assert_eq!(r.stop, StopReason::ForceLimit);
        // The jaws stop at the limit itself (the device's force loop), read in 10 mA counts
        // of about 1.8 N here: the reported peak is the count nearest 10 N.
        assert!((10.0 - r.peak_force_n).abs() < 1.0, "{}", r.peak_force_n);

        g.set_grip_force_n(20.0).unwrap();
        cmd.stop.force_limit_n = None;
        let r = g.squeeze(&cmd, &mut |_| {}).unwrap();
        assert_eq!(r.stop, StopReason::DeviceLimit);
        assert!(g.set_grip_force_n(300.0).is_err());

        cmd.speed_mm_s = 200.0;
        assert!(matches!(
            g.squeeze(&cmd, &mut |_| {}),
            Err(DeviceError::InvalidCommand {
                field: "speed_mm_s",
                ..
            })
        ));
        assert!(g.move_to_width(90.0).is_err());
    }

    #[test]
    fn empty_jaws_close_fully() {
        let mut g = Gripper2F85::new(Readout::Force, 1);
        g.move_to_width(10.0).unwrap();
        let cmd = SqueezeCommand {
            speed_mm_s: 30.0,
            stop: StopCondition {
                target_strain: Some(0.5),
                force_limit_n: None,
                target_width_mm: None,
            },
            thickness_mm: None,
            profile: Default::default(),
        };
        let r = g.squeeze(&cmd, &mut |_| {}).unwrap();
        assert_eq!(r.stop, StopReason::FullyClosed);
        assert!(r.min_width_mm < 0.05);
    }

    #[test]
    fn a_profile_changes_the_speed_at_its_strains_and_the_caller_may_release_early() {
        use crate::device::gripper::{SpeedChange, SqueezeProfile};
        let mut g = Gripper2F85::new(Readout::Force, 4).without_noise_for_test();
        g.jaws.place(SimObject::nominal(&foam(50.0)));
        g.move_to_width(55.0).unwrap();
        let profile = SqueezeProfile::with_changes(&[SpeedChange {
            at_strain: Some(0.3),
            at_force_n: None,
            not_before_strain: None,
            speed_mm_s: 30.0,
        }])
        .unwrap();
        let mut cmd = SqueezeCommand {
            speed_mm_s: 131.33,
            profile,
            stop: StopCondition {
                target_strain: Some(0.6),
                force_limit_n: None,
                target_width_mm: None,
            },
            thickness_mm: Some(50.0),
        };
        let mut samples = Vec::new();
        let report = g.squeeze(&cmd, &mut |s| samples.push(s)).unwrap();
        assert_eq!(report.stop, StopReason::TargetStrain);
        // Sampled at the period of 30 mm/s, the shorter of the two.
        let dt = samples[1].time_s - samples[0].time_s;
        assert!((dt - sample_period_s(30.0)).abs() < 1e-12, "{dt}");
        let speed_at = |width_mm: f64| {
            let i = samples.iter().position(|s| s.width_mm <= width_mm).unwrap();
            (samples[i].width_mm - samples[i + 1].width_mm) / dt
        };
        // 131.33 mm/s above strain 0.3 (width 35 mm), 30 mm/s below.
        assert!((speed_at(45.0) - 131.33).abs() < 1e-6, "{}", speed_at(45.0));
        assert!((speed_at(30.0) - 30.0).abs() < 1e-6, "{}", speed_at(30.0));
        // The stress drops where the jaws slow down (after the sample that reached strain 0.3):
        // eta times the change in rate.
        let i = 1 + samples.iter().position(|s| s.width_mm <= 35.0).unwrap();
        let drop_n = samples[i - 1].effort - samples[i].effort;
        let law_n = |s: &RawSample, speed: f64| {
            (50.0 - s.width_mm) / 50.0 * (20000.0 + 3000.0 * speed / 50.0) * 825e-6
        };
        let expected = law_n(&samples[i - 1], 131.33) - law_n(&samples[i], 30.0);
        assert!(
            (drop_n - expected).abs() < 0.05 * expected,
            "{drop_n} vs {expected}"
        );
        // Opens at the fastest speed, 131.33 mm/s.
        let peak = samples
            .iter()
            .position(|s| s.width_mm == report.min_width_mm)
            .unwrap();
        let open = (samples[peak + 8].width_mm - samples[peak + 2].width_mm) / (6.0 * dt);
        assert!((open - 131.33).abs() < 1e-6, "{open}");

        // Released at the 20th sample: the compression ends there.
        g.move_to_width(55.0).unwrap();
        let mut count = 0;
        let mut widths = Vec::new();
        let report = g
            .squeeze_controlled(&cmd, &mut |s| {
                count += 1;
                widths.push(s.width_mm);
                if count == 20 {
                    SqueezeControl::Release
                } else {
                    SqueezeControl::Continue
                }
            })
            .unwrap();
        assert_eq!(report.stop, StopReason::Released);
        let narrowest = widths.iter().cloned().fold(f64::INFINITY, f64::min);
        assert_eq!(narrowest, widths[19]);
        // Out of range speeds anywhere in the profile are refused.
        cmd.profile.changes[0] = Some(SpeedChange {
            at_strain: Some(0.3),
            at_force_n: None,
            not_before_strain: None,
            speed_mm_s: 1.0,
        });
        assert!(matches!(
            g.squeeze(&cmd, &mut |_| {}),
            Err(DeviceError::InvalidCommand {
                field: "profile.speed_mm_s",
                ..
            })
        ));
    }

    #[test]
    fn same_seed_same_recording() {
        assert_eq!(
            squeeze(Readout::Current, 50.0, 1.6, 0.7).0,
            squeeze(Readout::Current, 50.0, 1.6, 0.7).0
        );
    }
}
