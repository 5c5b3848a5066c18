<?xml version="1.0"?>
<!-- The same robot as auv.urdf's body, written with xacro macros and an include. -->
<robot name="auv_x" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="half_width" value="0.25"/>
  <xacro:include filename="parts.xacro"/>
  <gazebo>
    <plugin name="freefloating_gazebo_control" filename="libfreefloating_gazebo_control.so">
      <thruster><map>1 0 0 0 0 ${-half_width}</map><effort>40</effort></thruster>
      <thruster><map>1 0 0 0 0 ${half_width}</map><effort>40</effort></thruster>
    </plugin>
  </gazebo>
  <link name="base_link">
    <xacro:box_inertial mass="50" x="1.4" y="0.4" z="0.4"/>
    <visual><geometry><mesh filename="meshes/fin.stl"/></geometry></visual>
    <buoyancy><compensation>1.01</compensation><origin xyz="0 0 0.1"/><limit radius="0.3"/>
      <damping xyz="10 20 30" rpy="1 2 3"/></buoyancy>
  </link>
  <xacro:arm_link name="arm" parent="base_link" mass="2"/>
</robot>
