<?xml version="1.0"?>
<!-- Legacy <buoyancy> tags (freefloating <= 2018) and a link with both tag forms. -->
<robot name="legacy">
  <link name="hull">
    <inertial><mass value="20"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <buoyancy>
      <compensation>1.05</compensation>
      <origin xyz="0.1 0 0.2"/>
      <limit radius="0.15"/>
      <damping xyz="40 100 100" rpy="20 50 50"/>
    </buoyancy>
  </link>
  <joint name="j" type="prismatic">
    <parent link="hull"/><child link="slider"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.5" effort="10" velocity="0.1"/>
  </joint>
  <link name="slider">
    <inertial><mass value="2"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <buoyancy><compensation>0.9</compensation><damping xyz="1 2 3" type="linear"/></buoyancy>
    <fluid><density>1.2</density><hydrodynamics><drag xyz="4 5 6" rpy="7 8 9"/></hydrodynamics></fluid>
  </link>
</robot>
