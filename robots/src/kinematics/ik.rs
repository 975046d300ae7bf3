//! Inverse kinematics of an [`Arm`]'s TCP: damped least squares with restarts.
//!
//! [`Arm::ik`] solves `base_from_tcp` for joints inside the limits. Each attempt is a
//! Levenberg-Marquardt-damped least-squares iteration (minimum-norm step
//! `dq = J^T (J J^T + mu I)^-1 e` on the 6-D error [position m; rotation vector rad], `mu`
//! adapted, steps capped at 0.5 rad, joints clamped to their limits). Seeds, in order: the given
//! joints, the arm's home, then [`RANDOM_SEEDS`] deterministic pseudo-random configurations.
//! A solution from the given joints is returned at once (it stays on the current branch);
//! otherwise up to three solutions are collected and the one nearest the given joints wins.
//! Every joint of a solution is moved to its `2 pi` equivalent nearest the given joints (within
//! the limits; continuous joints always). A pose no seed reaches within [`IK_TOLERANCE_M`] and
//! [`IK_TOLERANCE_RAD`] is [`KinematicsError::Unreachable`] with the best residual found.

use nalgebra::{Isometry3, Matrix6, Vector3, Vector6};
use rand::{Rng as _, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::arm::Arm;
use super::KinematicsError;

/// Largest TCP position error of an accepted solution.
pub const IK_TOLERANCE_M: f64 = 1e-6;
/// Largest TCP rotation error (angle) of an accepted solution.
pub const IK_TOLERANCE_RAD: f64 = 1e-5;
/// Pseudo-random seeds tried after the given joints and home.
pub const RANDOM_SEEDS: usize = 40;
/// Iterations per seed.
const MAX_ITERATIONS: usize = 150;
/// An attempt stops early once both errors are below these (far inside the tolerances).
const CONVERGED_M: f64 = 1e-12;
const CONVERGED_RAD: f64 = 1e-11;
/// Largest joint change per iteration.
const MAX_STEP_RAD: f64 = 0.5;
/// Solutions collected before picking the nearest (when the given seed fails).
const SOLUTIONS_TO_COMPARE: usize = 3;
/// Fixed so that IK is deterministic.
const RNG_SEED: u64 = 0x5027_ce11;

/// A joint configuration reaching the target, and how closely.
#[derive(Clone, Debug, PartialEq)]
pub struct IkSolution {
    pub joints_rad: Vec<f64>,
    /// Distance between the TCP at `joints_rad` and the target.
    pub residual_m: f64,
    /// Rotation angle between the TCP at `joints_rad` and the target.
    pub residual_rad: f64,
}

impl Arm {
    /// Joints inside the limits that put the TCP at `base_from_tcp`, preferring the solution
    /// nearest `current_rad` (also the first seed). See the module doc for the method.
    pub fn ik(
        &self,
        base_from_tcp: &Isometry3<f64>,
        current_rad: &[f64],
    ) -> Result<IkSolution, KinematicsError> {
        self.check_joints(current_rad)?;
        let target_finite = base_from_tcp
            .translation
            .vector
            .iter()
            .all(|x| x.is_finite())
            && base_from_tcp.rotation.coords.iter().all(|x| x.is_finite());
        if !target_finite {
            return Err(KinematicsError::InvalidParameter {
                what: "IK target pose",
                value: f64::NAN,
            });
        }
        let mut solver = Solver::new(self, base_from_tcp);
        let mut rng = ChaCha8Rng::seed_from_u64(RNG_SEED);
        let mut seed = vec![0.0; self.dof()];
        let mut found: Vec<(f64, IkSolution)> = Vec::new();
        let mut best_failure = (f64::INFINITY, f64::INFINITY);
        for attempt in 0..RANDOM_SEEDS + 2 {
            self.fill_seed(attempt, current_rad, &mut rng, &mut seed);
            let (joints_rad, residual_m, residual_rad) = solver.solve(&seed);
            if residual_m <= IK_TOLERANCE_M && residual_rad <= IK_TOLERANCE_RAD {
                let solution = self.finish(&mut solver, joints_rad, current_rad);
                if attempt == 0 {
                    return Ok(solution);
                }
                let distance: f64 = solution
                    .joints_rad
                    .iter()
                    .zip(current_rad)
                    .map(|(q, c)| (q - c).powi(2))
                    .sum();
                found.push((distance, solution));
                if found.len() >= SOLUTIONS_TO_COMPARE {
                    break;
                }
            } else if residual_m + residual_rad < best_failure.0 + best_failure.1 {
                best_failure = (residual_m, residual_rad);
            }
        }
        found
            .into_iter()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, solution)| solution)
            .ok_or(KinematicsError::Unreachable {
                residual_m: best_failure.0,
                residual_rad: best_failure.1,
            })
    }

    /// Seed `attempt`: 0 the given joints, 1 home, then pseudo-random (clamped into the limits).
    fn fill_seed(
        &self,
        attempt: usize,
        current_rad: &[f64],
        rng: &mut ChaCha8Rng,
        seed: &mut [f64],
    ) {
        for (i, joint) in self.joints.iter().enumerate() {
            seed[i] = match (attempt, joint.limits) {
                (0, limits) => limits.clamp(current_rad[i]),
                (1, _) => self.home_rad[i],
                (_, super::JointLimits::Continuous) => {
                    current_rad[i] + std::f64::consts::PI * (2.0 * rng.random::<f64>() - 1.0)
                }
                (
                    _,
                    super::JointLimits::Bounded {
                        lower_rad,
                        upper_rad,
                    },
                ) => lower_rad + (upper_rad - lower_rad) * rng.random::<f64>(),
            };
        }
    }

    /// Moves each joint to its equivalent nearest `current_rad` and recomputes the residual.
    fn finish(
        &self,
        solver: &mut Solver,
        mut joints_rad: Vec<f64>,
        current_rad: &[f64],
    ) -> IkSolution {
        for ((q, joint), &c) in joints_rad.iter_mut().zip(&self.joints).zip(current_rad) {
            *q = joint.limits.nearest_equivalent(*q, c);
        }
        let error = solver.error(&joints_rad);
        IkSolution {
            residual_m: error.fixed_rows::<3>(0).norm(),
            residual_rad: error.fixed_rows::<3>(3).norm(),
            joints_rad,
        }
    }
}

/// One IK problem: the arm, the target, and reusable buffers.
struct Solver<'a> {
    arm: &'a Arm,
    target: &'a Isometry3<f64>,
    axes: Vec<(usize, Vector3<f64>, Vector3<f64>)>,
    columns: Vec<Vector6<f64>>,
    trial: Vec<f64>,
    frozen: Vec<bool>,
}

impl<'a> Solver<'a> {
    fn new(arm: &'a Arm, target: &'a Isometry3<f64>) -> Self {
        let dof = arm.dof();
        Solver {
            arm,
            target,
            axes: Vec::with_capacity(dof),
            columns: vec![Vector6::zeros(); dof],
            trial: vec![0.0; dof],
            frozen: vec![false; dof],
        }
    }

    /// [target - tcp position; rotation vector from tcp to target], in the base frame.
    fn error(&mut self, joints_rad: &[f64]) -> Vector6<f64> {
        let tcp = self.arm.tcp_with_axes(joints_rad, &mut self.axes);
        pose_error(self.target, &tcp)
    }

    /// Runs one damped least-squares descent from `seed`; returns the joints and residuals.
    fn solve(&mut self, seed: &[f64]) -> (Vec<f64>, f64, f64) {
        let mut q = seed.to_vec();
        let mut tcp = self.arm.tcp_with_axes(&q, &mut self.axes);
        let mut error = pose_error(self.target, &tcp);
        let mut cost = error.norm_squared();
        let mut mu = 1e-4;
        for _ in 0..MAX_ITERATIONS {
            if error.fixed_rows::<3>(0).norm() < CONVERGED_M
                && error.fixed_rows::<3>(3).norm() < CONVERGED_RAD
            {
                break;
            }
            // Geometric Jacobian columns at q (the axes were filled by the last FK at q).
            let p_tcp = tcp.translation.vector;
            for (joint_index, axis, origin) in &self.axes {
                let v = axis.cross(&(p_tcp - origin));
                self.columns[*joint_index] = Vector6::new(v.x, v.y, v.z, axis.x, axis.y, axis.z);
            }
            if !self.damped_step(&q, &error, mu) {
                mu *= 10.0;
                continue;
            }
            let trial_tcp = self.arm.tcp_with_axes(&self.trial, &mut self.axes);
            let trial_error = pose_error(self.target, &trial_tcp);
            let trial_cost = trial_error.norm_squared();
            if trial_cost < cost {
                q.copy_from_slice(&self.trial);
                tcp = trial_tcp;
                error = trial_error;
                cost = trial_cost;
                mu = (mu * 0.2).max(1e-12);
            } else {
                // Restore the axes at q for the next Jacobian.
                tcp = self.arm.tcp_with_axes(&q, &mut self.axes);
                mu *= 10.0;
                if mu > 1e4 {
                    break;
                }
            }
        }
        let residual_m = error.fixed_rows::<3>(0).norm();
        let residual_rad = error.fixed_rows::<3>(3).norm();
        (q, residual_m, residual_rad)
    }
}

impl Solver<'_> {
    /// Fills `trial` with `q` plus the damped minimum-norm step towards `error` (columns must be
    /// at `q`). Joints sitting on a limit that the step pushes outwards are frozen and the step
    /// recomputed without them (so the others still get a full Gauss-Newton step); joints that
    /// would overshoot a limit stop on it. False if the damped system is not positive definite.
    fn damped_step(&mut self, q: &[f64], error: &Vector6<f64>, mu: f64) -> bool {
        self.frozen.fill(false);
        let mut scale = 1.0;
        for _ in 0..q.len() {
            let mut jjt = Matrix6::identity() * mu;
            for (column, &frozen) in self.columns.iter().zip(&self.frozen) {
                if !frozen {
                    jjt += column * column.transpose();
                }
            }
            let Some(cholesky) = jjt.cholesky() else {
                return false;
            };
            let y = cholesky.solve(error);
            let mut largest = 0.0_f64;
            for (i, column) in self.columns.iter().enumerate() {
                self.trial[i] = if self.frozen[i] { 0.0 } else { column.dot(&y) };
                largest = largest.max(self.trial[i].abs());
            }
            scale = if largest > MAX_STEP_RAD {
                MAX_STEP_RAD / largest
            } else {
                1.0
            };
            let mut newly_frozen = false;
            for (i, joint) in self.arm.joints.iter().enumerate() {
                if let super::JointLimits::Bounded {
                    lower_rad,
                    upper_rad,
                } = joint.limits
                {
                    let pushes_out = (q[i] <= lower_rad && self.trial[i] < 0.0)
                        || (q[i] >= upper_rad && self.trial[i] > 0.0);
                    if pushes_out && !self.frozen[i] {
                        self.frozen[i] = true;
                        newly_frozen = true;
                    }
                }
            }
            if !newly_frozen {
                break;
            }
        }
        for (i, joint) in self.arm.joints.iter().enumerate() {
            self.trial[i] = joint.limits.clamp(q[i] + scale * self.trial[i]);
        }
        true
    }
}

/// The 6-D error taking `tcp` to `target`: translation difference and the rotation vector of
/// `target.rotation * tcp.rotation^-1`, both in the base frame.
fn pose_error(target: &Isometry3<f64>, tcp: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - tcp.translation.vector;
    let dr = (target.rotation * tcp.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::kinematics::{ArmModel, JointLimits};
    use nalgebra::{Translation3, UnitQuaternion};
    use proptest::prelude::*;
    use rand::Rng;

    fn random_joints(arm: &Arm, rng: &mut ChaCha8Rng) -> Vec<f64> {
        arm.joints()
            .iter()
            .map(|j| match j.limits {
                JointLimits::Continuous => {
                    rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)
                }
                JointLimits::Bounded {
                    lower_rad,
                    upper_rad,
                } => rng.random_range(lower_rad..upper_rad),
            })
            .collect()
    }

    /// FK of the solution against the target, as (m, rad).
    fn miss(arm: &Arm, joints_rad: &[f64], target: &Isometry3<f64>) -> (f64, f64) {
        let reached = arm.fk_tcp(joints_rad).unwrap();
        (
            (reached.translation.vector - target.translation.vector).norm(),
            reached.rotation.angle_to(&target.rotation),
        )
    }

    fn assert_within_limits(arm: &Arm, joints_rad: &[f64]) {
        arm.check_within_limits(joints_rad).unwrap();
    }

    const POSES: usize = 1000;

    #[test]
    fn round_trips_1000_random_poses_per_arm() {
        for model in ArmModel::ALL {
            let arm = model.load().unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(2024);
            let mut worst = (0.0_f64, 0.0_f64);
            for i in 0..POSES {
                let truth = random_joints(&arm, &mut rng);
                let target = arm.fk_tcp(&truth).unwrap();
                // A different seed: home for some, another random configuration for the rest.
                let seed = if i % 4 == 0 {
                    arm.home_rad().to_vec()
                } else {
                    random_joints(&arm, &mut rng)
                };
                let solution = arm
                    .ik(&target, &seed)
                    .unwrap_or_else(|e| panic!("{model:?} pose {i} ({truth:?}): {e}"));
                assert_within_limits(&arm, &solution.joints_rad);
                let (dp, dr) = miss(&arm, &solution.joints_rad, &target);
                assert!(
                    dp <= 1e-6 && dr <= 1e-5,
                    "{model:?} pose {i}: {dp:e} m {dr:e} rad"
                );
                assert!((dp - solution.residual_m).abs() < 1e-9);
                worst = (worst.0.max(dp), worst.1.max(dr));
            }
            eprintln!(
                "{model:?}: {POSES}/{POSES} solved, worst FK miss {:e} m {:e} rad",
                worst.0, worst.1
            );
        }
    }

    #[test]
    fn refuses_poses_outside_the_workspace() {
        for model in ArmModel::ALL {
            let arm = model.load().unwrap();
            let home_tcp = arm.fk_tcp(arm.home_rad()).unwrap();
            for far in [
                Isometry3::from_parts(Translation3::new(3.0, 0.0, 0.5), home_tcp.rotation),
                Isometry3::from_parts(
                    Translation3::new(0.0, -2.0, 2.5),
                    UnitQuaternion::identity(),
                ),
            ] {
                match arm.ik(&far, arm.home_rad()) {
                    Err(KinematicsError::Unreachable {
                        residual_m,
                        residual_rad,
                    }) => {
                        assert!(residual_m > 0.5, "{model:?}: {residual_m}");
                        assert!(residual_rad.is_finite());
                    }
                    other => panic!("{model:?}: expected Unreachable, got {other:?}"),
                }
            }
        }
    }

    #[test]
    fn solution_from_the_answer_is_the_answer() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for model in ArmModel::ALL {
            let arm = model.load().unwrap();
            for _ in 0..20 {
                let truth = random_joints(&arm, &mut rng);
                let target = arm.fk_tcp(&truth).unwrap();
                let solution = arm.ik(&target, &truth).unwrap();
                for (q, t) in solution.joints_rad.iter().zip(&truth) {
                    assert!((q - t).abs() < 1e-6, "{model:?}: {q} vs {t}");
                }
            }
        }
    }

    #[test]
    fn continuous_joints_land_on_the_equivalent_nearest_the_seed() {
        let arm = ArmModel::KinovaGen3.load().unwrap();
        let truth = [0.3, 0.5, -1.0, 1.2, 0.4, -0.8, 2.0];
        let target = arm.fk_tcp(&truth).unwrap();
        // Seed near the truth but with the continuous joints (1, 3, 5, 7) two turns further.
        let turns = 4.0 * std::f64::consts::PI;
        let seed = [
            0.3 + turns,
            0.5,
            -1.0 - turns,
            1.2,
            0.4 + turns,
            -0.8,
            2.0 - turns,
        ];
        let solution = arm.ik(&target, &seed).unwrap();
        for (q, s) in solution.joints_rad.iter().zip(&seed) {
            assert!((q - s).abs() < 1e-6, "{q} vs seed {s}");
        }
    }

    #[test]
    fn joint_count_and_non_finite_inputs_are_errors() {
        let arm = ArmModel::Ur10.load().unwrap();
        let target = arm.fk_tcp(arm.home_rad()).unwrap();
        assert!(matches!(
            arm.ik(&target, &[0.0; 5]),
            Err(KinematicsError::JointCount {
                expected: 6,
                got: 5,
                ..
            })
        ));
        let mut bad = arm.home_rad().to_vec();
        bad[2] = f64::NAN;
        assert!(matches!(
            arm.ik(&target, &bad),
            Err(KinematicsError::NotFinite { .. })
        ));
        let nan_target = Isometry3::translation(f64::NAN, 0.0, 0.0);
        assert!(matches!(
            arm.ik(&nan_target, arm.home_rad()),
            Err(KinematicsError::InvalidParameter { .. })
        ));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        #[test]
        fn ik_recovers_a_pose_from_any_seed(
            fractions in proptest::collection::vec(0.0..1.0_f64, 14),
            ur10 in any::<bool>(),
        ) {
            let model = if ur10 { ArmModel::Ur10 } else { ArmModel::KinovaGen3 };
            let arm = model.load().unwrap();
            let at = |f: f64, limits: JointLimits| match limits {
                JointLimits::Continuous => (2.0 * f - 1.0) * std::f64::consts::PI,
                JointLimits::Bounded { lower_rad, upper_rad } => lower_rad + f * (upper_rad - lower_rad),
            };
            let dof = arm.dof();
            let truth: Vec<f64> = arm.joints().iter().zip(&fractions).map(|(j, &f)| at(f, j.limits)).collect();
            let seed: Vec<f64> = arm.joints().iter().zip(&fractions[dof..]).map(|(j, &f)| at(f, j.limits)).collect();
            let target = arm.fk_tcp(&truth).unwrap();
            let solution = arm.ik(&target, &seed).unwrap();
            let (dp, dr) = miss(&arm, &solution.joints_rad, &target);
            prop_assert!(dp <= IK_TOLERANCE_M && dr <= IK_TOLERANCE_RAD);
            prop_assert!(arm.check_within_limits(&solution.joints_rad).is_ok());
        }
    }
}
