# Joint gains of the project's 3-DOF hook arm (robots/arm/arm.xacro), freefloating's YAML layout,
# tuned for the PARALLEL controller at 100 Hz on the DART-simulated arm (link inertias about the
# joints 0.1-0.4 kg m^2, joint damping 1 N m s, friction 0.1 N m, effort limits 10/10/6 N m):
# setpoints are reached within 0.01 rad in about 3 s (tests/test_control_sim.py: 5 s allowed).
# The controller clamps every effort to the URDF limit: the arm cannot lift what its limits forbid.
controllers:
  config:
    joints:
      dynamic_reconfigure: False
      cascaded_position: False
  Slew:
    position: {p: 60, i: 30, d: 6}
    velocity: {p: 10, i: 5, d: 0}
  Shoulder:
    position: {p: 60, i: 30, d: 6}
    velocity: {p: 10, i: 5, d: 0}
  Elbow:
    position: {p: 40, i: 20, d: 3}
    velocity: {p: 6, i: 3, d: 0}
