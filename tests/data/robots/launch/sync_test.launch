<?xml version="1.0"?>
<!-- A UWSim launch file as freefloating's script reads it: the uwsim node inside an active group,
     the dataPath and configfile arguments built from $(arg ...) with defaults. -->
<launch>
  <arg name="parse" default="false"/>
  <arg name="scene" default="scenes/sync_test.xml"/>
  <arg name="shaders" default="true"/>
  <arg name="disableShaders" default="" if="$(arg shaders)"/>
  <arg name="disableShaders" default="--disableShaders" unless="$(arg shaders)"/>
  <group if="$(arg parse)">
    <node name="not_this" pkg="uwsim" type="uwsim" args="--configfile nowhere.xml"/>
  </group>
  <group unless="$(arg parse)">
    <node name="uwsim" pkg="uwsim" type="uwsim"
          args="$(arg disableShaders) --dataPath $(find uwscene_test_robots) --configfile $(arg scene)"/>
  </group>
</launch>
