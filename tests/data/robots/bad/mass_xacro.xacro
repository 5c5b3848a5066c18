<?xml version="1.0"?>
<!-- xacro with a zero mass inside a link: the error points at the <mass> line -->
<robot name="bad" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="m" value="0"/>
  <link name="a">
    <inertial>
      <mass value="${m}"/> <!-- ERR -->
    </inertial>
  </link>
</robot>
