<?xml version="1.0"?>
<!-- Test robot: every feature robot.py reads. Numbers are chosen to be hand-checkable. -->
<robot name="auv">
  <material name="yellow"><color rgba="1 0.8 0 1"/><texture filename="meshes/hull.png"/></material>

  <gazebo>
    <plugin name="freefloating_gazebo_control" filename="libfreefloating_gazebo_control.so">
      <link>base_link</link>
      <bodyCommandTopic>body_command</bodyCommandTopic>
      <jointCommandTopic>joint_command</jointCommandTopic>
      <thruster><map>1 0 0 0 0 -0.25</map><effort>40</effort></thruster>
      <thruster><name>thr_port</name><effort>25</effort></thruster>
      <thruster><name>steer</name></thruster>
      <thruster><map>0 0 1 0 0 0</map></thruster>
    </plugin>
  </gazebo>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 -0.05"/>
      <mass value="50"/>
      <inertia ixx="2" ixy="0" ixz="0" iyy="3" iyz="0" izz="4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.2" length="1.4"/></geometry>
      <material name="yellow"/>
    </visual>
    <visual name="fin">
      <geometry><mesh filename="meshes/fin.stl" scale="2 2 2"/></geometry>
      <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
    </visual>
    <visual name="lost">
      <geometry><mesh filename="meshes/not_there.dae"/></geometry>
    </visual>
    <collision><geometry><box size="1.4 0.4 0.4"/></geometry></collision>
    <fluid>
      <density>1.025</density>
      <origin xyz="0 0 0.05"/>
      <buoyancy><compensation>1.02</compensation><limit radius="0.2"/></buoyancy>
      <hydrodynamics>
        <drag xyz="30 60 60" rpy="5 10 10" type="linear"/>
        <added_mass>1 0 0 0 0 0  0 2 0 0 0 0  0 0 3 0 0 0  0 0 0 4 0 0  0 0 0 0 5 0  0 0 0 0 0 6</added_mass>
      </hydrodynamics>
    </fluid>
  </link>

  <!-- rudder comes first in the file but after j1 in UWSim's (name-sorted) order -->
  <joint name="rudder" type="revolute">
    <parent link="base_link"/><child link="steer"/>
    <origin xyz="-0.7 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="10" velocity="1"/>
  </joint>
  <link name="steer">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>

  <joint name="mount_joint" type="fixed">
    <parent link="base_link"/><child link="mount"/>
    <origin xyz="0 0.3 0"/>
  </joint>
  <!-- a link on a fixed joint with its own hydro tags (kept, unlike freefloating) -->
  <link name="mount">
    <inertial><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <fluid><buoyancy><compensation>0.5</compensation></buoyancy></fluid>
  </link>
  <joint name="thr_port_joint" type="fixed">
    <parent link="mount"/><child link="thr_port"/>
    <origin xyz="-0.5 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="thr_port"/>

  <joint name="j1" type="revolute">
    <parent link="base_link"/><child link="l1"/>
    <origin xyz="0.7 0 -0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="50" velocity="0.8"/>
    <dynamics damping="0.7" friction="0.1"/>
  </joint>
  <link name="l1">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <buoyancy><compensation>1.0</compensation></buoyancy>
  </link>
  <joint name="j2" type="continuous">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="l2">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="finger_mimic" type="revolute">
    <parent link="l2"/><child link="finger_b"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="5" velocity="1"/>
    <mimic joint="finger" multiplier="-1" offset="0.1"/>
  </joint>
  <link name="finger_b">
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="finger" type="revolute">
    <parent link="l2"/><child link="finger_a"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="5" velocity="1"/>
  </joint>
  <link name="finger_a">
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
</robot>
