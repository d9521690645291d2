<?xml version="1.0"?>
<!-- Morales, Sira-Ramírez, Somolinos (Multibody Syst. Dyn.), Table 1: two-wheeled differential-drive base.
     Frame base_link: origin at O, the midpoint of the driving-wheel axle (the no-slip point), x forward, z up.
     m0 = 10 kg at a = 0.2 m ahead of O; I0 = 0.5 kg m² about the vertical through the base's centre of mass
     (Ixx, Iyy are not in the paper: chosen to satisfy the triangle inequality; they do no work in planar motion).
     Wheels: R = 0.1 m, half track b = 0.2 m; massless (m0 and I0 include them); mmrbd locks the wheel joints.
     Arm mount P1 (frame arm_mount): d = 0.4 m ahead of O. -->
<robot name="gpi_base">
  <material name="base_grey"><color rgba="0.55 0.57 0.6 1"/></material>
  <material name="tyre"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0.2 0 0.1" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.3" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.5"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0.1" rpy="0 0 0"/>
      <geometry><box size="0.7 0.34 0.1"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>
  <link name="wheel_right_link">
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
    <origin xyz="0 -0.2 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="wheel_left" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0 0.2 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="arm_mount"/>
  <joint name="arm_mount_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_mount"/>
    <origin xyz="0.4 0 0.15" rpy="0 0 0"/>
  </joint>
</robot>
