//! # robots: the arms and devices of the sorting cell, and their simulation
//!
//! - [`device`]: the gripping/sensing devices of the study (Robotiq 2F-85, OnRobot RG6,
//!   Robotiq FT300): their facts, calibrations, the raw sample type and the gripper traits that
//!   skills drive.
//! - [`kinematics`]: the two arms from their URDF files (urdf-rs + k): forward and inverse
//!   kinematics, limits, reachability.
//! - [`sim`]: the simulated world the cell runs on: materials and objects, device-faithful
//!   simulated grippers, simulated arms, a conveyor and a clock.
//!
//! The core does no I/O: URDF and YAML arrive as strings, results leave as values; typed errors.

pub mod device;
pub mod kinematics;
pub mod sim;
