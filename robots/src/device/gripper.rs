//! Gripper and sensor traits that the skills drive. (Filled in by the simulation work.)
