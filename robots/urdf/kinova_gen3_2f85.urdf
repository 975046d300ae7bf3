<?xml version="1.0" encoding="utf-8"?>
<!--
  sortcell: Kinova Gen3 7-DoF arm (spherical wrist, vision module) carrying a Robotiq 2F-85.
  Kinematic description only: frames, joint origins, axes and limits; no inertia, no meshes.

  Sources (values taken from the manufacturers' published ROS descriptions):
    - Kinova ros_kortex, kortex_description (arms/gen3/7dof gen3_macro.xacro): joint origins
      (xyz, rpy as published, including the rounded 3.1416 / 1.5708 angles), axes, effort and
      velocity limits; joints 1, 3, 5, 7 are continuous.
    - Kinova ros_kortex, robotiq_2f_85 gripper description: gripper base (rotated 1.57 rad
      about z) and the TCP 'tool_frame' 0.120 m along z of end_effector_link (fingertips).
  Checked: every joint origin, axis, limit (position, velocity, effort) and the TCP offset was
  compared against those descriptions (sortcell's reference copy, shared/reference/urdf);
  robots::kinematics tests recompute FK independently from the published numbers.
  Check value: all joints at 0 puts tool_frame at about (0, -0.0249, 1.3074) m in base_link.
  Units: m, rad, rad/s, N m. REP-103 axes.
-->
<robot name="kinova_gen3_2f85">
  <link name="base_link"/>
  <link name="shoulder_link"/>
  <link name="half_arm_1_link"/>
  <link name="half_arm_2_link"/>
  <link name="forearm_link"/>
  <link name="spherical_wrist_1_link"/>
  <link name="spherical_wrist_2_link"/>
  <link name="bracelet_link"/>
  <link name="end_effector_link"/>
  <link name="camera_link"/>
  <link name="camera_depth_frame"/>
  <link name="camera_color_frame"/>
  <link name="robotiq_arg2f_base_link"/>
  <link name="tool_frame"/>

  <!-- Arm: seven revolute axes, all about the child's local z. -->
  <joint name="joint_1" type="continuous">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.15643" rpy="3.1416 2.7629E-18 -4.9305E-36"/>
    <axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.3963"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="shoulder_link"/>
    <child link="half_arm_1_link"/>
    <origin xyz="0 0.005375 -0.12838" rpy="1.5708 2.1343E-17 -1.1102E-16"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.24" upper="2.24" effort="39" velocity="1.3963"/>
  </joint>
  <joint name="joint_3" type="continuous">
    <parent link="half_arm_1_link"/>
    <child link="half_arm_2_link"/>
    <origin xyz="0 -0.21038 -0.006375" rpy="-1.5708 1.2326E-32 -2.9122E-16"/>
    <axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.3963"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="half_arm_2_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 0.006375 -0.21038" rpy="1.5708 -6.6954E-17 -1.6653E-16"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.57" upper="2.57" effort="39" velocity="1.3963"/>
  </joint>
  <joint name="joint_5" type="continuous">
    <parent link="forearm_link"/>
    <child link="spherical_wrist_1_link"/>
    <origin xyz="0 -0.20843 -0.006375" rpy="-1.5708 2.2204E-16 -6.373E-17"/>
    <axis xyz="0 0 1"/>
    <limit effort="9" velocity="1.2218"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="spherical_wrist_1_link"/>
    <child link="spherical_wrist_2_link"/>
    <origin xyz="0 0.00017505 -0.10593" rpy="1.5708 9.2076E-28 -8.2157E-15"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.09" upper="2.09" effort="9" velocity="1.2218"/>
  </joint>
  <joint name="joint_7" type="continuous">
    <parent link="spherical_wrist_2_link"/>
    <child link="bracelet_link"/>
    <origin xyz="0 -0.10593 -0.00017505" rpy="-1.5708 -5.5511E-17 9.6396E-17"/>
    <axis xyz="0 0 1"/>
    <limit effort="9" velocity="1.2218"/>
  </joint>

  <!-- Interface: end_effector_link is the tool flange, z pointing out of the bracelet. -->
  <joint name="end_effector" type="fixed">
    <parent link="bracelet_link"/>
    <child link="end_effector_link"/>
    <origin xyz="0 0 -0.0615250000000001" rpy="3.14159265358979 1.09937075168372E-32 0"/>
  </joint>

  <!-- Vision module frames on the bracelet. -->
  <joint name="camera_module" type="fixed">
    <parent link="end_effector_link"/>
    <child link="camera_link"/>
    <origin xyz="0 0.05639 -0.00305" rpy="3.14159265358979 3.14159265358979 0"/>
  </joint>
  <joint name="depth_module" type="fixed">
    <parent link="end_effector_link"/>
    <child link="camera_depth_frame"/>
    <origin xyz="0.0275 0.066 -0.00305" rpy="3.14159265358979 3.14159265358979 0"/>
  </joint>
  <joint name="color_module" type="fixed">
    <parent link="end_effector_link"/>
    <child link="camera_color_frame"/>
    <origin xyz="0 0.05639 -0.00305" rpy="3.14159265358979 3.14159265358979 0"/>
  </joint>

  <!-- Robotiq 2F-85: gripper body on the flange (finger linkage not modelled) and its TCP. -->
  <joint name="gripper_base_joint" type="fixed">
    <parent link="end_effector_link"/>
    <child link="robotiq_arg2f_base_link"/>
    <origin xyz="0 0 0" rpy="0 0 1.57"/>
  </joint>
  <joint name="tool_frame_joint" type="fixed">
    <parent link="end_effector_link"/>
    <child link="tool_frame"/>
    <origin xyz="0 0 0.120" rpy="0 0 0"/>
  </joint>
</robot>
