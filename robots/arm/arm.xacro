<?xml version="1.0"?>
<!--
  3-DOF hook arm for uwscene: Slew (about z), Shoulder (about y), Elbow (about y), then a rigid
  J-shaped hook. Macro only: include it and call
    <xacro:hook_arm parent="base_link" xyz="..." rpy="..."/>
  Frames at zero joint angles: the mount frame is the parent's orientation (x forward, z up); the
  upper arm and forearm point along +x; a positive Shoulder or Elbow angle turns the arm down
  (R_y(+q) takes +x towards -z); a positive Slew swings it to the left (+y).
  The hook's cup opens sideways, to the left of the forearm (+y at Slew = 0): Shoulder and Elbow
  only lean the shank forward or back about an axis along the cup, so whatever the two pitch
  joints do (even when a load drags them to their limits) the cup stays level and keeps a bar it
  holds. The hook is caught under a bar by a Slew swing (robots/STATICS.md).

  Arm links are neutrally buoyant (compensation 1.0, centre of buoyancy at the centre of mass):
  they use freefloating's legacy <buoyancy> tag, so the project's robots exercise both tag forms.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="hook_arm_macro">

  <xacro:property name="arm_base_drop" value="0.06"/>     <!-- mount to slew axis origin -->
  <xacro:property name="arm_slew_drop" value="0.10"/>     <!-- slew to shoulder axis -->
  <xacro:property name="arm_upper_len" value="0.40"/>     <!-- shoulder to elbow -->
  <xacro:property name="arm_fore_len" value="0.35"/>      <!-- elbow to hook mount (wrist) -->
  <!-- the hook is mounted leaning back by this much, so its shank hangs about vertical in the
       middle of the Shoulder + Elbow range -->
  <xacro:property name="arm_hook_lean" value="0.35"/>

  <!-- J hook, in the hook frame: origin at the wrist, z up along the shank, x from the shank
       towards the tip (the cup's opening); the frame is yawed +90 deg from the forearm's -->
  <xacro:property name="hook_shank_len" value="0.22"/>
  <xacro:property name="hook_cup_len" value="0.16"/>      <!-- shank to tip, along +x -->
  <xacro:property name="hook_tip_h" value="0.10"/>        <!-- tip height from the hook bottom -->
  <xacro:property name="hook_bar_t" value="0.03"/>        <!-- thickness of every hook piece -->
  <xacro:property name="hook_w" value="0.04"/>            <!-- width, along the hook frame y -->

  <material name="arm_steel"><color rgba="0.55 0.57 0.60 1"/></material>
  <material name="arm_dark"><color rgba="0.15 0.16 0.18 1"/></material>
  <material name="arm_hook_red"><color rgba="0.80 0.12 0.10 1"/></material>

  <!-- Solid box inertial about its centre -->
  <xacro:macro name="arm_box_inertial" params="mass x y z cx cy cz">
    <inertial>
      <origin xyz="${cx} ${cy} ${cz}" rpy="0 0 0"/>
      <mass value="${mass}"/>
      <inertia ixx="${mass*(y*y+z*z)/12}" ixy="0" ixz="0"
               iyy="${mass*(x*x+z*z)/12}" iyz="0" izz="${mass*(x*x+y*y)/12}"/>
    </inertial>
  </xacro:macro>

  <xacro:macro name="arm_neutral" params="cx cy cz">
    <buoyancy>
      <compensation>1.0</compensation>
      <origin xyz="${cx} ${cy} ${cz}"/>
      <limit radius="0.05"/>
    </buoyancy>
  </xacro:macro>

  <xacro:macro name="hook_arm" params="parent xyz rpy">
    <link name="arm_base">
      <xacro:arm_box_inertial mass="0.8" x="0.12" y="0.12" z="${arm_base_drop}" cx="0" cy="0" cz="${-arm_base_drop/2}"/>
      <visual name="arm_base_housing">
        <origin xyz="0 0 ${-arm_base_drop/2}" rpy="0 0 0"/>
        <geometry><cylinder radius="0.065" length="${arm_base_drop}"/></geometry>
        <material name="arm_dark"/>
      </visual>
      <xacro:arm_neutral cx="0" cy="0" cz="${-arm_base_drop/2}"/>
    </link>
    <joint name="arm_mount" type="fixed">
      <parent link="${parent}"/>
      <child link="arm_base"/>
      <origin xyz="${xyz}" rpy="${rpy}"/>
    </joint>

    <link name="slew_link">
      <xacro:arm_box_inertial mass="0.8" x="0.10" y="0.10" z="${arm_slew_drop}" cx="0" cy="0" cz="${-arm_slew_drop/2}"/>
      <visual name="slew_column">
        <origin xyz="0 0 ${-arm_slew_drop/2}" rpy="0 0 0"/>
        <geometry><cylinder radius="0.045" length="${arm_slew_drop}"/></geometry>
        <material name="arm_steel"/>
      </visual>
      <visual name="shoulder_housing">
        <origin xyz="0 0 ${-arm_slew_drop}" rpy="${pi/2} 0 0"/>
        <geometry><cylinder radius="0.045" length="0.11"/></geometry>
        <material name="arm_dark"/>
      </visual>
      <xacro:arm_neutral cx="0" cy="0" cz="${-arm_slew_drop/2}"/>
    </link>
    <joint name="Slew" type="revolute">
      <parent link="arm_base"/>
      <child link="slew_link"/>
      <origin xyz="0 0 ${-arm_base_drop}" rpy="0 0 0"/>
      <axis xyz="0 0 1"/>
      <limit lower="${-pi/2}" upper="${pi/2}" effort="3" velocity="0.5"/>
      <dynamics damping="1.0" friction="0.1"/>
    </joint>

    <link name="upper_arm">
      <xacro:arm_box_inertial mass="1.2" x="${arm_upper_len}" y="0.06" z="0.06" cx="${arm_upper_len/2}" cy="0" cz="0"/>
      <visual name="upper_arm_beam">
        <origin xyz="${arm_upper_len/2} 0 0" rpy="0 0 0"/>
        <geometry><box size="${arm_upper_len} 0.06 0.06"/></geometry>
        <material name="arm_steel"/>
      </visual>
      <visual name="elbow_housing">
        <origin xyz="${arm_upper_len} 0 0" rpy="${pi/2} 0 0"/>
        <geometry><cylinder radius="0.04" length="0.09"/></geometry>
        <material name="arm_dark"/>
      </visual>
      <!-- collision stops short of both axes, so the neighbours never start in contact -->
      <collision name="upper_arm_beam">
        <origin xyz="${arm_upper_len/2} 0 0" rpy="0 0 0"/>
        <geometry><box size="${arm_upper_len - 0.10} 0.06 0.06"/></geometry>
      </collision>
      <xacro:arm_neutral cx="${arm_upper_len/2}" cy="0" cz="0"/>
    </link>
    <joint name="Shoulder" type="revolute">
      <parent link="slew_link"/>
      <child link="upper_arm"/>
      <origin xyz="0 0 ${-arm_slew_drop}" rpy="0 0 0"/>
      <axis xyz="0 1 0"/>
      <limit lower="-0.2" upper="1.15" effort="10" velocity="0.5"/>
      <dynamics damping="1.0" friction="0.1"/>
    </joint>

    <link name="forearm">
      <xacro:arm_box_inertial mass="0.9" x="${arm_fore_len}" y="0.05" z="0.05" cx="${arm_fore_len/2}" cy="0" cz="0"/>
      <visual name="forearm_beam">
        <origin xyz="${arm_fore_len/2} 0 0" rpy="0 0 0"/>
        <geometry><box size="${arm_fore_len} 0.05 0.05"/></geometry>
        <material name="arm_steel"/>
      </visual>
      <collision name="forearm_beam">
        <origin xyz="${arm_fore_len/2} 0 0" rpy="0 0 0"/>
        <geometry><box size="${arm_fore_len - 0.10} 0.05 0.05"/></geometry>
      </collision>
      <xacro:arm_neutral cx="${arm_fore_len/2}" cy="0" cz="0"/>
    </link>
    <joint name="Elbow" type="revolute">
      <parent link="upper_arm"/>
      <child link="forearm"/>
      <origin xyz="${arm_upper_len} 0 0" rpy="0 0 0"/>
      <axis xyz="0 1 0"/>
      <limit lower="-2.0" upper="-0.55" effort="6" velocity="0.5"/>
      <dynamics damping="1.0" friction="0.1"/>
    </joint>

    <!-- J hook: shank down from the wrist, bottom towards the arm's left, tip up; three boxes -->
    <xacro:macro name="hook_piece" params="name x0 x1 z0 z1">
      <visual name="${name}">
        <origin xyz="${(x0+x1)/2} 0 ${(z0+z1)/2}" rpy="0 0 0"/>
        <geometry><box size="${x1-x0} ${hook_w} ${z1-z0}"/></geometry>
        <material name="arm_hook_red"/>
      </visual>
      <collision name="${name}">
        <origin xyz="${(x0+x1)/2} 0 ${(z0+z1)/2}" rpy="0 0 0"/>
        <geometry><box size="${x1-x0} ${hook_w} ${z1-z0}"/></geometry>
      </collision>
    </xacro:macro>
    <link name="hook">
      <xacro:arm_box_inertial mass="0.4" x="0.08" y="${hook_w}" z="${hook_shank_len}" cx="0.03" cy="0" cz="${-0.6*hook_shank_len}"/>
      <xacro:hook_piece name="hook_shank" x0="${-hook_bar_t/2}" x1="${hook_bar_t/2}"
                        z0="${-hook_shank_len + hook_bar_t}" z1="0"/>
      <xacro:hook_piece name="hook_bottom" x0="${-hook_bar_t/2}" x1="${hook_cup_len}"
                        z0="${-hook_shank_len}" z1="${-hook_shank_len + hook_bar_t}"/>
      <xacro:hook_piece name="hook_tip" x0="${hook_cup_len - hook_bar_t}" x1="${hook_cup_len}"
                        z0="${-hook_shank_len + hook_bar_t}" z1="${-hook_shank_len + hook_tip_h}"/>
      <xacro:arm_neutral cx="0.03" cy="0" cz="${-0.6*hook_shank_len}"/>
    </link>
    <joint name="hook_mount" type="fixed">
      <parent link="forearm"/>
      <child link="hook"/>
      <!-- R = Rz(pi/2) Rx(-lean): lean back about the forearm's y, then turn the cup to its left -->
      <origin xyz="${arm_fore_len} 0 0" rpy="${-arm_hook_lean} 0 ${pi/2}"/>
    </joint>
  </xacro:macro>
</robot>
