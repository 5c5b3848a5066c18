<?xml version="1.0"?>
<!--
  Image-based visual servoing (issue 13) on scenes/visual_servoing.xml: the g500 starts 1.02 m
  and 25 deg of yaw from the goal pose and servos its down-looking camera onto the ArUco marker
  (DICT_4X4_50 id 0, 0.25 m) until the marker is centred, upright and seen from 0.75 m.

  <servo> (docs/scene_format.md, section 6): at every camera tick (down_cam's 10 Hz) the marker's
  4 corners give the IBVS body twist (uwscene/servo.py), set as velocity setpoints of the
  vehicle's controllable axes (x y z pitch yaw: the g500's roll is not one); a frame without the
  marker sets them to 0 (hold). log.csv gets servo.error_px and servo.detected, run.json
  servo_frames and servo_lost, plots/ servo_error.png.
-->
<scenario scene="visual_servoing.xml" duration="40" physicsRate="1000" controlRate="100"
          logRate="30" seed="0">
  <vehicle name="g500" gains="../robots/g500/body.yaml" controller="parallel" allocation="scale"/>
  <servo vehicle="g500" camera="down_cam" marker="0" dictionary="DICT_4X4_50" size="0.25"
         gain="0.8" goal_depth="0.75" vmax="0.3" wmax="0.3"/>
</scenario>
