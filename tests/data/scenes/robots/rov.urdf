<?xml version="1.0"?>
<!-- uwscene test robot: a box hull with a slider, a turret, a wrist and a two-jaw gripper.
     UWSim joint order (depth-first, children by joint name, mimic/fixed skipped):
     arm_slide, yaw_j, wrist, jaw1 -->
<robot name="rov">
  <link name="base_link">
    <inertial><origin xyz="0 0 0"/><mass value="50"/>
      <inertia ixx="4" ixy="0" ixz="0" iyy="6" iyz="0" izz="7"/></inertial>
    <visual><geometry><box size="1.0 0.6 0.4"/></geometry></visual>
    <collision><geometry><box size="1.0 0.6 0.4"/></geometry></collision>
  </link>
  <joint name="yaw_j" type="revolute">
    <parent link="base_link"/><child link="turret"/><origin xyz="0.4 0 -0.2"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="50" velocity="1"/>
  </joint>
  <link name="turret">
    <inertial><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><geometry><cylinder radius="0.05" length="0.1"/></geometry></visual>
  </link>
  <joint name="arm_slide" type="prismatic">
    <parent link="base_link"/><child link="slider"/><origin xyz="0 0.3 0"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.5" effort="100" velocity="0.2"/>
  </joint>
  <link name="slider">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="cam_mount" type="fixed">
    <parent link="base_link"/><child link="camera_link"/><origin xyz="0.5 0 0" rpy="0 1.5707963 0"/>
  </joint>
  <link name="camera_link">
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="wrist" type="continuous">
    <parent link="turret"/><child link="wrist_link"/><origin xyz="0 0 -0.1"/><axis xyz="1 0 0"/>
  </joint>
  <link name="wrist_link">
    <inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="jaw1" type="revolute">
    <parent link="wrist_link"/><child link="jaw1_link"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.8" effort="10" velocity="1"/>
  </joint>
  <link name="jaw1_link">
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="jaw2" type="revolute">
    <parent link="wrist_link"/><child link="jaw2_link"/><axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="0" effort="10" velocity="1"/><mimic joint="jaw1" multiplier="-1"/>
  </joint>
  <link name="jaw2_link">
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
</robot>
