"""Thruster allocation (paper eq. 4 and 5) on the project's g500 and a stand-in with the same maps."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uwscene.allocation import AXES, Allocator
from uwscene.robot import Hydro, Inertial, LinkSpec, Origin, RobotSpec, ThrusterSpec

REPO = Path(__file__).resolve().parents[1]
TOL = 1e-9
ARM = 0.35                 # surge pair yaw arm (m)
X_FORE, X_AFT = 0.5, -0.6  # vertical thrusters' x (m)
UMAX = 30.0


def stand_in_g500(extra_thrusters=()) -> RobotSpec:
    """A RobotSpec built in code with the g500's 5 thruster maps (REP 103: x fwd, y left, z up).

    Surge pair at y = +-0.35, one sway, two vertical fore/aft: roll is uncontrollable.
    """
    thr = (
        ThrusterSpec("surge_left", "fixed", UMAX, (1.0, 0, 0, 0, 0, -ARM)),
        ThrusterSpec("surge_right", "fixed", UMAX, (1.0, 0, 0, 0, 0, ARM)),
        ThrusterSpec("sway", "fixed", UMAX, (0, 1.0, 0, 0, 0, 0)),
        ThrusterSpec("heave_fore", "fixed", UMAX, (0, 0, 1.0, 0, -X_FORE, 0)),
        ThrusterSpec("heave_aft", "fixed", UMAX, (0, 0, 1.0, 0, -X_AFT, 0)),
    ) + tuple(extra_thrusters)
    base = LinkSpec("base_link", Inertial(100.0, Origin((0, 0, -0.1)), 8, 0, 0, 12, 0, 12),
                    hydro=Hydro(compensation=1.01, cob=(0, 0, 0.08), linear=(60, 100, 100, 20, 50, 50)))
    return RobotSpec("g500", (base,), (), "base_link", "base_link", thr, source="<stand-in g500>")


def project_g500() -> RobotSpec:
    """The project's robots/g500: a missing or broken file fails the test that uses it."""
    from uwscene.errors import Diagnostics
    from uwscene.resolve import Resolver
    from uwscene.robot import load_robot
    path = REPO / "robots" / "g500" / "g500.xacro"
    return load_robot(path, Resolver(path.parent), Diagnostics())


# Built inside the test, not at collection, so a broken project robot fails its own case
# instead of vanishing from the parametrisation (or erroring the whole module).
G500_ROBOTS = {"stand-in": stand_in_g500, "project": project_g500}


@pytest.mark.parametrize("which", sorted(G500_ROBOTS))
def test_pseudo_inverse_is_identity_on_controllable_axes(which):
    al = Allocator(G500_ROBOTS[which]())
    assert al.axes == ("x", "y", "z", "pitch", "yaw")
    k = len(al.axes)
    np.testing.assert_allclose(al.T[al.rows] @ al.pinv, np.eye(k), atol=TOL)
    assert not al.controllable[AXES.index("roll")]


def test_max_wrench_is_sum_of_abs_column_entries():
    al = Allocator(stand_in_g500())
    expected = [2 * UMAX, UMAX, 2 * UMAX, 0.0, UMAX * (X_FORE - X_AFT), 2 * UMAX * ARM]
    np.testing.assert_allclose(al.max_wrench, expected, atol=TOL)


def test_small_entries_are_zeroed():
    extra = ThrusterSpec("tiny_roll", "fixed", 10.0, (0, 0, 0, 0.05, 0, 0))
    al = Allocator(stand_in_g500((extra,)))
    assert al.T[3, 5] == 0.0 and al.T_raw[3, 5] == 0.05
    assert not al.controllable[3]        # the 0.05 roll entry does not make roll controllable


def test_within_limits_is_exact():
    al = Allocator(stand_in_g500(), "saturate")
    w = np.array([20.0, 5.0, -10.0, 0.0, 3.0, 2.0])
    u, wrench, load = al.allocate(w)
    np.testing.assert_allclose(wrench, w, atol=1e-9)
    np.testing.assert_allclose(load, 100 * u / UMAX)


def test_surge_saturation_eq4_clips_each_thruster():
    # fx = 80, tz = 7: u_l + u_r = 80, 0.35 (u_r - u_l) = 7 -> u_r = 50, u_l = 30 -> clip u_r to 30
    al = Allocator(stand_in_g500(), "saturate")
    u, wrench, load = al.allocate(np.array([80.0, 0, 0, 0, 0, 7.0]))
    np.testing.assert_allclose(u, [30.0, 30.0, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(wrench, [60.0, 0, 0, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(load, [100, 100, 0, 0, 0], atol=1e-9)


def test_surge_saturation_eq5_scales_all_thrusters():
    # same demand: u* = (30, 50); min_i umax/|u_i*| = 30/50 -> u = (18, 30): direction kept
    al = Allocator(stand_in_g500(), "scale")
    u, wrench, load = al.allocate(np.array([80.0, 0, 0, 0, 0, 7.0]))
    np.testing.assert_allclose(u, [18.0, 30.0, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(wrench, [48.0, 0, 0, 0, 0, 0.35 * 12.0], atol=1e-9)
    np.testing.assert_allclose(load, [60, 100, 0, 0, 0], atol=1e-9)


def test_negative_demand_saturates_with_sign():
    al = Allocator(stand_in_g500(), "saturate")
    u, _, load = al.allocate(np.array([0, -45.0, 0, 0, 0, 0]))
    assert u[2] == -UMAX and load[2] == -100.0


def test_roll_demand_gives_no_thrust():
    for mode in ("scale", "saturate"):
        u, wrench, load = Allocator(stand_in_g500(), mode).allocate(np.array([0, 0, 0, 25.0, 0, 0]))
        np.testing.assert_array_equal(u, np.zeros(5))
        np.testing.assert_array_equal(wrench, np.zeros(6))


def test_steering_thrusters_are_not_allocated():
    steer = ThrusterSpec("vector", "steering", 20.0, None, link="nozzle")
    al = Allocator(stand_in_g500((steer,)))
    assert al.names == ("surge_left", "surge_right", "sway", "heave_fore", "heave_aft")
    assert al.T.shape == (6, 5)


def test_direct_efforts_are_clipped():
    al = Allocator(stand_in_g500())
    u, wrench, load = al.apply_direct([40.0, -10.0, 0, 0, 0])
    np.testing.assert_allclose(u, [30.0, -10.0, 0, 0, 0])
    np.testing.assert_allclose(wrench[[0, 5]], [20.0, -0.35 * 30 - 0.35 * 10])
    np.testing.assert_allclose(load, [100.0, -100 / 3, 0, 0, 0])


def test_unknown_mode_is_rejected():
    with pytest.raises(ValueError, match="scale, saturate"):
        Allocator(stand_in_g500(), "clip")


WRENCH = st.lists(st.floats(-200.0, 200.0), min_size=6, max_size=6)


@settings(max_examples=200, deadline=None)
@given(WRENCH)
def test_allocation_properties(w):
    """Any demand: efforts within limits; eq. 5 keeps the direction of the controllable demand."""
    w = np.array(w)
    sc, sat = Allocator(stand_in_g500(), "scale"), Allocator(stand_in_g500(), "saturate")
    u_sc, w_sc, _ = sc.allocate(w)
    u_sat, _, _ = sat.allocate(w)
    assert np.all(np.abs(u_sc) <= sc.umax * (1 + 1e-12)) and np.all(np.abs(u_sat) <= sat.umax)
    wc = w[sc.rows]
    ratio = np.max(np.abs(sc.pinv @ wc) / sc.umax)
    np.testing.assert_allclose(w_sc[sc.rows], wc / max(1.0, ratio), atol=1e-9)
    assert w_sc[3] == 0.0                                  # nothing on the uncontrollable roll
