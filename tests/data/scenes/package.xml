<?xml version="1.0"?>
<package format="2">
  <name>uwscene_test_scenes</name>
  <version>0.0.0</version>
  <description>uwscene's own test scenes and macro library ($(find uwscene_test_scenes))</description>
  <maintainer email="uwscene@example.invalid">uwscene</maintainer>
  <license>MIT</license>
</package>
