<?xml version="1.0"?>
<!-- Lets the launch-file test find this folder as ROS package uwscene_test_robots. -->
<package format="2">
  <name>uwscene_test_robots</name>
  <version>0.0.0</version>
  <description>uwscene test robots</description>
  <maintainer email="none@example.com">uwscene</maintainer>
  <license>MIT</license>
</package>
