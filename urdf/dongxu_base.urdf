<?xml version="1.0"?>
<!-- Dong and Xu, "On Robust Control of Mobile Manipulators": the paper treats any nonholonomic base; mmrbd's
     example (numbers chosen here, documented in mmrbd/paper_robots.py) is a differential drive.
     Frame base_link: origin at O, the axle midpoint (no-slip point), x forward, z up.
     Chassis: 30 kg box 0.6 x 0.4 x 0.2 m, centre of mass 0.1 m ahead of O, box inertia.
     Wheels: R = 0.1 m, half track b = 0.25 m, 1 kg solid disks 0.04 m thick (locked by mmrbd: their mass and
     inertia merge into the base). Arm mount (frame arm_mount) 0.2 m ahead of O on the chassis top. -->
<robot name="dongxu_base">
  <material name="chassis"><color rgba="0.35 0.37 0.42 1"/></material>
  <material name="tyre"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0.1 0 0.05" rpy="0 0 0"/>
      <mass value="30.0"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="1.3"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.6 0.4 0.2"/></geometry>
      <material name="chassis"/>
    </visual>
  </link>
  <link name="wheel_right_link">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.0026333333333333334" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0026333333333333334"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.04"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.04"/></geometry>
    </collision>
  </link>
  <link name="wheel_left_link">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.0026333333333333334" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0026333333333333334"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.04"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="wheel_right" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <origin xyz="0 -0.25 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="40" velocity="30"/>
  </joint>
  <joint name="wheel_left" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0 0.25 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="40" velocity="30"/>
  </joint>
  <link name="arm_mount"/>
  <joint name="arm_mount_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_mount"/>
    <origin xyz="0.2 0 0.15" rpy="0 0 0"/>
  </joint>
</robot>
