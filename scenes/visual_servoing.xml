<?xml version="1.0"?>
<!DOCTYPE UWSimScene SYSTEM "UWSimScene.dtd">
<!--
  Image-based visual servoing (issue 13): the g500 (no arm) over an ArUco marker plate lying on
  the level floor of the black-box recovery's seabed. scenes/visual_servoing.scenario.xml runs it.

  Frames as in blackbox_recovery.xml: the scene frame is the world frame (z up, surface z = 0),
  REP-103 body frames. The plate (scenes/objects/aruco_plate.obj, made by make_marker.py:
  DICT_4X4_50 id 0, a 0.25 m black square) has its top face at z = -13.43 (the floor is -13.45)
  and is turned by yaw -90 deg so that the marker's top points along +x: the goal view (marker
  centred, its top up in the image) is reached with the vehicle at yaw 0.

  The down-looking camera sits under the bow, below the lower hull (whose bottom is at body
  z = -0.45): looking along body -z, image up = body +x (forward), image right = body -y. At
  320 x 240 with fovy 60 deg, fy = 207.8 px, so the 0.25 m marker spans 52 px at 1 m, 69 px at
  the 0.75 m goal depth and 31 px from the start, 1.66 m above it.

  Goal pose (uwscene.servo.goal_body_pose): the optical centre 0.75 m above the marker centre
  (4.6, 7.0, -13.43), so the base link at (4.1, 7.0, -12.21), yaw 0. The start (3.75, 7.3, -11.3,
  yaw 25 deg) is 1.02 m and 25 deg from it.
-->
<UWSimScene>
  <oceanState>
    <windx>0.04</windx>
    <windy>0.04</windy>
    <windSpeed>12</windSpeed>
    <depth>1000</depth>
    <reflectionDamping>0.35</reflectionDamping>
    <waveScale>1e-7</waveScale>
    <isNotChoppy>0</isNotChoppy>
    <choppyFactor>2.5</choppyFactor>
    <crestFoamHeight>2.2</crestFoamHeight>
    <oceanSurfaceHeight>0</oceanSurfaceHeight>
    <!-- the demo's coastal water; tests/test_servo.py runs it at 10x this density (turbid) -->
    <fog>
      <density>0.08</density>
      <color><r>0.02</r><g>0.08</g><b>0.22</b></color>
    </fog>
    <color><r>0.02</r><g>0.08</g><b>0.22</b></color>
    <attenuation><r>0.015</r><g>0.0075</g><b>0.005</b></attenuation>
  </oceanState>

  <simParams>
    <disableShaders>0</disableShaders>
    <resw>800</resw>
    <resh>600</resh>
    <offsetp><x>0</x><y>0</y><z>0</z></offsetp>
    <offsetr><x>0</x><y>0</y><z>0</z></offsetr>
    <enablePhysics>1</enablePhysics>
    <gravity><x>0</x><y>0</y><z>-9.81</z></gravity>
    <physicsFrequency>1000</physicsFrequency>
    <physicsSubSteps>0</physicsSubSteps>
    <physicsSolver>Dantzig</physicsSolver>
    <lightRate>1.0</lightRate>
  </simParams>

  <camera>
    <freeMotion>0</freeMotion>
    <fov>60</fov>
    <aspectRatio>1.33</aspectRatio>
    <near>0.1</near>
    <far>200</far>
    <position><x>2.0</x><y>4.0</y><z>-10.5</z></position>
    <lookAt><x>4.4</x><y>7.0</y><z>-12.8</z></lookAt>
  </camera>

  <vehicle>
    <name>g500</name>
    <!-- absent on disk: sync writes it from g500.xacro beside it (the paper's convention) -->
    <file>../robots/g500/g500_uwsim.urdf</file>
    <position><x>3.75</x><y>7.3</y><z>-11.3</z></position>
    <orientation><r>0</r><p>0</p><y>0.4363323</y></orientation>
    <virtualCamera>
      <name>down_cam</name>
      <relativeTo>base_link</relativeTo>
      <resw>320</resw>
      <resh>240</resh>
      <position><x>0.5</x><y>0</y><z>-0.47</z></position>
      <orientation><r>0</r><p>0</p><y>-M_PI_2</y></orientation>
      <frameId>g500/down_cam</frameId>
      <fovy>60</fovy>
      <std>0.005</std>
    </virtualCamera>
  </vehicle>

  <object>
    <name>marker</name>
    <file>objects/aruco_plate.obj</file>
    <position><x>4.6</x><y>7.0</y><z>-13.43</z></position>
    <orientation><r>0</r><p>0</p><y>-M_PI_2</y></orientation>
  </object>

  <object>
    <name>terrain</name>
    <file>seabed/seabed.obj</file>
    <position><x>0</x><y>0</y><z>0</z></position>
    <orientation><r>0</r><p>0</p><y>0</y></orientation>
    <physics>
      <mass>0</mass>
      <collisionShapeType>trimesh</collisionShapeType>
      <collisionShape>seabed/seabed_collision.obj</collisionShape>
    </physics>
  </object>

  <rosInterfaces>
    <ROSOdomToPAT>
      <topic>/g500/state</topic>
      <vehicleName>g500</vehicleName>
    </ROSOdomToPAT>
    <VirtualCameraToROSImage>
      <cameraName>down_cam</cameraName>
      <imageTopic>/g500/down_cam/image_raw</imageTopic>
      <infoTopic>/g500/down_cam/camera_info</infoTopic>
      <rate>10</rate>
    </VirtualCameraToROSImage>
  </rosInterfaces>
</UWSimScene>
