<?xml version="1.0"?>
<!-- inf in an origin (the line marked ERR is where the error must point) -->
<robot name="bad">
<link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<link name="b"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<joint name="j" type="fixed"><parent link="a"/><child link="b"/>
<origin xyz="0 inf 0"/> <!-- ERR -->
</joint>
</robot>
