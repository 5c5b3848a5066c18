<?xml version="1.0"?>
<!-- added_mass of 35 numbers (the line marked ERR is where the error must point) -->
<robot name="bad">
<link name="a"><inertial><mass value="1"/></inertial>
<fluid><hydrodynamics>
<added_mass>1 0 0 0 0 0 0 1 0 0 0 0 0 0 1 0 0 0 0 0 0 1 0 0 0 0 0 0 1 0 0 0 0 0 1</added_mass> <!-- ERR -->
</hydrodynamics></fluid></link>
</robot>
