//! A joint move that starts while the arm is moving: a move under way re-targeted (blended
//! into the next one without stopping).
//!
//! [`RetargetMove::plan`] goes from any joint state (positions inside the limits, velocities the
//! arm has) to a target at rest in the least time that keeps every joint within its published
//! velocity limit (URDF) and the common acceleration limit, inside its position limits; the joints
//! arrive together, each on its own profile (a moving start has no straight line in joint
//! space). The trajectories are Ruckig's (the `rsruckig` port, second order: no jerk limit).
//! Moves from rest are [`super::JointMove`]s (the straight line the arms' `movej` runs). Pure:
//! plan, then sample at `t`.

use rsruckig::prelude::{
    DataArrayOrVec, InputParameter, Ruckig, RuckigResult, Synchronization, ThrowErrorHandler,
    Trajectory,
};

use super::arm::{Arm, JointLimits};
use super::motion::{check_move, JointState};
use super::KinematicsError;

/// How far past a position limit a trajectory's extreme may lie (rounding), rad.
const LIMIT_SLACK_RAD: f64 = 1e-9;

/// Sample spacing of the position-limit check, s.
const CHECK_DT_S: f64 = 0.002;

/// A planned re-targeted move (module doc).
#[derive(Clone, Debug)]
pub struct RetargetMove {
    from: JointState,
    to_rad: Vec<f64>,
    trajectory: Trajectory<0>,
}

impl RetargetMove {
    /// Plans the move from `from` (positions inside the limits, any finite velocities; faster
    /// than the limits: the joint first slows down at the acceleration limit) to `to_rad` at
    /// rest, within every joint's published velocity limit (capped further at `speed_cap_rad_s`),
    /// the acceleration limit `accel_limit_rad_s2` and the joints' position limits.
    pub fn plan(
        arm: &Arm,
        from: &JointState,
        to_rad: &[f64],
        speed_cap_rad_s: f64,
        accel_limit_rad_s2: f64,
    ) -> Result<RetargetMove, KinematicsError> {
        check_move(
            arm,
            &from.positions_rad,
            to_rad,
            speed_cap_rad_s,
            accel_limit_rad_s2,
        )?;
        let dof = arm.dof();
        if from.velocities_rad_s.len() != dof {
            return Err(KinematicsError::JointCount {
                arm: arm.name().to_string(),
                expected: dof,
                got: from.velocities_rad_s.len(),
            });
        }
        if let Some(v) = from.velocities_rad_s.iter().find(|v| !v.is_finite()) {
            return Err(KinematicsError::InvalidParameter {
                what: "joint velocity (rad/s)",
                value: *v,
            });
        }
        let mut input = InputParameter::<0>::new(Some(dof));
        // Every joint arrives at the same time (each with its own profile: from a moving
        // state there is no straight line in joint space).
        input.synchronization = Synchronization::Time;
        let (mut lower, mut upper) = (vec![f64::NEG_INFINITY; dof], vec![f64::INFINITY; dof]);
        for (j, joint) in arm.joints().iter().enumerate() {
            input.current_position[j] = from.positions_rad[j];
            input.current_velocity[j] = from.velocities_rad_s[j];
            input.target_position[j] = to_rad[j];
            input.max_velocity[j] = joint.velocity_limit_rad_s.min(speed_cap_rad_s);
            input.max_acceleration[j] = accel_limit_rad_s2;
            input.max_jerk[j] = f64::INFINITY;
            if let JointLimits::Bounded {
                lower_rad,
                upper_rad,
            } = joint.limits
            {
                (lower[j], upper[j]) = (lower_rad, upper_rad);
            }
        }
        let mut trajectory = Trajectory::<0>::new(Some(dof));
        let mut ruckig = Ruckig::<0, ThrowErrorHandler>::new(Some(dof), 0.001);
        let no_trajectory = |message: String| KinematicsError::NoTrajectory {
            arm: arm.name().to_string(),
            message,
        };
        match ruckig.calculate(&input, &mut trajectory) {
            Ok(RuckigResult::Working | RuckigResult::Finished) => {}
            Ok(other) => return Err(no_trajectory(format!("{other:?}"))),
            Err(e) => return Err(no_trajectory(e.to_string())),
        }
        let planned = RetargetMove {
            from: from.clone(),
            to_rad: to_rad.to_vec(),
            trajectory,
        };
        // The port's own position limits (and its position extrema) missed overshoots in
        // testing, so the limits are checked here on the sampled trajectory. Between samples a
        // joint is monotonic unless its velocity changes sign, and then it passes the larger
        // sample by at most a dt^2 / 8 (|acceleration| <= a).
        let margin_rad = accel_limit_rad_s2 * CHECK_DT_S * CHECK_DT_S / 8.0;
        let steps = (planned.duration_s() / CHECK_DT_S).ceil() as usize;
        let mut previous = from.clone();
        for k in 1..=steps {
            let state = planned.sample(k as f64 * CHECK_DT_S);
            for (j, joint) in arm.joints().iter().enumerate() {
                let (q0, q1) = (previous.positions_rad[j], state.positions_rad[j]);
                let turns = previous.velocities_rad_s[j] * state.velocities_rad_s[j] < 0.0;
                let margin = if turns { margin_rad } else { 0.0 };
                let (lo, hi) = (q0.min(q1) - margin, q0.max(q1) + margin);
                if lo < lower[j] - LIMIT_SLACK_RAD || hi > upper[j] + LIMIT_SLACK_RAD {
                    return Err(no_trajectory(format!(
                        "joint '{}' cannot stop inside [{}, {}] rad (it would reach {:.4} rad)",
                        joint.name,
                        lower[j],
                        upper[j],
                        if lo < lower[j] { lo } else { hi }
                    )));
                }
            }
            previous = state;
        }
        Ok(planned)
    }

    /// Time the move takes.
    pub fn duration_s(&self) -> f64 {
        self.trajectory.get_duration()
    }

    /// The target joints.
    pub fn to_rad(&self) -> &[f64] {
        &self.to_rad
    }

    /// The joint state `t_s` after the start (clamped to [0, duration]): exactly the start
    /// state at or before 0, exactly the target at rest from the end on.
    pub fn sample(&self, t_s: f64) -> JointState {
        if t_s >= self.duration_s() {
            return JointState {
                positions_rad: self.to_rad.clone(),
                velocities_rad_s: vec![0.0; self.to_rad.len()],
            };
        }
        if t_s <= 0.0 {
            return self.from.clone();
        }
        let dof = self.to_rad.len();
        let mut p = DataArrayOrVec::<f64, 0>::new(Some(dof), 0.0);
        let mut v = DataArrayOrVec::<f64, 0>::new(Some(dof), 0.0);
        self.trajectory.at_time(
            t_s,
            &mut Some(&mut p),
            &mut Some(&mut v),
            &mut None,
            &mut None,
            &mut None,
        );
        JointState {
            positions_rad: p.to_vec(),
            velocities_rad_s: v.to_vec(),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::kinematics::{ArmModel, JointMove};
    use proptest::prelude::*;
    use std::f64::consts::PI;

    const A: f64 = 3.0;

    fn moving(positions_rad: Vec<f64>, velocities_rad_s: Vec<f64>) -> JointState {
        JointState {
            positions_rad,
            velocities_rad_s,
        }
    }

    #[test]
    fn a_joint_that_can_just_stop_at_the_target_stops_there_at_the_analytic_time() {
        let arm = ArmModel::Ur10.load().unwrap();
        let from = arm.home_rad().to_vec();
        // shoulder_pan at 1.2 rad/s: braking at 3 rad/s^2 takes 0.4 s over v^2 / 2a = 0.24 rad.
        let mut velocities = vec![0.0; 6];
        velocities[0] = 1.2;
        let mut to = from.clone();
        to[0] += 1.2 * 1.2 / (2.0 * A);
        let m = RetargetMove::plan(
            &arm,
            &moving(from.clone(), velocities),
            &to,
            f64::INFINITY,
            A,
        )
        .unwrap();
        assert!((m.duration_s() - 0.4).abs() < 1e-9, "{}", m.duration_s());
        let half = m.sample(0.2);
        assert!((half.velocities_rad_s[0] - 0.6).abs() < 1e-9, "{half:?}");
    }

    #[test]
    fn from_rest_it_takes_as_long_as_the_straight_line() {
        let arm = ArmModel::KinovaGen3.load().unwrap();
        let from = arm.home_rad().to_vec();
        let to: Vec<f64> = from
            .iter()
            .enumerate()
            .map(|(j, q)| q + 0.1 * j as f64)
            .collect();
        let line = JointMove::plan(&arm, &from, &to, A).unwrap();
        let at_rest = moving(from, vec![0.0; 7]);
        let m = RetargetMove::plan(&arm, &at_rest, &to, f64::INFINITY, A).unwrap();
        assert!((m.duration_s() - line.duration_s()).abs() < 1e-9);
    }

    #[test]
    fn bad_states_are_typed_errors() {
        let arm = ArmModel::Ur10.load().unwrap();
        let home = arm.home_rad().to_vec();
        let nan = moving(home.clone(), vec![f64::NAN; 6]);
        assert!(matches!(
            RetargetMove::plan(&arm, &nan, &home, f64::INFINITY, A),
            Err(KinematicsError::InvalidParameter { .. })
        ));
        let short = moving(home.clone(), vec![0.0; 5]);
        assert!(matches!(
            RetargetMove::plan(&arm, &short, &home, f64::INFINITY, A),
            Err(KinematicsError::JointCount { .. })
        ));
        // The elbow at +3.0 rad (limit pi) heading up at 3 rad/s needs 1.5 rad to stop.
        let mut q = home.clone();
        q[2] = 3.0;
        let mut v = vec![0.0; 6];
        v[2] = 3.0;
        assert!(matches!(
            RetargetMove::plan(&arm, &moving(q, v), &home, f64::INFINITY, A),
            Err(KinematicsError::NoTrajectory { .. })
        ));
    }

    fn within(lower: f64, upper: f64, f: f64) -> f64 {
        lower + f * (upper - lower)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn retargeted_moves_start_where_the_arm_is_and_stay_within_limits(
            fractions in proptest::collection::vec(0.0..1.0_f64, 21),
            accel in 1.0..6.0_f64,
            ur in any::<bool>(),
        ) {
            let arm = if ur { ArmModel::Ur10 } else { ArmModel::KinovaGen3 }.load().unwrap();
            let dof = arm.dof();
            let mut from = Vec::new();
            let mut to = Vec::new();
            let mut velocities = Vec::new();
            let mut can_stop = true;
            for (j, joint) in arm.joints().iter().enumerate() {
                let (lo, hi) = match joint.limits {
                    JointLimits::Continuous => (-2.0 * PI, 2.0 * PI),
                    JointLimits::Bounded { lower_rad, upper_rad } => (lower_rad, upper_rad),
                };
                let q = within(lo, hi, fractions[j]);
                let v = within(-1.0, 1.0, fractions[dof + j]) * joint.velocity_limit_rad_s;
                let room = if v > 0.0 { hi - q } else { q - lo };
                can_stop &= v * v / (2.0 * accel) <= room
                    || matches!(joint.limits, JointLimits::Continuous);
                from.push(q);
                velocities.push(v);
                to.push(within(lo, hi, fractions[2 * dof + j]));
            }
            let start = moving(from, velocities);
            let planned = RetargetMove::plan(&arm, &start, &to, f64::INFINITY, accel);
            let Ok(m) = planned else {
                // Only a joint too fast to stop inside its range may have no trajectory.
                prop_assert!(!can_stop, "{planned:?}");
                return Ok(());
            };
            let total = m.duration_s();
            prop_assert_eq!(m.sample(0.0), start.clone());
            prop_assert_eq!(&m.sample(total).positions_rad, &to);
            let n = 400;
            let dt = total / n as f64;
            let mut previous = start.clone();
            for k in 1..=n {
                let state = m.sample(k as f64 * dt);
                for (j, joint) in arm.joints().iter().enumerate() {
                    let v = state.velocities_rad_s[j];
                    prop_assert!(v.abs() <= joint.velocity_limit_rad_s * (1.0 + 1e-9));
                    let dv = (v - previous.velocities_rad_s[j]).abs();
                    prop_assert!(dv <= accel * dt * (1.0 + 1e-6) + 1e-9, "joint {j} dv {dv}");
                    // Positions follow the velocities (no jump) and stay inside the limits.
                    let mean_v = 0.5 * (v + previous.velocities_rad_s[j]);
                    let dq = state.positions_rad[j] - previous.positions_rad[j];
                    prop_assert!((dq - mean_v * dt).abs() <= accel * dt * dt + 1e-9);
                    if let JointLimits::Bounded { lower_rad, upper_rad } = joint.limits {
                        let q = state.positions_rad[j];
                        prop_assert!(q >= lower_rad - 1e-9 && q <= upper_rad + 1e-9, "joint {j} q {q} in [{lower_rad}, {upper_rad}] at {} of {total} accel {accel}: from {start:?} to {to:?}", k as f64 * dt);
                    }
                }
                previous = state;
            }
            let end = m.sample(total);
            prop_assert!(end.velocities_rad_s.iter().all(|v| *v == 0.0));
        }
    }
}
