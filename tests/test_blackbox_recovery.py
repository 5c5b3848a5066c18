"""The paper's black-box recovery (section 5, figs. 6-8) on log.csv of
scenes/blackbox_recovery.scenario.xml: the phenomena the paper reports, checked on the log."""
from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

from uwscene.record import read_log
from uwscene.simulation import Simulation

# iterations (log rows at 30 Hz) of the paper's key steps
IT_APPROACH, IT_SEABED_FROM, IT_NEW_JOINTS, IT_UP, IT_CARRIED = 70, 250, 520, 820, 840
SATURATED_PCT = 99.9                # docs/control.md, section 5: |load| >= 99.9
JOINT_ERR_STUCK_RAD = 0.1           # the arm "cannot follow its setpoint"
STUCK_FRACTION = 0.5                # of the rows 250-520 with an arm contact AND that error
BOX_RISE_M = 0.5
BOX_HOOK_MAX_M = 1.0
EFFORT_AT_LIMIT_FRAC = 0.99         # "at its effort limit": |effort| >= 99 % of the limit
AT_LIMIT_ROWS_MIN = 0.75            # ...in at least this fraction of the rows from 840: measured 94-95 %
                                    # before the robots had added mass; with it the box swings further
                                    # at lift-off (rows 840-869) and the Shoulder leaves its limit there:
                                    # 78.9 % (Elbow 91.7 %; robots/STATICS.md, section 6)
ORIENT_MAX_DEG = 5.0
ORIENT_NONZERO_DEG = 0.05           # after 840 the error is not null...
OSC_HYSTERESIS_DEG = 0.01           # ...and oscillates: it turns back (by more than this)
OSC_MIN_REVERSALS = 3               # at least this often (a monotonic settle has none)

SCENARIO = __import__("pathlib").Path(__file__).resolve().parents[1] / "scenes" / "blackbox_recovery.scenario.xml"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bb") / "out"
    with Simulation.from_file(SCENARIO, out, plots=False) as sim:
        sim.run()
        robot = sim.robots["g500"]
        layout = sim.layouts[0]
    log = read_log(out / "log.csv")
    log_sha256[0] = hashlib.sha256((out / "log.csv").read_bytes()).hexdigest()
    return log, robot, layout


log_sha256 = [None]   # the module run's log.csv digest (the fixture fills it)

# The demo's log.csv, byte for byte, per CPU target: numba compiles for the host CPU and numpy
# dispatches its SIMD kernels by CPU, so the bits are pinned where they were made. A deliberate
# change of physics, control or output format updates the digest and says so in its commit.
DEMO_LOG_SHA256 = {
    # (llvmlite host CPU, numba, numpy): digest       made on an AMD EPYC VM, 2026-12-18
    # Physics change (issue 12): the g500 and the black box got their added mass
    # (robots/STATICS.md, section 8).
    # Output-format change (issue 14): the g500's IMU, pressure, GPS and DVL add 13
    # g500.sensor.S.FIELD columns at the end of each row, and its altimeter the column
    # g500.sensor.altimeter.range (its multibeam and range image go to the MCAP only).
    # Rounding change (issue 12): the same added-mass equations solved through the root's
    # articulated inertia (g500) and the black box's constant inertia at its CoB, instead of
    # M + J^T M_A J (their forces agree to 1e-9 relative: tests/test_added_mass.py).
    ("znver1", "0.68.1", "2.4.6"): "2c92038de8952a277ddd2473139c21a767d17bb26e58ca0555cebb9d4ce5707a",
}


def test_demo_log_csv_is_byte_identical(run):
    import llvmlite.binding as llvm
    import numba
    key = (llvm.get_host_cpu_name(), numba.__version__, np.__version__)
    if key not in DEMO_LOG_SHA256:
        pytest.skip(f"no recorded demo digest for CPU target {key} (recorded: {sorted(DEMO_LOG_SHA256)}); "
                    f"this machine gives {log_sha256[0]}")
    assert log_sha256[0] == DEMO_LOG_SHA256[key], (key, log_sha256[0])


def rows(log, lo, hi=math.inf):
    it = log["iteration"]
    return (it >= lo) & (it <= hi)


def hook_positions(log, robot) -> np.ndarray:
    """(rows, 3) scene-frame hook origin from the logged vehicle pose and joint positions
    (forward kinematics of the robot model: the hook's pose is not a log column)."""
    from scipy.spatial.transform import Rotation
    from uwscene.robot import link_transforms
    names = [j.name for j in robot.movable_joints]
    out = np.empty((len(log["t"]), 3))
    rot = Rotation.from_quat(np.column_stack([log[f"g500.q{a}"] for a in "xyzw"])).as_matrix()
    for k in range(len(out)):
        T = link_transforms(robot, {j: log[f"g500.joint.{j}.pos"][k] for j in names})["hook"]
        out[k] = rot[k] @ T[:3, 3] + np.array([log[f"g500.{a}"][k] for a in "xyz"])
    return out


@pytest.mark.slow
def test_thrusters_saturate_on_approach_and_on_lift(run):
    log, _, layout = run
    load = np.column_stack([log[f"g500.thruster.{t}.load"] for t in layout.thrusters])
    sat = np.abs(load).max(axis=1) >= SATURATED_PCT
    assert sat[rows(log, IT_APPROACH, 350)].any()
    assert sat[rows(log, IT_UP + 1)].any()


@pytest.mark.slow
def test_hook_on_the_seabed_and_the_arm_cannot_follow(run):
    log, robot, layout = run
    arm_links = [lk for lk in layout.contact_links if lk != robot.base_link and lk != robot.root]
    contact = np.sum([log[f"g500.{lk}.contacts"] for lk in arm_links], axis=0) > 0
    err = np.max([np.abs(log[f"g500.joint.{j}.pos"] - log[f"g500.joint.{j}.sp"]) for j in layout.joints], axis=0)
    sel = rows(log, IT_SEABED_FROM, IT_NEW_JOINTS)
    stuck = contact[sel] & (err[sel] > JOINT_ERR_STUCK_RAD)
    assert stuck.mean() >= STUCK_FRACTION, f"stuck in {stuck.mean():.0%} of the rows 250-520"


@pytest.mark.slow
def test_box_is_carried_by_the_hook(run):
    log, robot, _ = run
    z = log["blackbox.z"]
    after = rows(log, IT_CARRIED)
    assert z[after][-1] - z[0] > BOX_RISE_M
    hook = hook_positions(log, robot)
    box = np.column_stack([log[f"blackbox.{a}"] for a in "xyz"])
    dist = np.linalg.norm(hook - box, axis=1)
    assert dist[after].max() < BOX_HOOK_MAX_M


@pytest.mark.slow
def test_shoulder_and_elbow_at_effort_limits_while_carrying(run):
    """README: after 820 both the shoulder and the elbow sit at their effort limits."""
    log, _, _ = run
    after = rows(log, IT_CARRIED)
    frac = {j: float(np.mean(np.abs(log[f"g500.joint.{j}.effort"][after]) >=
                             EFFORT_AT_LIMIT_FRAC * log[f"g500.joint.{j}.effort_limit"][after]))
            for j in ("Shoulder", "Elbow")}
    assert min(frac.values()) >= AT_LIMIT_ROWS_MIN, (
        f"fraction of the {after.sum()} rows from iteration {IT_CARRIED} with |effort| >= "
        f"{EFFORT_AT_LIMIT_FRAC:.0%} of the limit: " + ", ".join(f"{j} {f:.1%}" for j, f in frac.items())
        + f" (want >= {AT_LIMIT_ROWS_MIN:.0%} each)")


def reversals(x: np.ndarray, hysteresis: float) -> int:
    """How often x changes direction by more than `hysteresis` (turning points)."""
    n, direction, ext = 0, 0, x[0]
    for v in x[1:]:
        if direction >= 0 and v > ext:
            ext = v
            direction = direction or (1 if v > x[0] + hysteresis else 0)
        elif direction <= 0 and v < ext:
            ext = v
            direction = direction or (-1 if v < x[0] - hysteresis else 0)
        elif direction == 1 and v < ext - hysteresis:
            n, direction, ext = n + 1, -1, v
        elif direction == -1 and v > ext + hysteresis:
            n, direction, ext = n + 1, 1, v
    return n


def test_reversals_counts_turning_points():
    t = np.linspace(0, 10, 1000)
    assert reversals(np.sin(2 * np.pi * t / 4), 0.01) == 5          # extrema at 1, 3, 5, 7, 9 s
    assert reversals(np.exp(-t), 0.01) == 0                          # a monotonic settle
    assert reversals(np.exp(-t) + 0.001 * np.sin(20 * t), 0.01) == 0  # ripples under the hysteresis


@pytest.mark.slow
def test_orientation_error_small_but_oscillating_while_carrying(run):
    log, _, _ = run
    after = rows(log, IT_CARRIED + 1)
    for axis in ("pitch", "yaw"):
        e = np.degrees(log[f"g500.err.{axis}"])
        assert np.abs(e[np.isfinite(e)]).max() < ORIENT_MAX_DEG, axis
        ea = e[after]
        assert np.abs(ea).max() > ORIENT_NONZERO_DEG, axis
        assert reversals(ea, OSC_HYSTERESIS_DEG) >= OSC_MIN_REVERSALS, axis
