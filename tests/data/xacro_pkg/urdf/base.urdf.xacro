<?xml version="1.0"?>
<!-- The GPI base (mmrbd/urdf/gpi_base.urdf) written as xacro: properties, an arg, a macro from an
     included file, and a mesh by package:// URI. With the default half_track it is the same robot. -->
<robot name="gpi_base" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="half_track" default="0.2"/>
  <xacro:property name="b" value="$(arg half_track)"/>
  <xacro:property name="wheel_radius" value="0.1"/>
  <xacro:property name="m0" value="10.0"/>
  <xacro:property name="a" value="0.2"/>
  <xacro:include filename="$(find xacro_pkg)/urdf/wheel.xacro"/>

  <material name="base_grey"><color rgba="0.55 0.57 0.6 1"/></material>
  <material name="tyre"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="${a} 0 ${wheel_radius}" rpy="0 0 0"/>
      <mass value="${m0}"/>
      <inertia ixx="${0.03 * m0}" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="${m0 / 20}"/>
    </inertial>
    <visual>
      <origin xyz="${a} 0 ${wheel_radius}" rpy="0 0 0"/>
      <geometry><box size="0.7 0.34 0.1"/></geometry>
      <material name="base_grey"/>
    </visual>
    <visual>
      <geometry><mesh filename="package://xacro_pkg/meshes/marker.stl"/></geometry>
    </visual>
  </link>
  <xacro:wheel side="right" y="${-b}" radius="${wheel_radius}" width="0.04"/>
  <xacro:wheel side="left" y="${b}" radius="${wheel_radius}" width="0.04"/>
  <link name="arm_mount"/>
  <joint name="arm_mount_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_mount"/>
    <origin xyz="${2 * a} 0 0.15" rpy="0 0 0"/>
  </joint>
</robot>
