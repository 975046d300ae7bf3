//! The early decision: stop squeezing once the policy's answer is certain.
//!
//! A squeeze's provisional estimates (the samples so far as if the squeeze ended there, with
//! the Hunt-Crossley fit's standard errors) are due on a [`ProvisionalSchedule`] counted in the
//! messages of its stream: after the [`PROVISIONAL_EVERY`]th, every [`PROVISIONAL_EVERY`] more,
//! and past 40 every [`PROVISIONAL_GROWTH`] more (a slow squeeze has thousands). Both ends of
//! the line count the same messages, so the device node knows when a verdict is due.
//! [`provisional`] forms one while the jaws still compress. The policy names the class its
//! intervals leave no doubt about ([`crate::classify::certain_class`], at the policy's
//! `decision.sigmas`); once one is certain the squeeze releases: the compression ends there,
//! the jaws open, the final estimate is made of the samples streamed as always. A squeeze that
//! never becomes certain ends at its budget and is decided as before.
//!
//! On the line the three steps run in three processes (the estimator forms the provisional
//! estimates, the orchestrator asks the policy, the device node releases). [`EarlyDecision`]
//! is the same decision in one process, a [`SqueezeWatch`] (the skills' tests and benchmarks).
//! It does not decide the object's class: whoever classifies the final estimate does
//! ([`crate::classify::classify`]); the provisional class is kept for the record
//! ([`EarlyDecision::decided`]).

use robots::device::{RawSample, SqueezeControl};

use crate::classify::certain_class;
use crate::estimate::{OnlineEstimator, Phase, Provisional};
use crate::policy::{Classification, Policy};
use crate::squeeze::{estimate_options, SqueezeStart, SqueezeWatch};

/// Stream messages between two provisional estimates (each is a batch estimate of the samples
/// so far: a few tens of microseconds for a fast squeeze).
pub const PROVISIONAL_EVERY: usize = 4;

/// Past 40 messages the next provisional estimate waits for 10 % more: each is a batch estimate
/// of all the samples so far (its speed segments cost the square of their number), so a fixed
/// interval made a slow squeeze's decision cost grow with the cube of its samples; a geometric
/// one keeps it within a few final estimates' worth, and decides at most 10 % of the samples
/// later.
pub const PROVISIONAL_GROWTH: f64 = 1.1;

/// When a squeeze's provisional estimates are due (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProvisionalSchedule {
    next: usize,
}

impl Default for ProvisionalSchedule {
    fn default() -> Self {
        ProvisionalSchedule {
            next: PROVISIONAL_EVERY,
        }
    }
}

impl ProvisionalSchedule {
    /// Whether a provisional estimate is due after the stream's `count`th message (counted
    /// from 1, every message once, in order).
    pub fn due(&mut self, count: usize) -> bool {
        if count < self.next {
            return false;
        }
        let grown = (count as f64 * PROVISIONAL_GROWTH).ceil() as usize;
        self.next = grown.max(count + PROVISIONAL_EVERY);
        true
    }
}

/// The provisional estimate of the samples `estimator` holds, while the jaws still compress
/// (none before contact, during the release, or before enough samples).
pub fn provisional(estimator: &OnlineEstimator) -> Option<Provisional> {
    if estimator.running().phase != Phase::Compression {
        return None;
    }
    estimator.provisional()
}

/// The decision during one squeeze, in one process (module doc).
#[derive(Clone, Debug)]
pub struct EarlyDecision<'a> {
    policy: &'a Policy,
    sigmas: f64,
    estimator: Option<OnlineEstimator>,
    samples: usize,
    schedule: ProvisionalSchedule,
    decided: Option<(Classification, f64)>,
}

impl<'a> EarlyDecision<'a> {
    /// The decision of `policy`, or `None` when the policy asks for none (no `decision:`).
    pub fn new(policy: &'a Policy) -> Option<EarlyDecision<'a>> {
        let sigmas = policy.decision()?.sigmas;
        Some(EarlyDecision {
            policy,
            sigmas,
            estimator: None,
            samples: 0,
            schedule: ProvisionalSchedule::default(),
            decided: None,
        })
    }

    /// The class decided during the squeeze and the sample time (s) it was decided at.
    pub fn decided(&self) -> Option<(&Classification, f64)> {
        self.decided.as_ref().map(|(c, t)| (c, *t))
    }
}

impl SqueezeWatch for EarlyDecision<'_> {
    fn begin(&mut self, start: &SqueezeStart) {
        self.estimator = OnlineEstimator::new(estimate_options(start)).ok();
        self.samples = 0;
        self.schedule = ProvisionalSchedule::default();
        self.decided = None;
    }

    fn sample(&mut self, sample: &RawSample) -> SqueezeControl {
        if self.decided.is_some() {
            return SqueezeControl::Release;
        }
        let Some(estimator) = self.estimator.as_mut() else {
            return SqueezeControl::Continue;
        };
        if estimator.push(*sample).is_err() {
            // A bad sample: the stream is rejected at its end; no decision from it.
            self.estimator = None;
            return SqueezeControl::Continue;
        }
        self.samples += 1;
        if !self.schedule.due(self.samples) {
            return SqueezeControl::Continue;
        }
        let decided = provisional(estimator)
            .and_then(|p| certain_class(self.policy, &p.estimate, p.errors.as_ref(), self.sigmas));
        match decided {
            Some(class) => {
                self.decided = Some((class, sample.time_s));
                SqueezeControl::Release
            }
            None => SqueezeControl::Continue,
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::classify::classify;
    use crate::pick::{approach, grasp};
    use crate::squeeze::{squeeze_watched, EstimatorSink};
    use crate::test_cell::{cell, pick_plan, squeeze_plan};
    use robots::device::{Device, Gripper, ObjectSource, SpeedChange, SqueezeProfile, StopReason};

    const POLICY: &str = include_str!("../../policies/recycling.yaml");

    fn fast_plan() -> crate::squeeze::SqueezePlan {
        let mut plan = squeeze_plan(131.33);
        plan.profile = SqueezeProfile::with_changes(&[SpeedChange {
            at_strain: Some(0.3),
            at_force_n: Some(30.0),
            not_before_strain: None,
            speed_mm_s: 30.0,
        }])
        .unwrap();
        plan
    }

    #[test]
    fn provisional_estimates_come_every_four_messages_then_ten_percent_apart() {
        let mut schedule = ProvisionalSchedule::default();
        let due: Vec<usize> = (1..=100).filter(|&n| schedule.due(n)).collect();
        assert_eq!(
            due,
            [4, 8, 12, 16, 20, 24, 28, 32, 36, 40, 44, 49, 54, 60, 66, 73, 81, 90, 100]
        );
        // A slow squeeze's thousands of samples: a few tens of estimates.
        let mut schedule = ProvisionalSchedule::default();
        let many = (1..=5000).filter(|&n| schedule.due(n)).count();
        assert!((50..70).contains(&many), "{many}");
    }

    #[test]
    fn a_policy_without_a_decision_asks_for_none() {
        let policy = Policy::from_yaml_str(POLICY).unwrap();
        assert!(policy.decision().is_none());
        assert!(EarlyDecision::new(&policy).is_none());
    }

    #[test]
    fn the_squeeze_stops_once_the_class_is_certain_and_the_final_estimate_agrees() {
        let text = POLICY.to_owned() + "decision: {sigmas: 4}\n";
        let policy = Policy::from_yaml_str(&text).unwrap();
        let names = ["small_box", "carton", "steel_can", "aluminium_can"];
        let mut c = cell(Device::Robotiq2F85, &names);
        let plan = pick_plan(Device::Robotiq2F85);
        for name in names {
            let object = c.conveyor.next_object().unwrap().unwrap();
            approach(&mut c.arm, &mut c.gripper, &plan, &object).unwrap();
            grasp(&mut c.gripper, &plan, &object).unwrap();
            let mut decision = EarlyDecision::new(&policy).unwrap();
            let mut sink = EstimatorSink::new();
            let report = squeeze_watched(
                &mut c.gripper,
                &fast_plan(),
                &object,
                &mut sink,
                &mut decision,
            )
            .unwrap();
            let (early, at_s) = decision.decided().expect("a certain class");
            assert_eq!(report.stop, StopReason::Released, "{name}");
            assert!(at_s < report.duration_s);
            let (_, truth) = c.truth(object.id).unwrap();
            assert_eq!(Some(early.class.clone()), truth, "{name}");
            let last = classify(&policy, &sink.finish().unwrap());
            assert_eq!(&last, early, "{name}: the final estimate's class");
            c.gripper.open().unwrap();
        }
    }
}
