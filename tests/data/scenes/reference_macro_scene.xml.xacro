<?xml version="1.0"?>
<!-- a UWSim scene written with UWSim's own macro library common.xacro (from the uwsim package:
     run with the folder holding uwsim/ as a package path) -->
<UWSimScene xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(find uwsim)/data/scenes/common.xacro"/>
  <xacro:default_oceanState/>
  <xacro:defaultSimpleNoTrajectory_simParams/>
  <xacro:track_camera objectToTrack="rov/base_link" x="-5" y="-5" z="8"/>
  <xacro:simple_vehicle name="rov" file="robots/rov.urdf" x="0" y="0" z="4" roll="0" pitch="0" yaw="${pi/2}">
    <sensors>
      <xacro:simple_Vcam name="front" relativeTo="camera_link" resw="160" resh="120" x="0" y="0" z="0" roll="0" pitch="0" yaw="0"/>
      <xacro:_imu name="imu" relativeTo="base_link" x="0" y="0" z="0" roll="0" pitch="0" yaw="0" std="0.001"/>
    </sensors>
  </xacro:simple_vehicle>
  <xacro:simple_object name="crate" file="objects/box.stl" x="3" y="0" z="8" roll="0" pitch="0" yaw="0" scalex="1" scaley="1" scalez="1" mass="15" collisionShapeType="box"/>
  <rosInterfaces>
    <xacro:_ROSOdomToPAT topic="/rov/odom" vehicle="rov"/>
    <xacro:_VirtualCameraToROSImage cameraName="front" imageTopic="/rov/front" infoTopic="/rov/front_info"/>
  </rosInterfaces>
</UWSimScene>
