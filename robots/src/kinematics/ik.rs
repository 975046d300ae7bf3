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
use rand::{Rng, SeedableRng};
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
            let mut jjt = Matrix6::identity() * mu;
            for column in &self.columns {
                jjt += column * column.transpose();
            }
            let Some(cholesky) = jjt.cholesky() else {
                mu *= 10.0;
                continue;
            };
            let y = cholesky.solve(&error);
            let mut largest = 0.0_f64;
            for (i, column) in self.columns.iter().enumerate() {
                self.trial[i] = column.dot(&y);
                largest = largest.max(self.trial[i].abs());
            }
            let scale = if largest > MAX_STEP_RAD {
                MAX_STEP_RAD / largest
            } else {
                1.0
            };
            for (i, joint) in self.arm.joints.iter().enumerate() {
                self.trial[i] = joint.limits.clamp(q[i] + scale * self.trial[i]);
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

/// The 6-D error taking `tcp` to `target`: translation difference and the rotation vector of
/// `target.rotation * tcp.rotation^-1`, both in the base frame.
fn pose_error(target: &Isometry3<f64>, tcp: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - tcp.translation.vector;
    let dr = (target.rotation * tcp.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}
