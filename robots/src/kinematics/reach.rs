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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::kinematics::ArmModel;
    use nalgebra::Translation3;

    #[test]
    fn reachable_poses_return_joints_for_each() {
        let arm = ArmModel::Ur10.load().unwrap();
        let home_tcp = arm.fk_tcp(arm.home_rad()).unwrap();
        let pick = Translation3::new(0.6, 0.3, -0.9) * home_tcp;
        let drop = Translation3::new(-0.2, 0.5, -0.7) * home_tcp;
        let poses = [("pick", pick), ("drop", drop)];
        let joints = check_reachable(&arm, &poses, arm.home_rad()).unwrap();
        assert_eq!(joints.len(), 2);
        for ((_, pose), q) in poses.iter().zip(&joints) {
            let reached = arm.fk_tcp(q).unwrap();
            assert!((reached.translation.vector - pose.translation.vector).norm() < 1e-6);
        }
    }

    #[test]
    fn the_first_unreachable_pose_is_named() {
        let arm = ArmModel::KinovaGen3.load().unwrap();
        let home_tcp = arm.fk_tcp(arm.home_rad()).unwrap();
        let near = Translation3::new(0.0, 0.1, 0.0) * home_tcp;
        let far = Translation3::new(3.0, 0.0, 0.0) * home_tcp;
        let poses = vec![
            ("bin_a".to_string(), near),
            ("bin_far".to_string(), far),
            ("bin_also_far".to_string(), far),
        ];
        let error = check_reachable(&arm, &poses, arm.home_rad()).unwrap_err();
        match &error {
            ReachError::Unreachable {
                pose,
                index,
                residual_m,
                ..
            } => {
                assert_eq!((pose.as_str(), *index), ("bin_far", 1));
                assert!(*residual_m > 1.0);
            }
            other => panic!("{other:?}"),
        }
        assert!(error.to_string().starts_with(
            "kinova_gen3_2f85: pose 'bin_far' (#1) is unreachable by tool_frame: best residual"
        ));
        let bad_seed = check_reachable(&arm, &poses, &[0.0; 3]).unwrap_err();
        assert!(matches!(bad_seed, ReachError::Kinematics { index: 0, .. }));
    }
}
