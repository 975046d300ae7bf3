//! Reachability of a set of named poses, checked when a cell configuration is loaded.
//!
//! [`check_reachable`] solves IK for each pose in order, seeding each with the previous
//! solution, and names the first pose that cannot be reached ([`ReachError`]).

use nalgebra::Isometry3;
use thiserror::Error;

use super::arm::Arm;
use super::KinematicsError;

/// Why a set of poses is not reachable.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum ReachError {
    /// Pose `pose` (index `index` in the list) has no IK solution within the tolerances.
    #[error(
        "{arm}: pose '{pose}' (#{index}) is unreachable by {tcp_frame}: best residual \
         {residual_m:.3e} m, {residual_rad:.3e} rad"
    )]
    Unreachable {
        arm: String,
        tcp_frame: String,
        pose: String,
        index: usize,
        residual_m: f64,
        residual_rad: f64,
    },
    /// Pose `pose` could not be attempted (bad seed or target).
    #[error("pose '{pose}' (#{index}): {error}")]
    Kinematics {
        pose: String,
        index: usize,
        error: KinematicsError,
    },
}

/// The joints reaching each `base_from_tcp` pose, in order; the first is seeded with `seed_rad`,
/// each next one with the previous solution.
pub fn check_reachable<N: AsRef<str>>(
    arm: &Arm,
    poses: &[(N, Isometry3<f64>)],
    seed_rad: &[f64],
) -> Result<Vec<Vec<f64>>, ReachError> {
    let mut solutions: Vec<Vec<f64>> = Vec::with_capacity(poses.len());
    for (index, (name, base_from_tcp)) in poses.iter().enumerate() {
        let seed = solutions.last().map_or(seed_rad, |s| s.as_slice());
        match arm.ik(base_from_tcp, seed) {
            Ok(solution) => solutions.push(solution.joints_rad),
            Err(KinematicsError::Unreachable {
                residual_m,
                residual_rad,
            }) => {
                return Err(ReachError::Unreachable {
                    arm: arm.name().to_string(),
                    tcp_frame: arm.tcp_frame().to_string(),
                    pose: name.as_ref().to_string(),
                    index,
                    residual_m,
                    residual_rad,
                })
            }
            Err(error) => {
                return Err(ReachError::Kinematics {
                    pose: name.as_ref().to_string(),
                    index,
                    error,
                })
            }
        }
    }
    Ok(solutions)
}
