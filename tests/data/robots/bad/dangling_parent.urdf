<?xml version="1.0"?>
<!-- joint parent link missing (the line marked ERR is where the error must point) -->
<robot name="bad">
<link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<joint name="j" type="fixed"> <!-- ERR -->
<parent link="nope"/><child link="a"/></joint>
</robot>
