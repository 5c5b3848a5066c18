<?xml version="1.0"?>
<!-- mass 0 (the line marked ERR is where the error must point) -->
<robot name="bad">
<link name="a"><inertial>
<mass value="0"/> <!-- ERR -->
</inertial></link>
</robot>
