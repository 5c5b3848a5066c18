<?xml version="1.0"?>
<!--
  The black-box recovery of the paper's section 5 (figs. 5-8), played on scenes/blackbox_recovery.xml:
  the g500 with its 3-DOF hook arm, the black box on the seabed at (5, 7, -13.33), a 0.1 m/s current
  across (+y). Iterations count log rows at logRate = 30 Hz, as in the paper's figures.
  Geometry (robots/STATICS.md, forward kinematics of robots/g500/g500_arm.xacro): the box's handle is
  a bar along x at z = -12.85; the hook's cup opens to the vehicle's left (+y), so a Slew swing
  slides it under the bar, and Shoulder/Elbow only lean the shank: the cup stays level under load.
  wrench_clamp="axis" (docs/control.md, section 5): the per-axis clamp before the allocation, not
  freefloating's law. With the raw wrench into T+ the 2.1 m lift's z demand (~630 N) scales the
  attitude and sway demands to a tenth: the vehicle yaws to -6 deg while rising and the hook misses
  the bar (measured: the box does not rise), so this timeline keeps the clamp it was authored with.
-->
<scenario scene="blackbox_recovery.xml" duration="40" physicsRate="1000" controlRate="100"
          logRate="30" seed="0">
  <vehicle name="g500" gains="../robots/g500/body.yaml ../robots/arm/joints.yaml"
           controller="parallel" allocation="scale" wrench_clamp="axis"/>
  <current x="0" y="0.1" z="0"/>
  <!-- success (run.json, sweep.csv): the box is carried, at least 1 m above where it lay during
       the last 5 s (measured: 1.11 m at iteration 1000, 1.22 m at 1050, 1.25 m at the end; a
       hook that misses the bar leaves it at 0) -->
  <success>
    <condition column="blackbox.z" after_iteration="1050" reduce="min" relative="initial" op="&gt;" value="1.0"/>
  </success>

  <!-- 1. joint control only: the arm unfolds to its idle pose, hook low (joint upper limits) -->
  <at iteration="0">
    <joints vehicle="g500" mode="position">
      <joint name="Slew" value="0"/><joint name="Shoulder" value="1.15"/><joint name="Elbow" value="-0.55"/>
    </joints>
  </at>
  <!-- 2. body position control: approach to the right of the box, first above the site, then down,
       low enough that the hook ends on the seabed beside the box and the arm can no longer follow
       its setpoint (from about iteration 350) -->
  <at iteration="70">
    <body vehicle="g500" mode="position" x="4.03" y="6.68" z="-11.6" pitch="0" yaw="0"/>
  </at>
  <at iteration="290">
    <body vehicle="g500" mode="position" z="-12.30"/>
  </at>
  <!-- 3. prepare the recovery: the hook comes up beside the box to just under the handle's height -->
  <at iteration="520">
    <joints vehicle="g500" mode="position">
      <joint name="Slew" value="0"/><joint name="Shoulder" value="0.5"/><joint name="Elbow" value="-1.0"/>
    </joints>
  </at>
  <!-- ... and swings left: the cup slides under the bar -->
  <at iteration="680">
    <joints vehicle="g500" mode="position"><joint name="Slew" value="0.31"/></joints>
  </at>
  <!-- 4. go up: the bar drops into the cup and the box is carried (after about iteration 840) -->
  <at iteration="820">
    <body vehicle="g500" mode="position" x="4.03" y="6.68" z="-10.2" pitch="0" yaw="0"/>
  </at>
</scenario>
