//! Simulated joint-space motion of an arm.
//!
//! - [`JointMove`]: a synchronised straight-line move in joint space, `q(t) = from + s(t) (to -
//!   from)`, with `s` a trapezoidal (or, for short moves, triangular) profile from 0 to 1. The
//!   profile's peak rate and acceleration are the largest that keep every joint within its
//!   published velocity limit (URDF) and the common acceleration limit, so all joints start and
//!   finish together and the slowest joint runs at its limits. Pure: plan, then sample at `t`.
//! - [`SimArm`]: the current joints and simulated time of one arm; executes moves (joint
//!   targets or TCP poses through IK) and reports each move.
//!
//! Acceleration limit: the URDFs carry none, so the simulation uses
//! [`DEFAULT_JOINT_ACCEL_RAD_S2`] = 3 rad/s^2 for every joint (a mid value of the 2-5 rad/s^2
//! range of these arms' joint-space moves; callers may pass their own).

use nalgebra::Isometry3;

use super::arm::Arm;
use super::KinematicsError;

/// Joint acceleration limit used by the simulated arms.
pub const DEFAULT_JOINT_ACCEL_RAD_S2: f64 = 3.0;

pub use crate::device::arm::JointState;

/// A planned synchronised joint-space move.
#[derive(Clone, Debug, PartialEq)]
pub struct JointMove {
    from_rad: Vec<f64>,
    to_rad: Vec<f64>,
    delta_rad: Vec<f64>,
    /// Peak of ds/dt (1/s) and |d2s/dt2| (1/s^2) of the path parameter.
    peak_rate_per_s: f64,
    accel_per_s2: f64,
    accel_time_s: f64,
    duration_s: f64,
}

/// Checks a joint move's inputs: the speed cap positive (infinite: none), the acceleration
/// limit positive and finite, both ends inside the joints' limits.
pub(super) fn check_move(
    arm: &Arm,
    from_rad: &[f64],
    to_rad: &[f64],
    speed_cap_rad_s: f64,
    accel_limit_rad_s2: f64,
) -> Result<(), KinematicsError> {
    if speed_cap_rad_s.is_nan() || speed_cap_rad_s <= 0.0 {
        return Err(KinematicsError::InvalidParameter {
            what: "joint speed cap (rad/s)",
            value: speed_cap_rad_s,
        });
    }
    if !(accel_limit_rad_s2.is_finite() && accel_limit_rad_s2 > 0.0) {
        return Err(KinematicsError::InvalidParameter {
            what: "joint acceleration limit (rad/s^2)",
            value: accel_limit_rad_s2,
        });
    }
    arm.check_within_limits(from_rad)?;
    arm.check_within_limits(to_rad)
}

impl JointMove {
    /// Plans the move `from_rad` -> `to_rad` for `arm` (both inside its limits) with joint
    /// acceleration limit `accel_limit_rad_s2` and each joint's published velocity limit.
    pub fn plan(
        arm: &Arm,
        from_rad: &[f64],
        to_rad: &[f64],
        accel_limit_rad_s2: f64,
    ) -> Result<JointMove, KinematicsError> {
        JointMove::plan_capped(arm, from_rad, to_rad, f64::INFINITY, accel_limit_rad_s2)
    }

    /// As [`JointMove::plan`], with every joint's speed also capped at `speed_cap_rad_s`
    /// (positive; infinite: no cap below the published limits).
    pub fn plan_capped(
        arm: &Arm,
        from_rad: &[f64],
        to_rad: &[f64],
        speed_cap_rad_s: f64,
        accel_limit_rad_s2: f64,
    ) -> Result<JointMove, KinematicsError> {
        check_move(arm, from_rad, to_rad, speed_cap_rad_s, accel_limit_rad_s2)?;
        let delta_rad: Vec<f64> = to_rad.iter().zip(from_rad).map(|(t, f)| t - f).collect();
        // Path-parameter limits: every joint j needs rate * |d_j| <= v_j, accel * |d_j| <= a.
        let mut peak_rate_per_s = f64::INFINITY;
        let mut accel_per_s2 = f64::INFINITY;
        for (d, joint) in delta_rad.iter().zip(arm.joints()) {
            if d.abs() > 0.0 {
                let speed_rad_s = joint.velocity_limit_rad_s.min(speed_cap_rad_s);
                peak_rate_per_s = peak_rate_per_s.min(speed_rad_s / d.abs());
                accel_per_s2 = accel_per_s2.min(accel_limit_rad_s2 / d.abs());
            }
        }
        let (accel_time_s, duration_s) = if accel_per_s2.is_infinite() {
            (0.0, 0.0)
        } else if peak_rate_per_s * peak_rate_per_s / accel_per_s2 >= 1.0 {
            // Triangular: the rate limit is never reached.
            let t_a = (1.0 / accel_per_s2).sqrt();
            peak_rate_per_s = accel_per_s2 * t_a;
            (t_a, 2.0 * t_a)
        } else {
            let t_a = peak_rate_per_s / accel_per_s2;
            (t_a, t_a + 1.0 / peak_rate_per_s)
        };
        Ok(JointMove {
            from_rad: from_rad.to_vec(),
            to_rad: to_rad.to_vec(),
            delta_rad,
            peak_rate_per_s,
            accel_per_s2,
            accel_time_s,
            duration_s,
        })
    }

    /// Time the move takes.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The start joints.
    pub fn from_rad(&self) -> &[f64] {
        &self.from_rad
    }

    /// The target joints.
    pub fn to_rad(&self) -> &[f64] {
        &self.to_rad
    }

    /// The joint state `t_s` after the start (clamped to [0, duration]).
    pub fn sample(&self, t_s: f64) -> JointState {
        let (s, rate) = self.path_at(t_s);
        JointState {
            positions_rad: if s >= 1.0 {
                self.to_rad.clone()
            } else {
                self.from_rad
                    .iter()
                    .zip(&self.delta_rad)
                    .map(|(f, d)| f + s * d)
                    .collect()
            },
            velocities_rad_s: self.delta_rad.iter().map(|d| rate * d).collect(),
        }
    }

    /// Path parameter s in [0, 1] and its rate ds/dt at `t_s`.
    fn path_at(&self, t_s: f64) -> (f64, f64) {
        let (a, t_a, total) = (self.accel_per_s2, self.accel_time_s, self.duration_s);
        if total <= 0.0 || t_s >= total {
            return (1.0, 0.0);
        }
        let t = t_s.max(0.0);
        if t < t_a {
            (0.5 * a * t * t, a * t)
        } else if t <= total - t_a {
            (
                0.5 * a * t_a * t_a + self.peak_rate_per_s * (t - t_a),
                self.peak_rate_per_s,
            )
        } else {
            let remaining = total - t;
            (1.0 - 0.5 * a * remaining * remaining, a * remaining)
        }
    }
}

/// The duration of the move `from_rad` -> `to_rad` (see [`JointMove::plan`]).
pub fn move_duration_s(
    arm: &Arm,
    from_rad: &[f64],
    to_rad: &[f64],
    accel_limit_rad_s2: f64,
) -> Result<f64, KinematicsError> {
    JointMove::plan(arm, from_rad, to_rad, accel_limit_rad_s2).map(|m| m.duration_s())
}

/// What one executed move did.
#[derive(Clone, Debug, PartialEq)]
pub struct MoveReport {
    /// Simulated time at the start of the move.
    pub start_time_s: f64,
    /// The move (its duration, and states at any time within it).
    pub joint_move: JointMove,
}

impl MoveReport {
    /// How long the move took.
    pub fn duration_s(&self) -> f64 {
        self.joint_move.duration_s()
    }
}

/// A simulated arm: current joints and simulated time; moves complete instantly in wall time and
/// advance the simulated time by their duration.
#[derive(Clone, Debug)]
pub struct SimArm {
    arm: Arm,
    joints_rad: Vec<f64>,
    time_s: f64,
    accel_limit_rad_s2: f64,
}

impl SimArm {
    /// An arm at `joints_rad` (inside the limits) at time 0.
    pub fn new(
        arm: Arm,
        joints_rad: &[f64],
        accel_limit_rad_s2: f64,
    ) -> Result<SimArm, KinematicsError> {
        arm.check_within_limits(joints_rad)?;
        if !(accel_limit_rad_s2.is_finite() && accel_limit_rad_s2 > 0.0) {
            return Err(KinematicsError::InvalidParameter {
                what: "joint acceleration limit (rad/s^2)",
                value: accel_limit_rad_s2,
            });
        }
        Ok(SimArm {
            joints_rad: joints_rad.to_vec(),
            arm,
            time_s: 0.0,
            accel_limit_rad_s2,
        })
    }

    /// An arm at its home pose at time 0, with [`DEFAULT_JOINT_ACCEL_RAD_S2`].
    pub fn at_home(arm: Arm) -> SimArm {
        SimArm {
            joints_rad: arm.home_rad().to_vec(),
            arm,
            time_s: 0.0,
            accel_limit_rad_s2: DEFAULT_JOINT_ACCEL_RAD_S2,
        }
    }

    /// The arm's kinematics.
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// The current joints.
    pub fn joints_rad(&self) -> &[f64] {
        &self.joints_rad
    }

    /// The current joint state (at rest between moves).
    pub fn state(&self) -> JointState {
        JointState {
            positions_rad: self.joints_rad.clone(),
            velocities_rad_s: vec![0.0; self.joints_rad.len()],
        }
    }

    /// Puts the arm at `joints_rad` (inside the limits), where a move planned elsewhere (a
    /// [`super::RetargetMove`]) ends; the time does not change.
    pub fn set_joints(&mut self, joints_rad: &[f64]) -> Result<(), KinematicsError> {
        self.arm.check_within_limits(joints_rad)?;
        self.joints_rad = joints_rad.to_vec();
        Ok(())
    }

    /// Simulated time since creation.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The current `base_from_tcp`.
    pub fn base_from_tcp(&self) -> Result<Isometry3<f64>, KinematicsError> {
        self.arm.fk_tcp(&self.joints_rad)
    }

    /// Moves to `target_rad`; the arm ends there and time advances by the move's duration.
    pub fn move_joints(&mut self, target_rad: &[f64]) -> Result<MoveReport, KinematicsError> {
        self.move_joints_capped(target_rad, f64::INFINITY, self.accel_limit_rad_s2)
    }

    /// As [`SimArm::move_joints`] with a joint speed cap and acceleration limit of this move.
    pub fn move_joints_capped(
        &mut self,
        target_rad: &[f64],
        speed_cap_rad_s: f64,
        accel_limit_rad_s2: f64,
    ) -> Result<MoveReport, KinematicsError> {
        let joint_move = JointMove::plan_capped(
            &self.arm,
            &self.joints_rad,
            target_rad,
            speed_cap_rad_s,
            accel_limit_rad_s2,
        )?;
        let report = MoveReport {
            start_time_s: self.time_s,
            joint_move,
        };
        self.time_s += report.duration_s();
        self.joints_rad = target_rad.to_vec();
        Ok(report)
    }

    /// Moves the TCP to `base_from_tcp` (IK from the current joints, then a joint move).
    pub fn move_to_pose(
        &mut self,
        base_from_tcp: &Isometry3<f64>,
    ) -> Result<MoveReport, KinematicsError> {
        let solution = self.arm.ik(base_from_tcp, &self.joints_rad)?;
        self.move_joints(&solution.joints_rad)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::kinematics::{ArmModel, JointLimits};
    use proptest::prelude::*;
    use std::f64::consts::PI;

    const A: f64 = DEFAULT_JOINT_ACCEL_RAD_S2;

    fn ur10() -> Arm {
        ArmModel::Ur10.load().unwrap()
    }

    #[test]
    fn single_joint_trapezoid_has_the_analytic_duration() {
        let arm = ur10();
        let from = arm.home_rad().to_vec();
        // shoulder_pan 3 rad at v = 2 pi / 3 rad/s reaches its speed limit: T = d / v + v / a.
        let mut to = from.clone();
        to[0] += 3.0;
        let v = 2.0943951023931953;
        let m = JointMove::plan(&arm, &from, &to, A).unwrap();
        assert!(
            (m.duration_s() - (3.0 / v + v / A)).abs() < 1e-12,
            "{}",
            m.duration_s()
        );
        let cruise = m.sample(m.duration_s() / 2.0);
        assert!((cruise.velocities_rad_s[0] - v).abs() < 1e-12);
        // wrist_3 3 rad at v = pi rad/s never reaches it (v^2 / a > d): T = 2 sqrt(d / a).
        let mut to = from.clone();
        to[5] = 3.0;
        let m = JointMove::plan(&arm, &from, &to, A).unwrap();
        assert!((m.duration_s() - 2.0 * (3.0 / A).sqrt()).abs() < 1e-12);
        let peak = m.sample(m.duration_s() / 2.0).velocities_rad_s[5];
        assert!((peak - (3.0 * A).sqrt()).abs() < 1e-12 && peak < PI);
        assert!((move_duration_s(&arm, &from, &to, A).unwrap() - m.duration_s()).abs() < 1e-15);
    }

    #[test]
    fn no_motion_takes_no_time() {
        let arm = ur10();
        let m = JointMove::plan(&arm, arm.home_rad(), arm.home_rad(), A).unwrap();
        assert_eq!(m.duration_s(), 0.0);
        assert_eq!(m.sample(0.0).positions_rad, arm.home_rad());
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let arm = ur10();
        let home = arm.home_rad().to_vec();
        let mut beyond = home.clone();
        beyond[2] = 3.5; // elbow is limited to +-pi
        assert!(matches!(
            JointMove::plan(&arm, &home, &beyond, A),
            Err(KinematicsError::OutOfLimits { ref joint, .. }) if joint == "elbow_joint"
        ));
        assert!(matches!(
            JointMove::plan(&arm, &home, &home, 0.0),
            Err(KinematicsError::InvalidParameter { .. })
        ));
        assert!(matches!(
            JointMove::plan(&arm, &home, &home[..5], A),
            Err(KinematicsError::JointCount { .. })
        ));
        assert!(SimArm::new(arm, &beyond, A).is_err());
    }

    #[test]
    fn sim_arm_moves_advance_time_and_reach_poses() {
        let arm = ArmModel::KinovaGen3.load().unwrap();
        let mut sim = SimArm::at_home(arm.clone());
        assert_eq!(sim.time_s(), 0.0);
        let home_tcp = sim.base_from_tcp().unwrap();
        let target = nalgebra::Translation3::new(0.0, 0.1, -0.15) * home_tcp;
        let first = sim.move_to_pose(&target).unwrap();
        assert!(first.duration_s() > 0.0);
        assert_eq!(first.start_time_s, 0.0);
        assert!((sim.time_s() - first.duration_s()).abs() < 1e-15);
        let reached = sim.base_from_tcp().unwrap();
        assert!((reached.translation.vector - target.translation.vector).norm() < 1e-6);
        assert_eq!(
            first.joint_move.sample(first.duration_s()).positions_rad,
            sim.joints_rad()
        );
        let back = sim.move_joints(arm.home_rad()).unwrap();
        assert!((back.start_time_s - first.duration_s()).abs() < 1e-15);
        assert!((sim.time_s() - first.duration_s() - back.duration_s()).abs() < 1e-12);
        assert_eq!(sim.state().positions_rad, arm.home_rad());
        assert!(sim.state().velocities_rad_s.iter().all(|v| *v == 0.0));
    }

    fn joints_from(arm: &Arm, fractions: &[f64]) -> Vec<f64> {
        arm.joints()
            .iter()
            .zip(fractions)
            .map(|(j, f)| match j.limits {
                JointLimits::Continuous => (2.0 * f - 1.0) * 2.0 * PI,
                JointLimits::Bounded {
                    lower_rad,
                    upper_rad,
                } => lower_rad + f * (upper_rad - lower_rad),
            })
            .collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn moves_are_synchronised_and_within_limits(
            fractions in proptest::collection::vec(0.0..1.0_f64, 14),
            accel in 1.0..6.0_f64,
            ur in any::<bool>(),
        ) {
            let arm = if ur { ur10() } else { ArmModel::KinovaGen3.load().unwrap() };
            let dof = arm.dof();
            let from = joints_from(&arm, &fractions[..dof]);
            let to = joints_from(&arm, &fractions[dof..]);
            let m = JointMove::plan(&arm, &from, &to, accel).unwrap();
            let total = m.duration_s();
            prop_assert_eq!(m.sample(0.0).positions_rad, from.clone());
            prop_assert_eq!(m.sample(total).positions_rad, to.clone());
            // No joint could do its own move faster than the synchronised one.
            for (j, joint) in arm.joints().iter().enumerate() {
                let d = (to[j] - from[j]).abs();
                let v = joint.velocity_limit_rad_s;
                let alone = if v * v / accel >= d { 2.0 * (d / accel).sqrt() } else { d / v + v / accel };
                prop_assert!(alone <= total + 1e-9);
            }
            let n = 400;
            let dt = total / n as f64;
            let mut previous = m.sample(0.0);
            let mut slowest_at_limit = false;
            for k in 1..=n {
                let state = m.sample(k as f64 * dt);
                for (j, joint) in arm.joints().iter().enumerate() {
                    let v = state.velocities_rad_s[j];
                    prop_assert!(v.abs() <= joint.velocity_limit_rad_s * (1.0 + 1e-9));
                    prop_assert!((v - previous.velocities_rad_s[j]).abs() <= accel * dt * (1.0 + 1e-9) + 1e-12);
                    // Straight line in joint space: every joint is the same fraction of the way.
                    let d = to[j] - from[j];
                    if d.abs() > 1e-9 {
                        let s = (state.positions_rad[j] - from[j]) / d;
                        let s0 = (state.positions_rad[0] - from[0]) / (to[0] - from[0]);
                        if (to[0] - from[0]).abs() > 1e-9 {
                            prop_assert!((s - s0).abs() < 1e-9);
                        }
                        prop_assert!((-1e-12..=1.0 + 1e-12).contains(&s));
                        let at_speed = (v.abs() - joint.velocity_limit_rad_s).abs() < 1e-9;
                        let at_accel = ((v - previous.velocities_rad_s[j]).abs() / dt - accel).abs() < 1e-6 * accel;
                        slowest_at_limit |= at_speed || at_accel;
                    }
                }
                previous = state;
            }
            // Some joint runs at its speed or acceleration limit (the move is not needlessly slow).
            prop_assert!(total == 0.0 || slowest_at_limit);
        }
    }
}
