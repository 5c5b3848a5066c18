"""The low-level PID controller: modes, anti-windup, bumpless switching (the gains YAML: test_gains)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from test_allocation import REPO, UMAX, X_AFT, X_FORE, project_g500, stand_in_g500
from uwscene.errors import Diagnostics, SceneError
from uwscene.frames import rpy_to_quat
from uwscene.gains import Gains, load_gains
from uwscene.layouts import StateLayout
from uwscene.pid import VehicleController, terminal_velocity
from uwscene.robot import Inertial, JointSpec, LinkSpec, Origin, RobotSpec, ThrusterSpec

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "freefloating" / "config"
BODY_YAML = REPO / "robots" / "g500" / "body.yaml"
JOINTS_YAML = REPO / "robots" / "arm" / "joints.yaml"
TOL_ROT = 1e-9            # rad, rotation helpers vs scipy
TOL_BUMP = 1e-6           # N, output continuity at a mode switch (closed form)
DT = 0.01                 # s, control period
ARM_JOINTS = ("Slew", "Shoulder", "Elbow", "JawRotate", "JawOpening")
JOINT_EFFORT = 50.0       # N m, stand-in arm effort limit


def stand_in_uvms(steering=False) -> RobotSpec:
    """The stand-in g500 plus a serial 5-joint arm named like arm5e (no JawOpening2)."""
    veh = stand_in_g500((ThrusterSpec("nozzle", "steering", 20.0, None, link="Slew_link"),) if steering else ())
    links = list(veh.links)
    joints = []
    parent = "base_link"
    for name in ARM_JOINTS:
        links.append(LinkSpec(f"{name}_link", Inertial(1.0, Origin(), 0.01, 0, 0, 0.01, 0, 0.01)))
        joints.append(JointSpec(name, "revolute", parent, f"{name}_link", axis=(0, 0, 1), lower=-1.5,
                                upper=1.5, effort=JOINT_EFFORT, velocity=1.0))
        parent = f"{name}_link"
    return RobotSpec("g500_arm", tuple(links), tuple(joints), "base_link", "base_link", veh.thrusters,
                     source="<stand-in uvms>")


def write(tmp_path, text, name="gains.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def gains_for(robot, *texts, tmp_path) -> Gains:
    paths = [write(tmp_path, t, f"g{k}.yaml") for k, t in enumerate(texts)]
    return load_gains(paths, robot, Diagnostics())


SIMPLE = """controllers:
  x: {position: {p: 100, i: 5, d: 100}, velocity: {p: 150, i: 100, d: 0}}
  z: {position: {p: 100, i: 5, d: 100}, velocity: {p: 150, i: 100, d: 0}}
  pitch: {position: {p: 100, i: 5, d: 100}, velocity: {p: 150, i: 100, d: 0}}
  yaw: {position: {p: 100, i: 5, d: 40}, velocity: {p: 150, i: 100, d: 0}}
  y: {position: {p: 100, i: 5, d: 100}, velocity: {p: 150, i: 100, d: 0}}
  Slew: {position: {p: 10, i: 0.1, d: 0.5}, velocity: {p: 1, i: 0, d: 0}}
"""


def tick(ctrl, pos=(0, 0, 0), quat=(0, 0, 0, 1), v=(0, 0, 0), w=(0, 0, 0), q=None, qd=None):
    nj = len(ctrl.joint_names)
    return ctrl.update(DT, StateLayout(nj).pack(position=pos, quaternion_xyzw=quat, v_body=v, w_body=w,
                                                q=0.0 if q is None else q, qd=0.0 if qd is None else qd))


def test_position_error_is_in_the_body_frame(tmp_path):
    ctrl = VehicleController(stand_in_g500(), gains_for(stand_in_g500(), SIMPLE, tmp_path=tmp_path))
    ctrl.set_body_setpoint("position", {"x": 1.0, "y": 0.0, "z": 0.0, "pitch": 0.0, "yaw": math.pi / 2})
    out = tick(ctrl, quat=rpy_to_quat(0, 0, math.pi / 2))      # facing +y: scene +x is body -y
    np.testing.assert_allclose(out.position_error[[0, 1, 2, 4, 5]], [0, -1, 0, 0, 0], atol=TOL_ROT)
    assert math.isnan(out.position_error[3])                   # roll: no PID


def test_uncontrollable_roll_does_not_leak_into_pitch_and_yaw(tmp_path):
    robot = stand_in_g500()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path))
    ctrl.set_body_setpoint("position", {"pitch": 0.1, "yaw": 0.5})
    out = tick(ctrl, quat=rpy_to_quat(0.35, 0.1, 0.5))           # rolled 20 deg, pitch/yaw on target
    np.testing.assert_allclose(out.position_error[[4, 5]], [0, 0], atol=TOL_ROT)
    # a naive error against the full setpoint (roll 0) would be ~0.35 rad on the roll axis only,
    # but with yaw off by 0.2 the error is a rotation about the rolled body's axes:
    out = tick(ctrl, quat=rpy_to_quat(0.35, 0.1, 0.3))
    ref = (Rotation.from_euler("ZYX", (0.3, 0.1, 0.35)).inv() * Rotation.from_euler("ZYX", (0.5, 0.1, 0.35)))
    np.testing.assert_allclose(out.position_error[[4, 5]], ref.as_rotvec()[[1, 2]], atol=TOL_ROT)


# ------------------------------------------------------------------------------------ commands
def test_roll_command_gives_no_thrust_and_a_warning(tmp_path):
    robot = stand_in_g500()
    diag = Diagnostics()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path), diag=diag)
    ctrl.set_body_setpoint("effort", {"tx": 20.0}, file="s.xml", line=9)
    ctrl.set_body_setpoint("position", {"roll": 0.5}, file="s.xml", line=10)
    out = tick(ctrl)
    np.testing.assert_array_equal(out.thruster_efforts, np.zeros(5))
    np.testing.assert_array_equal(out.body_wrench, np.zeros(6))
    assert [w.split(": warning:")[0] for w in diag.warnings] == ["s.xml:9", "s.xml:10"]
    assert all("'roll'" in w and "not controllable" in w for w in diag.warnings)


def test_axes_are_uncontrolled_until_their_first_command(tmp_path):
    robot = stand_in_uvms()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path))
    out = tick(ctrl, pos=(3, 4, -5), v=(0.2, 0, 0), q=[0.3] * 5)
    assert not out.body_wrench.any() and not out.joint_efforts.any()
    assert all(ctrl.body_mode(a) == "off" for a in ctrl.body_axes)
    ctrl.set_body_setpoint("effort", {"fz": 12.0})
    out = tick(ctrl)
    np.testing.assert_allclose(out.body_wrench, [0, 0, 12.0, 0, 0, 0], atol=1e-9)


@pytest.mark.parametrize("wrench_clamp,demand", [("none", 500.0), ("axis", UMAX)])
def test_effort_mode_passes_through_unless_clamped_per_axis(tmp_path, wrench_clamp, demand):
    robot = stand_in_g500()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path), allocation="saturate",
                             wrench_clamp=wrench_clamp)
    ctrl.set_body_setpoint("effort", {"fy": 500.0})
    out = tick(ctrl)
    assert out.wrench_demand[1] == demand and out.thruster_load[2] == 100.0


# issue 12's saturated demand on the g500 (x, y, z, pitch, yaw; roll is uncontrollable) and the
# wrench freefloating's law (57.7 N, -1.4 N m) and the per-axis clamp (42.4 N, -10.6 N m) make of it
SATURATED_DEMAND = {"fx": 20.0, "fy": 5.0, "fz": 630.0, "ty": -15.0, "tz": 3.0}
ISSUE_TABLE = {"none": (57.7, -1.4), "axis": (42.4, -10.6)}
ISSUE_TABLE_TOL = 0.05          # the issue rounds to 0.1
SURGE_ARM, HEAVE_ARM = 0.35, 0.6   # m: the g500's surge pair yaw arm, heave pair pitch arm


def g500_scaled_wrench(demand: np.ndarray, umax: float) -> np.ndarray:
    """The allocated wrench under eq. 5 for the g500's square T (5 controllable axes): T+ = T^-1,
    written out, u = T^-1 w; every u scaled by max(1, max|u| / umax); T u = w / that ratio."""
    fx, fy, fz, _, ty, tz = demand
    u = np.array([fx / 2 - tz / (2 * SURGE_ARM), fx / 2 + tz / (2 * SURGE_ARM), fy,
                  fz / 2 - ty / (2 * HEAVE_ARM), fz / 2 + ty / (2 * HEAVE_ARM)])
    return demand / max(1.0, np.abs(u).max() / umax)


@pytest.mark.parametrize("wrench_clamp", ["none", "axis"])
def test_saturated_g500_demand_is_shared_as_the_chosen_law_says(wrench_clamp):
    """freefloating's law (the raw wrench into T+, then eq. 5) against the per-axis clamp first:
    the allocated z force and pitch torque, analytic from T, T+ and umax."""
    robot = project_g500()
    ctrl = VehicleController(robot, Gains(), wrench_clamp=wrench_clamp)
    al = ctrl.allocator
    # the closed-form T^-1 below is the g500's: surge pair at +-SURGE_ARM, heave pair at -+HEAVE_ARM
    np.testing.assert_allclose(al.T_raw, [[1, 1, 0, 0, 0], [0, 0, 1, 0, 0], [0, 0, 0, 1, 1], [0] * 5,
                                          [0, 0, 0, -HEAVE_ARM, HEAVE_ARM], [-SURGE_ARM, SURGE_ARM, 0, 0, 0]],
                               atol=1e-12)
    umax = float(al.umax[0])
    assert np.all(al.umax == umax)
    demand = np.array([SATURATED_DEMAND.get(k, 0.0) for k in ("fx", "fy", "fz", "tx", "ty", "tz")])
    if wrench_clamp == "axis":
        demand = np.clip(demand, -al.max_wrench, al.max_wrench)
    ctrl.set_body_setpoint("effort", SATURATED_DEMAND)
    out = tick(ctrl)
    expected = g500_scaled_wrench(demand, umax)
    np.testing.assert_allclose(out.body_wrench, expected, atol=1e-9)
    np.testing.assert_allclose(out.body_wrench[[2, 4]], ISSUE_TABLE[wrench_clamp], atol=ISSUE_TABLE_TOL)
    assert np.abs(out.thruster_load).max() == pytest.approx(100.0, abs=1e-9)


@pytest.mark.parametrize("wrench_clamp", ["none", "axis"])
def test_pid_wrench_goes_raw_into_the_allocation_and_the_integral_stays_clamped(tmp_path, wrench_clamp):
    """A 10 m/s heave error with p = 150: demand 1500 N (axis maximum 2 x 30 N); the integral is
    frozen (anti-windup) and within the clamp either way."""
    robot = stand_in_g500()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path), wrench_clamp=wrench_clamp)
    ctrl.set_body_setpoint("velocity", {"w": 10.0})
    zmax = ctrl.axis_max_wrench("z")
    for _ in range(5):
        out = tick(ctrl)
    assert out.wrench_demand[2] == pytest.approx(150.0 * 10.0 if wrench_clamp == "none" else zmax, rel=1e-12)
    assert ctrl.pid_state("z").integral_velocity == 0.0     # saturated from the first tick: frozen
    # a pure heave wrench: the fore thruster (x = 0.5, lever 0.6 to the aft one's -0.6... pitch-free
    # split u_fore = fz |X_AFT| / (X_FORE - X_AFT)) saturates, so fz = UMAX (X_FORE - X_AFT) / |X_AFT|
    np.testing.assert_allclose(out.body_wrench[2], UMAX * (X_FORE - X_AFT) / -X_AFT, rtol=1e-12)


def test_unknown_wrench_clamp_is_an_error():
    with pytest.raises(ValueError, match="none, axis"):
        VehicleController(stand_in_g500(), wrench_clamp="per-axis")


def test_position_hold_latches_the_measured_pose(tmp_path):
    robot = stand_in_g500()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path))
    ctrl.set_body_mode("position")
    out = tick(ctrl, pos=(1, 2, -3), quat=rpy_to_quat(0.1, 0.05, 1.0))
    np.testing.assert_allclose(out.position_setpoint[[0, 1, 2, 4, 5]], [1, 2, -3, 0.05, 1.0], atol=TOL_ROT)
    np.testing.assert_allclose(out.position_error[[0, 1, 2, 4, 5]], 0, atol=TOL_ROT)


def test_depth_alias_is_position_on_z_roll_pitch_and_velocity_on_x_y_yaw(tmp_path):
    """freefloating's depth mode; the g500's uncontrollable roll is skipped without a warning."""
    robot = stand_in_g500()
    diag = Diagnostics()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path), diag=diag)
    ctrl.set_depth(-7.0, file="s.xml", line=3)
    assert diag.warnings == []
    assert [ctrl.body_mode(a) for a in ctrl.body_axes] == ["velocity", "velocity", "position", "position",
                                                             "velocity"]
    out = tick(ctrl, pos=(0, 0, -7.0), quat=rpy_to_quat(0.0, 0.2, 0.0))
    np.testing.assert_array_equal(out.position_setpoint[[2, 4]], [-7.0, 0.0])
    assert np.isnan(out.position_setpoint[[0, 1, 3, 5]]).all()
    np.testing.assert_array_equal(out.velocity_setpoint[[0, 1, 5]], 0.0)
    assert out.position_error[4] == pytest.approx(-0.2, abs=TOL_ROT)      # pitched 0.2 rad: back to 0


def test_thruster_mode_and_steering_thrusters(tmp_path):
    robot = stand_in_uvms(steering=True)
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path))
    ctrl.set_body_setpoint("position", {"z": -1.0})
    ctrl.set_thruster_efforts({"nozzle": -50.0})               # steering: body PIDs keep running
    assert ctrl.body_mode("z") == "position"
    out = tick(ctrl)
    np.testing.assert_allclose(out.link_forces["Slew_link"], [0, 0, 20.0])
    assert out.thruster_load[5] == -100.0
    ctrl.set_thruster_efforts({"surge_left": 10.0, "surge_right": 40.0})
    assert ctrl.body_mode("z") == "thruster"
    out = tick(ctrl)
    np.testing.assert_allclose(out.thruster_efforts[:5], [10.0, 30.0, 0, 0, 0])
    np.testing.assert_allclose(out.body_wrench, [40.0, 0, 0, 0, 0, 0.35 * 20.0], atol=1e-9)
    with pytest.raises(KeyError, match="surge_left, surge_right"):
        ctrl.set_thruster_efforts({"main": 1.0})


def test_bad_commands_name_the_valid_options(tmp_path):
    robot = stand_in_uvms()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path))
    with pytest.raises(ValueError, match="position, velocity, effort, thruster"):
        ctrl.set_body_mode("hover")
    with pytest.raises(KeyError, match="u, v, w, p, q, r"):
        ctrl.set_body_setpoint("velocity", {"x": 1.0})
    with pytest.raises(KeyError, match="Slew, Shoulder"):
        ctrl.set_joint_setpoint("position", {"Wrist": 0.0})
    with pytest.raises(ValueError, match="position, velocity, effort"):
        ctrl.set_joint_mode("torque")
    with pytest.raises(ValueError, match="position, velocity, effort"):
        ctrl.set_body_setpoint("hover", {"z": 1.0})
    with pytest.raises(ValueError, match="expected position, velocity"):
        ctrl.set_gains("z", "inner", p=1.0)
    # the same mistakes read from a scenario file are SceneErrors at its line
    with pytest.raises(SceneError) as e:
        ctrl.set_body_mode("hover", file="s.scenario.xml", line=7)
    assert str(e.value) == ("s.scenario.xml:7: error: unknown body mode 'hover' "
                            "(expected one of position, velocity, effort, thruster)")
    with pytest.raises(SceneError) as e:
        ctrl.set_joint_setpoint("position", {"Wrist": 0.0}, file="s.scenario.xml", line=9)
    assert str(e.value).startswith("s.scenario.xml:9: error: ") and "no movable joint 'Wrist'" in str(e.value)


def test_joint_setpoint_outside_limits_is_clamped_with_a_warning(tmp_path):
    robot = stand_in_uvms()
    diag = Diagnostics()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path), diag=diag)
    ctrl.set_joint_setpoint("position", {"Slew": 2.0})
    assert tick(ctrl).joint_setpoint[0] == 1.5
    assert any("'Slew'" in w and "clamped" in w for w in diag.warnings)


SLEW_VEL_GAINS = "controllers:\n  Slew: {velocity: {p: 4, i: 2, d: 0}}\n"
SLEW_VMAX = 1.0               # rad/s, stand_in_uvms' URDF velocity limit
SLEW_LIMITS = (-1.5, 1.5)     # rad


def test_joint_velocity_setpoint_is_clamped_to_vmax(tmp_path):
    """freefloating clamps a joint velocity setpoint to +-vmax: 5 rad/s acts as 1 rad/s."""
    robot = stand_in_uvms()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, SLEW_VEL_GAINS, tmp_path=tmp_path))
    for sp, qd in ((5.0, 0.2), (-5.0, 0.2), (0.5, 0.2)):
        ctrl.set_joint_setpoint("velocity", {"Slew": sp})
        i0 = ctrl.pid_state("Slew").integral_velocity
        e = max(-SLEW_VMAX, min(SLEW_VMAX, sp)) - qd
        out = tick(ctrl, q=[0.0] * 5, qd=[qd] + [0.0] * 4)
        assert out.joint_efforts[0] == pytest.approx(4.0 * e + i0 + 2.0 * e * DT, rel=1e-12), sp
        assert ctrl.pid_state("Slew").velocity_reference == max(-SLEW_VMAX, min(SLEW_VMAX, sp))


@pytest.mark.parametrize("q,sp,zero", [(SLEW_LIMITS[1], 0.5, True), (SLEW_LIMITS[1] + 0.01, 0.5, True),
                                       (SLEW_LIMITS[1], -0.5, False), (SLEW_LIMITS[0], -0.5, True),
                                       (SLEW_LIMITS[0], 0.5, False), (0.0, 0.5, False)])
def test_joint_velocity_error_is_zero_at_a_limit_the_setpoint_pushes_beyond(tmp_path, q, sp, zero):
    """freefloating's rule: at (or past) a limit with the setpoint pushing further, the velocity
    error is 0: P gives nothing and the integral holds its value."""
    robot = stand_in_uvms()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, SLEW_VEL_GAINS, tmp_path=tmp_path))
    ctrl.set_joint_setpoint("velocity", {"Slew": sp})
    tick(ctrl, q=[0.0] * 5)                                  # inside the limits: integral 2 sp DT
    i0 = ctrl.pid_state("Slew").integral_velocity
    assert i0 == pytest.approx(2.0 * sp * DT, rel=1e-12)
    qd = 0.05
    out = tick(ctrl, q=[q] + [0.0] * 4, qd=[qd] + [0.0] * 4)
    e = 0.0 if zero else sp - qd
    assert out.joint_efforts[0] == pytest.approx(4.0 * e + i0 + 2.0 * e * DT, rel=1e-12)
    assert ctrl.pid_state("Slew").integral_velocity == pytest.approx(i0 + 2.0 * e * DT, rel=1e-12)


def test_joint_effort_is_clamped_to_the_urdf_limit(tmp_path):
    robot = stand_in_uvms()
    stiff = "controllers:\n  Slew: {position: {p: 100, i: 1, d: 1}}\n"
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, stiff, tmp_path=tmp_path))
    ctrl.set_joint_setpoint("position", {"Slew": 1.0})
    for _ in range(300):    # the joint is held (a load it cannot lift): error stays 1 rad
        out = tick(ctrl)
    assert out.joint_efforts[0] == JOINT_EFFORT
    ctrl.set_joint_setpoint("effort", {"Slew": -80.0})
    assert tick(ctrl).joint_efforts[0] == -JOINT_EFFORT


# ------------------------------------------------------------------------------------ PID maths
def test_terminal_velocity():
    assert terminal_velocity(60.0, 60.0, 0.0) == 1.0
    assert terminal_velocity(40.0, 0.0, 10.0) == 2.0
    v = terminal_velocity(30.0, 10.0, 5.0)
    assert abs(10 * v + 5 * v * v - 30.0) < 1e-12
    assert terminal_velocity(30.0, 0.0, 0.0) == math.inf


def test_vmax_from_hydro_or_yaml(tmp_path):
    robot = stand_in_g500()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path), controller="cascaded")
    vmax = {a: ctrl.pid_state(a).max_velocity for a in ctrl.body_axes}
    assert vmax["x"] == pytest.approx(60.0 / 60.0) and vmax["yaw"] == pytest.approx(2 * UMAX * 0.35 / 50.0)
    g = gains_for(robot, SIMPLE, "controllers:\n  x: {max_velocity: 0.4}\n", tmp_path=tmp_path)
    ctrl = VehicleController(robot, g, controller="cascaded")
    ctrl.set_body_setpoint("position", {"x": 50.0})
    tick(ctrl)
    assert ctrl.pid_state("x").velocity_reference == 0.4             # far setpoint: the velocity reference saturates


class Plant1D:
    """m a = u - l v + bias, integrated exactly enough with 10 sub-steps per control tick."""

    def __init__(self, m, l, bias=0.0):
        self.m, self.l, self.bias, self.x, self.v = m, l, bias, 0.0, 0.0

    def step(self, u, dt=DT, sub=10):
        h = dt / sub
        for _ in range(sub):
            self.v += (u - self.l * self.v + self.bias) / self.m * h
            self.x += self.v * h


def run_heave(ctrl, plant, n, z_sp=None):
    zs, fz, integrals = [], [], []
    if z_sp is not None:
        ctrl.set_body_setpoint("position", {"z": z_sp})
    for _ in range(n):
        out = tick(ctrl, pos=(0, 0, plant.x), v=(0, 0, plant.v))
        plant.step(out.body_wrench[2])
        zs.append(plant.x)
        fz.append(out.wrench_demand[2])
        integrals.append(ctrl.pid_state("z").integral_position)
    return np.array(zs), np.array(fz), np.array(integrals)


OVERSHOOT_MAX = 0.05     # fraction of the step (issue 5)


def test_anti_windup_limits_overshoot_of_a_saturating_step():
    """3 m heave step of a buoyant 100 kg body (1-D plant) with the project's z gains."""
    robot = stand_in_g500()
    ctrl = VehicleController(robot, load_gains([BODY_YAML], robot))
    zmax = ctrl.axis_max_wrench("z")
    g = ctrl.pid_state("z").position_gains
    kp, ki, kd = g.p, g.i, g.d
    plant = Plant1D(100.0, 100.0, bias=9.81)
    zs, fz, integ = run_heave(ctrl, plant, 3000, z_sp=-3.0)
    assert np.sum(np.abs(fz) >= zmax * 0.999) * DT >= 1.0       # it did saturate
    assert np.all(np.abs(integ) <= zmax + 1e-9)                 # integral clamped at the axis maximum
    overshoot = max(0.0, -(zs.min() + 3.0)) / 3.0
    assert overshoot < OVERSHOOT_MAX, overshoot
    # the same gains without conditional integration and clamp (a naive PID) overshoot far more
    x = v = i_naive = 0.0
    xs = []
    for _ in range(3000):
        e = -3.0 - x
        i_naive += ki * e * DT
        u = max(-zmax, min(zmax, kp * e + i_naive - kd * v))
        for _ in range(10):
            v += (u - 100 * v + 9.81) / 100 * DT / 10
            x += v * DT / 10
        xs.append(x)
    assert -(min(xs) + 3.0) / 3.0 > 3 * overshoot + 0.02


def test_parallel_velocity_to_position_switch_is_bumpless(tmp_path):
    robot = stand_in_g500()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path))
    plant = Plant1D(100.0, 100.0, bias=9.81)
    ctrl.set_body_setpoint("velocity", {"w": -0.2})
    for _ in range(300):
        out = tick(ctrl, pos=(0, 0, plant.x), v=(0, 0, plant.v))
        plant.step(out.body_wrench[2])
    before = out.wrench_demand[2]
    ctrl.set_body_setpoint("position", {"z": plant.x})
    out = tick(ctrl, pos=(0, 0, plant.x), v=(0, 0, plant.v))
    assert abs(out.wrench_demand[2] - before) < TOL_BUMP + 5 * DT * abs(plant.v)  # only ki*e*dt-size moves
    assert ctrl.pid_state("z").integral_velocity == 0.0                 # the inactive PID is reset


@pytest.mark.parametrize("controller", ["parallel", "cascaded"])
def test_position_to_velocity_switch(tmp_path, controller):
    robot = stand_in_g500()
    g = gains_for(robot, SIMPLE, "controllers:\n  z: {position: {p: 1, i: 0.1, d: 0}}\n", tmp_path=tmp_path) \
        if controller == "cascaded" else gains_for(robot, SIMPLE, tmp_path=tmp_path)
    ctrl = VehicleController(robot, g, controller=controller)
    g = ctrl.pid_state("z").velocity_gains
    kp_v, ki_v = g.p, g.i
    plant = Plant1D(100.0, 100.0, bias=9.81)
    _, fz, _ = run_heave(ctrl, plant, 150, z_sp=-0.5)
    vref_before, v = ctrl.pid_state("z").velocity_reference, plant.v
    ctrl.set_body_mode("velocity", ["z"])          # velocity setpoint 0 (never set)
    _, fz2, _ = run_heave(ctrl, plant, 1)
    if controller == "parallel":    # the velocity PID starts where the position PID left off
        expected = fz[-1]
        assert ctrl.pid_state("z").integral_position == 0.0     # the inactive PID is reset
    else:                           # the velocity PID was already running: only its reference moves
        expected = fz[-1] + kp_v * (0.0 - vref_before)
    assert abs(fz2[0] - expected) <= ki_v * abs(v) * DT + kp_v * abs(plant.v - v) + TOL_BUMP


def test_effort_to_position_switch_continues_the_effort(tmp_path):
    robot = stand_in_g500()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path))
    ctrl.set_body_setpoint("effort", {"fz": -25.0})
    tick(ctrl, pos=(0, 0, -2.0))
    ctrl.set_body_setpoint("position", {"z": -2.3})             # 0.3 m away: P alone would give -30
    out = tick(ctrl, pos=(0, 0, -2.0))
    assert abs(out.wrench_demand[2] - (-25.0)) <= 5 * 0.3 * DT + TOL_BUMP   # + one tick of ki*e*dt


def test_retuning_the_integral_gain_is_bumpless(tmp_path):
    robot = stand_in_g500()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path))
    plant = Plant1D(100.0, 100.0, bias=9.81)
    run_heave(ctrl, plant, 500, z_sp=-1.0)
    e = -1.0 - plant.x
    ctrl.set_gains("z", "position", i=50.0)
    i_before = ctrl.pid_state("z").integral_position
    run_heave(ctrl, plant, 1)
    # only this tick's integration moves the integral: the retune itself does not
    assert abs(ctrl.pid_state("z").integral_position - i_before) <= 50.0 * abs(e) * DT + 1e-12
    with pytest.raises(ValueError, match=">= 0"):
        ctrl.set_gains("z", "position", p=-1.0)


def test_retune_unknown_name(tmp_path):
    robot = stand_in_g500()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path))
    with pytest.raises(KeyError, match="x, y, z, pitch, yaw"):
        ctrl.set_gains("heave", "position", p=1.0)


def test_joint_position_control_on_a_1dof_plant(tmp_path):
    robot = stand_in_uvms()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path))
    ctrl.set_joint_setpoint("position", {"Slew": 0.8})
    q = qd = 0.0
    inertia = 0.05
    for _ in range(500):
        out = tick(ctrl, q=[q, 0, 0, 0, 0], qd=[qd, 0, 0, 0, 0])
        for _ in range(10):
            qd += (out.joint_efforts[0] - 0.5 * qd) / inertia * DT / 10
            q += qd * DT / 10
    assert abs(q - 0.8) < 0.01


def test_thruster_mode_to_position_is_bumpless(tmp_path):
    robot = stand_in_g500()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path))
    ctrl.set_thruster_efforts({"heave_fore": -12.0, "heave_aft": -12.0})
    out = tick(ctrl, pos=(0, 0, -4.0), v=(0, 0, -0.1))
    assert out.body_wrench[2] == -24.0
    ctrl.set_body_setpoint("position", {"z": -4.0})
    out = tick(ctrl, pos=(0, 0, -4.0), v=(0, 0, -0.1))
    assert abs(out.wrench_demand[2] - (-24.0)) < TOL_BUMP
    assert ctrl.body_mode("x") == "off"                  # axes not named leave thruster mode uncontrolled


def test_cascaded_velocity_to_position_keeps_the_velocity_reference(tmp_path):
    robot = stand_in_g500()
    ctrl = VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path), controller="cascaded")
    plant = Plant1D(100.0, 100.0, bias=9.81)
    ctrl.set_body_setpoint("velocity", {"w": -0.2})
    _, fz, _ = run_heave(ctrl, plant, 300)
    ctrl.set_body_mode("position", ["z"])               # hold where it is (setpoint latched)
    v = plant.v
    _, fz2, _ = run_heave(ctrl, plant, 1)
    st = ctrl.pid_state("z")
    assert st.velocity_reference == pytest.approx(-0.2, abs=1e-9)
    kp_v, ki_v = st.velocity_gains.p, st.velocity_gains.i
    assert abs(fz2[0] - fz[-1]) <= kp_v * abs(plant.v - v) + ki_v * 0.2 * DT + TOL_BUMP


def test_reference_gains_on_the_project_g500_arm():
    if not REFERENCE.is_dir():
        pytest.skip("../shared/reference is absent")
    from uwscene.resolve import Resolver
    from uwscene.robot import load_robot
    path = REPO / "robots" / "g500" / "g500_arm.xacro"
    robot = load_robot(path, Resolver(path.parent), Diagnostics())
    diag = Diagnostics()
    g = load_gains([REFERENCE / "g500_control.yaml", REFERENCE / "arm5e_control.yaml"], robot, diag)
    assert set(g.joints) == {"Slew", "Shoulder", "Elbow"}
    missing = sorted(w.split("joint '")[1].split("'")[0] for w in diag.warnings)
    assert missing == ["JawOpening", "JawOpening2", "JawRotate"]
    ctrl = VehicleController(robot, g, diag=diag)             # and the controller runs on them
    ctrl.set_joint_setpoint("position", {"Slew": 0.2})
    assert tick(ctrl).joint_efforts[ctrl.joint_names.index("Slew")] > 0


# ------------------------------------------------------------------------ compiled tick vs numpy
TOL_REFERENCE = 1e-9      # relative, compiled tick vs the numpy/scipy reference (round-off only)


def test_compiled_tick_matches_the_numpy_reference():
    """The compiled tick against tests/reference's vectorised numpy/scipy version of the same law
    (parallel position mode, eq. 5), on the project's g500_arm, along a trajectory that
    saturates the thrusters at first (large errors) and then integrates."""
    from reference.naive_controller import tick_setup
    ctrl, naive, (dt, pos, quat, v, w, q, qd) = tick_setup()
    rng = np.random.default_rng(3)
    saturated = False
    for k in range(300):
        pos = pos + 0.01 * rng.normal(size=3) if k else np.array([4.0, -2.0, 1.0])
        quat = (Rotation.from_quat(quat) * Rotation.from_rotvec(0.02 * rng.normal(size=3))).as_quat()
        v, w = 0.2 * rng.normal(size=3), 0.05 * rng.normal(size=3)
        q, qd = q + 0.01 * rng.normal(size=q.size), 0.1 * rng.normal(size=q.size)
        out = ctrl.update(dt, StateLayout(q.size).pack(position=pos, quaternion_xyzw=quat, v_body=v,
                                                       w_body=w, q=q, qd=qd))
        wrench, jeff, load = naive.update(dt, pos, quat, v, w, q, qd)
        scale = 1.0 + np.abs(wrench).max()
        assert np.allclose(out.body_wrench, wrench, rtol=0, atol=TOL_REFERENCE * scale), k
        assert np.allclose(out.joint_efforts, jeff, rtol=TOL_REFERENCE, atol=TOL_REFERENCE), k
        assert np.allclose(out.thruster_load, load, rtol=0, atol=TOL_REFERENCE * 100), k
        saturated = saturated or np.abs(out.thruster_load).max() >= 100.0 - 1e-9
    assert saturated                       # eq. 5 was exercised


def test_update_reads_the_state_layout(tmp_path):
    """update reads position, quaternion, twist and joints through StateLayout: the entries after
    qd (effort, here 7.0) are not read, and the fixed-offset fields sit where the layout says."""
    robot = stand_in_uvms()
    a, b = (VehicleController(robot, gains_for(robot, SIMPLE, tmp_path=tmp_path)) for _ in range(2))
    for c in (a, b):
        c.set_body_setpoint("position", {"x": 1.0, "z": -2.0, "yaw": 0.3})
        c.set_joint_setpoint("position", {"Slew": 0.4})
    rng = np.random.default_rng(5)
    nj = len(robot.movable_joints)
    lay = StateLayout(nj)
    assert lay.size == 22 + 3 * nj and lay.control_size == 22 + 2 * nj
    assert (lay.slices["v_body"], lay.slices["w_body"], lay.slices["q"]) == (slice(7, 10), slice(10, 13),
                                                                             slice(22, 22 + nj))
    for _ in range(50):
        quat = Rotation.random(random_state=rng).as_quat()
        fields = dict(position=rng.normal(size=3), quaternion_xyzw=quat, v_body=rng.normal(size=3),
                      w_body=rng.normal(size=3), q=rng.normal(size=nj), qd=rng.normal(size=nj))
        full = lay.pack(**fields, rpy=rng.normal(size=3), effort=7.0)
        oa = a.update(DT, lay.pack(**fields))
        ob = b.update(DT, full)
        for f in ("body_wrench", "joint_efforts", "thruster_load", "position_error", "joint_setpoint"):
            assert np.array_equal(getattr(oa, f), getattr(ob, f), equal_nan=True), f
