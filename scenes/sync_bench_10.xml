<?xml version="1.0"?>
<!DOCTYPE UWSimScene SYSTEM "UWSimScene.dtd">
<!--
  Ten entities for benchmarks/bench_sync.py: the g500 with its arm, three black boxes (vehicles:
  they carry hydro tags), the seabed, three rocks and two pipe sections (objects with UWSim
  <physics>: static where mass is 0), each placed on the seabed. Same frames as
  blackbox_recovery.xml: z up, surface at z = 0, no offsetr.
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
  </simParams>

  <camera>
    <freeMotion>0</freeMotion>
    <fov>60</fov>
    <aspectRatio>1.33</aspectRatio>
    <near>0.1</near>
    <far>200</far>
    <position><x>-2</x><y>0</y><z>-8</z></position>
    <lookAt><x>5</x><y>7</y><z>-13</z></lookAt>
  </camera>

  <vehicle>
    <name>g500</name>
    <file>../robots/g500/g500_arm_uwsim.urdf</file>
    <jointValues>
      <joint>0</joint>
      <joint>1.05</joint>
      <joint>-0.7</joint>
    </jointValues>
    <position><x>3</x><y>6.5</y><z>-10</z></position>
    <orientation><r>0</r><p>0</p><y>0.3</y></orientation>
  </vehicle>

  <vehicle>
    <name>blackbox</name>
    <file>../robots/blackbox/blackbox_uwsim.urdf</file>
    <position><x>5</x><y>7</y><z>-13.33</z></position>
    <orientation><r>0</r><p>0</p><y>0</y></orientation>
  </vehicle>

  <vehicle>
    <name>blackbox_2</name>
    <file>../robots/blackbox/blackbox_uwsim.urdf</file>
    <position><x>6.2</x><y>7.8</y><z>-13.33</z></position>
    <orientation><r>0</r><p>0</p><y>0.8</y></orientation>
  </vehicle>

  <vehicle>
    <name>blackbox_3</name>
    <file>../robots/blackbox/blackbox_uwsim.urdf</file>
    <position><x>4.0</x><y>8.2</y><z>-13.33</z></position>
    <orientation><r>0</r><p>0</p><y>-1.2</y></orientation>
  </vehicle>

  <object>
    <name>terrain</name>
    <file>seabed/seabed.obj</file>
    <position><x>0</x><y>0</y><z>0</z></position>
    <orientation><r>0</r><p>0</p><y>0</y></orientation>
    <physics>
      <mass>0</mass>
      <collisionShapeType>trimesh</collisionShapeType>
    </physics>
  </object>

  <object>
    <name>rock_1</name>
    <file>objects/rock.obj</file>
    <position><x>6.5</x><y>5.8</y><z>-13.19</z></position>
    <orientation><r>0</r><p>0</p><y>0.4</y></orientation>
    <physics>
      <mass>0</mass>
      <collisionShapeType>trimesh</collisionShapeType>
    </physics>
  </object>

  <object>
    <name>rock_2</name>
    <file>objects/rock.obj</file>
    <position><x>3.2</x><y>8.6</y><z>-13.31</z></position>
    <orientation><r>0</r><p>0</p><y>2.1</y></orientation>
    <scaleFactor><x>0.6</x><y>0.5</y><z>0.5</z></scaleFactor>
    <physics>
      <mass>40</mass>
      <collisionShapeType>sphere</collisionShapeType>
      <linearDamping>0.5</linearDamping>
      <angularDamping>0.5</angularDamping>
    </physics>
  </object>

  <object>
    <name>rock_3</name>
    <file>objects/rock.obj</file>
    <position><x>7.5</x><y>9.0</y><z>-13.0</z></position>
    <orientation><r>0</r><p>0.2</p><y>-0.7</y></orientation>
    <scaleFactor><x>1.6</x><y>1.4</y><z>1.2</z></scaleFactor>
    <physics>
      <mass>0</mass>
      <collisionShapeType>box</collisionShapeType>
    </physics>
  </object>

  <object>
    <name>pipe_1</name>
    <file>objects/pipe.obj</file>
    <position><x>5.5</x><y>4.5</y><z>-13.27</z></position>
    <orientation><r>0</r><p>0</p><y>0.15</y></orientation>
    <physics>
      <mass>25</mass>
      <inertia><x>8.5</x><y>8.5</y><z>0.5</z></inertia>
      <collisionShapeType>compound cylinder</collisionShapeType>
    </physics>
  </object>

  <object>
    <name>pipe_2</name>
    <file>objects/pipe.obj</file>
    <position><x>7.5</x><y>4.6</y><z>-12.93</z></position>
    <orientation><r>0</r><p>0</p><y>0.15</y></orientation>
    <offsetp><x>-1</x><y>0</y><z>0</z></offsetp>
  </object>

  <rosInterfaces>
    <ROSOdomToPAT>
      <topic>/g500/state</topic>
      <vehicleName>g500</vehicleName>
    </ROSOdomToPAT>
    <WorldToROSTF>
      <rootName>world</rootName>
      <enableObjects>1</enableObjects>
    </WorldToROSTF>
  </rosInterfaces>
</UWSimScene>
