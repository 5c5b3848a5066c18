<?xml version="1.0"?>
<!-- a root plus a detached cycle (the line marked ERR is where the error must point) -->
<robot name="bad">
<link name="r"/>
<link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<link name="b"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<joint name="ra" type="fixed"><parent link="r"/><child link="a"/></joint><joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
<link name="c"/><link name="d"/>
<joint name="cd" type="fixed"><parent link="c"/><child link="d"/></joint>
<joint name="dc" type="fixed"> <!-- ERR -->
<parent link="d"/><child link="c"/></joint>
</robot>
