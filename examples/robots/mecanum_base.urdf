<?xml version="1.0"?>
<!-- mecanum_base: a four-wheel mecanum base of our own, primitive geometry only.
     Frame base_link: origin at the centre of the wheel rectangle, at wheel-centre height, x forward, z up;
       ground at z = -0.1. mmrbd's q = [x, y, theta] is this origin and heading.
     Chassis: 30 kg box 0.6 x 0.4 x 0.15 m centred at (0, 0, 0.05); solid-box inertia
       ixx = m(b²+c²)/12, iyy = m(a²+c²)/12, izz = m(a²+b²)/12 [kg m²].
     Wheels: four continuous joints, axis +y (positive rotation drives forward), centres at (±a, ±b) with
       a = 0.25 m, b = 0.25 m, R = 0.1 m, 2 kg solid disks 0.06 m thick: I_axle = m R²/2, I_other = m(3R²+h²)/12.
       Rollers at 45° (not modelled as links): front-left and rear-right γ = -45°, front-right and rear-left
       γ = +45° (Modern Robotics §13.2, Fig. 13.5). Load with
       base_model=mmrbd.Mecanum(wheel_radius=0.1, half_length=0.25, half_width=0.25); its default wheel
       names are these joints' names, so the effort limits (20 N m) are the inputs' limits.
     Arm mount: link arm_mount on the chassis top, 0.1 m ahead of the centre (z = 0.125). -->
<robot name="mecanum_base">
  <material name="chassis"><color rgba="0.65 0.45 0.20 1"/></material>
  <material name="tyre"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="30.0"/>
      <inertia ixx="0.45625000000000004" ixy="0" ixz="0" iyy="0.9562499999999999" iyz="0" izz="1.3"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.6 0.4 0.15"/></geometry>
      <material name="chassis"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.6 0.4 0.15"/></geometry>
    </collision>
  </link>
  <link name="wheel_front_left_link">
    <inertial>
      <mass value="2.0"/>
      <inertia ixx="0.005600000000000001" ixy="0" ixz="0" iyy="0.010000000000000002" iyz="0" izz="0.005600000000000001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.06"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="wheel_front_left" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_front_left_link"/>
    <origin xyz="0.25 0.25 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="20" velocity="30"/>
  </joint>
  <link name="wheel_front_right_link">
    <inertial>
      <mass value="2.0"/>
      <inertia ixx="0.005600000000000001" ixy="0" ixz="0" iyy="0.010000000000000002" iyz="0" izz="0.005600000000000001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.06"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="wheel_front_right" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_front_right_link"/>
    <origin xyz="0.25 -0.25 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="20" velocity="30"/>
  </joint>
  <link name="wheel_rear_right_link">
    <inertial>
      <mass value="2.0"/>
      <inertia ixx="0.005600000000000001" ixy="0" ixz="0" iyy="0.010000000000000002" iyz="0" izz="0.005600000000000001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.06"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="wheel_rear_right" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_rear_right_link"/>
    <origin xyz="-0.25 -0.25 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="20" velocity="30"/>
  </joint>
  <link name="wheel_rear_left_link">
    <inertial>
      <mass value="2.0"/>
      <inertia ixx="0.005600000000000001" ixy="0" ixz="0" iyy="0.010000000000000002" iyz="0" izz="0.005600000000000001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.06"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="wheel_rear_left" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_rear_left_link"/>
    <origin xyz="-0.25 0.25 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="20" velocity="30"/>
  </joint>
  <link name="arm_mount"/>
  <joint name="arm_mount_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_mount"/>
    <origin xyz="0.1 0 0.125" rpy="0 0 0"/>
  </joint>
</robot>
