<?xml version="1.0"?>
<!DOCTYPE UWSimScene SYSTEM "UWSimScene.dtd">
<!--
  The black-box recovery of the paper's section 5, with the project's own robots.

  Frames: the world is z up with the water surface at z = 0 (oceanSurfaceHeight) and simParams
  has no offsetp/offsetr: the scene frame IS the world frame, so every position below is an ENU
  world position and the vehicles use REP-103 body frames (x forward, z up) with orientation 0.
  UWSim's usual offsetr (pi, 0, -pi/2) that turns a NED scene into its z-up world is NOT used.

  The DTD named above is UWSim's; it is not shipped with the project and the parser does not load
  it. write_scene() output validates against it where ../shared/reference is present.

  Entities: g500 (Girona-500-like vehicle + 3-DOF hook arm) starts 3 m above and 2 m behind the
  site; the black box rests on the level patch of the seabed (its centre is half its height,
  0.12 m, above the floor at z = -13.45); the terrain is the generated seabed mesh, with its
  coarser collision mesh (seabed/seabed_collision.obj) for the physics.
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
    <!-- coastal water at 10-13 m: blue-green haze, about 12 m of visibility -->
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
    <!-- identity: scene frame = world frame (z up), see the header -->
    <offsetp><x>0</x><y>0</y><z>0</z></offsetp>
    <offsetr><x>0</x><y>0</y><z>0</z></offsetr>
    <enablePhysics>1</enablePhysics>
    <gravity><x>0</x><y>0</y><z>-9.81</z></gravity>
    <physicsFrequency>1000</physicsFrequency>
    <physicsSubSteps>0</physicsSubSteps>
    <physicsSolver>Dantzig</physicsSolver>
    <showTrajectory>
      <target>g500</target>
    </showTrajectory>
    <lightRate>1.0</lightRate>
  </simParams>

  <!-- the main view: from the vehicle's starboard side, a little above, onto the site (the
       paper's fig. 5 angle: the hook, the box and the seabed in profile) -->
  <camera>
    <freeMotion>0</freeMotion>
    <fov>60</fov>
    <aspectRatio>1.33</aspectRatio>
    <near>0.1</near>
    <far>200</far>
    <position><x>3.6</x><y>1.5</y><z>-10.6</z></position>
    <lookAt><x>4.0</x><y>7.0</y><z>-11.6</z></lookAt>
  </camera>

  <vehicle>
    <name>g500</name>
    <!-- absent on disk: sync writes it from g500_arm.xacro beside it (the paper's convention) -->
    <file>../robots/g500/g500_arm_uwsim.urdf</file>
    <!-- Slew, Shoulder, Elbow (UWSim order): the arm starts folded forward, clear of the hull -->
    <jointValues>
      <joint>0</joint>
      <joint>0.5</joint>
      <joint>-1.2</joint>
    </jointValues>
    <position><x>3</x><y>6.5</y><z>-10</z></position>
    <orientation><r>0</r><p>0</p><y>0</y></orientation>
    <!-- eye-in-hand camera on the starboard side of the bow, looking down and to port at the hook
         and the box (clear of the arm); image up is about the vehicle's forward direction -->
    <virtualCamera>
      <name>eye_in_hand</name>
      <relativeTo>base_link</relativeTo>
      <resw>320</resw>
      <resh>240</resh>
      <position><x>0.75</x><y>-0.15</y><z>-0.40</z></position>
      <orientation><r>0.162</r><p>0.5124</p><y>-M_PI_2</y></orientation>
      <frameId>g500/eye_in_hand</frameId>
      <fovy>60</fovy>
      <std>0.005</std>
    </virtualCamera>
    <!-- a down-looking altimeter under the lower hull: local +X turned down by pitch pi/2 -->
    <rangeSensor>
      <name>altimeter</name>
      <relativeTo>base_link</relativeTo>
      <range>30</range>
      <position><x>0.3</x><y>0</y><z>-0.46</z></position>
      <orientation><r>0</r><p>M_PI_2</p><y>0</y></orientation>
    </rangeSensor>
    <!-- navigation sensors (docs/sensors.md), std as UWSim's cirs.xml: an IMU at the hull's centre,
         a pressure sensor on the aft deck, a GPS antenna on the top, a DVL under the hull (its
         frame is the vehicle's: x forward, z up) -->
    <imu>
      <name>imu</name>
      <relativeTo>base_link</relativeTo>
      <position><x>0</x><y>0</y><z>0</z></position>
      <orientation><r>0</r><p>0</p><y>0</y></orientation>
      <std>0.00000001</std>
    </imu>
    <pressureSensor>
      <name>pressure</name>
      <relativeTo>base_link</relativeTo>
      <position><x>-0.3</x><y>0</y><z>0.2</z></position>
      <orientation><r>0</r><p>0</p><y>0</y></orientation>
      <std>0.02</std>
    </pressureSensor>
    <gpsSensor>
      <name>gps</name>
      <relativeTo>base_link</relativeTo>
      <position><x>-0.4</x><y>0</y><z>0.35</z></position>
      <orientation><r>0</r><p>0</p><y>0</y></orientation>
      <std>0.00005</std>
    </gpsSensor>
    <dvlSensor>
      <name>dvl</name>
      <relativeTo>base_link</relativeTo>
      <position><x>-0.2</x><y>0</y><z>-0.3</z></position>
      <orientation><r>0</r><p>0</p><y>0</y></orientation>
      <std>0.0015</std>
    </dvlSensor>
    <!-- a depth camera beside it, on the same axis -->
    <virtualRangeImage underwaterParticles="false">
      <name>eye_range</name>
      <relativeTo>base_link</relativeTo>
      <resw>160</resw>
      <resh>120</resh>
      <position><x>0.75</x><y>-0.20</y><z>-0.40</z></position>
      <orientation><r>0.162</r><p>0.5124</p><y>-M_PI_2</y></orientation>
      <frameId>g500/eye_range</frameId>
      <fovy>60</fovy>
    </virtualRangeImage>
    <!-- a forward multibeam at the bow: UWSim's fan (0, sin a, -cos a) lies in the sensor's y-z
         plane about its -Z, here turned to point forward and 30 degrees down (pitch -60 deg), so
         its 120-degree fan sweeps the seabed ahead from port to starboard -->
    <multibeamSensor underwaterParticles="false">
      <name>multibeam</name>
      <relativeTo>base_link</relativeTo>
      <position><x>0.76</x><y>0</y><z>-0.3</z></position>
      <orientation><r>0</r><p>-1.0471975511965976</p><y>0</y></orientation>
      <initAngle>-60</initAngle>
      <finalAngle>60</finalAngle>
      <angleIncr>1</angleIncr>
      <range>20</range>
    </multibeamSensor>
  </vehicle>

  <vehicle>
    <name>blackbox</name>
    <file>../robots/blackbox/blackbox_uwsim.urdf</file>
    <position><x>5</x><y>7</y><z>-13.33</z></position>
    <orientation><r>0</r><p>0</p><y>0</y></orientation>
  </vehicle>

  <object>
    <name>terrain</name>
    <file>seabed/seabed.obj</file>
    <position><x>0</x><y>0</y><z>0</z></position>
    <orientation><r>0</r><p>0</p><y>0</y></orientation>
    <physics>
      <mass>0</mass>
      <collisionShapeType>trimesh</collisionShapeType>
      <!-- the collision mesh (make_seabed.py): the visual mesh's own triangles on the level
           square around the site, a coarse grid of its vertices elsewhere (1,104 triangles
           instead of 19,602: each shape near the seabed costs less in DART's contact search) -->
      <collisionShape>seabed/seabed_collision.obj</collisionShape>
    </physics>
  </object>

  <rosInterfaces>
    <ROSOdomToPAT>
      <topic>/g500/state</topic>
      <vehicleName>g500</vehicleName>
    </ROSOdomToPAT>
    <ROSOdomToPAT>
      <topic>/blackbox/state</topic>
      <vehicleName>blackbox</vehicleName>
    </ROSOdomToPAT>
    <WorldToROSTF>
      <rootName>world</rootName>
      <enableObjects>1</enableObjects>
      <rate>30</rate>
    </WorldToROSTF>
    <ROSJointStateToArm>
      <topic>/g500/joint_states</topic>
      <vehicleName>g500</vehicleName>
    </ROSJointStateToArm>
    <VirtualCameraToROSImage>
      <cameraName>eye_in_hand</cameraName>
      <imageTopic>/g500/eye_in_hand/image_raw</imageTopic>
      <infoTopic>/g500/eye_in_hand/camera_info</infoTopic>
      <rate>10</rate>
    </VirtualCameraToROSImage>
    <RangeSensorToROSRange>
      <name>altimeter</name>
      <topic>/g500/altimeter</topic>
      <rate>10</rate>
    </RangeSensorToROSRange>
    <ImuToROSImu>
      <name>imu</name>
      <topic>/g500/imu</topic>
      <rate>20</rate>
    </ImuToROSImu>
    <PressureSensorToROS>
      <name>pressure</name>
      <topic>/g500/pressure</topic>
      <rate>5</rate>
    </PressureSensorToROS>
    <GPSSensorToROS>
      <name>gps</name>
      <topic>/g500/gps</topic>
      <rate>1</rate>
    </GPSSensorToROS>
    <DVLSensorToROS>
      <name>dvl</name>
      <topic>/g500/dvl</topic>
      <rate>5</rate>
    </DVLSensorToROS>
    <RangeImageSensorToROSImage>
      <cameraName>eye_range</cameraName>
      <imageTopic>/g500/eye_range/image_raw</imageTopic>
      <infoTopic>/g500/eye_range/camera_info</infoTopic>
      <rate>10</rate>
    </RangeImageSensorToROSImage>
    <multibeamSensorToLaserScan>
      <name>multibeam</name>
      <topic>/g500/multibeam</topic>
      <rate>10</rate>
    </multibeamSensorToLaserScan>
  </rosInterfaces>
</UWSimScene>
