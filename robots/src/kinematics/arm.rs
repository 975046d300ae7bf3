//! An arm: its joints and named frames, and forward kinematics.
//!
//! - [`JointLimits`]: bounded (revolute) or unbounded (continuous) position range.
//! - [`JointSpec`]: one actuated joint (name, limits, published velocity and effort limits).
//! - [`Arm`]: a serial arm loaded from URDF (see [`super::urdf`]). Every URDF link is a named
//!   frame; [`Arm::fk`] gives `base_from_frame` for any of them. The joint vector is the
//!   actuated joints from the root to the TCP frame, in that order.
//!
//! Each frame is stored as its path from the root, with runs of fixed joints folded into the next
//! joint origin, so FK is a pure, allocation-free product of a few isometries (thread-safe; no
//! shared mutable chain state).

use std::collections::HashMap;
use std::f64::consts::{PI, TAU};

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use super::KinematicsError;

/// Position range of a joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointLimits {
    /// URDF `continuous`: any angle.
    Continuous,
    /// URDF `revolute`: `lower_rad <= q <= upper_rad`.
    Bounded { lower_rad: f64, upper_rad: f64 },
}

impl JointLimits {
    /// Whether `q_rad` is inside the range.
    pub fn contains(self, q_rad: f64) -> bool {
        match self {
            JointLimits::Continuous => q_rad.is_finite(),
            JointLimits::Bounded {
                lower_rad,
                upper_rad,
            } => (lower_rad..=upper_rad).contains(&q_rad),
        }
    }

    /// `q_rad` clamped into the range.
    pub fn clamp(self, q_rad: f64) -> f64 {
        match self {
            JointLimits::Continuous => q_rad,
            JointLimits::Bounded {
                lower_rad,
                upper_rad,
            } => q_rad.clamp(lower_rad, upper_rad),
        }
    }

    /// Of the angles equivalent to `q_rad` (`q_rad + 2 pi k`) that are inside the range, the one
    /// nearest `reference_rad`; `q_rad` itself if it is the only one (or outside the range).
    pub fn nearest_equivalent(self, q_rad: f64, reference_rad: f64) -> f64 {
        let nearest = reference_rad + wrap_to_pi(q_rad - reference_rad);
        match self {
            JointLimits::Continuous => nearest,
            JointLimits::Bounded { .. } if !self.contains(q_rad) => q_rad,
            JointLimits::Bounded { .. } => [nearest - TAU, nearest, nearest + TAU]
                .into_iter()
                .filter(|&q| self.contains(q))
                .min_by(|a, b| {
                    (a - reference_rad)
                        .abs()
                        .total_cmp(&(b - reference_rad).abs())
                })
                .unwrap_or(q_rad),
        }
    }
}

/// `angle_rad` wrapped into `[-pi, pi)`.
pub fn wrap_to_pi(angle_rad: f64) -> f64 {
    (angle_rad + PI).rem_euclid(TAU) - PI
}

/// One actuated joint of an arm.
#[derive(Clone, Debug, PartialEq)]
pub struct JointSpec {
    pub name: String,
    pub limits: JointLimits,
    /// Published maximum joint speed (URDF `limit/@velocity`).
    pub velocity_limit_rad_s: f64,
    /// Published maximum joint torque (URDF `limit/@effort`).
    pub effort_limit_n_m: f64,
}

/// A revolute step of a frame path: `parent_from_joint` (fixed joints before it folded in), then a
/// rotation of joint `joint_index` about `axis` (unit, in the joint frame).
#[derive(Clone, Debug)]
pub(crate) struct Step {
    pub(crate) parent_from_joint: Isometry3<f64>,
    pub(crate) axis: Unit<Vector3<f64>>,
    pub(crate) joint_index: usize,
}

/// The path from the root to one frame: revolute steps, then a fixed `tail`.
#[derive(Clone, Debug)]
pub(crate) struct FramePath {
    pub(crate) steps: Vec<Step>,
    pub(crate) tail: Isometry3<f64>,
}

/// A serial arm loaded from URDF.
#[derive(Clone, Debug)]
pub struct Arm {
    pub(crate) name: String,
    pub(crate) source_name: String,
    pub(crate) joints: Vec<JointSpec>,
    pub(crate) frame_names: Vec<String>,
    pub(crate) frames: Vec<FramePath>,
    pub(crate) frame_index: HashMap<String, usize>,
    pub(crate) root_frame: String,
    pub(crate) tcp_frame: usize,
    pub(crate) home_rad: Vec<f64>,
}

impl Arm {
    /// The URDF robot name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The source name the arm was loaded under (used in error messages).
    pub fn source_name(&self) -> &str {
        &self.source_name
    }

    /// The actuated joints, in joint-vector order (root to TCP).
    pub fn joints(&self) -> &[JointSpec] {
        &self.joints
    }

    /// Number of actuated joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Every frame (URDF link) name, in URDF order.
    pub fn frames(&self) -> &[String] {
        &self.frame_names
    }

    /// The root frame (e.g. `base_link`); all poses are `base_from_*` in this frame.
    pub fn base_frame(&self) -> &str {
        &self.root_frame
    }

    /// The TCP frame IK solves for.
    pub fn tcp_frame(&self) -> &str {
        &self.frame_names[self.tcp_frame]
    }

    /// Published joint speed limits, in joint-vector order.
    pub fn velocity_limits_rad_s(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.velocity_limit_rad_s).collect()
    }

    /// The home configuration (a first IK seed and the rest pose of a simulated arm).
    pub fn home_rad(&self) -> &[f64] {
        &self.home_rad
    }

    /// Replaces the home configuration; it must be inside the joint limits.
    pub fn set_home_rad(&mut self, home_rad: &[f64]) -> Result<(), KinematicsError> {
        self.check_within_limits(home_rad)?;
        self.home_rad = home_rad.to_vec();
        Ok(())
    }

    /// `base_from_frame` for the joint vector `joints_rad`.
    pub fn fk(&self, joints_rad: &[f64], frame: &str) -> Result<Isometry3<f64>, KinematicsError> {
        let index =
            self.frame_index
                .get(frame)
                .copied()
                .ok_or_else(|| KinematicsError::FrameNotFound {
                    source_name: self.source_name.clone(),
                    frame: frame.to_string(),
                })?;
        self.check_joints(joints_rad)?;
        Ok(self.fk_path(&self.frames[index], joints_rad))
    }

    /// `base_from_tcp` for the joint vector `joints_rad`.
    pub fn fk_tcp(&self, joints_rad: &[f64]) -> Result<Isometry3<f64>, KinematicsError> {
        self.check_joints(joints_rad)?;
        Ok(self.fk_path(&self.frames[self.tcp_frame], joints_rad))
    }

    /// Checks the length and finiteness of a joint vector.
    pub fn check_joints(&self, joints_rad: &[f64]) -> Result<(), KinematicsError> {
        if joints_rad.len() != self.joints.len() {
            return Err(KinematicsError::JointCount {
                arm: self.name.clone(),
                expected: self.joints.len(),
                got: joints_rad.len(),
            });
        }
        match joints_rad
            .iter()
            .zip(&self.joints)
            .find(|(q, _)| !q.is_finite())
        {
            Some((&q, joint)) => Err(KinematicsError::NotFinite {
                arm: self.name.clone(),
                joint: joint.name.clone(),
                value_rad: q,
            }),
            None => Ok(()),
        }
    }

    /// Checks a joint vector and that every joint is inside its position limits.
    pub fn check_within_limits(&self, joints_rad: &[f64]) -> Result<(), KinematicsError> {
        self.check_joints(joints_rad)?;
        for (&q, joint) in joints_rad.iter().zip(&self.joints) {
            if let JointLimits::Bounded {
                lower_rad,
                upper_rad,
            } = joint.limits
            {
                if !joint.limits.contains(q) {
                    return Err(KinematicsError::OutOfLimits {
                        arm: self.name.clone(),
                        joint: joint.name.clone(),
                        value_rad: q,
                        lower_rad,
                        upper_rad,
                    });
                }
            }
        }
        Ok(())
    }

    /// FK of the TCP plus, for each step, the joint's axis and origin in the base frame (for the
    /// Jacobian). `joints_rad` must have been checked.
    pub(crate) fn tcp_with_axes(
        &self,
        joints_rad: &[f64],
        axes: &mut Vec<(usize, Vector3<f64>, Vector3<f64>)>,
    ) -> Isometry3<f64> {
        axes.clear();
        let path = &self.frames[self.tcp_frame];
        let mut base_from = Isometry3::identity();
        for step in &path.steps {
            base_from *= step.parent_from_joint;
            let axis_base = base_from.rotation * step.axis.into_inner();
            axes.push((step.joint_index, axis_base, base_from.translation.vector));
            base_from *= rotation(step, joints_rad);
        }
        base_from * path.tail
    }

    fn fk_path(&self, path: &FramePath, joints_rad: &[f64]) -> Isometry3<f64> {
        let mut base_from = Isometry3::identity();
        for step in &path.steps {
            base_from = base_from * step.parent_from_joint * rotation(step, joints_rad);
        }
        base_from * path.tail
    }
}

fn rotation(step: &Step, joints_rad: &[f64]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&step.axis, joints_rad[step.joint_index]),
    )
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn wrap_to_pi_maps_into_half_open_range() {
        assert!((wrap_to_pi(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_to_pi(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
        assert!((wrap_to_pi(0.25) - 0.25).abs() < 1e-15);
        assert!((wrap_to_pi(PI) + PI).abs() < 1e-12);
    }

    #[test]
    fn nearest_equivalent_respects_range() {
        let continuous = JointLimits::Continuous;
        assert!((continuous.nearest_equivalent(0.1 + 4.0 * PI, 0.0) - 0.1).abs() < 1e-12);
        assert!((continuous.nearest_equivalent(0.1, 12.0) - (0.1 + 4.0 * PI)).abs() < 1e-12);
        let bounded = JointLimits::Bounded {
            lower_rad: -TAU,
            upper_rad: TAU,
        };
        // 5.0 and 5.0 - 2 pi are both in range; the one near -1 wins.
        assert!((bounded.nearest_equivalent(5.0, -1.0) - (5.0 - TAU)).abs() < 1e-12);
        let tight = JointLimits::Bounded {
            lower_rad: -2.0,
            upper_rad: 2.0,
        };
        // 1.5 - 2 pi is outside the range, so 1.5 stays even though the reference is -3.
        assert!((tight.nearest_equivalent(1.5, -3.0) - 1.5).abs() < 1e-15);
        assert_eq!(tight.clamp(3.0), 2.0);
        assert!(!tight.contains(-2.1));
    }
}
