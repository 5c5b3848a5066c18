<?xml version="1.0"?>
<!-- two root links (the line marked ERR is where the error must point) -->
<robot name="bad">
<link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<link name="b"/> <!-- ERR -->
</robot>
