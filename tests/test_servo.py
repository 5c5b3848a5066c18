"""Visual servoing (issue 13): the IBVS law against analytic cases, the marker target and its
detection on rendered images, the <servo> element, and the closed loop (the issue's Must show:
convergence from 1 m / 25 deg away, and holding in turbid water).

Cost: the two closed-loop runs simulate 25 s and 12 s with a render + detection every 0.1 s;
about 10 s and 5 s of wall time on a quiet 2-core machine (2-3x that under load)."""
from __future__ import annotations

import dataclasses
import importlib.util
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from uwscene import servo
from uwscene.conventions import AXES
from uwscene.errors import SceneError
from uwscene.placement import world_pose
from uwscene.scenario import ServoSpec, parse_scenario
from uwscene.simulation import RunOptions, Simulation, load_run_inputs, run

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenes" / "visual_servoing.scenario.xml"
OBJECTS = ROOT / "scenes" / "objects"
EXACT = 1e-12              # float round-off of closed forms
SUBPIXEL = 0.25            # px: ArUco's sub-pixel corners on a 320x240 render of the goal view
POS_TOL, YAW_TOL = 0.05, 2.0   # m, deg: the "within 5 cm and 2 deg of the goal pose"

# the down_cam mount of scenes/visual_servoing.xml: (0.5, 0, -0.47) in base_link, yaw -90 deg,
# so the optical frame has x = -y_body, y = -x_body, z = -z_body
R_MOUNT = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
T_MOUNT = np.eye(4)
T_MOUNT[:3, :3], T_MOUNT[:3, 3] = R_MOUNT, (0.5, 0.0, -0.47)
SERVOED = np.array([a != "roll" for a in AXES])    # the g500's controllable axes


# --------------------------------------------------------------------------------------------
# The law, analytic cases
# --------------------------------------------------------------------------------------------
def test_pure_lateral_translation_gives_minus_gain_times_offset():
    """Camera displaced by d in its own x/y at the goal depth: every corner is shifted by -d/Z,
    and the law returns exactly v = -gain * d (camera = body, all axes)."""
    Z, gain, d = 0.75, 0.8, np.array([0.12, -0.05])
    goal = servo.desired_features(Z)
    pts = goal - d / Z
    assert servo.marker_depth(pts) == pytest.approx(Z, abs=EXACT)
    nu = servo.ibvs_twist(pts, goal, servo.marker_depth(pts), np.eye(6), np.ones(6, bool), gain)
    np.testing.assert_allclose(nu, [-gain * d[0], -gain * d[1], 0, 0, 0, 0], atol=EXACT)


def test_pure_depth_offset_gives_closed_form_approach_speed():
    """Camera on the axis at Z > Z*: s = s* Z*/Z lies in the span of the v_z column (x/Z, y/Z),
    so v_z = gain * Z (Z - Z*) / Z* exactly (towards the marker) and nothing else moves."""
    Zs, Z, gain = 0.75, 1.6, 0.5
    goal = servo.desired_features(Zs)
    pts = goal * Zs / Z
    assert servo.marker_depth(pts) == pytest.approx(Z, rel=EXACT)
    nu = servo.ibvs_twist(pts, goal, Z, np.eye(6), np.ones(6, bool), gain)
    np.testing.assert_allclose(nu, [0, 0, gain * Z * (Z - Zs) / Zs, 0, 0, 0], atol=1e-12)


def test_interaction_matrix_matches_point_kinematics():
    """Rows of L against the closed forms for a point (X, Y, Z) fixed in the world while the
    camera moves: translation along z gives (x, y) vz / Z, rotation about z gives (y, -x) wz."""
    X, Y, Z = 0.3, -0.2, 1.5
    x, y = X / Z, Y / Z
    L = servo.interaction_matrix([[x, y]], Z)
    np.testing.assert_allclose(L @ [0, 0, 1, 0, 0, 0], [x / Z, y / Z], atol=EXACT)
    np.testing.assert_allclose(L @ [0, 0, 0, 0, 0, 1], [y, -x], atol=EXACT)
    np.testing.assert_allclose(L @ [1, 0, 0, 0, 0, 0], [-1 / Z, 0], atol=EXACT)


def test_twist_transform_of_the_down_camera_mount():
    """A body yaw rate of 1 rad/s moves the camera, 0.5 m ahead, at 0.5 m/s to the body's left
    (+y_body = -x_optical) and turns it at -1 rad/s about its optical axis (z_opt = -z_body)."""
    V_cb = servo.twist_body_to_camera(T_MOUNT)
    np.testing.assert_allclose(V_cb @ [0, 0, 0, 0, 0, 1], [-0.5, 0, 0, 0, 0, -1], atol=EXACT)
    # surge (+x_body) is -y_optical; and the two transforms are inverses
    np.testing.assert_allclose(V_cb @ [1, 0, 0, 0, 0, 0], [0, -1, 0, 0, 0, 0], atol=EXACT)
    np.testing.assert_allclose(servo.twist_camera_to_body(T_MOUNT) @ V_cb, np.eye(6), atol=EXACT)


def test_law_solves_only_the_servoed_axes():
    """An error made by a small body motion delta (roll 0) through the linear model is undone
    exactly, nu = -gain * delta, with roll (not controllable) left at 0."""
    goal = servo.desired_features(0.75)
    delta = np.array([0.01, -0.02, 0.015, 0.0, 0.005, -0.01])
    V_cb = servo.twist_body_to_camera(T_MOUNT)
    e = servo.interaction_matrix(goal, 0.75) @ V_cb @ delta
    nu = servo.ibvs_twist(goal + e.reshape(4, 2), goal, 0.75, V_cb, SERVOED, 0.6)
    # L is evaluated at the perturbed points: first order in |delta| away from the exact answer
    np.testing.assert_allclose(nu, -0.6 * delta, atol=2e-4)
    assert nu[AXES.index("roll")] == 0.0


def test_saturation_keeps_the_direction():
    nu = servo.saturate(np.array([0.3, 0.4, 0.0, 0.0, 0.0, 0.2]), vmax=0.25, wmax=0.1)
    np.testing.assert_allclose(nu, [0.15, 0.2, 0, 0, 0, 0.1], atol=EXACT)
    small = np.array([0.01, 0, 0, 0, 0.02, 0])
    np.testing.assert_array_equal(servo.saturate(small, 0.25, 0.1), small)


def test_goal_body_pose_of_the_scene():
    """The scene header's goal: optical centre 0.75 m above the marker (4.6, 7, -13.43), base
    link at (4.1, 7.0, -12.21), yaw 0; the start is >= 1 m and >= 20 deg away (the issue)."""
    from uwscene.camera import scene_cameras
    _, scene, robots, _ = load_run_inputs(SCENARIO)
    cam = scene_cameras(scene, robots)["down_cam"]
    np.testing.assert_allclose(cam.local @ servo.OPTICAL_FROM_CAMERA, T_MOUNT, atol=1e-15)
    goal = _goal(scene)
    expect = np.eye(4)
    expect[:3, 3] = (4.1, 7.0, -12.21)
    np.testing.assert_allclose(goal, expect, atol=1e-9)
    start = world_pose(scene, scene.vehicles[0])
    assert np.linalg.norm(start[:3, 3] - goal[:3, 3]) >= 1.0
    assert _angle_deg(start, goal) >= 20.0


# --------------------------------------------------------------------------------------------
# The target and its detection
# --------------------------------------------------------------------------------------------
def _make_marker():
    spec = importlib.util.spec_from_file_location("make_marker", OBJECTS / "make_marker.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_committed_marker_files_are_the_scripts_output():
    mk = _make_marker()
    assert (OBJECTS / mk.OBJ).read_text() == mk.plate_obj()
    np.testing.assert_array_equal(cv2.imread(str(OBJECTS / mk.PNG), cv2.IMREAD_UNCHANGED), mk.marker_texture())
    assert mk.MARKER_SIZE == servo.MARKER_SIZE


def test_texture_decodes_as_id_0_with_exact_corners():
    """The black square covers texels 32..223 (a one-cell quiet zone of 32 px): its corners are
    at 32 and 224 in the detector's convention (pixel centres at +0.5)."""
    tex = cv2.cvtColor(cv2.imread(str(OBJECTS / "aruco_0.png"), cv2.IMREAD_GRAYSCALE), cv2.COLOR_GRAY2RGB)
    corners = servo.MarkerDetector(0).detect(tex)
    np.testing.assert_allclose(corners, [[32, 32], [224, 32], [224, 224], [32, 224]], atol=0.1)
    np.testing.assert_array_equal(servo.MarkerDetector(0).detect(tex[:, :, 0]), corners)   # grayscale camera
    assert servo.MarkerDetector(1).detect(tex) is None          # another id is not this marker
    with pytest.raises(ValueError, match="DICT_4X4_50"):
        servo.MarkerDetector(0, "DICT_NOPE")


@pytest.fixture(scope="module")
def renderer():
    from uwscene.render_osmesa import Renderer
    _, scene, robots, res = load_run_inputs(SCENARIO)
    with Renderer(scene, robots, resolver=res) as r:
        yield scene, r


def test_goal_view_renders_the_desired_features(renderer):
    """Rendered from goal_body_pose, the detected corners are the desired ones to sub-pixel
    accuracy, the marker spans >= 60 px (the issue), and the law commands (almost) nothing."""
    scene, r = renderer
    img = r.render("down_cam", {"g500": {"base_link": _goal(scene)}})
    K = np.asarray(r.camera_info("down_cam").K)
    ibvs = servo.IBVSController(K, [a for a in AXES if a != "roll"], ServoSpec("g500", "down_cam"))
    step = ibvs.step(img, T_MOUNT)
    assert step.detected and step.error_px < SUBPIXEL
    corners = ibvs.detector.detect(img)
    np.testing.assert_allclose(corners, ibvs.goal_px, atol=SUBPIXEL)
    assert np.ptp(corners[:, 0]) >= 60
    assert np.abs(step.twist).max() < 2e-3     # m/s, rad/s: 0.25 px of error through the gain


def test_frame_without_marker_holds_and_counts(renderer):
    scene, r = renderer
    away = _goal(scene)
    away[:3, 3] += (5.0, 0.0, 0.0)            # 5 m off: only sand in view
    K = np.asarray(r.camera_info("down_cam").K)
    ibvs = servo.IBVSController(K, ("x", "y", "z", "yaw"), ServoSpec("g500", "down_cam"))
    step = ibvs.step(r.render("down_cam", {"g500": {"base_link": away}}), T_MOUNT)
    assert (step.detected, ibvs.frames, ibvs.lost) == (False, 1, 1)
    assert math.isnan(step.error_px) and not step.twist.any()


# --------------------------------------------------------------------------------------------
# <servo>
# --------------------------------------------------------------------------------------------
def _scenario(tmp_path, servo_xml: str) -> Path:
    p = tmp_path / "s.scenario.xml"
    p.write_text(f'<scenario scene="{ROOT}/scenes/visual_servoing.xml" duration="1">\n'
                 f'  <vehicle name="g500" gains="{ROOT}/robots/g500/body.yaml"/>\n  {servo_xml}\n</scenario>\n')
    return p


def test_servo_element_parses_with_defaults(tmp_path):
    s = parse_scenario(_scenario(tmp_path, '<servo vehicle="g500" camera="down_cam" gain="0.8" axes="x y yaw"/>')).servo
    assert s == ServoSpec("g500", "down_cam", gain=0.8, axes=("x", "y", "yaw"), line=3)
    assert parse_scenario(SCENARIO).servo.goal_depth == 0.75


@pytest.mark.parametrize("xml, words", [
    ('<servo vehicle="g500"/>', "needs the attribute camera="),
    ('<servo vehicle="g500" camera="down_cam" gain="-1"/>', "gain=-1 must be a positive number"),
    ('<servo vehicle="g500" camera="down_cam" axes="x sway"/>', "axes= names 'sway'"),
    ('<servo vehicle="g500" camera="down_cam" dictionary="4X4"/>', "not an ArUco predefined dictionary"),
    ('<servo vehicle="g500" camera="down_cam" focus="1"/>', "no attribute 'focus'"),
    ('<servo vehicle="g500" camera="down_cam"/><servo vehicle="g500" camera="down_cam"/>', "a second <servo>"),
])
def test_servo_element_errors(tmp_path, xml, words):
    with pytest.raises(SceneError, match=re.escape(words)) as e:
        parse_scenario(_scenario(tmp_path, xml))
    assert e.value.line == 3


@pytest.mark.parametrize("xml, words", [
    ('<servo vehicle="g500" camera="eye"/>', "has no virtualCamera 'eye' (virtual cameras: down_cam)"),
    ('<servo vehicle="g500" camera="down_cam" axes="x roll"/>', "axes roll of 'g500' are not controllable"),
    ('<servo vehicle="g500" camera="down_cam" dictionary="DICT_NOPE"/>', "unknown ArUco dictionary"),
])
def test_servo_checked_against_the_run(tmp_path, xml, words):
    scenario, scene, robots, res = load_run_inputs(_scenario(tmp_path, xml))
    with pytest.raises(SceneError, match=re.escape(words)) as e:
        Simulation(scenario, scene, robots, resolver=res)
    assert e.value.line == 3


def test_cli_bad_servo_is_one_line_exit_2_nothing_written(tmp_path):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "uwscene", "run", _scenario(tmp_path, '<servo vehicle="g500" camera="eye"/>'),
                        "-o", out], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "s.scenario.xml:3: error: <servo>: vehicle 'g500' has no virtualCamera" in r.stderr
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["s.scenario.xml"]


# --------------------------------------------------------------------------------------------
# The closed loop (Must show)
# --------------------------------------------------------------------------------------------
CONVERGE_S = 30.0          # the issue: below 5 px within 30 s of simulated time, and it stays


def test_servoing_converges_and_ends_at_the_goal(tmp_path):
    """The scenario run by `uwscene run`'s function (records on), shortened to 25 s: error
    > 20 px at the start, < 5 px from some t < 30 s to the end, the end pose within 5 cm and
    2 deg of the goal; run.json counts 250 frames, none lost; plots/servo_error.png is drawn."""
    summary = run(SCENARIO, tmp_path / "out", RunOptions(duration=25.0, progress=False))
    assert summary.exit_code == 0
    from uwscene.record import read_log
    log = read_log(tmp_path / "out" / "log.csv")
    t, err, det = log["t"], log["servo.error_px"], log["servo.detected"]
    assert det.all() and err[0] > 20.0
    above = np.nonzero(err >= 5.0)[0]
    t_in = t[above[-1] + 1]
    assert t_in < CONVERGE_S and t[-1] - t_in > 5.0        # below 5 px well before the end
    _, scene, _, _ = load_run_inputs(SCENARIO)
    goal = _goal(scene)
    end = np.eye(4)
    from uwscene.frames import rpy_rotation
    end[:3, :3] = rpy_rotation([log[f"g500.{a}"][-1] for a in ("roll", "pitch", "yaw")])
    end[:3, 3] = [log[f"g500.{a}"][-1] for a in "xyz"]
    assert np.linalg.norm(end[:3, 3] - goal[:3, 3]) < POS_TOL
    assert _angle_deg(end, goal) < YAW_TOL
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert (info["servo_frames"], info["servo_lost"]) == (250, 0)
    assert cv2.imread(str(tmp_path / "out" / "plots" / "servo_error.png")).shape == (400, 800, 3)


def test_turbid_water_counts_lost_frames_and_holds():
    """Ten times the fog density, the vehicle raised so the camera starts 2.4 m above the marker,
    where the dimmed marker is not detected; a depth setpoint (z, roll and pitch in position mode)
    takes it down to 2.1 m, where it is. The servo runs on x, y and yaw: the frames without the
    marker are counted, each sets the zero twist (the servoed axes' velocity setpoints are 0 after
    it), and the vehicle never moves away from the goal nor faster than the servo's vmax (no
    divergence); once the marker is seen, it converges on x, y and yaw."""
    scenario, scene, robots, res = load_run_inputs(SCENARIO, duration=12.0)
    scenario = dataclasses.replace(scenario, servo=dataclasses.replace(scenario.servo, axes=("x", "y", "yaw")))
    oc, v = scene.ocean, scene.vehicles[0]
    scene = dataclasses.replace(
        scene, ocean=dataclasses.replace(oc, fog=dataclasses.replace(oc.fog, density=10 * oc.fog.density)),
        vehicles=(dataclasses.replace(v, position=(v.position[0], v.position[1], -10.58)),))
    sim = Simulation(scenario, scene, robots, resolver=res)
    sim.set_body_setpoint("g500", "depth", z=-10.9)
    ctl = sim.controller("g500")
    goal = _goal(scene)[:3, 3]
    seen = []

    def probe(sim, t, image):       # runs after the servo's callback, on the same frame
        st = sim.state("g500")
        vsp = [ctl.pid_state(a).velocity_setpoint for a in sim.servo.ibvs.axes]
        seen.append((sim.servo.last.detected, np.abs(vsp).max(), np.linalg.norm(st.position - goal),
                     np.linalg.norm(st.v_world), np.linalg.norm((st.position - goal)[:2])))
    sim.on_image("g500", "down_cam", probe)
    try:
        sim.run()
    finally:
        sim.close()
    detected, vsp, dist, speed, dxy = (np.array(c) for c in zip(*seen))
    lost = ~detected.astype(bool)
    assert sim.servo.summary() == {"servo_frames": 120, "servo_lost": int(lost.sum())}
    assert 0 < sim.servo.ibvs.lost < 120 and lost[0]
    assert not vsp[lost].any()                                # lost: zero velocity setpoints
    assert dist.max() <= dist[0] + 0.02 and dist[-1] < dist[0]
    assert speed.max() < 0.3 + 0.05
    assert dxy[-1] < 0.05 < dxy[0]                            # converged on x and y once seen


def test_example_closes_the_loop_through_on_image():
    """examples/visual_servoing.py (its own on_image callback, the scenario's <servo> removed):
    one frame per 0.1 s, and the error falls while the vehicle is still approaching at vmax."""
    spec = importlib.util.spec_from_file_location("visual_servoing", ROOT / "examples" / "visual_servoing.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    hist = mod.main(None, 3.0)
    t, err = (np.array(c) for c in zip(*hist))
    np.testing.assert_allclose(t, np.arange(30) / 10, atol=1e-9)
    assert err[0] > 80.0 and err[-1] < err[0] - 20.0 and np.all(np.diff(err) < 0.5)


# --------------------------------------------------------------------------------------------
def _goal(scene) -> np.ndarray:
    marker = next(o for o in scene.objects if o.name == "marker")
    return servo.goal_body_pose(world_pose(scene, marker), T_MOUNT, 0.75)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))
