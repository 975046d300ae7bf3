//! Arms from URDF (filled in by the kinematics work).
