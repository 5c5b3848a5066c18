<?xml version="1.0"?>
<!DOCTYPE UWSimScene SYSTEM "UWSimScene.dtd">
<!--
  Analytic scene of the ray-cast sensor tests (tests/test_raycast*.py): a flat seabed at z = -10
  (a 200 m square, objects/flat_seabed.stl) and the box-hulled probe (../robots/probe.urdf) at
  z = -6, so its base_link is 4 m above the floor. Scene frame = world frame (z up).
  Sensors on base_link: a down-looking altimeter from the hull's centre (its ray leaves the hull
  0.2 m below), a DVL at the same point, a down-looking 140-degree multibeam (two UWSim depth
  cameras of 70 degrees), and a down-looking range image with an RGB camera at the same pose.
-->
<UWSimScene>
  <oceanState>
    <windx>1.0</windx><windy>1.0</windy><windSpeed>12</windSpeed><depth>1000</depth>
    <reflectionDamping>0.35</reflectionDamping><waveScale>1e-8</waveScale><isNotChoppy>0</isNotChoppy>
    <choppyFactor>-2.5</choppyFactor><crestFoamHeight>2.2</crestFoamHeight><oceanSurfaceHeight>0</oceanSurfaceHeight>
    <fog><density>0.1</density><color><r>0.017</r><g>0.027</g><b>0.079</b></color></fog>
    <color><r>0.017</r><g>0.027</g><b>0.079</b></color>
    <attenuation><r>0.015</r><g>0.0075</g><b>0.005</b></attenuation>
  </oceanState>
  <simParams><disableShaders>0</disableShaders><resw>800</resw><resh>600</resh></simParams>
  <vehicle>
    <name>probe</name>
    <file>../robots/probe.urdf</file>
    <position><x>0</x><y>0</y><z>-6</z></position>
    <orientation><r>0</r><p>0</p><y>0</y></orientation>
    <virtualCamera>
      <name>cam</name>
      <relativeTo>base_link</relativeTo>
      <resw>160</resw>
      <resh>120</resh>
      <position><x>0.2</x><y>0</y><z>-0.25</z></position>
      <fovy>50</fovy>
    </virtualCamera>
    <!-- +X turned down by pitch +pi/2 -->
    <rangeSensor>
      <name>altimeter</name>
      <relativeTo>base_link</relativeTo>
      <range>20</range>
      <orientation><r>0</r><p>M_PI_2</p><y>0</y></orientation>
    </rangeSensor>
    <!-- a DVL at the hull's centre: under the realistic model its bottom lock casts down -->
    <dvlSensor>
      <name>dvl</name>
      <relativeTo>base_link</relativeTo>
    </dvlSensor>
    <virtualRangeImage>
      <name>depthcam</name>
      <relativeTo>base_link</relativeTo>
      <resw>160</resw>
      <resh>120</resh>
      <position><x>0.2</x><y>0</y><z>-0.25</z></position>
      <fovy>50</fovy>
    </virtualRangeImage>
    <multibeamSensor>
      <name>multibeam</name>
      <relativeTo>base_link</relativeTo>
      <position><x>-0.2</x><y>0</y><z>-0.2</z></position>
      <initAngle>-70</initAngle>
      <finalAngle>70</finalAngle>
      <angleIncr>1</angleIncr>
      <range>20</range>
    </multibeamSensor>
  </vehicle>
  <object>
    <name>terrain</name>
    <file>objects/flat_seabed.stl</file>
    <position><x>0</x><y>0</y><z>-10</z></position>
    <orientation><r>0</r><p>0</p><y>0</y></orientation>
  </object>
  <rosInterfaces>
    <VirtualCameraToROSImage>
      <cameraName>cam</cameraName>
      <imageTopic>/probe/cam/image_raw</imageTopic>
      <infoTopic>/probe/cam/camera_info</infoTopic>
      <rate>10</rate>
    </VirtualCameraToROSImage>
    <RangeSensorToROSRange>
      <name>altimeter</name>
      <topic>/probe/altimeter</topic>
      <rate>10</rate>
    </RangeSensorToROSRange>
    <RangeImageSensorToROSImage>
      <cameraName>depthcam</cameraName>
      <imageTopic>/probe/depthcam/image_raw</imageTopic>
      <infoTopic>/probe/depthcam/camera_info</infoTopic>
      <rate>10</rate>
    </RangeImageSensorToROSImage>
    <multibeamSensorToLaserScan>
      <name>multibeam</name>
      <topic>/probe/multibeam</topic>
      <rate>10</rate>
    </multibeamSensorToLaserScan>
  </rosInterfaces>
</UWSimScene>
