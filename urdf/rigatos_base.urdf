<?xml version="1.0"?>
<!-- Rigatos et al. (Cybernetics and Physics, 2020): four-wheel steered vehicle, modelled as a holonomic planar
     body driven by the generalized forces F_X, F_Y, T_Z ((22)-(24)). The paper gives no numbers; mmrbd's choice
     (ERRATA.md): M = 40 kg, Iz = 2.97 kg m² about the vertical through the centre of mass (base_link origin).
     Ixx, Iyy chosen for a 0.8 x 0.5 x 0.2 m box-like body (triangle inequality holds).
     The arm mounts at the centre of mass (as the paper's model assumes), 0.2 m above it (frame arm_mount). -->
<robot name="rigatos_base">
  <material name="body_green"><color rgba="0.25 0.55 0.35 1"/></material>
  <material name="tyre"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="40.0"/>
      <inertia ixx="1.0" ixy="0" ixz="0" iyy="2.27" iyz="0" izz="2.97"/>
    </inertial>
    <visual>
      <geometry><box size="0.8 0.5 0.2"/></geometry>
      <material name="body_green"/>
    </visual>
    <visual>
      <origin xyz="0.3 0.3 -0.05" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.12" length="0.08"/></geometry>
      <material name="tyre"/>
    </visual>
    <visual>
      <origin xyz="0.3 -0.3 -0.05" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.12" length="0.08"/></geometry>
      <material name="tyre"/>
    </visual>
    <visual>
      <origin xyz="-0.3 0.3 -0.05" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.12" length="0.08"/></geometry>
      <material name="tyre"/>
    </visual>
    <visual>
      <origin xyz="-0.3 -0.3 -0.05" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.12" length="0.08"/></geometry>
      <material name="tyre"/>
    </visual>
  </link>
  <link name="arm_mount"/>
  <joint name="arm_mount_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_mount"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
  </joint>
</robot>
