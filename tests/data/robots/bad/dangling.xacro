<?xml version="1.0"?>
<!-- xacro whose expansion has a joint with a missing parent: the error names this file and line -->
<robot name="bad" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="m" value="2"/>
  <link name="a"><inertial><mass value="${m}"/></inertial></link>
  <joint name="j" type="fixed"> <!-- ERR -->
    <parent link="nowhere"/><child link="a"/>
  </joint>
</robot>
