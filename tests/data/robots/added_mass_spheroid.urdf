<?xml version="1.0"?>
<!-- Added-mass test (d): a neutral 50 kg prolate body along x (semi-axes 1 and 0.2 m), CoB at
     the CoG; surge added mass 5 kg, sway and heave 45 kg (an elongated body: A22 > A11). -->
<robot name="am_spheroid">
  <link name="base_link">
    <inertial>
      <mass value="50"/>
      <inertia ixx="0.8" ixy="0" ixz="0" iyy="10.4" iyz="0" izz="10.4"/>
    </inertial>
    <fluid>
      <buoyancy><compensation>1</compensation></buoyancy>
      <hydrodynamics>
        <added_mass>5 0 0 0 0 0  0 45 0 0 0 0  0 0 45 0 0 0  0 0 0 0 0 0  0 0 0 0 4 0  0 0 0 0 0 4</added_mass>
      </hydrodynamics>
    </fluid>
  </link>
</robot>
