//! A simulated Gen3 + 2F-85 cell for the skills' in-process tests (poses as config/cell.yaml).

use std::collections::BTreeSet;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use robots::device::{Device, MotionLimits};
use robots::kinematics::ArmModel;
use robots::sim::cell::{SimCell, SimCellSetup};
use robots::sim::clock::Pacing;
use robots::sim::material::MaterialLibrary;

use crate::pick::PickPlan;
use crate::place::PlacePlan;
use crate::squeeze::SqueezePlan;

/// A TCP pose pointing the gripper straight down.
pub fn down(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_quaternion(Quaternion::new(0.0, 1.0, 0.0, 0.0)),
    )
}

pub const BINS: [(&str, [f64; 3]); 3] = [
    ("paper", [0.10, 0.50, 0.25]),
    ("metal", [0.10, -0.50, 0.25]),
    ("reject", [-0.40, 0.0, 0.25]),
];

pub fn bin(name: &str) -> Isometry3<f64> {
    let [x, y, z] = BINS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, p)| *p)
        .unwrap_or([0.0, 0.0, 0.0]);
    down(x, y, z)
}

/// A Gen3 + 2F-85 (or `device`) cell carrying `names` from the shipped library.
#[allow(clippy::expect_used)]
pub fn cell(device: Device, names: &[&str]) -> SimCell {
    let library = MaterialLibrary::from_yaml_str(include_str!("../../config/materials.yaml"))
        .expect("config/materials.yaml loads");
    let model = match device {
        Device::OnRobotRg6 | Device::RobotiqFt300 => ArmModel::Ur10,
        Device::Force | Device::Robotiq2F85 => ArmModel::KinovaGen3,
    };
    SimCell::new(SimCellSetup {
        arm: model.load().expect("built-in arm"),
        device,
        objects: names
            .iter()
            .map(|n| library.get(n).expect("a shipped material").clone())
            .collect(),
        skip_ids: BTreeSet::new(),
        seed: 5,
        base_from_pick: pick_pose(device),
        places: BINS.iter().map(|(n, _)| (n.to_string(), bin(n))).collect(),
        pacing: Pacing::AsFastAsPossible,
    })
    .expect("a valid simulated cell")
}

pub fn pick_pose(device: Device) -> Isometry3<f64> {
    match device {
        Device::OnRobotRg6 | Device::RobotiqFt300 => down(0.8, 0.0, 0.10),
        Device::Force | Device::Robotiq2F85 => down(0.45, 0.0, 0.10),
    }
}

pub fn pick_plan(device: Device) -> PickPlan {
    PickPlan {
        base_from_pick: pick_pose(device),
        approach_height_m: 0.15,
        motion: MotionLimits::DEFAULT,
        grasp_margin_mm: 5.0,
    }
}

pub const PLACE: PlacePlan = PlacePlan {
    lift_height_m: 0.15,
    blend_radius_m: 0.0,
    motion: MotionLimits::DEFAULT,
};

pub fn squeeze_plan(speed_mm_s: f64) -> SqueezePlan {
    SqueezePlan {
        speed_mm_s,
        profile: Default::default(),
        target_strain: 0.8,
        force_limit_n: 50.0,
        budget_s: None,
        start_margin_mm: 5.0,
    }
}
