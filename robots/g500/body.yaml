# Body gains of the project's g500 (freefloating's YAML layout), tuned for the PARALLEL controller
# at 100 Hz on the DART-simulated g500 (100 kg, linear drag 60/100/100 20/50/50, 5 x 30 N
# thrusters). Measured by tests/test_control_sim.py's set-ups (physics 500 Hz): a 1 m depth step
# is within 5 cm after 3.5 s and 0.2 mm at 30 s; a 3 m step keeps both vertical thrusters
# saturated for ~6 s and overshoots 0.25 %; a 30 deg yaw step is within 1 deg after 2.5 s. The
# 1 m depth step also passes with controller="cascaded" (tested). i is ki (the integral holds ki * sum(e dt)); d acts on
# the measured velocity. Roll is not controllable: no entry.
controllers:
  config:
    body:
      dynamic_reconfigure: False
      cascaded_position: False
  x:
    position: {p: 300, i: 30, d: 200}
    velocity: {p: 200, i: 100, d: 0}
  y:
    position: {p: 300, i: 30, d: 200}
    velocity: {p: 200, i: 100, d: 0}
  z:
    position: {p: 300, i: 30, d: 200}
    velocity: {p: 200, i: 100, d: 0}
  pitch:
    position: {p: 100, i: 20, d: 40}
    velocity: {p: 60, i: 20, d: 0}
  yaw:
    position: {p: 100, i: 1, d: 40}
    velocity: {p: 60, i: 20, d: 0}
