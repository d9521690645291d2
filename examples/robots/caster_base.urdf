<?xml version="1.0"?>
<!-- caster_base (from my_base): a small differential-drive base of our own, primitive geometry only (the tutorial's base).
     Frame base_link: origin at O, the axle midpoint at wheel-centre height, x forward, z up; ground at z = -0.1.
     Chassis: 20 kg box 0.5 x 0.4 x 0.15 m centred at (0.05, 0, 0.05); solid-box inertia
       ixx = m(b²+c²)/12, iyy = m(a²+c²)/12, izz = m(a²+b²)/12 [kg m²].
     Wheels: two continuous joints on a common axle (the y axis), R = 0.1 m, half track b = 0.25 m,
       1.5 kg solid disks 0.05 m thick: I_axle = m R²/2, I_other = m(3R²+h²)/12. mmrbd locks them
       (their mass merges into the base) and reads R and b from the geometry and the joint origins.
     Casters (this file: my_base.urdf with its ball caster replaced): two swivel casters, pivots at
       (-0.2, +-0.15, 0) about +z, each a 0.2 kg fork and a 0.3 kg wheel (r = 0.05 m, contact at the
       ground), trail d = 0.04 m (left, wheel axis +y) and 0.06 m (right, wheel axis -y).
       load_robot(..., casters="kinematic") keeps their four joints as coordinates.
     Arm mount: link arm_mount on the chassis top, 0.1 m ahead of O (z = 0.125). -->
<robot name="caster_base">
  <material name="chassis"><color rgba="0.30 0.45 0.65 1"/></material>
  <material name="tyre"><color rgba="0.1 0.1 0.1 1"/></material>
  <material name="steel"><color rgba="0.7 0.7 0.72 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0.05 0 0.05" rpy="0 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="0.30416666666666664" ixy="0" ixz="0" iyy="0.45416666666666666" iyz="0" izz="0.6833333333333333"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.5 0.4 0.15"/></geometry>
      <material name="chassis"/>
    </visual>
    <collision>
      <origin xyz="0.05 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.5 0.4 0.15"/></geometry>
    </collision>
  </link>
  <link name="wheel_right_link">
    <inertial>
      <mass value="1.5"/>
      <inertia ixx="0.0040625" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0040625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.05"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.05"/></geometry>
    </collision>
  </link>
  <link name="wheel_left_link">
    <inertial>
      <mass value="1.5"/>
      <inertia ixx="0.0040625" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0040625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.05"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.05"/></geometry>
    </collision>
  </link>
  <joint name="wheel_right" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <origin xyz="0 -0.25 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="40" velocity="20"/>
  </joint>
  <joint name="wheel_left" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0 0.25 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="40" velocity="20"/>
  </joint>
  <link name="caster_left_fork">
    <inertial><origin xyz="-0.02 0 -0.025"/><mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.00008"/></inertial>
    <visual><origin xyz="-0.02 0 -0.02"/><geometry><box size="0.06 0.04 0.01"/></geometry>
      <material name="steel"/></visual>
  </link>
  <joint name="caster_left_swivel" type="continuous">
    <parent link="base_link"/><child link="caster_left_fork"/>
    <origin xyz="-0.2 0.15 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="caster_left_wheel_link">
    <inertial><mass value="0.3"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.000375" iyz="0" izz="0.0002"/></inertial>
    <visual><origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry><material name="tyre"/></visual>
    <collision><origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry></collision>
  </link>
  <joint name="caster_left_wheel" type="continuous">
    <parent link="caster_left_fork"/><child link="caster_left_wheel_link"/>
    <origin xyz="-0.04 0 -0.05" rpy="0 0 0"/><axis xyz="0 1 0"/>
  </joint>
  <link name="caster_right_fork">
    <inertial><origin xyz="-0.03 0 -0.025"/><mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.00008"/></inertial>
    <visual><origin xyz="-0.03 0 -0.02"/><geometry><box size="0.08 0.04 0.01"/></geometry>
      <material name="steel"/></visual>
  </link>
  <joint name="caster_right_swivel" type="continuous">
    <parent link="base_link"/><child link="caster_right_fork"/>
    <origin xyz="-0.2 -0.15 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="caster_right_wheel_link">
    <inertial><mass value="0.3"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.000375" iyz="0" izz="0.0002"/></inertial>
    <visual><origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry><material name="tyre"/></visual>
    <collision><origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry></collision>
  </link>
  <joint name="caster_right_wheel" type="continuous">
    <parent link="caster_right_fork"/><child link="caster_right_wheel_link"/>
    <origin xyz="-0.06 0 -0.05" rpy="0 0 0"/><axis xyz="0 -1 0"/>
  </joint>
  <link name="arm_mount"/>
  <joint name="arm_mount_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_mount"/>
    <origin xyz="0.1 0 0.125" rpy="0 0 0"/>
  </joint>
</robot>
