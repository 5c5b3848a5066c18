<?xml version="1.0"?>
<!-- Added-mass test (a): a 10 kg sphere displacing 0.012 m^3 of water (radius 0.14202 m), so
     1.2 times buoyant; added mass 1/2 rho V = 0.5 * 1000 * 0.012 = 6 kg on each linear axis. -->
<robot name="am_sphere">
  <link name="base_link">
    <inertial>
      <mass value="10"/>
      <inertia ixx="0.080678" ixy="0" ixz="0" iyy="0.080678" iyz="0" izz="0.080678"/>
    </inertial>
    <collision><geometry><sphere radius="0.14202"/></geometry></collision>
    <fluid>
      <buoyancy><compensation>1.2</compensation></buoyancy>
      <hydrodynamics>
        <added_mass>6 0 0 0 0 0  0 6 0 0 0 0  0 0 6 0 0 0  0 0 0 0 0 0  0 0 0 0 0 0  0 0 0 0 0 0</added_mass>
      </hydrodynamics>
    </fluid>
  </link>
</robot>
