<?xml version="1.0"?>
<!-- Rigatos et al.: 2-DOF arm in a vertical plane (the base's x-z plane), under gravity.
     Angle convention: theta1 is measured from the UPWARD vertical (theta1 = 0: link 1 points up), positive
     tilting towards the base's +x; theta2 is relative to link 1. Then P = m g lc cos(theta) and
     g1 = -g[m1 lc1 s1 + m2 (l1 s1 + lc2 s12)], g2 = -g m2 lc2 s12 (ERRATA.md).
     Numbers (mmrbd's choice, ERRATA.md): m1 = 4 kg, l1 = 0.5 m, lc1 = 0.25 m; m2 = 2.5 kg, l2 = 0.4 m,
     lc2 = 0.2 m. I1, I2 about each centre of mass, about the joint axis: thin rods m l²/12 (0.0833, 0.0333);
     about the rod axis: solid cylinders of radius 0.03 m and 0.025 m. -->
<robot name="rigatos_arm">
  <material name="link_blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="link_orange"><color rgba="0.95 0.55 0.15 1"/></material>
  <link name="arm_base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.08333333333333333" ixy="0" ixz="0" iyy="0.08333333333333333" iyz="0" izz="0.0018"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.5"/></geometry>
      <material name="link_blue"/>
    </visual>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.03333333333333333" ixy="0" ixz="0" iyy="0.03333333333333333" iyz="0" izz="0.00078125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.4"/></geometry>
      <material name="link_orange"/>
    </visual>
  </link>
  <link name="tool"/>
  <joint name="theta1" type="revolute">
    <parent link="arm_base"/>
    <child link="link1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="200" velocity="5"/>
  </joint>
  <joint name="theta2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="5"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
  </joint>
</robot>
