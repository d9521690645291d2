<?xml version="1.0"?>
<!-- Morales, Sira-Ramírez, Somolinos, Table 1: counterbalanced 2-link planar arm in the horizontal plane.
     Joint axes vertical, so gravity does no work. Link lengths l1 = l2 = 0.3 m, m1 = m2 = 1 kg,
     I1 = I2 = 0.1 kg m² about each link's own centre of mass (Ixx, Iyy chosen, triangle inequality holds).
     Counterbalancing: lc2 = 0 (link 2's centre of mass on joint 2) and lc1 = -m2 l1 / m1 = -0.3 m
     (link 1's centre of mass on the counterweight side), so the arm's centre of mass stays at P1.
     theta1 is actuated and turns without limit (continuous); theta2 is passive with the torsion
     spring k2 = 1 N m/rad, declared by mmrbd.load_paper_robot("gpi") (URDF has no stiffness). -->
<robot name="gpi_arm">
  <material name="link_blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="link_orange"><color rgba="0.95 0.55 0.15 1"/></material>
  <link name="arm_base"/>
  <link name="link1">
    <inertial>
      <origin xyz="-0.3 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.06" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.1"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.62 0.05 0.04"/></geometry>
      <material name="link_blue"/>
    </visual>
    <visual>
      <origin xyz="-0.3 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.06"/></geometry>
      <material name="link_blue"/>
    </visual>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.06" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.1"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.04 0.04"/></geometry>
      <material name="link_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.05"/></geometry>
      <material name="link_orange"/>
    </visual>
  </link>
  <link name="tool">
  </link>
  <joint name="theta1" type="continuous">
    <parent link="arm_base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="20" velocity="10"/>
  </joint>
  <joint name="theta2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.3 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="0" velocity="10"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
</robot>
