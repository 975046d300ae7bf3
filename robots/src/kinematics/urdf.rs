//! Loading an [`Arm`] from URDF text (urdf-rs parses, k builds the kinematic tree).
//!
//! [`load_arm`] takes the URDF text, a source name for messages (usually the file name) and the
//! TCP frame. It validates what k would silently accept (joint types, limits, axes, the tree),
//! builds a `k::Chain`, and compiles each link's path from the root into the [`Arm`]'s frames.
//! No file I/O: the caller reads the file.

use std::collections::{HashMap, HashSet};

use nalgebra::{Isometry3, Unit, Vector3};
use urdf_rs::JointType;

use super::arm::{Arm, FramePath, JointLimits, JointSpec, Step};
use super::KinematicsError;

/// One k node on a link's path: joint name, origin, axis if revolute.
type NodeStep = (String, Isometry3<f64>, Option<Unit<Vector3<f64>>>);

/// Loads a serial arm whose actuated joints all lie on the path from the root to `tcp_frame`.
///
/// Errors name `source_name` and the offending joint, link or frame. Revolute and continuous
/// joints are supported, fixed joints anywhere; prismatic, floating, planar and mimic joints are
/// refused. The home configuration is 0 rad (clamped into the limits); see
/// [`Arm::set_home_rad`].
pub fn load_arm(urdf: &str, source_name: &str, tcp_frame: &str) -> Result<Arm, KinematicsError> {
    let robot = urdf_rs::read_from_string(urdf).map_err(|e| {
        let message = e.to_string();
        match locate_missing_field(urdf, &message) {
            Some((joint, line)) => KinematicsError::Joint {
                source_name: source_name.to_string(),
                joint,
                message: format!("line {line}: {}", message.trim_start_matches("custom: ")),
            },
            None => KinematicsError::Parse {
                source_name: source_name.to_string(),
                message,
            },
        }
    })?;
    let root_frame = validate(&robot, source_name)?;
    let tcp_index = robot
        .links
        .iter()
        .position(|l| l.name == tcp_frame)
        .ok_or_else(|| KinematicsError::FrameNotFound {
            source_name: source_name.to_string(),
            frame: tcp_frame.to_string(),
        })?;
    let urdf_joints: HashMap<&str, &urdf_rs::Joint> =
        robot.joints.iter().map(|j| (j.name.as_str(), j)).collect();
    let chain = k::Chain::<f64>::from(&robot);

    // Node paths (root first) of every link, as (joint name, origin, axis if revolute).
    let mut node_paths = Vec::with_capacity(robot.links.len());
    for link in &robot.links {
        let node = chain
            .find_link(&link.name)
            .ok_or_else(|| KinematicsError::Link {
                source_name: source_name.to_string(),
                link: link.name.clone(),
                message: "not attached to the kinematic tree".to_string(),
            })?;
        let mut path: Vec<NodeStep> = node
            .iter_ancestors()
            .map(|n| {
                let joint = n.joint();
                let axis = match joint.joint_type {
                    k::JointType::Rotational { axis } => Some(axis),
                    k::JointType::Fixed | k::JointType::Linear { .. } => None,
                };
                (joint.name.clone(), *joint.origin(), axis)
            })
            .collect();
        path.reverse();
        node_paths.push(path);
    }

    // The actuated joints are those on the TCP path, root first.
    let mut joints = Vec::new();
    for (name, _, axis) in &node_paths[tcp_index] {
        if axis.is_some() {
            let joint = urdf_joints
                .get(name.as_str())
                .ok_or_else(|| KinematicsError::Joint {
                    source_name: source_name.to_string(),
                    joint: name.clone(),
                    message: "in the k chain but not in the URDF".to_string(),
                })?;
            joints.push(joint_spec(joint));
        }
    }
    let joint_index: HashMap<&str, usize> = joints
        .iter()
        .enumerate()
        .map(|(i, j)| (j.name.as_str(), i))
        .collect();

    let mut frames = Vec::with_capacity(node_paths.len());
    for path in &node_paths {
        let mut steps = Vec::new();
        let mut pending = Isometry3::identity();
        for (name, origin, axis) in path {
            pending *= origin;
            if let Some(axis) = axis {
                let index = joint_index.get(name.as_str()).copied().ok_or_else(|| {
                    KinematicsError::Joint {
                        source_name: source_name.to_string(),
                        joint: name.clone(),
                        message: format!(
                            "movable joint not on the path from '{root_frame}' to the TCP \
                             '{tcp_frame}' (only serial arms are supported)"
                        ),
                    }
                })?;
                steps.push(Step {
                    parent_from_joint: pending,
                    axis: *axis,
                    joint_index: index,
                });
                pending = Isometry3::identity();
            }
        }
        frames.push(FramePath {
            steps,
            tail: pending,
        });
    }

    let frame_names: Vec<String> = robot.links.iter().map(|l| l.name.clone()).collect();
    let frame_index = frame_names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.clone(), i))
        .collect();
    let home_rad = joints.iter().map(|j| j.limits.clamp(0.0)).collect();
    Ok(Arm {
        name: robot.name.clone(),
        source_name: source_name.to_string(),
        joints,
        frame_names,
        frames,
        frame_index,
        root_frame,
        tcp_frame: tcp_index,
        home_rad,
    })
}

fn joint_spec(joint: &urdf_rs::Joint) -> JointSpec {
    JointSpec {
        name: joint.name.clone(),
        limits: match joint.joint_type {
            JointType::Revolute => JointLimits::Bounded {
                lower_rad: joint.limit.lower,
                upper_rad: joint.limit.upper,
            },
            _ => JointLimits::Continuous,
        },
        velocity_limit_rad_s: joint.limit.velocity,
        effort_limit_n_m: joint.limit.effort,
    }
}

/// For a urdf-rs "missing field `x`" error: the first `<joint>` element (name, line) whose text
/// has neither an `<x` element nor an `x=` attribute. A diagnostic aid only (a plain text scan).
fn locate_missing_field(urdf: &str, message: &str) -> Option<(String, usize)> {
    let field = message.split("missing field `").nth(1)?.split('`').next()?;
    urdf.match_indices("<joint").find_map(|(offset, _)| {
        let rest = &urdf[offset..];
        let element = &rest[..rest.find("</joint>").unwrap_or(rest.len())];
        let has_field =
            element.contains(&format!("<{field}")) || element.contains(&format!(" {field}="));
        if has_field {
            return None;
        }
        let name = element.split("name=\"").nth(1)?.split('"').next()?;
        let line = urdf[..offset].matches('\n').count() + 1;
        Some((name.to_string(), line))
    })
}

/// Checks the joints and the tree; returns the root link's name.
fn validate(robot: &urdf_rs::Robot, source_name: &str) -> Result<String, KinematicsError> {
    let link_error = |link: &str, message: String| KinematicsError::Link {
        source_name: source_name.to_string(),
        link: link.to_string(),
        message,
    };
    let joint_error = |joint: &str, message: String| KinematicsError::Joint {
        source_name: source_name.to_string(),
        joint: joint.to_string(),
        message,
    };

    let mut links = HashSet::new();
    for link in &robot.links {
        if !links.insert(link.name.as_str()) {
            return Err(link_error(&link.name, "defined twice".to_string()));
        }
    }
    let mut joint_names = HashSet::new();
    let mut parent_of: HashMap<&str, (&str, &str)> = HashMap::new(); // child -> (parent, joint)
    for joint in &robot.joints {
        let name = joint.name.as_str();
        if !joint_names.insert(name) {
            return Err(joint_error(name, "defined twice".to_string()));
        }
        for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
            if !links.contains(link.as_str()) {
                return Err(joint_error(name, format!("{role} link '{link}' not found")));
            }
        }
        if joint.parent.link == joint.child.link {
            return Err(joint_error(
                name,
                "parent and child are the same link".to_string(),
            ));
        }
        if let Some((_, other)) = parent_of.insert(&joint.child.link, (&joint.parent.link, name)) {
            return Err(link_error(
                &joint.child.link,
                format!("child of both joints '{other}' and '{name}'"),
            ));
        }
        validate_joint(joint).map_err(|message| joint_error(name, message))?;
    }

    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !parent_of.contains_key(l))
        .collect();
    let root = match roots.as_slice() {
        [root] => root.to_string(),
        [] => {
            return Err(KinematicsError::Structure {
                source_name: source_name.to_string(),
                message: "no root link (no <link>, or the joints form a loop)".to_string(),
            })
        }
        many => {
            return Err(KinematicsError::Structure {
                source_name: source_name.to_string(),
                message: format!("more than one root link: {}", many.join(", ")),
            })
        }
    };
    // With one parent per link and one root, a link that cannot reach the root is on a loop.
    for link in &robot.links {
        let mut current = link.name.as_str();
        for _ in 0..=robot.links.len() {
            match parent_of.get(current) {
                Some((parent, _)) => current = parent,
                None => break,
            }
        }
        if current != root {
            return Err(link_error(&link.name, "on a loop of joints".to_string()));
        }
    }
    Ok(root)
}

/// Checks one joint's type, origin, axis and limits; the message omits the joint's name.
fn validate_joint(joint: &urdf_rs::Joint) -> Result<(), String> {
    let finite = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
    if !finite(&joint.origin.xyz) || !finite(&joint.origin.rpy) {
        return Err("origin xyz/rpy is not finite".to_string());
    }
    if joint.mimic.is_some() {
        return Err("mimic joints are not supported".to_string());
    }
    match joint.joint_type {
        JointType::Fixed => return Ok(()),
        JointType::Revolute | JointType::Continuous => {}
        ref other => {
            return Err(format!(
                "type {other:?} is not supported (revolute, continuous, fixed only)"
            ))
        }
    }
    let axis = Vector3::from(*joint.axis.xyz);
    if !finite(&joint.axis.xyz) || axis.norm() < 1e-9 {
        return Err(format!("axis {:?} is not a direction", *joint.axis.xyz));
    }
    let limit = &joint.limit;
    if !(limit.velocity.is_finite() && limit.velocity > 0.0) {
        return Err(format!(
            "missing <limit> or velocity limit not positive ({})",
            limit.velocity
        ));
    }
    if !(limit.effort.is_finite() && limit.effort >= 0.0) {
        return Err(format!(
            "effort limit negative or not finite ({})",
            limit.effort
        ));
    }
    if joint.joint_type == JointType::Revolute
        && !(limit.lower.is_finite() && limit.upper.is_finite() && limit.lower < limit.upper)
    {
        return Err(format!(
            "revolute joint needs <limit lower upper> with lower < upper (got {} .. {})",
            limit.lower, limit.upper
        ));
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::kinematics::{ArmModel, KINOVA_GEN3_2F85_URDF, UR10_FT300_RG6_URDF};

    const GEN3: &str = "kinova_gen3_2f85.urdf";

    fn gen3_with(from: &str, to: &str) -> Result<Arm, KinematicsError> {
        assert!(KINOVA_GEN3_2F85_URDF.contains(from), "{from}");
        load_arm(
            &KINOVA_GEN3_2F85_URDF.replacen(from, to, 1),
            GEN3,
            "tool_frame",
        )
    }

    fn message(result: Result<Arm, KinematicsError>) -> String {
        result.unwrap_err().to_string()
    }

    #[test]
    fn shipped_urdfs_load_with_their_joints_and_frames() {
        let gen3 = load_arm(KINOVA_GEN3_2F85_URDF, GEN3, "tool_frame").unwrap();
        assert_eq!(gen3.dof(), 7);
        assert_eq!(gen3.base_frame(), "base_link");
        assert_eq!(gen3.tcp_frame(), "tool_frame");
        let continuous: Vec<bool> = gen3
            .joints()
            .iter()
            .map(|j| j.limits == JointLimits::Continuous)
            .collect();
        assert_eq!(continuous, [true, false, true, false, true, false, true]);
        assert_eq!(
            gen3.joints()[3].limits,
            JointLimits::Bounded {
                lower_rad: -2.57,
                upper_rad: 2.57
            }
        );
        assert_eq!(
            gen3.velocity_limits_rad_s(),
            [1.3963, 1.3963, 1.3963, 1.3963, 1.2218, 1.2218, 1.2218]
        );
        assert_eq!(gen3.joints()[6].effort_limit_n_m, 9.0);

        let ur10 = load_arm(UR10_FT300_RG6_URDF, "ur10_ft300_rg6.urdf", "rg6_tcp").unwrap();
        let names: Vec<&str> = ur10.joints().iter().map(|j| j.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "shoulder_pan_joint",
                "shoulder_lift_joint",
                "elbow_joint",
                "wrist_1_joint",
                "wrist_2_joint",
                "wrist_3_joint"
            ]
        );
        assert_eq!(
            ur10.joints()[2].limits,
            JointLimits::Bounded {
                lower_rad: -std::f64::consts::PI,
                upper_rad: std::f64::consts::PI
            }
        );
        for frame in [
            "base_link",
            "base",
            "tool0",
            "ft300_sensor",
            "robotiq_ft_frame_id",
            "ft300_tool_side",
            "rg6_tcp",
        ] {
            assert!(ur10.frames().iter().any(|f| f == frame), "{frame}");
        }
    }

    #[test]
    fn fk_agrees_with_k_chain_fk() {
        for model in ArmModel::ALL {
            let arm = model.load().unwrap();
            let robot = urdf_rs::read_from_string(model.urdf()).unwrap();
            let chain = k::Chain::<f64>::from(&robot);
            let q: Vec<f64> = (0..arm.dof()).map(|i| 0.3 * i as f64 - 0.7).collect();
            // k orders movable joints depth-first from the root, which is our order here.
            chain.set_joint_positions(&q).unwrap();
            chain.update_transforms();
            for frame in arm.frames() {
                let by_k = chain.find_link(frame).unwrap().world_transform().unwrap();
                let ours = arm.fk(&q, frame).unwrap();
                let dp = (by_k.translation.vector - ours.translation.vector).norm();
                assert!(
                    dp < 1e-12 && by_k.rotation.angle_to(&ours.rotation) < 1e-12,
                    "{frame}"
                );
            }
        }
    }

    #[test]
    fn errors_name_the_file_and_the_element() {
        assert_eq!(
            message(load_arm(KINOVA_GEN3_2F85_URDF, GEN3, "gripper_tip")),
            "kinova_gen3_2f85.urdf: frame 'gripper_tip' not found"
        );
        assert_eq!(
            message(gen3_with(
                r#"<limit lower="-2.57" upper="2.57" effort="39" velocity="1.3963"/>"#,
                ""
            )),
            "kinova_gen3_2f85.urdf: joint 'joint_4': missing <limit> or velocity limit not positive (0)"
        );
        assert!(message(gen3_with(
            r#"lower="-2.24" upper="2.24""#,
            r#"lower="2.24" upper="-2.24""#
        ))
        .starts_with(
            "kinova_gen3_2f85.urdf: joint 'joint_2': revolute joint needs <limit lower upper>"
        ));
        assert_eq!(
            message(gen3_with(
                r#"<parent link="half_arm_1_link"/>"#,
                r#"<parent link="half_arm_9_link"/>"#
            )),
            "kinova_gen3_2f85.urdf: joint 'joint_3': parent link 'half_arm_9_link' not found"
        );
        assert!(message(gen3_with(
            r#"name="joint_5" type="continuous""#,
            r#"name="joint_5" type="prismatic""#
        ))
        .starts_with("kinova_gen3_2f85.urdf: joint 'joint_5': type Prismatic is not supported"));
        assert!(message(gen3_with(
            r#"<axis xyz="0 0 1"/>"#,
            r#"<axis xyz="0 0 0"/>"#
        ))
        .starts_with("kinova_gen3_2f85.urdf: joint 'joint_1': axis"));
        assert_eq!(
            message(gen3_with(
                r#"<link name="tool_frame"/>"#,
                r#"<link name="tool_frame"/><link name="tool_frame"/>"#
            )),
            "kinova_gen3_2f85.urdf: link 'tool_frame': defined twice"
        );
        assert_eq!(
            message(gen3_with(
                r#"<link name="tool_frame"/>"#,
                r#"<link name="tool_frame"/><link name="stray"/>"#
            )),
            "kinova_gen3_2f85.urdf: more than one root link: base_link, stray"
        );
        // A movable joint on a branch the TCP does not depend on.
        assert!(message(gen3_with(
            r#"name="camera_module" type="fixed""#,
            r#"name="camera_module" type="continuous""#
        ))
        .starts_with("kinova_gen3_2f85.urdf: joint 'camera_module': "));
        let parse = message(gen3_with("</robot>", ""));
        assert!(
            parse.starts_with("kinova_gen3_2f85.urdf: not a valid URDF: "),
            "{parse}"
        );
        assert_eq!(
            message(gen3_with(r#"<child link="forearm_link"/>"#, "")),
            "kinova_gen3_2f85.urdf: joint 'joint_4': line 56: missing field `child`"
        );
    }
}
