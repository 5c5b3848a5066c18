<?xml version="1.0"?>
<!-- A box-hulled probe for the ray-cast sensor tests (tests/data/scenes/flat_seabed.xml): the hull
     is 1.0 x 0.6 x 0.4 m about base_link, so a ray from its centre leaves it 0.2 m below. -->
<robot name="probe">
  <link name="base_link">
    <inertial>
      <mass value="100"/>
      <inertia ixx="5" ixy="0" ixz="0" iyy="10" iyz="0" izz="10"/>
    </inertial>
    <visual>
      <geometry><box size="1.0 0.6 0.4"/></geometry>
      <material name="orange"><color rgba="1 0.5 0 1"/></material>
    </visual>
    <collision><geometry><box size="1.0 0.6 0.4"/></geometry></collision>
    <buoyancy><compensation>1.0</compensation></buoyancy>
  </link>
</robot>
