<?xml version="1.0"?>
<!-- g500 with the 3-DOF hook arm hanging under its bow. Scenes name it g500_arm_uwsim.urdf (the
     paper's convention: sync writes that lean file from this xacro). -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="g500_arm">
  <xacro:include filename="g500.macro.xacro"/>
  <xacro:include filename="../arm/arm.xacro"/>
  <xacro:g500_vehicle/>
  <!-- under the lower hull (its bottom is at z = -0.45), a quarter of the way to the bow -->
  <xacro:hook_arm parent="base_link" xyz="0.20 0 ${g500_lower_z - g500_hull_r}" rpy="0 0 0"/>
</robot>
