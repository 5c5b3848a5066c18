<?xml version="1.0"?>
<!-- nan mass (the line marked ERR is where the error must point) -->
<robot name="bad">
<link name="a"><inertial>
<mass value="nan"/> <!-- ERR -->
</inertial></link>
</robot>
