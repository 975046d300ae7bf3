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

/// Joint positions and velocities at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct JointState {
    pub positions_rad: Vec<f64>,
    pub velocities_rad_s: Vec<f64>,
}

/// A planned synchronised joint-space move.
#[derive(Clone, Debug, PartialEq)]
pub struct JointMove {
    from_rad: Vec<f64>,
    delta_rad: Vec<f64>,
    /// Peak of ds/dt (1/s) and |d2s/dt2| (1/s^2) of the path parameter.
    peak_rate_per_s: f64,
    accel_per_s2: f64,
    accel_time_s: f64,
    duration_s: f64,
}

impl JointMove {
    /// Plans the move `from_rad` -> `to_rad` for `arm` (both inside its limits) with joint
    /// acceleration limit `accel_limit_rad_s2`.
    pub fn plan(
        arm: &Arm,
        from_rad: &[f64],
        to_rad: &[f64],
        accel_limit_rad_s2: f64,
    ) -> Result<JointMove, KinematicsError> {
        if !(accel_limit_rad_s2.is_finite() && accel_limit_rad_s2 > 0.0) {
            return Err(KinematicsError::InvalidParameter {
                what: "joint acceleration limit (rad/s^2)",
                value: accel_limit_rad_s2,
            });
        }
        arm.check_within_limits(from_rad)?;
        arm.check_within_limits(to_rad)?;
        let delta_rad: Vec<f64> = to_rad.iter().zip(from_rad).map(|(t, f)| t - f).collect();
        // Path-parameter limits: every joint j needs rate * |d_j| <= v_j, accel * |d_j| <= a.
        let mut peak_rate_per_s = f64::INFINITY;
        let mut accel_per_s2 = f64::INFINITY;
        for (d, joint) in delta_rad.iter().zip(arm.joints()) {
            if d.abs() > 0.0 {
                peak_rate_per_s = peak_rate_per_s.min(joint.velocity_limit_rad_s / d.abs());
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
    pub fn to_rad(&self) -> Vec<f64> {
        self.from_rad
            .iter()
            .zip(&self.delta_rad)
            .map(|(f, d)| f + d)
            .collect()
    }

    /// The joint state `t_s` after the start (clamped to [0, duration]).
    pub fn sample(&self, t_s: f64) -> JointState {
        let (s, rate) = self.path_at(t_s);
        JointState {
            positions_rad: self
                .from_rad
                .iter()
                .zip(&self.delta_rad)
                .map(|(f, d)| if s >= 1.0 { f + d } else { f + s * d })
                .collect(),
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
        let joint_move = JointMove::plan(
            &self.arm,
            &self.joints_rad,
            target_rad,
            self.accel_limit_rad_s2,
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
