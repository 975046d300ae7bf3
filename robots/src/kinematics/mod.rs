//! The arms of the cell from their URDF files: forward and inverse kinematics, limits,
//! reachability and simulated joint-space motion.
//!
//! - [`urdf`]: [`load_arm`] (URDF text + source name -> [`Arm`], typed errors; no I/O).
//! - [`arm`]: [`Arm`] (joints, frames, [`Arm::fk`] `base_from_frame`), [`JointSpec`],
//!   [`JointLimits`].
//! - [`ik`]: [`Arm::ik`] -> [`IkSolution`] or [`KinematicsError::Unreachable`].
//! - [`model`]: the built-in [`ArmModel`]s (Kinova Gen3 + 2F-85, UR10 + FT300 + RG6) with their
//!   URDF text compiled in and the manufacturers' home poses.
//! - [`reach`]: [`check_reachable`] for a config's named poses.
//! - [`motion`]: [`JointMove`] (synchronised trapezoidal joint moves) and [`SimArm`].
//! - [`retarget`]: [`RetargetMove`] (a move that starts while the arm moves).

pub mod arm;
mod error;
pub mod ik;
pub mod model;
pub mod motion;
pub mod reach;
pub mod retarget;
pub mod urdf;

pub use arm::{wrap_to_pi, Arm, JointLimits, JointSpec};
pub use error::KinematicsError;
pub use ik::{IkSolution, IK_TOLERANCE_M, IK_TOLERANCE_RAD};
pub use model::{ArmModel, KINOVA_GEN3_2F85_URDF, UR10_FT300_RG6_URDF};
pub use motion::{
    move_duration_s, JointMove, JointState, MoveReport, SimArm, DEFAULT_JOINT_ACCEL_RAD_S2,
};
pub use reach::{check_reachable, ReachError};
pub use retarget::RetargetMove;
pub use urdf::load_arm;

#[cfg(test)]
mod reference;
