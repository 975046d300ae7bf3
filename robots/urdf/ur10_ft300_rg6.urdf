<?xml version="1.0" encoding="utf-8"?>
<!--
  sortcell: Universal Robots UR10 (CB3) with a Robotiq FT300 force/torque sensor on the flange
  and an OnRobot RG6 gripper on the sensor. Kinematic description only: frames, joint origins,
  axes and limits; no inertia, no meshes.

  Sources (values taken from the manufacturers' published descriptions):
    - Universal Robots ROS description (ur_description, config/ur10): default_kinematics.yaml
      (DH d1 0.1273, a2 -0.612, a3 -0.5723, d4 0.163941, d5 0.1157, d6 0.0922, converted to
      URDF origins the way UR's ur_macro.xacro does, including its rounding of pi/2),
      joint_limits.yaml (position, velocity, effort). base_link is REP-103 (x forward); 'base'
      is the UR controller's Base frame (pi about z); tool0 is the flange frame, z out of it.
    - Robotiq FT300 ROS description (robotiq_ft_sensor): 0.0415 m stack from tool0 to the
      sensor's tool-side face; ft300_sensor / robotiq_ft_frame_id measurement frames.
    - OnRobot RG6 ROS2 description (onrobot-ros2): RG6 base on the sensor face (no adapter
      plate), body 0.0503 m up; TCP between the fingertips with the fingers closed 0.2631 m
      from the RG6 base, i.e. rg6_tcp 0.3046 m from tool0 (it moves toward the flange as the
      gripper opens).
  Checked: every joint origin, axis, limit (position, velocity, effort) and the TCP offset was
  compared against those descriptions (sortcell's reference copy, shared/reference/urdf);
  robots::kinematics tests recompute FK independently from the published numbers.
  Units: m, rad, rad/s, N m. REP-103 axes.
-->
<robot name="ur10_ft300_rg6">
  <link name="base_link"/>
  <link name="base"/>
  <link name="base_link_inertia"/>
  <link name="shoulder_link"/>
  <link name="upper_arm_link"/>
  <link name="forearm_link"/>
  <link name="wrist_1_link"/>
  <link name="wrist_2_link"/>
  <link name="wrist_3_link"/>
  <link name="flange"/>
  <link name="tool0"/>
  <link name="ft_frame"/>
  <link name="ft300_mounting_plate"/>
  <link name="ft300_sensor"/>
  <link name="robotiq_ft_frame_id"/>
  <link name="ft300_tool_side"/>
  <link name="rg6_base_link"/>
  <link name="rg6_body_link"/>
  <link name="rg6_tcp"/>

  <!-- Base frames. -->
  <joint name="base_link-base_fixed_joint" type="fixed">
    <parent link="base_link"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
  </joint>
  <joint name="base_link-base_link_inertia" type="fixed">
    <parent link="base_link"/>
    <child link="base_link_inertia"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
  </joint>

  <!-- Arm: six revolute axes about the child's local z (UR10 CB3 nominal kinematics). -->
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link_inertia"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.1273" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330" velocity="2.0943951023931953"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330" velocity="2.0943951023931953"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.612 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150" velocity="3.141592653589793"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.5723 0 0.163941" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.141592653589793"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 -0.1157 -2.373046667922381e-11" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.141592653589793"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0.0922 -1.891053610911353e-11" rpy="1.570796326589793 3.141592653589793 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.141592653589793"/>
  </joint>

  <!-- Flange frames: ft_frame (UR's wrench frame), flange (x out), tool0 (z out). -->
  <joint name="wrist_3_link-ft_frame" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="ft_frame"/>
    <origin xyz="0 0 0" rpy="3.141592653589793 0 0"/>
  </joint>
  <joint name="wrist_3-flange" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 -1.5707963267948966 -1.5707963267948966"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 1.5707963267948966"/>
  </joint>

  <!-- Robotiq FT300 on tool0: mounting plate at the flange, sensor face 0.0415 m out. -->
  <joint name="ft300_fix" type="fixed">
    <parent link="tool0"/>
    <child link="ft300_mounting_plate"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="ft300_mounting_plate" type="fixed">
    <parent link="ft300_mounting_plate"/>
    <child link="ft300_sensor"/>
    <origin xyz="0 0 0.0415" rpy="0 3.141592653589793 0"/>
  </joint>
  <joint name="measurment_joint" type="fixed">
    <parent link="ft300_sensor"/>
    <child link="robotiq_ft_frame_id"/>
    <origin xyz="0 0 0" rpy="0 3.141592653589793 -1.5707963267948966"/>
  </joint>
  <!-- Sensor tool-side face with tool0's axes (z out): where the gripper mounts. -->
  <joint name="ft300_tool_side_joint" type="fixed">
    <parent link="ft300_mounting_plate"/>
    <child link="ft300_tool_side"/>
    <origin xyz="0 0 0.0415" rpy="0 0 0"/>
  </joint>

  <!-- OnRobot RG6 on the sensor face (no adapter plate); TCP with the fingers closed. -->
  <joint name="rg6_mount_joint" type="fixed">
    <parent link="ft300_tool_side"/>
    <child link="rg6_base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="rg6_body_joint" type="fixed">
    <parent link="rg6_base_link"/>
    <child link="rg6_body_link"/>
    <origin xyz="0 0 0.0503000000000003" rpy="0 -1.5707963267949 0"/>
  </joint>
  <joint name="rg6_tcp_joint" type="fixed">
    <parent link="rg6_base_link"/>
    <child link="rg6_tcp"/>
    <origin xyz="0 0 0.2631" rpy="0 0 0"/>
  </joint>
</robot>
