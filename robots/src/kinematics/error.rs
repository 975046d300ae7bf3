//! The typed error of the kinematics module.
//!
//! [`KinematicsError`] says what went wrong and where: loading errors name the URDF source and the
//! joint, link or frame; runtime errors name the arm and the joint; [`KinematicsError::Unreachable`]
//! carries the best residual the IK reached.

use thiserror::Error;

/// What went wrong loading an arm or computing its kinematics.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum KinematicsError {
    /// The text is not a URDF robot (XML or schema error from urdf-rs).
    #[error("{source_name}: not a valid URDF: {message}")]
    Parse {
        source_name: String,
        message: String,
    },
    /// A joint element is malformed, missing a part, or unsupported.
    #[error("{source_name}: joint '{joint}': {message}")]
    Joint {
        source_name: String,
        joint: String,
        message: String,
    },
    /// A link element is malformed or misplaced in the tree.
    #[error("{source_name}: link '{link}': {message}")]
    Link {
        source_name: String,
        link: String,
        message: String,
    },
    /// The robot as a whole is not a tree with a single root.
    #[error("{source_name}: {message}")]
    Structure {
        source_name: String,
        message: String,
    },
    /// A frame (URDF link) name that the arm does not have.
    #[error("{source_name}: frame '{frame}' not found")]
    FrameNotFound { source_name: String, frame: String },
    /// A joint vector of the wrong length.
    #[error("{arm}: expected {expected} joint values, got {got}")]
    JointCount {
        arm: String,
        expected: usize,
        got: usize,
    },
    /// A joint value that is NaN or infinite.
    #[error("{arm}: joint '{joint}' is not finite ({value_rad})")]
    NotFinite {
        arm: String,
        joint: String,
        value_rad: f64,
    },
    /// A joint value outside the joint's position limits.
    #[error("{arm}: joint '{joint}' = {value_rad} rad is outside [{lower_rad}, {upper_rad}] rad")]
    OutOfLimits {
        arm: String,
        joint: String,
        value_rad: f64,
        lower_rad: f64,
        upper_rad: f64,
    },
    /// A motion parameter (acceleration limit) that is not positive and finite.
    #[error("invalid {what}: {value} (must be positive and finite)")]
    InvalidParameter { what: &'static str, value: f64 },
    /// No joint trajectory within the limits goes from the state to the target (a moving
    /// joint that cannot stop before its position limit).
    #[error("{arm}: no joint trajectory within the limits: {message}")]
    NoTrajectory { arm: String, message: String },
    /// No joint configuration inside the limits reaches the pose within the IK tolerances; the
    /// residual is the best any seed reached.
    #[error("pose unreachable: best residual {residual_m:.3e} m, {residual_rad:.3e} rad")]
    Unreachable { residual_m: f64, residual_rad: f64 },
    /// An arm model name that is not built in.
    #[error("unknown arm model '{name}' (built in: kinova_gen3, ur10)")]
    UnknownModel { name: String },
}
