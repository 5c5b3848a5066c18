<?xml version="1.0"?>
<!-- Added-mass test (b): a 10 kg box (0.4 x 0.3 x 0.2 m) with <density> 2, which scales both
     the buoyancy (compensation 0.5 x 2: neutral) and the added mass (5 x 2 = 10 kg = m on each
     linear axis). -->
<robot name="am_neutral">
  <link name="base_link">
    <inertial>
      <mass value="10"/>
      <inertia ixx="0.108333" ixy="0" ixz="0" iyy="0.166667" iyz="0" izz="0.208333"/>
    </inertial>
    <collision><geometry><box size="0.4 0.3 0.2"/></geometry></collision>
    <fluid>
      <density>2</density>
      <buoyancy><compensation>0.5</compensation></buoyancy>
      <hydrodynamics>
        <added_mass>5 0 0 0 0 0  0 5 0 0 0 0  0 0 5 0 0 0  0 0 0 0.05 0 0  0 0 0 0 0.08 0  0 0 0 0 0 0.1</added_mass>
      </hydrodynamics>
    </fluid>
  </link>
</robot>
