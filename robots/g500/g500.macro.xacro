<?xml version="1.0"?>
<!--
  Girona-500-like hover-capable AUV, written for uwscene (see robots/STATICS.md for the numbers).

  Body frame (REP 103): x forward, y left, z up; origin at the centre of the frame, between the
  three hulls. Two buoyant upper hulls and one heavy lower hull make a keel: the centre of
  gravity sits 0.23 m below the centre of buoyancy (g500_cob_z - g500_cog_z), so roll is
  passively stable (and not actuated: no thruster has a roll component).

  Thruster columns of T are written about the base_link origin in this frame. Thrusters carry no
  <name>, so they are thr0..thr4 in file order:
    thr0 surge, port side      thr1 surge, starboard side      thr2 sway
    thr3 heave, fore           thr4 heave, aft
  Positive effort pushes +x, +x, +y, +z, +z.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="g500_macro">

  <!-- Hull layout (m) -->
  <xacro:property name="g500_hull_r" value="0.15"/>
  <xacro:property name="g500_hull_len" value="1.5"/>        <!-- tip to tip, caps included -->
  <xacro:property name="g500_upper_y" value="0.30"/>
  <xacro:property name="g500_upper_z" value="0.30"/>
  <xacro:property name="g500_lower_z" value="-0.30"/>

  <!-- Mass properties: 100 kg rigid body, keel (BG) of 0.23 m -->
  <xacro:property name="g500_mass" value="100.0"/>
  <xacro:property name="g500_cog_z" value="-0.10"/>
  <xacro:property name="g500_cob_z" value="0.13"/>
  <xacro:property name="g500_compensation" value="1.01"/>

  <!-- Thrusters: 30 N each; surge pair +-0.35 m off the centre line, heave pair +-0.6 m fore/aft -->
  <xacro:property name="g500_thrust" value="30"/>
  <xacro:property name="g500_surge_arm" value="0.35"/>
  <xacro:property name="g500_surge_x" value="-0.60"/>
  <xacro:property name="g500_heave_arm" value="0.60"/>
  <xacro:property name="g500_heave_z" value="0.15"/>

  <material name="g500_yellow"><color rgba="0.95 0.72 0.05 1"/></material>
  <material name="g500_grey"><color rgba="0.32 0.34 0.37 1"/></material>
  <material name="g500_alu"><color rgba="0.70 0.72 0.74 1"/></material>
  <material name="g500_black"><color rgba="0.08 0.08 0.09 1"/></material>

  <!-- A hull along x: cylinder body plus two hemispherical caps (visual only) -->
  <xacro:macro name="g500_hull_visual" params="name y z material">
    <visual name="${name}_body">
      <origin xyz="0 ${y} ${z}" rpy="0 ${pi/2} 0"/>
      <geometry><cylinder radius="${g500_hull_r}" length="${g500_hull_len - 2*g500_hull_r}"/></geometry>
      <material name="${material}"/>
    </visual>
    <visual name="${name}_bow">
      <origin xyz="${g500_hull_len/2 - g500_hull_r} ${y} ${z}" rpy="0 0 0"/>
      <geometry><sphere radius="${g500_hull_r}"/></geometry>
      <material name="${material}"/>
    </visual>
    <visual name="${name}_stern">
      <origin xyz="${-(g500_hull_len/2 - g500_hull_r)} ${y} ${z}" rpy="0 0 0"/>
      <geometry><sphere radius="${g500_hull_r}"/></geometry>
      <material name="${material}"/>
    </visual>
  </xacro:macro>

  <!-- A thruster duct: a short open cylinder (drawn solid) with its axis given by rpy -->
  <xacro:macro name="g500_duct_visual" params="name xyz rpy">
    <visual name="${name}">
      <origin xyz="${xyz}" rpy="${rpy}"/>
      <geometry><cylinder radius="0.09" length="0.16"/></geometry>
      <material name="g500_black"/>
    </visual>
  </xacro:macro>

  <!-- Collision: one cylinder per hull (caps ignored); three shapes keep contact tests cheap -->
  <xacro:macro name="g500_hull_collision" params="y z">
    <collision>
      <origin xyz="0 ${y} ${z}" rpy="0 ${pi/2} 0"/>
      <geometry><cylinder radius="${g500_hull_r}" length="${g500_hull_len}"/></geometry>
    </collision>
  </xacro:macro>

  <xacro:macro name="g500_vehicle">
    <link name="base_link">
      <inertial>
        <origin xyz="0 0 ${g500_cog_z}" rpy="0 0 0"/>
        <mass value="${g500_mass}"/>
        <!-- about the CoG: hulls as solid cylinders (15 + 15 + 55 kg) and 15 kg of frame,
             thrusters and electronics (robots/statics.py, component_inertia) -->
        <inertia ixx="11.6" ixy="0" ixz="0" iyy="25.7" iyz="0" izz="21.4"/>
      </inertial>

      <xacro:g500_hull_visual name="hull_port" y="${g500_upper_y}" z="${g500_upper_z}" material="g500_yellow"/>
      <xacro:g500_hull_visual name="hull_starboard" y="${-g500_upper_y}" z="${g500_upper_z}" material="g500_yellow"/>
      <xacro:g500_hull_visual name="hull_lower" y="0" z="${g500_lower_z}" material="g500_grey"/>

      <!-- frame: two cross beams joining the hulls, and four struts down to the lower hull -->
      <visual name="frame_fore">
        <origin xyz="0.45 0 ${g500_upper_z}" rpy="0 0 0"/>
        <geometry><box size="0.06 ${2*g500_upper_y} 0.04"/></geometry>
        <material name="g500_alu"/>
      </visual>
      <visual name="frame_aft">
        <origin xyz="-0.45 0 ${g500_upper_z}" rpy="0 0 0"/>
        <geometry><box size="0.06 ${2*g500_upper_y} 0.04"/></geometry>
        <material name="g500_alu"/>
      </visual>
      <xacro:macro name="g500_strut" params="name x side">
        <visual name="${name}">
          <origin xyz="${x} ${side*g500_upper_y/2} 0" rpy="${-side*atan2(g500_upper_y, g500_upper_z - g500_lower_z)} 0 0"/>
          <geometry><box size="0.05 0.03 0.62"/></geometry>
          <material name="g500_alu"/>
        </visual>
      </xacro:macro>
      <xacro:g500_strut name="strut_fore_port" x="0.45" side="1"/>
      <xacro:g500_strut name="strut_fore_starboard" x="0.45" side="-1"/>
      <xacro:g500_strut name="strut_aft_port" x="-0.45" side="1"/>
      <xacro:g500_strut name="strut_aft_starboard" x="-0.45" side="-1"/>

      <!-- thruster ducts at the positions the map columns below are written for -->
      <xacro:g500_duct_visual name="duct_surge_port" xyz="${g500_surge_x} ${g500_surge_arm} 0" rpy="0 ${pi/2} 0"/>
      <xacro:g500_duct_visual name="duct_surge_starboard" xyz="${g500_surge_x} ${-g500_surge_arm} 0" rpy="0 ${pi/2} 0"/>
      <xacro:g500_duct_visual name="duct_sway" xyz="0 0 0" rpy="${pi/2} 0 0"/>
      <xacro:g500_duct_visual name="duct_heave_fore" xyz="${g500_heave_arm} 0 ${g500_heave_z}" rpy="0 0 0"/>
      <xacro:g500_duct_visual name="duct_heave_aft" xyz="${-g500_heave_arm} 0 ${g500_heave_z}" rpy="0 0 0"/>

      <xacro:g500_hull_collision y="${g500_upper_y}" z="${g500_upper_z}"/>
      <xacro:g500_hull_collision y="${-g500_upper_y}" z="${g500_upper_z}"/>
      <xacro:g500_hull_collision y="0" z="${g500_lower_z}"/>

      <fluid>
        <density>1</density>
        <origin xyz="0 0 ${g500_cob_z}"/>
        <buoyancy>
          <compensation>${g500_compensation}</compensation>
          <limit radius="0.5"/>
        </buoyancy>
        <hydrodynamics>
          <drag xyz="60 100 100" rpy="20 50 50" type="linear"/>
          <!-- at the CoB, link frame: a prolate spheroid 1.5 m long with the vehicle's displaced
               volume, Lamb's coefficients (robots/STATICS.md, section 8; statics.py computes it) -->
          <added_mass>
            7.73 0 0 0 0 0
            0 87.6 0 0 0 0
            0 0 87.6 0 0 0
            0 0 0 0 0 0
            0 0 0 0 7.54 0
            0 0 0 0 0 7.54
          </added_mass>
        </hydrodynamics>
      </fluid>
    </link>

    <gazebo>
      <plugin name="freefloating_gazebo_control" filename="libfreefloating_gazebo_control.so">
        <link>base_link</link>
        <updateRate>100</updateRate>
        <bodyCommandTopic>body_command</bodyCommandTopic>
        <jointCommandTopic>joint_command</jointCommandTopic>
        <!-- map = [force xyz; r x force], r = thruster position from the base_link origin -->
        <thruster>  <!-- thr0: surge, port (y = +0.35) -->
          <map>1 0 0 0 0 ${-g500_surge_arm}</map>
          <effort>${g500_thrust}</effort>
        </thruster>
        <thruster>  <!-- thr1: surge, starboard (y = -0.35) -->
          <map>1 0 0 0 0 ${g500_surge_arm}</map>
          <effort>${g500_thrust}</effort>
        </thruster>
        <thruster>  <!-- thr2: sway, on the centre line at the origin height -->
          <map>0 1 0 0 0 0</map>
          <effort>${g500_thrust}</effort>
        </thruster>
        <thruster>  <!-- thr3: heave, fore (x = +0.6) -->
          <map>0 0 1 0 ${-g500_heave_arm} 0</map>
          <effort>${g500_thrust}</effort>
        </thruster>
        <thruster>  <!-- thr4: heave, aft (x = -0.6) -->
          <map>0 0 1 0 ${g500_heave_arm} 0</map>
          <effort>${g500_thrust}</effort>
        </thruster>
      </plugin>
    </gazebo>
  </xacro:macro>
</robot>
