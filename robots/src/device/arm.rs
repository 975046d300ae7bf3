//! The arm as the skills drive it, simulated or real.
//!
//! - [`RobotArm`]: read the joint state and the TCP pose, move to joints or to a TCP pose within
//!   [`MotionLimits`], stop. Moves block until the arm is at rest at the target (or failed) and
//!   report how long they took ([`MoveReport`]); a real driver watches the arm's modes while it
//!   waits, so a protective stop is an error, never a silent wait. A pose move may also be
//!   started and finished apart ([`RobotArm::start_move_to_pose`], [`RobotArm::finish_move`]),
//!   so that the arm moves while another device works (the gripper squeezes while the arm
//!   lifts), and a move may leave the one under way without stopping
//!   ([`RobotArm::blend_move_to_pose`]: the lift blends into the carry to the bin).
//! - [`JointState`]: joint positions and velocities at one instant.
//!
//! Frames: every pose is `base_from_tcp`, the TCP (the gripper's tool frame) in the arm's base
//! frame, metres and a unit quaternion. Joints in radians, in the order of the arm's URDF chain.

use nalgebra::Isometry3;

use super::error::DeviceError;

/// Joint positions and velocities at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct JointState {
    pub positions_rad: Vec<f64>,
    pub velocities_rad_s: Vec<f64>,
}

/// Speed and acceleration limits of one move. Joint moves (and pose moves, which the arm
/// interpolates in joint space) use the joint limits, capped further by each joint's own
/// published velocity limit; a device may clamp them to its range, never exceed them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionLimits {
    /// Largest joint speed, rad/s (every joint).
    pub joint_speed_rad_s: f64,
    /// Largest joint acceleration, rad/s^2 (every joint).
    pub joint_accel_rad_s2: f64,
}

impl MotionLimits {
    /// The limits the cell uses unless its config says otherwise: 3 rad/s^2 (the middle of the
    /// 2-5 rad/s^2 these arms use for joint-space moves) and no speed cap below each joint's own.
    pub const DEFAULT: MotionLimits = MotionLimits {
        joint_speed_rad_s: f64::INFINITY,
        joint_accel_rad_s2: 3.0,
    };

    /// Checks that the speed is positive (infinite: each joint's own limit) and the
    /// acceleration positive and finite.
    pub fn validate(&self, device: &str) -> Result<(), DeviceError> {
        if self.joint_speed_rad_s.is_nan() || self.joint_speed_rad_s <= 0.0 {
            return Err(DeviceError::invalid(
                device,
                "joint_speed_rad_s",
                self.joint_speed_rad_s,
                "must be > 0",
            ));
        }
        if !(self.joint_accel_rad_s2.is_finite() && self.joint_accel_rad_s2 > 0.0) {
            return Err(DeviceError::invalid(
                device,
                "joint_accel_rad_s2",
                self.joint_accel_rad_s2,
                "must be finite and > 0",
            ));
        }
        Ok(())
    }
}

impl Default for MotionLimits {
    fn default() -> Self {
        MotionLimits::DEFAULT
    }
}

/// What a finished move did.
#[derive(Clone, Debug, PartialEq)]
pub struct MoveReport {
    /// How long the move took, seconds (simulated time for a simulated arm).
    pub duration_s: f64,
    /// The joints the arm ended at.
    pub joints_rad: Vec<f64>,
}

/// An arm the skills drive.
pub trait RobotArm {
    /// The device's name in errors and logs (`"kinova_gen3"`, `"ur10 at 127.0.0.2"`).
    fn name(&self) -> &str;
    /// Number of actuated joints.
    fn dof(&self) -> usize;
    /// The current joint state.
    fn joint_state(&mut self) -> Result<JointState, DeviceError>;
    /// The current `base_from_tcp`.
    fn tcp_pose(&mut self) -> Result<Isometry3<f64>, DeviceError>;
    /// Moves to `target_rad` (one value per joint, inside the limits) and waits until there.
    fn move_joints(
        &mut self,
        target_rad: &[f64],
        limits: &MotionLimits,
    ) -> Result<MoveReport, DeviceError>;
    /// Moves the TCP to `base_from_tcp` (joint-space interpolation; the arm solves the inverse
    /// kinematics itself) and waits until there. `Unreachable` when no joints within the limits
    /// reach it: the arm does not move.
    fn move_to_pose(
        &mut self,
        base_from_tcp: &Isometry3<f64>,
        limits: &MotionLimits,
    ) -> Result<MoveReport, DeviceError>;
    /// Stops any motion now (decelerating within the limits). Stopping an arm at rest is fine.
    fn stop(&mut self) -> Result<(), DeviceError>;
    /// Starts a move as [`RobotArm::move_to_pose`] and returns while the arm moves;
    /// [`RobotArm::finish_move`] waits for it, and every other call of the arm waits for it
    /// first. The default, for arms that cannot be left moving, moves and waits here.
    fn start_move_to_pose(
        &mut self,
        base_from_tcp: &Isometry3<f64>,
        limits: &MotionLimits,
    ) -> Result<(), DeviceError> {
        self.move_to_pose(base_from_tcp, limits).map(drop)
    }
    /// Waits for the move begun by [`RobotArm::start_move_to_pose`]: its report, or `None` when
    /// none is under way (the default's moves are done when they start).
    fn finish_move(&mut self) -> Result<Option<MoveReport>, DeviceError> {
        Ok(None)
    }
    /// Moves the TCP to `base_from_tcp` out of the move under way without stopping, and waits
    /// until there: the arm follows that move until its TCP is within `blend_radius_m` of the
    /// move's target, then leaves it for `base_from_tcp` with the joint velocities it has
    /// (within `limits` and each joint's position limits), as a UR `movej` with a blend radius
    /// does. With no move under way (or a radius of 0, or an arm that cannot blend: the
    /// default) the move under way is finished first. The report's duration counts from this
    /// call.
    fn blend_move_to_pose(
        &mut self,
        base_from_tcp: &Isometry3<f64>,
        blend_radius_m: f64,
        limits: &MotionLimits,
    ) -> Result<MoveReport, DeviceError> {
        let _ = blend_radius_m;
        self.finish_move()?;
        self.move_to_pose(base_from_tcp, limits)
    }
}

impl<T: RobotArm + ?Sized> RobotArm for &mut T {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn dof(&self) -> usize {
        (**self).dof()
    }
    fn joint_state(&mut self) -> Result<JointState, DeviceError> {
        (**self).joint_state()
    }
    fn tcp_pose(&mut self) -> Result<Isometry3<f64>, DeviceError> {
        (**self).tcp_pose()
    }
    fn move_joints(
        &mut self,
        target_rad: &[f64],
        limits: &MotionLimits,
    ) -> Result<MoveReport, DeviceError> {
        (**self).move_joints(target_rad, limits)
    }
    fn move_to_pose(
        &mut self,
        base_from_tcp: &Isometry3<f64>,
        limits: &MotionLimits,
    ) -> Result<MoveReport, DeviceError> {
        (**self).move_to_pose(base_from_tcp, limits)
    }
    fn stop(&mut self) -> Result<(), DeviceError> {
        (**self).stop()
    }
    fn start_move_to_pose(
        &mut self,
        base_from_tcp: &Isometry3<f64>,
        limits: &MotionLimits,
    ) -> Result<(), DeviceError> {
        (**self).start_move_to_pose(base_from_tcp, limits)
    }
    fn finish_move(&mut self) -> Result<Option<MoveReport>, DeviceError> {
        (**self).finish_move()
    }
    fn blend_move_to_pose(
        &mut self,
        base_from_tcp: &Isometry3<f64>,
        blend_radius_m: f64,
        limits: &MotionLimits,
    ) -> Result<MoveReport, DeviceError> {
        (**self).blend_move_to_pose(base_from_tcp, blend_radius_m, limits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_validation_names_the_field() {
        assert!(MotionLimits::DEFAULT.validate("arm").is_ok());
        let bad = MotionLimits {
            joint_speed_rad_s: 0.0,
            ..MotionLimits::DEFAULT
        };
        assert!(matches!(
            bad.validate("arm"),
            Err(DeviceError::InvalidCommand {
                field: "joint_speed_rad_s",
                ..
            })
        ));
        let bad = MotionLimits {
            joint_accel_rad_s2: f64::NAN,
            ..MotionLimits::DEFAULT
        };
        assert!(matches!(
            bad.validate("arm"),
            Err(DeviceError::InvalidCommand {
                field: "joint_accel_rad_s2",
                ..
            })
        ));
    }
}
