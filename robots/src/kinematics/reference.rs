//! Test-only: forward kinematics recomputed independently of urdf-rs and k, from the joint
//! origins, rpy angles and axes of the manufacturers' descriptions, typed in here as constants
//! (from shared/reference/urdf: ros_kortex gen3 + robotiq_2f_85, UR ROS description + FT300 +
//! RG6). Composes 4x4 homogeneous matrices by hand (Rz(yaw) Ry(pitch) Rx(roll) for rpy,
//! Rodrigues for joint rotations) and compares every frame of the shipped URDFs with
//! [`Arm::fk`].

#![allow(clippy::unwrap_used, clippy::expect_used)]
// The published origins use rounded angles (3.1416, 1.5708); they are data, not pi.
#![allow(clippy::approx_constant)]

use nalgebra::{Matrix3, Matrix4, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{Arm, ArmModel, JointLimits};

/// (joint, parent link, child link, xyz m, rpy rad, axis if revolute/continuous)
type RefJoint = (
    &'static str,
    &'static str,
    &'static str,
    [f64; 3],
    [f64; 3],
    Option<[f64; 3]>,
);

const Z: Option<[f64; 3]> = Some([0.0, 0.0, 1.0]);

const GEN3: &[RefJoint] = &[
    (
        "joint_1",
        "base_link",
        "shoulder_link",
        [0.0, 0.0, 0.15643],
        [3.1416, 2.7629e-18, -4.9305e-36],
        Z,
    ),
    (
        "joint_2",
        "shoulder_link",
        "half_arm_1_link",
        [0.0, 0.005375, -0.12838],
        [1.5708, 2.1343e-17, -1.1102e-16],
        Z,
    ),
    (
        "joint_3",
        "half_arm_1_link",
        "half_arm_2_link",
        [0.0, -0.21038, -0.006375],
        [-1.5708, 1.2326e-32, -2.9122e-16],
        Z,
    ),
    (
        "joint_4",
        "half_arm_2_link",
        "forearm_link",
        [0.0, 0.006375, -0.21038],
        [1.5708, -6.6954e-17, -1.6653e-16],
        Z,
    ),
    (
        "joint_5",
        "forearm_link",
        "spherical_wrist_1_link",
        [0.0, -0.20843, -0.006375],
        [-1.5708, 2.2204e-16, -6.373e-17],
        Z,
    ),
    (
        "joint_6",
        "spherical_wrist_1_link",
        "spherical_wrist_2_link",
        [0.0, 0.00017505, -0.10593],
        [1.5708, 9.2076e-28, -8.2157e-15],
        Z,
    ),
    (
        "joint_7",
        "spherical_wrist_2_link",
        "bracelet_link",
        [0.0, -0.10593, -0.00017505],
        [-1.5708, -5.5511e-17, 9.6396e-17],
        Z,
    ),
    (
        "end_effector",
        "bracelet_link",
        "end_effector_link",
        [0.0, 0.0, -0.0615250000000001],
        [3.14159265358979, 1.09937075168372e-32, 0.0],
        None,
    ),
    (
        "camera_module",
        "end_effector_link",
        "camera_link",
        [0.0, 0.05639, -0.00305],
        [3.14159265358979, 3.14159265358979, 0.0],
        None,
    ),
    (
        "depth_module",
        "end_effector_link",
        "camera_depth_frame",
        [0.0275, 0.066, -0.00305],
        [3.14159265358979, 3.14159265358979, 0.0],
        None,
    ),
    (
        "color_module",
        "end_effector_link",
        "camera_color_frame",
        [0.0, 0.05639, -0.00305],
        [3.14159265358979, 3.14159265358979, 0.0],
        None,
    ),
    (
        "gripper_base_joint",
        "end_effector_link",
        "robotiq_arg2f_base_link",
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 1.57],
        None,
    ),
    (
        "tool_frame_joint",
        "end_effector_link",
        "tool_frame",
        [0.0, 0.0, 0.120],
        [0.0, 0.0, 0.0],
        None,
    ),
];

const PI: f64 = 3.141592653589793;
const HALF_PI: f64 = 1.5707963267948966;

const UR10: &[RefJoint] = &[
    (
        "base_link-base_link_inertia",
        "base_link",
        "base_link_inertia",
        [0.0; 3],
        [0.0, 0.0, PI],
        None,
    ),
    (
        "shoulder_pan_joint",
        "base_link_inertia",
        "shoulder_link",
        [0.0, 0.0, 0.1273],
        [0.0; 3],
        Z,
    ),
    (
        "shoulder_lift_joint",
        "shoulder_link",
        "upper_arm_link",
        [0.0; 3],
        [1.570796327, 0.0, 0.0],
        Z,
    ),
    (
        "elbow_joint",
        "upper_arm_link",
        "forearm_link",
        [-0.612, 0.0, 0.0],
        [0.0; 3],
        Z,
    ),
    (
        "wrist_1_joint",
        "forearm_link",
        "wrist_1_link",
        [-0.5723, 0.0, 0.163941],
        [0.0; 3],
        Z,
    ),
    (
        "wrist_2_joint",
        "wrist_1_link",
        "wrist_2_link",
        [0.0, -0.1157, -2.373046667922381e-11],
        [1.570796327, 0.0, 0.0],
        Z,
    ),
    (
        "wrist_3_joint",
        "wrist_2_link",
        "wrist_3_link",
        [0.0, 0.0922, -1.891053610911353e-11],
        [1.570796326589793, PI, PI],
        Z,
    ),
    (
        "wrist_3_link-ft_frame",
        "wrist_3_link",
        "ft_frame",
        [0.0; 3],
        [PI, 0.0, 0.0],
        None,
    ),
    (
        "base_link-base_fixed_joint",
        "base_link",
        "base",
        [0.0; 3],
        [0.0, 0.0, PI],
        None,
    ),
    (
        "wrist_3-flange",
        "wrist_3_link",
        "flange",
        [0.0; 3],
        [0.0, -HALF_PI, -HALF_PI],
        None,
    ),
    (
        "flange-tool0",
        "flange",
        "tool0",
        [0.0; 3],
        [HALF_PI, 0.0, HALF_PI],
        None,
    ),
    (
        "ft300_fix",
        "tool0",
        "ft300_mounting_plate",
        [0.0; 3],
        [0.0; 3],
        None,
    ),
    (
        "ft300_mounting_plate",
        "ft300_mounting_plate",
        "ft300_sensor",
        [0.0, 0.0, 0.0415],
        [0.0, PI, 0.0],
        None,
    ),
    (
        "measurment_joint",
        "ft300_sensor",
        "robotiq_ft_frame_id",
        [0.0; 3],
        [0.0, PI, -HALF_PI],
        None,
    ),
    (
        "ft300_tool_side_joint",
        "ft300_mounting_plate",
        "ft300_tool_side",
        [0.0, 0.0, 0.0415],
        [0.0; 3],
        None,
    ),
    (
        "rg6_mount_joint",
        "ft300_tool_side",
        "rg6_base_link",
        [0.0; 3],
        [0.0; 3],
        None,
    ),
    (
        "rg6_body_joint",
        "rg6_base_link",
        "rg6_body_link",
        [0.0, 0.0, 0.0503000000000003],
        [0.0, -1.5707963267949, 0.0],
        None,
    ),
    (
        "rg6_tcp_joint",
        "rg6_base_link",
        "rg6_tcp",
        [0.0, 0.0, 0.2631],
        [0.0; 3],
        None,
    ),
];

fn reference(model: ArmModel) -> &'static [RefJoint] {
    match model {
        ArmModel::KinovaGen3 => GEN3,
        ArmModel::Ur10 => UR10,
    }
}

fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Rodrigues: rotation by `angle` about the unit vector `axis`.
fn rot_axis(axis: [f64; 3], angle: f64) -> Matrix3<f64> {
    let k = Vector3::from(axis).normalize();
    let k_hat = Matrix3::new(0.0, -k.z, k.y, k.z, 0.0, -k.x, -k.y, k.x, 0.0);
    Matrix3::identity() + k_hat * angle.sin() + k_hat * k_hat * (1.0 - angle.cos())
}

fn homogeneous(r: Matrix3<f64>, t: [f64; 3]) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_slice_mut::<3, 3>(0, 0).copy_from(&r);
    m.fixed_slice_mut::<3, 1>(0, 3).copy_from(&Vector3::from(t));
    m
}

/// `base_from_frame` from the reference table; `joints` by joint name.
fn reference_fk(model: ArmModel, joints: &[(&str, f64)], frame: &str) -> Matrix4<f64> {
    let table = reference(model);
    let mut chain = Vec::new();
    let mut link = frame;
    while let Some(joint) = table.iter().find(|j| j.2 == link) {
        chain.push(joint);
        link = joint.1;
    }
    let mut m = Matrix4::identity();
    for (name, _, _, xyz, rpy, axis) in chain.into_iter().rev() {
        let origin = homogeneous(rot_z(rpy[2]) * rot_y(rpy[1]) * rot_x(rpy[0]), *xyz);
        let motion = match axis {
            Some(axis) => {
                let q = joints.iter().find(|(n, _)| n == name).unwrap().1;
                homogeneous(rot_axis(*axis, q), [0.0; 3])
            }
            None => Matrix4::identity(),
        };
        m = m * origin * motion;
    }
    m
}

/// Compares every frame of `arm` at `joints_rad`; returns the worst (position m, rotation rad).
fn worst_difference(model: ArmModel, arm: &Arm, joints_rad: &[f64]) -> (f64, f64) {
    let named: Vec<(&str, f64)> = arm
        .joints()
        .iter()
        .map(|j| j.name.as_str())
        .zip(joints_rad.iter().copied())
        .collect();
    let mut worst = (0.0_f64, 0.0_f64);
    for frame in arm.frames() {
        let expected = reference_fk(model, &named, frame);
        let actual = arm.fk(joints_rad, frame).unwrap().to_homogeneous();
        let dp = (expected.fixed_slice::<3, 1>(0, 3) - actual.fixed_slice::<3, 1>(0, 3)).norm();
        let r = expected.fixed_slice::<3, 3>(0, 0).transpose() * actual.fixed_slice::<3, 3>(0, 0);
        // atan2 of the skew and symmetric parts: accurate for small angles (acos is not).
        let skew = Vector3::new(
            r[(2, 1)] - r[(1, 2)],
            r[(0, 2)] - r[(2, 0)],
            r[(1, 0)] - r[(0, 1)],
        );
        let angle = (skew.norm() / 2.0).atan2((r.trace() - 1.0) / 2.0);
        worst = (worst.0.max(dp), worst.1.max(angle));
    }
    worst
}

fn random_joints(arm: &Arm, rng: &mut ChaCha8Rng) -> Vec<f64> {
    arm.joints()
        .iter()
        .map(|j| match j.limits {
            JointLimits::Continuous => rng.random_range(-7.0..7.0),
            JointLimits::Bounded {
                lower_rad,
                upper_rad,
            } => rng.random_range(lower_rad..upper_rad),
        })
        .collect()
}

#[test]
fn every_reference_frame_is_in_the_shipped_urdf_and_back() {
    for model in ArmModel::ALL {
        let arm = model.load().unwrap();
        let table = reference(model);
        for joint in table {
            assert!(
                arm.frames().iter().any(|f| f == joint.2),
                "{model:?}: {}",
                joint.2
            );
        }
        // Every frame but the root is some joint's child in the table.
        assert_eq!(arm.frames().len(), table.len() + 1, "{model:?}");
        let movable: Vec<&str> = table
            .iter()
            .filter(|j| j.5.is_some())
            .map(|j| j.0)
            .collect();
        let names: Vec<&str> = arm.joints().iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, movable, "{model:?}");
    }
}

#[test]
fn fk_matches_reference_at_zero_home_and_random_configurations() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for model in ArmModel::ALL {
        let arm = model.load().unwrap();
        let mut configurations = vec![vec![0.0; arm.dof()], arm.home_rad().to_vec()];
        configurations.extend((0..200).map(|_| random_joints(&arm, &mut rng)));
        let mut worst = (0.0_f64, 0.0_f64);
        for q in &configurations {
            let (dp, dr) = worst_difference(model, &arm, q);
            assert!(
                dp < 1e-6 && dr < 1e-6,
                "{model:?} at {q:?}: {dp:e} m, {dr:e} rad"
            );
            worst = (worst.0.max(dp), worst.1.max(dr));
        }
        eprintln!(
            "{model:?}: worst FK difference {:e} m, {:e} rad",
            worst.0, worst.1
        );
    }
}

#[test]
fn gen3_tool_frame_at_zero_is_the_published_check_point() {
    let arm = ArmModel::KinovaGen3.load().unwrap();
    let p = arm.fk(&[0.0; 7], "tool_frame").unwrap().translation.vector;
    assert!(
        (p - Vector3::new(0.0, -0.0249, 1.3074)).norm() < 1e-3,
        "{p:?}"
    );
    // The hand-composed reference agrees to far better than the published rounding.
    let zeros: Vec<(&str, f64)> = arm
        .joints()
        .iter()
        .map(|j| (j.name.as_str(), 0.0))
        .collect();
    let expected = reference_fk(ArmModel::KinovaGen3, &zeros, "tool_frame");
    assert!((expected.fixed_slice::<3, 1>(0, 3) - p).norm() < 1e-9);
}

#[test]
fn tcp_offsets_along_the_flange_z_axis() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for (model, flange, tcp, offset_m) in [
        (
            ArmModel::KinovaGen3,
            "end_effector_link",
            "tool_frame",
            0.120,
        ),
        (ArmModel::Ur10, "tool0", "rg6_tcp", 0.3046),
        (ArmModel::Ur10, "tool0", "ft300_tool_side", 0.0415),
    ] {
        let arm = model.load().unwrap();
        for _ in 0..20 {
            let q = random_joints(&arm, &mut rng);
            let flange_from_tcp = arm.fk(&q, flange).unwrap().inverse() * arm.fk(&q, tcp).unwrap();
            let t = flange_from_tcp.translation.vector;
            assert!(
                (t - Vector3::new(0.0, 0.0, offset_m)).norm() < 1e-12,
                "{tcp}: {t:?}"
            );
            assert!(flange_from_tcp.rotation.angle() < 1e-12);
        }
    }
}
