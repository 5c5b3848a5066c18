<?xml version="1.0"?>
<!-- The g500 vehicle alone (no arm). The macro lives in g500.macro.xacro so that g500_arm.xacro
     can compose it with the arm. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="g500">
  <xacro:include filename="g500.macro.xacro"/>
  <xacro:g500_vehicle/>
</robot>
