<?xml version="1.0"?>
<!-- negative compensation (the line marked ERR is where the error must point) -->
<robot name="bad">
<link name="a"><inertial><mass value="1"/></inertial>
<fluid><buoyancy>
<compensation>-0.5</compensation> <!-- ERR -->
</buoyancy></fluid></link>
</robot>
