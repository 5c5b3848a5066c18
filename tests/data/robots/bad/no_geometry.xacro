<?xml version="1.0"?>
<!-- xacro with a visual lacking <geometry>: the error points at the <visual> line -->
<robot name="bad" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="r" value="0.1"/>
  <link name="a">
    <inertial><mass value="1"/></inertial>
    <visual> <!-- ERR -->
      <origin xyz="0 0 ${r}"/>
    </visual>
  </link>
</robot>
