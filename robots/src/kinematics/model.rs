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
//!   Its TCP is at (0.577, 0.001, 0.434) m, approach along base +x, as Kortex shows Home.
//! - UR10: [0, -90, 0, -90, 0, 0] deg, the "up" pose of Universal Robots' ROS descriptions and
//!   MoveIt configurations: upper arm and forearm vertical, tool0 1.427 m up, facing base +y. It
//!   is an elbow/wrist singular pose; IK uses it only as one of several seeds.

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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_are_errors() {
        for model in ArmModel::ALL {
            assert_eq!(ArmModel::from_name(model.name()).unwrap(), model);
        }
        assert_eq!(
            ArmModel::from_name("ur5").unwrap_err().to_string(),
            "unknown arm model 'ur5' (built in: kinova_gen3, ur10)"
        );
    }

    #[test]
    fn built_in_arms_load_with_home_inside_the_limits() {
        for model in ArmModel::ALL {
            let arm = model.load().unwrap();
            assert_eq!(arm.tcp_frame(), model.tcp_frame());
            assert_eq!(arm.source_name(), model.urdf_file_name());
            assert_eq!(arm.home_rad().len(), arm.dof());
            arm.check_within_limits(arm.home_rad()).unwrap();
            for (h, d) in arm.home_rad().iter().zip(model.home_deg()) {
                assert!((h - d.to_radians()).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn gen3_home_is_kortex_home_modulo_a_turn() {
        // Kortex reports joint 4 of Home as 230 deg; -130 deg is the same angle.
        let kortex_deg = [0.0, 15.0, 180.0, 230.0, 0.0, 55.0, 90.0];
        let arm = ArmModel::KinovaGen3.load().unwrap();
        let kortex_rad: Vec<f64> = kortex_deg.iter().map(|d: &f64| d.to_radians()).collect();
        let ours = arm.fk_tcp(arm.home_rad()).unwrap();
        let theirs = arm.fk_tcp(&kortex_rad).unwrap();
        assert!((ours.translation.vector - theirs.translation.vector).norm() < 1e-12);
        assert!(arm.check_within_limits(&kortex_rad).is_err());
    }

    #[test]
    fn home_poses_put_the_tcp_where_the_manufacturers_show_it() {
        // Gen3 Home: the gripper in front of the base, horizontal, approach along base +x.
        let gen3 = ArmModel::KinovaGen3.load().unwrap();
        let tcp = gen3.fk_tcp(gen3.home_rad()).unwrap();
        let approach = tcp.rotation * nalgebra::Vector3::z();
        // Kortex shows Home's tool pose as about (0.576, 0.001, 0.434) m.
        let expected_m = nalgebra::Vector3::new(0.576, 0.001, 0.434);
        assert!(
            (tcp.translation.vector - expected_m).norm() < 2e-3,
            "{tcp:?}"
        );
        assert!(approach.x > 0.999, "{approach:?}");
        // UR10 home: upper arm and forearm vertical, tool0 at their full height.
        let ur10 = ArmModel::Ur10.load().unwrap();
        let tool0 = ur10
            .fk(ur10.home_rad(), "tool0")
            .unwrap()
            .translation
            .vector;
        let height_m = 0.1273 + 0.612 + 0.5723 + 0.1157;
        assert!((tool0.z - height_m).abs() < 1e-6, "{tool0:?}");
        let facing = ur10.fk(ur10.home_rad(), "tool0").unwrap().rotation * nalgebra::Vector3::z();
        assert!(facing.y > 0.999, "{facing:?}");
    }
}
