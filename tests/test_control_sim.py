"""Closed loop on DART: the project's g500 (and g500_arm) with the project's gains (issue 5).

Control at CONTROL_RATE, physics at PHYSICS_RATE, the wrench applied at the base-link origin.
Each test is its own simulation (xdist-friendly).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from uwscene import physics_dart
from uwscene.errors import Diagnostics
from uwscene.gains import load_gains
from uwscene.pid import VehicleController
from uwscene.resolve import Resolver
from uwscene.robot import load_robot
from uwscene.scene import Scene, Vehicle

REPO = Path(__file__).resolve().parents[1]
G500 = REPO / "robots" / "g500" / "g500.xacro"
G500_ARM = REPO / "robots" / "g500" / "g500_arm.xacro"
BODY_YAML = REPO / "robots" / "g500" / "body.yaml"
JOINTS_YAML = REPO / "robots" / "arm" / "joints.yaml"
PHYSICS_RATE = 500.0
CONTROL_RATE = 100.0
START = (0.0, 0.0, -10.0)               # scene frame, well under water (surface at 0)

# issue 5's tolerances
DEPTH_TOL_15S_M = 0.05
DEPTH_TOL_30S_M = 0.01
YAW_TOL_RAD = math.radians(1.0)
SURGE_TOL_FRAC = 0.02
SATURATED_LOAD = 99.9
SATURATION_MIN_S = 1.0
OVERSHOOT_MAX_FRAC = 0.05
JOINT_TOL_RAD = 0.01
SWITCH_TOL_FRAC = 0.01                  # of the axis maximum


class Loop:
    """One vehicle in a PhysicsWorld driven by a VehicleController; records every control tick."""

    def __init__(self, robot_file: Path, gain_files, current=(0.0, 0.0, 0.0), controller="parallel",
                 allocation="scale", orientation=(0.0, 0.0, 0.0)):
        self.diag = diag = Diagnostics()
        self.robot = load_robot(robot_file, Resolver(robot_file.parent), diag)
        scene = Scene(vehicles=(Vehicle(name="veh", file=robot_file.name, path=robot_file, position=START,
                                        orientation=orientation),))
        self.world = physics_dart.PhysicsWorld(scene, {"veh": self.robot}, physics_rate=PHYSICS_RATE, diag=diag)
        self.world.set_current(current)
        self.ctrl = VehicleController(self.robot, load_gains(gain_files, self.robot, diag), allocation=allocation,
                                      controller=controller, diag=diag)
        assert self.world.entity_state("veh").joint_names == self.ctrl.joint_names   # read_state's order
        self.sub = int(round(PHYSICS_RATE / CONTROL_RATE))
        self.t, self.states, self.outs = [], [], []

    def run(self, seconds: float) -> None:
        dt = 1.0 / CONTROL_RATE
        for _ in range(int(round(seconds * CONTROL_RATE))):
            st = self.world.entity_state("veh")
            out = self.ctrl.update(dt, self.world.read_state("veh"))
            self.world.apply_control("veh", out.body_wrench, out.joint_efforts)
            self.t.append(self.world.time)
            self.states.append(st)
            self.outs.append(out)
            self.world.step(self.sub)

    def series(self, attr: str) -> np.ndarray:
        return np.array([getattr(s, attr) for s in self.states])

    def out_series(self, attr: str) -> np.ndarray:
        return np.array([getattr(o, attr) for o in self.outs])


def hold_all(loop: Loop, **position) -> None:
    """Every controllable axis in position mode: given values, the rest held where they are."""
    loop.ctrl.set_body_mode("position")
    if position:
        loop.ctrl.set_body_setpoint("position", position)


def longest_run(mask: np.ndarray) -> int:
    best = cur = 0
    for m in mask:
        cur = cur + 1 if m else 0
        best = max(best, cur)
    return best


@pytest.mark.parametrize("controller,allocation", [("parallel", "scale"), ("cascaded", "saturate")])
def test_depth_step_1m(controller, allocation):
    loop = Loop(G500, [BODY_YAML], controller=controller, allocation=allocation)
    hold_all(loop, z=START[2] - 1.0)
    loop.run(30.0)
    t, z = np.array(loop.t), loop.series("position")[:, 2]
    err = np.abs(z - (START[2] - 1.0))
    assert err[t >= 15.0].max() <= DEPTH_TOL_15S_M, err[t >= 15.0].max()
    assert err[-1] <= DEPTH_TOL_30S_M, err[-1]


def test_yaw_step_30deg():
    loop = Loop(G500, [BODY_YAML])
    hold_all(loop, yaw=math.radians(30.0))
    loop.run(20.0)
    t, yaw = np.array(loop.t), loop.series("rpy")[:, 2]
    err = np.abs(yaw - math.radians(30.0))
    assert err[t >= 15.0].max() <= YAW_TOL_RAD, math.degrees(err[t >= 15.0].max())


def test_surge_velocity_in_a_cross_current():
    loop = Loop(G500, [BODY_YAML], current=(0.0, 0.1, 0.0))
    hold_all(loop)
    loop.ctrl.set_body_setpoint("velocity", {"u": 0.3, "v": 0.0})
    loop.run(20.0)
    t, u = np.array(loop.t), loop.series("v_body")[:, 0]
    err = np.abs(u - 0.3)
    assert err[t >= 10.0].max() <= SURGE_TOL_FRAC * 0.3, err[t >= 10.0].max()


def test_depth_step_3m_saturates_without_windup():
    loop = Loop(G500, [BODY_YAML])
    hold_all(loop, z=START[2] - 3.0)
    loop.run(25.0)
    z = loop.series("position")[:, 2]
    load = loop.out_series("thruster_load")
    vertical = [i for i, t in enumerate(loop.robot.thrusters) if t.kind == "fixed" and abs(t.map[2]) > 0.5]
    sat_s = max(longest_run(np.abs(load[:, i]) >= SATURATED_LOAD) for i in vertical) / CONTROL_RATE
    assert sat_s >= SATURATION_MIN_S, sat_s
    overshoot = max(0.0, (START[2] - 3.0) - z.min()) / 3.0
    assert overshoot < OVERSHOOT_MAX_FRAC, overshoot


DEPTH_PITCH0_RAD = 0.2                  # initial pitch disturbance
DEPTH_PITCH_TOL_RAD = math.radians(0.5)  # held from DEPTH_SETTLE_S on
DEPTH_SETTLE_S = 8.0


def test_depth_mode_holds_pitch_at_zero_without_a_roll_warning():
    """freefloating's depth mode is position on roll, pitch and z: a vehicle started pitched 0.2 rad
    is brought back to pitch 0 (uwscene used to hold pitch RATE 0, keeping the disturbance); the
    g500's uncontrollable roll is skipped without a warning."""
    loop = Loop(G500, [BODY_YAML], orientation=(0.0, DEPTH_PITCH0_RAD, 0.0))
    assert abs(loop.world.entity_state("veh").rpy[1]) == pytest.approx(DEPTH_PITCH0_RAD, abs=1e-9)
    loop.ctrl.set_depth(START[2], file="s.xml", line=1)
    loop.run(12.0)
    t, pitch, z = np.array(loop.t), loop.series("rpy")[:, 1], loop.series("position")[:, 2]
    assert np.abs(pitch[t >= DEPTH_SETTLE_S]).max() <= DEPTH_PITCH_TOL_RAD, np.abs(pitch[t >= DEPTH_SETTLE_S]).max()
    assert abs(z[-1] - START[2]) <= DEPTH_TOL_15S_M, z[-1]
    assert loop.diag.warnings == []


def test_velocity_to_position_switch_is_bumpless():
    loop = Loop(G500, [BODY_YAML])
    hold_all(loop)
    loop.ctrl.set_body_setpoint("velocity", {"w": -0.2, "u": 0.15})
    loop.run(6.0)
    st = loop.world.entity_state("veh")
    loop.ctrl.set_body_setpoint("position", {"x": st.position[0], "z": st.position[2]})
    loop.run(1.0)
    k = int(6.0 * CONTROL_RATE)            # first tick after the switch
    demand = loop.out_series("wrench_demand")
    for axis in (0, 2):
        d = np.abs(np.diff(demand[k - 11:k, axis]))          # changes over the 10 ticks before
        jump = abs(demand[k, axis] - demand[k - 1, axis])
        allowed = d.max() + SWITCH_TOL_FRAC * loop.ctrl.allocator.max_wrench[axis]
        assert jump <= allowed, (axis, jump, allowed)


def test_arm_joint_position_control():
    loop = Loop(G500_ARM, [BODY_YAML, JOINTS_YAML])
    hold_all(loop)
    target = {"Slew": 0.4, "Shoulder": 0.5, "Elbow": -1.0}
    loop.ctrl.set_joint_setpoint("position", target)
    loop.run(5.0)
    q = loop.states[-1].q
    for name, val in target.items():
        assert abs(q[loop.ctrl.joint_names.index(name)] - val) <= JOINT_TOL_RAD, (name, q)


def test_arm_joint_effort_saturates_at_the_urdf_limit():
    loop = Loop(G500_ARM, [BODY_YAML, JOINTS_YAML])
    hold_all(loop)
    loop.ctrl.set_joint_setpoint("position", {"Slew": 0.0, "Shoulder": 0.3, "Elbow": -1.0})
    loop.run(2.0)
    # 40 N down on the hook, ~0.6 m from the shoulder axis: ~24 N m, beyond the 10 N m limit
    loop.world.set_link_force("veh", "hook", np.array([0.0, 0.0, -40.0]))
    loop.run(2.0)
    k = loop.ctrl.joint_names.index("Shoulder")
    last = loop.states[-1]
    limit = last.effort_limit[k]
    assert abs(loop.outs[-1].joint_efforts[k]) == pytest.approx(limit, rel=1e-12)
    assert abs(last.effort[k]) == pytest.approx(limit, rel=1e-12)
    q = loop.series("q")[:, k]
    assert abs(q[-1] - 0.3) > 5 * JOINT_TOL_RAD       # the load wins: it cannot hold its setpoint


# joint velocity mode: the Slew joint (vertical axis: no gravity torque) of robots/arm/arm.xacro
SLEW_VEL_SP = 0.3                       # rad/s, under its 0.5 rad/s limit: 5 s to its +pi/2 stop
JOINT_VEL_TOL = 0.01                    # rad/s, held from 3 s on
PI_MODEL_TOL_FRAC = 0.3                 # first-order model vs DART (link drag, vehicle reaction)


def test_arm_joint_velocity_mode_reaches_and_holds_its_setpoint():
    """PI on the velocity error against viscous damping b and friction f: the fast pole settles
    within a few ticks at e0 = (b w + f) / (kp + b), then the integral removes it with time
    constant (kp + b) / ki. The measured error follows that envelope and is held within
    JOINT_VEL_TOL; the other joints hold their positions meanwhile."""
    loop = Loop(G500_ARM, [BODY_YAML, JOINTS_YAML])
    hold_all(loop)
    held = {"Shoulder": 0.5, "Elbow": -1.0}
    loop.ctrl.set_joint_setpoint("position", held)
    loop.ctrl.set_joint_setpoint("velocity", {"Slew": SLEW_VEL_SP})
    loop.run(4.0)
    gains = load_gains([JOINTS_YAML], loop.robot, Diagnostics()).joints["Slew"].velocity
    slew = loop.robot.joint("Slew")                          # <dynamics damping=b friction=f>
    e0 = (slew.damping * SLEW_VEL_SP + slew.friction) / (gains.p + slew.damping)
    tau = (gains.p + slew.damping) / gains.i
    t = np.array(loop.t)
    k = loop.ctrl.joint_names.index("Slew")
    err = SLEW_VEL_SP - loop.series("qd")[:, k]
    after = t >= 1.0                                        # past the fast pole
    ratio = err[after] / (e0 * np.exp(-t[after] / tau))
    assert np.all(np.abs(ratio - 1.0) <= PI_MODEL_TOL_FRAC), (ratio.min(), ratio.max())
    assert np.abs(err[t >= 3.0]).max() <= JOINT_VEL_TOL
    q = loop.states[-1].q
    for name, val in held.items():
        assert abs(q[loop.ctrl.joint_names.index(name)] - val) <= JOINT_TOL_RAD, (name, q)
