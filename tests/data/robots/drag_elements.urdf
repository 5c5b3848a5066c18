<?xml version="1.0"?>
<!-- freefloating's tag rules: <buoyancy><density> (legacy form) and several drag elements in one link. -->
<robot name="drag_elements">
  <link name="hull">
    <inertial><mass value="10"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <buoyancy>
      <density>1.5</density>
      <compensation>1.0</compensation>
      <damping xyz="10 20 30" rpy="1 2 3" type="linear"/>
    </buoyancy>
  </link>
  <joint name="j" type="revolute">
    <parent link="hull"/><child link="fin"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
  <link name="fin">
    <inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <fluid>
      <buoyancy><compensation>1.0</compensation></buoyancy>
      <hydrodynamics>
        <drag xyz="1 2 3" type="linear"/>           <!-- linear xyz -->
        <drag rpy="4 5 6" type="linear"/>           <!-- linear rpy: combines with the line above -->
        <drag xyz="7 8 9" rpy="1 1 1"/>             <!-- quadratic: acts beside the linear one -->
        <damping xyz="10 11 12"/>                   <!-- quadratic xyz again: replaces 7 8 9 -->
      </hydrodynamics>
    </fluid>
  </link>
</robot>
