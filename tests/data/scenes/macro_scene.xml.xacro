<?xml version="1.0"?>
<!-- a UWSim scene written with uwscene's own macro library (found through $(find)) -->
<UWSimScene xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(find uwscene_test_scenes)/macros.xacro"/>
  <xacro:uw_ocean fog="0.05" surface="1"/>
  <xacro:uw_ned_sim/>
  <xacro:uw_vehicle name="rov" file="robots/rov.urdf" x="1" y="2" z="5" yaw="${half_pi}">
    <xacro:uw_camera name="front" link="camera_link" fovy="70"/>
  </xacro:uw_vehicle>
  <xacro:uw_object name="crate" file="objects/box.stl" x="3" y="0" z="8" mass="15"/>
  <rosInterfaces>
    <xacro:uw_odom vehicle="rov"/>
  </rosInterfaces>
</UWSimScene>
