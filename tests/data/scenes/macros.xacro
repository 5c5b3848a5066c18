<?xml version="1.0"?>
<!-- uwscene's own small UWSim macro library (tests): a vector helper, an ocean, a vehicle with
     a sensor block, a mesh object and a ROS odometry interface. -->
<UWSimScene xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="half_pi" value="${pi/2}"/>

  <xacro:macro name="uw_vec" params="tag a b c names:=xyz">
    <xacro:element xacro:name="${tag}">
      <xacro:element xacro:name="${names[0]}">${a}</xacro:element>
      <xacro:element xacro:name="${names[1]}">${b}</xacro:element>
      <xacro:element xacro:name="${names[2]}">${c}</xacro:element>
    </xacro:element>
  </xacro:macro>

  <xacro:macro name="uw_ocean" params="fog:=0.1 surface:=0">
    <oceanState>
      <oceanSurfaceHeight>${surface}</oceanSurfaceHeight>
      <fog>
        <density>${fog}</density>
        <xacro:uw_vec tag="color" a="0" b="0.05" c="0.3" names="rgb"/>
      </fog>
    </oceanState>
  </xacro:macro>

  <xacro:macro name="uw_ned_sim">
    <simParams>
      <xacro:uw_vec tag="offsetr" a="${pi}" b="0" c="${-half_pi}"/>
    </simParams>
  </xacro:macro>

  <xacro:macro name="uw_vehicle" params="name file x y z yaw:=0 *sensors">
    <vehicle>
      <name>${name}</name>
      <file>${file}</file>
      <xacro:uw_vec tag="position" a="${x}" b="${y}" c="${z}"/>
      <xacro:uw_vec tag="orientation" a="0" b="0" c="${yaw}" names="rpy"/>
      <xacro:insert_block name="sensors"/>
    </vehicle>
  </xacro:macro>

  <xacro:macro name="uw_camera" params="name link fovy:=50">
    <virtualCamera>
      <name>${name}</name>
      <relativeTo>${link}</relativeTo>
      <fovy>${fovy}</fovy>
    </virtualCamera>
  </xacro:macro>

  <xacro:macro name="uw_object" params="name file x y z mass:=0">
    <object>
      <name>${name}</name>
      <file>${file}</file>
      <xacro:uw_vec tag="position" a="${x}" b="${y}" c="${z}"/>
      <xacro:uw_vec tag="orientation" a="0" b="0" c="0" names="rpy"/>
      <physics><mass>${mass}</mass></physics>
    </object>
  </xacro:macro>

  <xacro:macro name="uw_odom" params="vehicle">
    <ROSOdomToPAT>
      <topic>/${vehicle}/odom</topic>
      <vehicleName>${vehicle}</vehicleName>
    </ROSOdomToPAT>
  </xacro:macro>
</UWSimScene>
