<?xml version="1.0"?>
<!-- thruster with neither map nor name (the line marked ERR is where the error must point) -->
<robot name="bad">
<gazebo><plugin name="freefloating_gazebo_control" filename="libfreefloating_gazebo_control.so">
<thruster><effort>10</effort></thruster> <!-- ERR -->
</plugin></gazebo>
<link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
</robot>
