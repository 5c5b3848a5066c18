<?xml version="1.0"?>
<!--
  The flight-recorder "black box" of the recovery experiment, as a floating robot (it carries hydro
  tags, so scenes declare it as a vehicle). Frame: origin at the centre of the box, z up, x along
  its long side; the grab handle is a bar along x on two posts above the lid (one at each end),
  with a clear gap under it that the arm's hook swings into from the side. Scenes name it
  blackbox_uwsim.urdf (the paper's convention: sync writes that lean file from this xacro).

  Wet weight: m g (1 - compensation) = 10 kg * 9.81 * 0.305 = 29.9 N (robots/STATICS.md).
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="blackbox">
  <xacro:property name="bb_len" value="0.32"/>     <!-- x -->
  <xacro:property name="bb_wid" value="0.26"/>     <!-- y -->
  <xacro:property name="bb_hgt" value="0.24"/>     <!-- z -->
  <xacro:property name="bb_mass" value="9.6"/>
  <xacro:property name="bb_compensation" value="0.695"/>
  <xacro:property name="hd_post_h" value="0.36"/>  <!-- lid to bar axis -->
  <xacro:property name="hd_bar_r" value="0.015"/>
  <xacro:property name="hd_post_x" value="0.14"/>  <!-- posts at x = +-hd_post_x -->
  <xacro:property name="hd_bar_len" value="0.30"/>
  <xacro:property name="hd_mass" value="0.4"/>

  <material name="bb_orange"><color rgba="1.0 0.42 0.0 1"/></material>
  <material name="bb_stripe"><color rgba="0.92 0.92 0.90 1"/></material>
  <material name="bb_handle"><color rgba="0.20 0.20 0.22 1"/></material>

  <link name="blackbox_link">
    <inertial>
      <!-- a little bottom-heavy, like a recorder with its memory module low in the case -->
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="${bb_mass}"/>
      <inertia ixx="${bb_mass*(bb_wid*bb_wid + bb_hgt*bb_hgt)/12}" ixy="0" ixz="0"
               iyy="${bb_mass*(bb_len*bb_len + bb_hgt*bb_hgt)/12}" iyz="0"
               izz="${bb_mass*(bb_len*bb_len + bb_wid*bb_wid)/12}"/>
    </inertial>
    <visual name="case">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="${bb_len} ${bb_wid} ${bb_hgt}"/></geometry>
      <material name="bb_orange"/>
    </visual>
    <visual name="reflective_band">
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><box size="${bb_len + 0.004} ${bb_wid + 0.004} 0.03"/></geometry>
      <material name="bb_stripe"/>
    </visual>
    <collision name="case">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="${bb_len} ${bb_wid} ${bb_hgt}"/></geometry>
    </collision>
    <fluid>
      <density>1</density>
      <origin xyz="0 0 0"/>
      <buoyancy>
        <compensation>${bb_compensation}</compensation>
        <limit radius="0.12"/>
      </buoyancy>
      <hydrodynamics>
        <!-- a bluff body: quadratic drag, so a swinging box keeps a lightly damped pendulum motion -->
        <drag xyz="25 25 30" rpy="0.5 0.5 0.5" type="quadratic"/>
        <!-- at the box centre (its CoB): the case as flat plates, DNV-RP-H103 coefficients
             (robots/STATICS.md, section 8; statics.py computes it); the handle has none -->
        <added_mass>
          7.06 0 0 0 0 0
          0 9.53 0 0 0 0
          0 0 10.8 0 0 0
          0 0 0 0.0359 0 0
          0 0 0 0 0.0669 0
          0 0 0 0 0 0.0618
        </added_mass>
      </hydrodynamics>
    </fluid>
  </link>

  <link name="handle">
    <inertial>
      <origin xyz="0 0 ${hd_post_h*0.8}" rpy="0 0 0"/>
      <mass value="${hd_mass}"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.002"/>
    </inertial>
    <visual name="bar">
      <origin xyz="0 0 ${hd_post_h}" rpy="0 ${pi/2} 0"/>
      <geometry><cylinder radius="${hd_bar_r}" length="${hd_bar_len}"/></geometry>
      <material name="bb_handle"/>
    </visual>
    <visual name="post_front">
      <origin xyz="${hd_post_x} 0 ${hd_post_h/2}" rpy="0 0 0"/>
      <geometry><box size="0.02 0.025 ${hd_post_h}"/></geometry>
      <material name="bb_handle"/>
    </visual>
    <visual name="post_back">
      <origin xyz="${-hd_post_x} 0 ${hd_post_h/2}" rpy="0 0 0"/>
      <geometry><box size="0.02 0.025 ${hd_post_h}"/></geometry>
      <material name="bb_handle"/>
    </visual>
    <collision name="bar">
      <origin xyz="0 0 ${hd_post_h}" rpy="0 ${pi/2} 0"/>
      <geometry><cylinder radius="${hd_bar_r}" length="${hd_bar_len}"/></geometry>
    </collision>
    <collision name="post_front">
      <origin xyz="${hd_post_x} 0 ${hd_post_h/2}" rpy="0 0 0"/>
      <geometry><box size="0.02 0.025 ${hd_post_h}"/></geometry>
    </collision>
    <collision name="post_back">
      <origin xyz="${-hd_post_x} 0 ${hd_post_h/2}" rpy="0 0 0"/>
      <geometry><box size="0.02 0.025 ${hd_post_h}"/></geometry>
    </collision>
    <buoyancy>
      <compensation>${bb_compensation}</compensation>
      <origin xyz="0 0 ${hd_post_h*0.8}"/>
    </buoyancy>
  </link>

  <!-- the handle frame sits on the lid, centred -->
  <joint name="handle_mount" type="fixed">
    <parent link="blackbox_link"/>
    <child link="handle"/>
    <origin xyz="0 0 ${bb_hgt/2}" rpy="0 0 0"/>
  </joint>
</robot>
