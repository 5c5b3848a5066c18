# Body gains of the project's g500 (freefloating's YAML layout), tuned for the PARALLEL controller
# at 100 Hz on the DART-simulated g500 (100 kg, linear drag 60/100/100 20/50/50, 30 N thrusters):
# a 1 m depth step settles within 1 cm in ~10 s and a 3 m step saturates a vertical thruster with
# < 1 % overshoot (tests/test_control_sim.py). Gains are ki in N/(m s) (the integral holds
# ki * sum(e dt)); d acts on the measured velocity. Roll is not controllable: no entry.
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
