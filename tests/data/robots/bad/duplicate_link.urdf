<?xml version="1.0"?>
<!-- duplicate link name (the line marked ERR is where the error must point) -->
<robot name="bad">
<link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<link name="b"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<link name="a"/> <!-- ERR -->
<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>
</robot>
