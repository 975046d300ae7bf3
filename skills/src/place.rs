//! The place skill: lift the object, carry it over its bin and open.
//!
//! [`place`] lifts the TCP [`PlacePlan::lift_height_m`] straight up from where it is (so that
//! the object clears the belt), moves over the bin pose and opens the jaws fully. It returns the
//! seconds it took (device time).
//!
//! Classifying while transporting: [`squeeze_and_lift`] squeezes the object and starts the lift
//! as soon as the jaws hold it (the force reaches [`LIFT_GRIP_FORCE_N`]), so that the arm rises
//! while the squeeze measures and the decision is made, and returns with the lift still under
//! way; [`carry`] then takes the object to the bin chosen meanwhile, leaving the lift without
//! stopping once the TCP is within [`PlacePlan::blend_radius_m`] of its top
//! ([`RobotArm::blend_move_to_pose`]). The arm's moves are joint-space moves within the plan's
//! [`MotionLimits`] (each joint also within its URDF velocity limit).

use nalgebra::Isometry3;
use robots::device::{DeviceError, SqueezeReport};
use robots::device::{Gripper, MotionLimits, ObjectInfo, RawSample, RobotArm, SqueezeControl};

use crate::error::SkillError;
use crate::squeeze::{squeeze_watched, SampleSink, SqueezePlan, SqueezeStart, SqueezeWatch};

/// Force (N, calibrated) at which the jaws hold the object well enough to lift it.
pub const LIFT_GRIP_FORCE_N: f64 = 5.0;

/// How to place.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacePlan {
    /// Straight up from the grasp before moving to the bin, m.
    pub lift_height_m: f64,
    /// The carry leaves the lift once the TCP is this close to the lift's top, m (0: the arm
    /// stops at the top first).
    pub blend_radius_m: f64,
    pub motion: MotionLimits,
}

/// Lifts, moves over `base_from_bin` and opens.
pub fn place(
    arm: &mut dyn RobotArm,
    gripper: &mut dyn Gripper,
    plan: &PlacePlan,
    base_from_bin: &Isometry3<f64>,
) -> Result<f64, SkillError> {
    let lifted = plan.lifted(arm.tcp_pose()?);
    arm.start_move_to_pose(&lifted, &plan.motion)?;
    carry(arm, gripper, plan, base_from_bin)
}

/// Moves the object over `base_from_bin` (out of the lift under way, if one is: see the module
/// doc) and opens.
pub fn carry(
    arm: &mut dyn RobotArm,
    gripper: &mut dyn Gripper,
    plan: &PlacePlan,
    base_from_bin: &Isometry3<f64>,
) -> Result<f64, SkillError> {
    let carry_s = arm
        .blend_move_to_pose(base_from_bin, plan.blend_radius_m, &plan.motion)?
        .duration_s;
    let open_s = gripper.open()?.duration_s;
    Ok(carry_s + open_s)
}

impl PlacePlan {
    /// The pose `lift_height_m` straight above `base_from_tcp`.
    pub fn lifted(&self, base_from_tcp: Isometry3<f64>) -> Isometry3<f64> {
        let mut lifted = base_from_tcp;
        lifted.translation.vector.z += self.lift_height_m;
        lifted
    }
}

/// What [`squeeze_and_lift`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SqueezeLift {
    pub squeeze: SqueezeReport,
    /// When the lift started, s from the squeeze's start.
    pub lift_started_s: f64,
}

/// Squeezes the object (streamed to `sink`, every sample shown to `watch` too) and lifts it
/// meanwhile: the lift to [`PlacePlan::lift_height_m`] above the grasp starts at the first
/// sample whose force reaches [`LIFT_GRIP_FORCE_N`] (or after the squeeze, if none does). It
/// returns when the squeeze is done, with the lift under way (the arm's next command waits for
/// it, or [`carry`] blends out of it).
pub fn squeeze_and_lift(
    arm: &mut dyn RobotArm,
    gripper: &mut dyn Gripper,
    plans: (&SqueezePlan, &PlacePlan),
    object: &ObjectInfo,
    sink: &mut dyn SampleSink,
    watch: &mut dyn SqueezeWatch,
) -> Result<SqueezeLift, SkillError> {
    let (squeeze_plan, place_plan) = plans;
    let lifted = place_plan.lifted(arm.tcp_pose()?);
    let device = gripper.device();
    let mut lift = LiftOnGrip {
        arm: &mut *arm,
        to: lifted,
        limits: place_plan.motion,
        to_force_n: move |effort| device.effort_to_force_n(effort),
        started_s: None,
        error: None,
        inner: watch,
    };
    let squeeze = squeeze_watched(gripper, squeeze_plan, object, sink, &mut lift)?;
    let (started_s, error) = (lift.started_s, lift.error);
    if let Some(e) = error {
        return Err(e.into());
    }
    let lift_started_s = match started_s {
        Some(t) => t,
        None => {
            arm.start_move_to_pose(&lifted, &place_plan.motion)?;
            squeeze.duration_s
        }
    };
    Ok(SqueezeLift {
        squeeze,
        lift_started_s,
    })
}

/// Starts the lift once the jaws hold the object, and passes every sample on to `inner`.
struct LiftOnGrip<'a, F> {
    arm: &'a mut dyn RobotArm,
    to: Isometry3<f64>,
    limits: MotionLimits,
    to_force_n: F,
    started_s: Option<f64>,
    error: Option<DeviceError>,
    inner: &'a mut dyn SqueezeWatch,
}

impl<F: Fn(f64) -> f64> SqueezeWatch for LiftOnGrip<'_, F> {
    fn begin(&mut self, start: &SqueezeStart) {
        self.inner.begin(start);
    }

    fn sample(&mut self, sample: &RawSample) -> SqueezeControl {
        let held = (self.to_force_n)(sample.effort) >= LIFT_GRIP_FORCE_N;
        if held && self.started_s.is_none() && self.error.is_none() {
            match self.arm.start_move_to_pose(&self.to, &self.limits) {
                Ok(()) => self.started_s = Some(sample.time_s),
                Err(e) => self.error = Some(e),
            }
        }
        self.inner.sample(sample)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::pick::{approach, grasp};
    use crate::test_cell::{bin, cell, pick_plan, PLACE};
    use robots::device::{Device, ObjectSource};

    #[test]
    fn the_object_lands_in_the_bin_it_is_placed_over() {
        let mut c = cell(Device::Robotiq2F85, &["steel_can", "small_box"]);
        let plan = pick_plan(Device::Robotiq2F85);
        for (expected_bin, id) in [("metal", 0), ("paper", 1)] {
            let object = c.conveyor.next_object().unwrap().unwrap();
            assert_eq!(object.id, id);
            approach(&mut c.arm, &mut c.gripper, &plan, &object).unwrap();
            grasp(&mut c.gripper, &plan, &object).unwrap();
            let seconds = place(&mut c.arm, &mut c.gripper, &PLACE, &bin(expected_bin)).unwrap();
            assert!(seconds > 0.5, "{seconds}");
            let landing = c.landings().last().cloned().unwrap();
            assert_eq!(
                (landing.object_id, landing.place.as_str()),
                (id, expected_bin)
            );
        }
        assert_eq!(c.held(), None);
    }

    /// Squeezes a steel can at 80 mm/s to 10 % strain lifting it meanwhile, carries it to the
    /// metal bin with `blend_radius_m`: (squeeze and lift, seconds from the squeeze's start
    /// until over the bin).
    fn squeeze_lift_carry(blend_radius_m: f64) -> (SqueezeLift, f64) {
        use crate::squeeze::{EstimatorSink, NoWatch};
        use crate::test_cell::squeeze_plan;
        use robots::device::CellClock;
        let mut c = cell(Device::Robotiq2F85, &["steel_can"]);
        let plan = pick_plan(Device::Robotiq2F85);
        let object = c.conveyor.next_object().unwrap().unwrap();
        approach(&mut c.arm, &mut c.gripper, &plan, &object).unwrap();
        grasp(&mut c.gripper, &plan, &object).unwrap();
        let t0 = c.clock.now_s();
        let mut sink = EstimatorSink::new();
        let place = PlacePlan {
            blend_radius_m,
            ..PLACE
        };
        // Over before the lift is (as a squeeze decided early is).
        let short = SqueezePlan {
            target_strain: 0.1,
            ..squeeze_plan(80.0)
        };
        let done = squeeze_and_lift(
            &mut c.arm,
            &mut c.gripper,
            (&short, &place),
            &object,
            &mut sink,
            &mut NoWatch,
        )
        .unwrap();
        // The lift began at the grip, part-way into the squeeze, and is still under way when
        // the squeeze is over: the clock stands at the squeeze's end.
        assert!(done.lift_started_s > 0.0 && done.lift_started_s < done.squeeze.duration_s);
        let elapsed = c.clock.now_s() - t0;
        assert!(
            (elapsed - done.squeeze.duration_s).abs() < 1e-9,
            "{elapsed} {done:?}"
        );
        sink.finish().unwrap();
        carry(&mut c.arm, &mut c.gripper, &place, &bin("metal")).unwrap();
        assert_eq!(c.landings().last().unwrap().place, "metal");
        (done, c.landings().last().unwrap().time_s - t0)
    }

    #[test]
    fn the_arm_lifts_while_the_gripper_squeezes_then_carries_to_the_bin() {
        let (_, stop_and_go_s) = squeeze_lift_carry(0.0);
        // Leaving the lift 5 cm below its top instead of stopping there.
        let (done, blended_s) = squeeze_lift_carry(0.05);
        assert!(done.squeeze.duration_s < 0.5, "{done:?}");
        assert!(
            blended_s < stop_and_go_s - 0.1,
            "{blended_s} {stop_and_go_s}"
        );
    }

    #[test]
    fn an_unreachable_bin_fails_and_the_object_stays_in_the_jaws() {
        let mut c = cell(Device::Robotiq2F85, &["steel_can"]);
        let plan = pick_plan(Device::Robotiq2F85);
        let object = c.conveyor.next_object().unwrap().unwrap();
        approach(&mut c.arm, &mut c.gripper, &plan, &object).unwrap();
        grasp(&mut c.gripper, &plan, &object).unwrap();
        let far = crate::test_cell::down(4.0, 0.0, 0.2);
        assert!(matches!(
            place(&mut c.arm, &mut c.gripper, &PLACE, &far),
            Err(crate::SkillError::Device(
                robots::device::DeviceError::Unreachable { .. }
            ))
        ));
        assert_eq!(c.held(), Some(0));
        assert!(c.landings().is_empty());
    }
}
