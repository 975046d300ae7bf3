//! The squeeze skill: one compression/release cycle of the object between the jaws, its
//! samples streamed to a [`SampleSink`] as they are taken.
//!
//! [`squeeze`] moves the jaws to just above the object (a re-squeeze starts from there again),
//! tells the sink how the squeeze starts ([`SqueezeStart`]: device, width, thickness, contact
//! area), streams every sample, and ends the stream with the device's report (or aborts it
//! when the device fails). The sink is where the estimate is made:
//! - in the line, the device node's sink publishes the stream to the estimator process;
//! - [`EstimatorSink`] estimates in-process with the same [`OnlineEstimator`] the estimator
//!   process runs (that process feeds its received stream into an `EstimatorSink` too), so
//!   both paths give the same numbers.
//!
//! The plan's [`SqueezeProfile`] changes the closing speed part-way (so that the compression
//! alone tells the Hunt-Crossley `eta` from `K`). [`squeeze_watched`] also shows every sample
//! to a [`SqueezeWatch`], which may end the compression there (the early decision,
//! [`crate::decide`]) or act meanwhile (start the lift, [`crate::place::squeeze_and_lift`]).

use robots::device::{
    contact_area_mm2, Device, Gripper, ObjectInfo, RawSample, SqueezeCommand, SqueezeControl,
    SqueezeProfile, SqueezeReport, StopCondition,
};

use crate::error::SkillError;
use crate::estimate::{EstimateError, EstimateOptions, MaterialEstimate, OnlineEstimator};

/// How to squeeze.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SqueezePlan {
    /// Closing speed at the start, mm/s (the jaws open at the profile's fastest).
    pub speed_mm_s: f64,
    /// Speed changes part-way ([`SqueezeProfile::CONSTANT`]: none).
    pub profile: SqueezeProfile,
    /// Stop the compression at this strain ...
    pub target_strain: f64,
    /// ... or at this force, N, whichever comes first ...
    pub force_limit_n: f64,
    /// ... or once it has lasted this long (device time since its first sample, s); `None`:
    /// no time budget.
    pub budget_s: Option<f64>,
    /// The squeeze starts this far above the object's thickness, mm.
    pub start_margin_mm: f64,
}

/// How a squeeze starts: what the estimator needs before the first sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SqueezeStart {
    pub device: Device,
    /// Jaw gap at the start, mm.
    pub width_mm: f64,
    /// The object's thickness (L0), mm, where known.
    pub thickness_mm: Option<f64>,
    /// The smaller of the pad and the object's face, mm².
    pub contact_area_mm2: f64,
}

/// Where a squeeze's stream goes. An `Err` stops the squeeze's streaming (the device still
/// finishes its cycle) and fails the skill with [`SkillError::Sink`].
pub trait SampleSink {
    fn begin(&mut self, start: &SqueezeStart) -> Result<(), String>;
    fn sample(&mut self, sample: RawSample) -> Result<(), String>;
    /// The squeeze finished normally.
    fn end(&mut self, report: &SqueezeReport) -> Result<(), String>;
    /// The squeeze failed part-way: discard what was streamed.
    fn abort(&mut self, why: &str) -> Result<(), String>;
}

/// Sees a squeeze's samples as they are taken, and may end its compression.
pub trait SqueezeWatch {
    /// The squeeze starts (before its first sample).
    fn begin(&mut self, _start: &SqueezeStart) {}
    /// After each sample: go on, or release now.
    fn sample(&mut self, sample: &RawSample) -> SqueezeControl;
}

/// A watch that never acts.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoWatch;

impl SqueezeWatch for NoWatch {
    fn sample(&mut self, _sample: &RawSample) -> SqueezeControl {
        SqueezeControl::Continue
    }
}

/// Two watches: both see every sample; either may release.
#[allow(missing_debug_implementations)]
pub struct BothWatches<'a>(pub &'a mut dyn SqueezeWatch, pub &'a mut dyn SqueezeWatch);

impl SqueezeWatch for BothWatches<'_> {
    fn begin(&mut self, start: &SqueezeStart) {
        self.0.begin(start);
        self.1.begin(start);
    }

    fn sample(&mut self, sample: &RawSample) -> SqueezeControl {
        let (a, b) = (self.0.sample(sample), self.1.sample(sample));
        if a == SqueezeControl::Release || b == SqueezeControl::Release {
            SqueezeControl::Release
        } else {
            SqueezeControl::Continue
        }
    }
}

/// Squeezes the object between the jaws once (see the module doc).
pub fn squeeze(
    gripper: &mut dyn Gripper,
    plan: &SqueezePlan,
    object: &ObjectInfo,
    sink: &mut dyn SampleSink,
) -> Result<SqueezeReport, SkillError> {
    squeeze_watched(gripper, plan, object, sink, &mut NoWatch)
}

/// [`squeeze`], every sample shown to `watch` after the sink has it.
pub fn squeeze_watched(
    gripper: &mut dyn Gripper,
    plan: &SqueezePlan,
    object: &ObjectInfo,
    sink: &mut dyn SampleSink,
    watch: &mut dyn SqueezeWatch,
) -> Result<SqueezeReport, SkillError> {
    if let Some(t) = object.thickness_mm {
        let width_mm = (t + plan.start_margin_mm).min(gripper.max_width_mm());
        gripper.move_to_width(width_mm)?;
    }
    let device = gripper.device();
    let start = SqueezeStart {
        device,
        width_mm: gripper.width_mm()?,
        thickness_mm: object.thickness_mm,
        contact_area_mm2: contact_area_mm2(device.default_pad_area_mm2(), object.face_mm),
    };
    let cmd = SqueezeCommand {
        speed_mm_s: plan.speed_mm_s,
        stop: StopCondition::strain_or_force(plan.target_strain, plan.force_limit_n),
        thickness_mm: object.thickness_mm,
        profile: plan.profile,
    };
    // Refused before anything streams: the sink never hears of it.
    cmd.validate(gripper.name())?;
    sink.begin(&start).map_err(SkillError::Sink)?;
    watch.begin(&start);
    let mut sink_error = None;
    let mut first_s = None;
    let result = gripper.squeeze_controlled(&cmd, &mut |s| {
        if sink_error.is_none() {
            sink_error = sink.sample(s).err();
        }
        let control = watch.sample(&s);
        let start_s = *first_s.get_or_insert(s.time_s);
        if plan.budget_s.is_some_and(|b| s.time_s - start_s >= b) {
            return SqueezeControl::Release;
        }
        control
    });
    match (result, sink_error) {
        (Ok(report), None) => {
            sink.end(&report).map_err(SkillError::Sink)?;
            Ok(report)
        }
        (Ok(_), Some(e)) => Err(SkillError::Sink(e)),
        (Err(e), _) => {
            sink.abort(&e.to_string()).map_err(SkillError::Sink)?;
            Err(e.into())
        }
    }
}

/// The estimator's options for a squeeze that starts as `start` says.
pub fn estimate_options(start: &SqueezeStart) -> EstimateOptions {
    let mut opts = EstimateOptions::new(start.device);
    opts.thickness_mm = start.thickness_mm;
    opts.contact_area_mm2 = Some(start.contact_area_mm2);
    opts
}

/// Estimates a squeeze while it streams (module doc): [`EstimatorSink::finish`] gives the
/// final estimate, or why there is none (the first bad sample, an aborted stream, ...).
#[derive(Clone, Debug, Default)]
pub struct EstimatorSink {
    estimator: Option<OnlineEstimator>,
    /// The first error of the stream; the rest is drained.
    error: Option<String>,
    ended: bool,
}

impl EstimatorSink {
    pub fn new() -> EstimatorSink {
        EstimatorSink::default()
    }

    /// The estimator, once the squeeze has begun (for running estimates).
    pub fn estimator(&self) -> Option<&OnlineEstimator> {
        self.estimator.as_ref()
    }

    /// Whether the stream has had a bad sample (it is then rejected at the end).
    pub fn failed(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// The stream ended normally (its end marker arrived).
    pub fn ended(&mut self) {
        self.ended = true;
    }

    /// The final estimate of a squeeze whose stream has ended.
    pub fn finish(self) -> Result<MaterialEstimate, String> {
        if let Some(e) = self.error {
            return Err(e);
        }
        if !self.ended {
            return Err("the stream did not end".into());
        }
        let estimator = self.estimator.ok_or("the stream did not begin")?;
        estimator.finish().map_err(|e: EstimateError| e.to_string())
    }
}

impl SampleSink for EstimatorSink {
    fn begin(&mut self, start: &SqueezeStart) -> Result<(), String> {
        *self = EstimatorSink::default();
        match OnlineEstimator::new(estimate_options(start)) {
            Ok(e) => self.estimator = Some(e),
            Err(e) => self.error = Some(e.to_string()),
        }
        Ok(())
    }

    fn sample(&mut self, sample: RawSample) -> Result<(), String> {
        if self.error.is_none() {
            if let Some(estimator) = self.estimator.as_mut() {
                if let Err(e) = estimator.push(sample) {
                    self.error = Some(e.to_string());
                }
            }
        }
        Ok(())
    }

    fn end(&mut self, _report: &SqueezeReport) -> Result<(), String> {
        self.ended = true;
        Ok(())
    }

    fn abort(&mut self, why: &str) -> Result<(), String> {
        self.error
            .get_or_insert_with(|| format!("squeeze aborted: {why}"));
        Ok(())
    }
}

/// Squeezes and estimates in-process: the squeeze's report and the final estimate (or why
/// there is none).
pub fn squeeze_and_estimate(
    gripper: &mut dyn Gripper,
    plan: &SqueezePlan,
    object: &ObjectInfo,
) -> Result<(SqueezeReport, Result<MaterialEstimate, String>), SkillError> {
    let mut sink = EstimatorSink::new();
    let report = squeeze(gripper, plan, object, &mut sink)?;
    Ok((report, sink.finish()))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::estimate::estimate;
    use crate::pick::{approach, grasp};
    use crate::test_cell::{cell, pick_plan, squeeze_plan};
    use robots::device::ObjectSource;
    use robots::sim::cell::SimCell;

    /// Picks the next object; returns it.
    fn picked(c: &mut SimCell, device: Device) -> ObjectInfo {
        let plan = pick_plan(device);
        let object = c.conveyor.next_object().unwrap().unwrap();
        approach(&mut c.arm, &mut c.gripper, &plan, &object).unwrap();
        grasp(&mut c.gripper, &plan, &object).unwrap();
        object
    }

    /// Keeps every message of the stream.
    #[derive(Default)]
    struct Keep {
        start: Option<SqueezeStart>,
        samples: Vec<RawSample>,
        ended: bool,
        aborted: Option<String>,
        fail_at: Option<usize>,
    }

    impl SampleSink for Keep {
        fn begin(&mut self, start: &SqueezeStart) -> Result<(), String> {
            self.start = Some(*start);
            Ok(())
        }
        fn sample(&mut self, sample: RawSample) -> Result<(), String> {
            if self.fail_at == Some(self.samples.len()) {
                return Err("link down".into());
            }
            self.samples.push(sample);
            Ok(())
        }
        fn end(&mut self, _report: &SqueezeReport) -> Result<(), String> {
            self.ended = true;
            Ok(())
        }
        fn abort(&mut self, why: &str) -> Result<(), String> {
            self.aborted = Some(why.to_string());
            Ok(())
        }
    }

    #[test]
    fn the_in_process_estimate_is_the_batch_estimate_of_the_stream() {
        for device in [Device::Robotiq2F85, Device::RobotiqFt300] {
            let mut c = cell(device, &["steel_can"]);
            let object = picked(&mut c, device);
            let speed = if device == Device::RobotiqFt300 {
                30.0
            } else {
                1.6
            };
            let mut keep = Keep::default();
            let report = squeeze(&mut c.gripper, &squeeze_plan(speed), &object, &mut keep).unwrap();
            assert!(keep.ended && keep.aborted.is_none());
            assert_eq!(report.samples, keep.samples.len());
            let start = keep.start.unwrap();
            assert_eq!(start.thickness_mm, object.thickness_mm);
            assert_eq!(
                start.contact_area_mm2,
                contact_area_mm2(device.default_pad_area_mm2(), object.face_mm)
            );
            let batch = estimate(&keep.samples, &estimate_options(&start)).unwrap();

            let mut c = cell(device, &["steel_can"]);
            let object = picked(&mut c, device);
            let (_, online) =
                squeeze_and_estimate(&mut c.gripper, &squeeze_plan(speed), &object).unwrap();
            assert_eq!(online.unwrap(), batch, "{device:?}");
        }
    }

    #[test]
    fn a_steel_can_squeezed_at_the_study_speed_estimates_near_its_table_values() {
        let mut c = cell(Device::Robotiq2F85, &["steel_can"]);
        let object = picked(&mut c, Device::Robotiq2F85);
        let (report, estimate) =
            squeeze_and_estimate(&mut c.gripper, &squeeze_plan(1.6), &object).unwrap();
        let hc = estimate.unwrap().hunt_crossley.unwrap();
        // The study's steel can: K = 44303 Pa; one grasp spreads a few per cent.
        assert!((hc.k_pa / 44303.0 - 1.0).abs() < 0.15, "{hc:?}");
        assert!(
            report.duration_s > 30.0,
            "1.6 mm/s is slow: {}",
            report.duration_s
        );
        // The jaws are back where the squeeze started.
        let back = c.gripper.width_mm().unwrap();
        assert!(
            (back - (object.thickness_mm.unwrap() + 5.0)).abs() < 0.5,
            "{back}"
        );
    }

    #[test]
    fn jaws_around_nothing_give_no_estimate() {
        let mut c = cell(Device::Robotiq2F85, &["steel_can"]);
        let object = c.conveyor.next_object().unwrap().unwrap();
        // Not picked: the arm is at home, the can still on the belt.
        let (_, estimate) =
            squeeze_and_estimate(&mut c.gripper, &squeeze_plan(30.0), &object).unwrap();
        assert!(estimate.is_err(), "{estimate:?}");
    }

    #[test]
    fn a_failing_sink_fails_the_skill_and_a_refused_command_streams_nothing() {
        let mut c = cell(Device::Robotiq2F85, &["steel_can"]);
        let object = picked(&mut c, Device::Robotiq2F85);
        let mut keep = Keep {
            fail_at: Some(10),
            ..Keep::default()
        };
        let e = squeeze(&mut c.gripper, &squeeze_plan(30.0), &object, &mut keep).unwrap_err();
        assert_eq!(e, SkillError::Sink("link down".into()));
        assert_eq!(keep.samples.len(), 10);
        assert!(!keep.ended);

        let mut keep = Keep::default();
        let mut plan = squeeze_plan(30.0);
        plan.speed_mm_s = 500.0;
        let e = squeeze(&mut c.gripper, &plan, &object, &mut keep).unwrap_err();
        assert!(matches!(e, SkillError::Device(_)), "{e:?}");
        // The 2F-85 refuses 500 mm/s itself, after begin: the stream is aborted.
        assert!(keep.aborted.is_some() || keep.start.is_none());
    }
}
