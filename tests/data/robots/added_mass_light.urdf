<?xml version="1.0"?>
<!-- Added-mass test (c): a light 1 kg box (0.3 x 0.2 x 0.1 m) with ten times (and more) its
     mass and moments as added mass, different on every axis; neutral with the CoB at the CoG,
     no drag: the motion is force-free and keeps 1/2 nu^T (M + M_A) nu. -->
<robot name="am_light">
  <link name="base_link">
    <inertial>
      <mass value="1"/>
      <inertia ixx="0.0041667" ixy="0" ixz="0" iyy="0.0083333" iyz="0" izz="0.0108333"/>
    </inertial>
    <fluid>
      <buoyancy><compensation>1</compensation></buoyancy>
      <hydrodynamics>
        <added_mass>10 0 0 0 0 0  0 14 0 0 0 0  0 0 18 0 0 0  0 0 0 0.05 0 0  0 0 0 0 0.09 0  0 0 0 0 0 0.12</added_mass>
      </hydrodynamics>
    </fluid>
  </link>
</robot>
