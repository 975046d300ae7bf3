//! The two built-in arms of the cell, with their URDF text compiled in.
//!
//! [`ArmModel`]: `KinovaGen3` (Gen3 7-DoF + Robotiq 2F-85, TCP `tool_frame`) and `Ur10`
//! (UR10 CB3 + Robotiq FT300 + OnRobot RG6, TCP `rg6_tcp`); [`ArmModel::load`] builds the
//! [`Arm`] with the manufacturer's home pose.
//!
//! Home poses:
//! - Gen3: Kortex's predefined "Home" position, [0, 15, 180, 230, 0, 55, 90] deg as Kortex
//!   reports it (angles in 0..360). Joint 4 is limited to +-2.57 rad in the URDF, so its 230 deg
//!   is the equivalent -130 deg here; the other joints are unchanged.
//! - UR10: [0, -90, 0, -90, 0, 0] deg, the arm upright with the tool flange pointing along the
//!   base x axis: the "home"/"up" pose of Universal Robots' ROS MoveIt configurations. It is a
//!   wrist/elbow singular pose; IK uses it only as one of several seeds.

use super::arm::Arm;
use super::urdf::load_arm;
use super::KinematicsError;

/// URDF of the Kinova Gen3 7-DoF with the Robotiq 2F-85.
pub const KINOVA_GEN3_2F85_URDF: &str = include_str!("../../urdf/kinova_gen3_2f85.urdf");
/// URDF of the UR10 with the Robotiq FT300 and the OnRobot RG6.
pub const UR10_FT300_RG6_URDF: &str = include_str!("../../urdf/ur10_ft300_rg6.urdf");

/// A built-in arm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ArmModel {
    KinovaGen3,
    Ur10,
}

impl ArmModel {
    /// Every built-in arm.
    pub const ALL: [ArmModel; 2] = [ArmModel::KinovaGen3, ArmModel::Ur10];

    /// Short name used in configs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ArmModel::KinovaGen3 => "kinova_gen3",
            ArmModel::Ur10 => "ur10",
        }
    }

    /// Parses a short name (see [`ArmModel::name`]).
    pub fn from_name(name: &str) -> Result<ArmModel, KinematicsError> {
        ArmModel::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| KinematicsError::UnknownModel {
                name: name.to_string(),
            })
    }

    /// The URDF text.
    pub fn urdf(self) -> &'static str {
        match self {
            ArmModel::KinovaGen3 => KINOVA_GEN3_2F85_URDF,
            ArmModel::Ur10 => UR10_FT300_RG6_URDF,
        }
    }

    /// The URDF file name under `robots/urdf/` (the source name in errors).
    pub fn urdf_file_name(self) -> &'static str {
        match self {
            ArmModel::KinovaGen3 => "kinova_gen3_2f85.urdf",
            ArmModel::Ur10 => "ur10_ft300_rg6.urdf",
        }
    }

    /// The TCP frame of the mounted gripper (fingers closed for the RG6).
    pub fn tcp_frame(self) -> &'static str {
        match self {
            ArmModel::KinovaGen3 => "tool_frame",
            ArmModel::Ur10 => "rg6_tcp",
        }
    }

    /// The manufacturer's home pose in degrees, within the URDF limits (see the module doc).
    pub fn home_deg(self) -> &'static [f64] {
        match self {
            ArmModel::KinovaGen3 => &[0.0, 15.0, 180.0, -130.0, 0.0, 55.0, 90.0],
            ArmModel::Ur10 => &[0.0, -90.0, 0.0, -90.0, 0.0, 0.0],
        }
    }

    /// Loads the arm from the compiled-in URDF, with its home pose set.
    pub fn load(self) -> Result<Arm, KinematicsError> {
        let mut arm = load_arm(self.urdf(), self.urdf_file_name(), self.tcp_frame())?;
        let home_rad: Vec<f64> = self.home_deg().iter().map(|d| d.to_radians()).collect();
        arm.set_home_rad(&home_rad)?;
        Ok(arm)
    }
}
