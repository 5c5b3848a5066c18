<?xml version="1.0"?>
<!-- Test robot with the structure of freefloating's vectored AUV (issue 12, section 1): a 1 %
     buoyant hull, two steering thrusters on revolute joints, and three thruster frames on fixed
     joints without <inertial>. Hand numbers: the frames add no mass and no buoyancy, so the net
     lift is 9.81 * 20 * 0.01 = 1.962 N; z drag is quadratic, 80 (hull) + 2 x 10 (thr3, thr4, their
     own tags) = 100 N/(m/s)^2, so the vehicle rises at sqrt(1.962 / 100) = 0.14007 m/s. -->
<robot name="vectored_frames">
  <gazebo>
    <plugin name="freefloating_gazebo_control" filename="libfreefloating_gazebo_control.so">
      <link>base_link</link>
      <thruster><name>steer_left</name><effort>30</effort></thruster>
      <thruster><name>steer_right</name><effort>30</effort></thruster>
      <thruster><map>0 1 0 0 0 0</map><effort>30</effort></thruster>
      <thruster><map>0 0 -1 0 -0.4 0</map><effort>30</effort></thruster>
      <thruster><map>0 0 -1 0 0.4 0</map><effort>30</effort></thruster>
    </plugin>
  </gazebo>

  <link name="base_link">
    <visual><origin rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.12" length="1.2"/></geometry></visual>
    <inertial>
      <origin xyz="0 0 -0.06"/>
      <mass value="20"/>
      <inertia ixx="0.144" ixy="0" ixz="0" iyy="2.472" iyz="0" izz="2.472"/>
    </inertial>
    <buoyancy>
      <compensation>1.01</compensation>
      <origin xyz="0 0 0"/>
      <limit radius="0.12"/>
      <damping xyz="40 80 80" rpy="20 40 40"/>
    </buoyancy>
  </link>

  <joint name="steer_left" type="revolute">
    <parent link="base_link"/><child link="steer_left"/>
    <origin xyz="-0.4 0.17 0" rpy="0 -1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="30" velocity="5" lower="-1.5" upper="1.5"/>
    <dynamics damping="10"/>
  </joint>
  <link name="steer_left">
    <visual><geometry><cylinder radius="0.03" length="0.1"/></geometry></visual>
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <buoyancy><compensation>1.0</compensation></buoyancy>
  </link>
  <joint name="steer_right" type="revolute">
    <parent link="base_link"/><child link="steer_right"/>
    <origin xyz="-0.4 -0.17 0" rpy="0 -1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="30" velocity="5" lower="-1.5" upper="1.5"/>
    <dynamics damping="10"/>
  </joint>
  <link name="steer_right">
    <visual><geometry><cylinder radius="0.03" length="0.1"/></geometry></visual>
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <buoyancy><compensation>1.0</compensation></buoyancy>
  </link>

  <!-- thruster frames: no <inertial>, so no mass; thr3 and thr4 carry drag (and a compensation,
       which has no mass to act on) -->
  <joint name="thr2" type="fixed">
    <parent link="base_link"/><child link="thr2"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="thr2"/>
  <joint name="thr3" type="fixed">
    <parent link="base_link"/><child link="thr3"/>
    <origin xyz="-0.4 0 0"/>
  </joint>
  <link name="thr3">
    <fluid><buoyancy><compensation>1.0</compensation></buoyancy>
      <hydrodynamics><drag xyz="0 0 10" rpy="0 0 0"/></hydrodynamics></fluid>
  </link>
  <joint name="thr4" type="fixed">
    <parent link="base_link"/><child link="thr4"/>
    <origin xyz="0.4 0 0"/>
  </joint>
  <link name="thr4">
    <fluid><buoyancy><compensation>1.0</compensation></buoyancy>
      <hydrodynamics><drag xyz="0 0 10" rpy="0 0 0"/></hydrodynamics></fluid>
  </link>
</robot>
