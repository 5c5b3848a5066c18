"""Added mass and its Coriolis term (docs/hydro.md, section 7) on the real DART world, against
analytic references: the robots are tests/data/robots/added_mass_*.urdf."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uwscene import hydro
from uwscene.errors import Diagnostics
from uwscene.physics_dart import PhysicsWorld
from uwscene.resolve import Resolver
from uwscene.robot import load_robot
from uwscene.scene import OceanState, Scene, SimParams, Vehicle

DATA = Path(__file__).resolve().parent / "data" / "robots"
G = 9.81

TOL_ACCEL_REL = 0.01        # (a), (b): acceleration against F / (m + m_a)
TOL_ENERGY_REL = 0.01       # (c): kinetic energy with added mass over 60 s
TOL_MUNK_REL = 0.01         # (d): yaw acceleration from the Munk moment
TOL_EXACT = 1e-9            # pure math identities


def world(robot: str, **veh) -> PhysicsWorld:
    spec = load_robot(DATA / robot, Resolver(DATA), Diagnostics())
    scene = Scene(path=Path("/nonexistent/test.xml"), ocean=OceanState(ocean_surface_height=0.0),
                  sim=SimParams(), vehicles=(Vehicle(spec.name, robot, position=(0, 0, -20), **veh),))
    return PhysicsWorld(scene, {spec.name: spec}, diag=Diagnostics())


def set_body_velocity(pw: PhysicsWorld, v_body, w_body) -> None:
    """Give the base link a velocity in its own frame, whatever DART's free-joint convention:
    through the body Jacobian, then snapshot/restore to re-read the state buffers."""
    (name,) = pw.entities
    skel = pw.world.getSkeleton(name)
    body = skel.getBodyNode(0)
    J = body.getJacobian(body)                     # [w; v] of the link origin, link frame
    skel.setVelocities(np.linalg.solve(J, np.r_[w_body, v_body]))
    pw.restore(pw.snapshot())


def test_a_buoyant_sphere_accelerates_with_added_mass():
    pw = world("added_mass_sphere.urdf")
    m, m_a, comp = 10.0, 0.5 * 1000.0 * 0.012, 1.2
    expected = (comp - 1.0) * m * G / (m + m_a)              # (B - W) / (m + m_a)
    n = 10
    pw.step(n)
    a = pw.entity_state("am_sphere").v_world[2] / (n * pw.dt)
    assert a == pytest.approx(expected, rel=TOL_ACCEL_REL)
    assert abs(a - (comp - 1.0) * G) > 0.3 * expected        # far from the bare (B - W) / m


def test_b_neutral_body_pushed_accelerates_at_f_over_m_plus_ma():
    pw = world("added_mass_neutral.urdf", orientation=(0.0, 0.0, 0.6))
    m, m_a, F = 10.0, 10.0, 20.0
    pw.apply_control("am_neutral", np.array([F, 0, 0, 0, 0, 0.0]))   # base-link frame, surge
    seconds = 1.0
    pw.step(int(round(seconds / pw.dt)))
    st = pw.entity_state("am_neutral")
    assert st.v_body[0] / seconds == pytest.approx(F / (m + m_a), rel=TOL_ACCEL_REL)
    assert np.linalg.norm(st.v_body[1:]) < 1e-6 and np.linalg.norm(st.w_body) < 1e-6


def _kinetic(st, M_rb, MA) -> float:
    nu = np.r_[st.v_body, st.w_body]
    return 0.5 * nu @ (M_rb + MA) @ nu


def test_c_light_body_stays_bounded_and_keeps_its_energy():
    pw = world("added_mass_light.urdf")
    spec = load_robot(DATA / "added_mass_light.urdf", Resolver(DATA), Diagnostics())
    lk = spec.link("base_link")
    MA = hydro.added_mass_matrix(lk.hydro)
    M_rb = np.diag([1.0, 1.0, 1.0, lk.inertial.ixx, lk.inertial.iyy, lk.inertial.izz])
    assert np.diag(MA)[:3].min() / 1.0 >= 10.0                 # m_a / m >= 10
    # the Munk moments pass translational energy into the small moments; at these speeds the
    # rotation stays near 1 rad/s, where DART's own explicit step keeps a rigid body's energy
    # (measured without added mass: 0.3 %/s at 5 rad/s, so faster tumbling would test DART)
    set_body_velocity(pw, (0.1, 0.04, -0.02), (0.3, -0.4, 0.5))
    K0 = _kinetic(pw.entity_state("am_light"), M_rb, MA)
    worst = 0.0
    for _ in range(60):                                        # 60 s, checked every second
        pw.step(1000)
        st = pw.entity_state("am_light")
        assert np.all(np.isfinite(st.v_body)) and np.linalg.norm(st.w_body) < 10.0
        worst = max(worst, abs(_kinetic(st, M_rb, MA) / K0 - 1.0))
    assert worst < TOL_ENERGY_REL, worst


def test_d_munk_moment_turns_an_elongated_body_broadside():
    pw = world("added_mass_spheroid.urdf", orientation=(0.3, -0.2, 0.9))
    A11, A22, A66, Izz = 5.0, 45.0, 4.0, 10.4
    u, v = 1.0, 0.2                                            # angle of attack atan(v/u) = 11 deg
    set_body_velocity(pw, (u, v, 0.0), (0.0, 0.0, 0.0))
    MA = np.diag([A11, A22, 45.0, 0.0, 4.0, 4.0])
    nu = np.array([u, v, 0, 0, 0, 0.0])
    munk = -(hydro.added_mass_coriolis(MA, nu) @ nu)[5]        # the water's yaw moment
    assert munk == pytest.approx((A11 - A22) * u * v, abs=TOL_EXACT)   # -8 N m: destabilising
    n = 10
    pw.step(n)
    wdot = pw.entity_state("am_spheroid").w_body[2] / (n * pw.dt)
    assert wdot < 0.0
    assert wdot == pytest.approx(munk / (Izz + A66), rel=TOL_MUNK_REL)


def test_coriolis_matrix_is_kirchhoff_and_skew():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(6, 6))
    MA = X @ X.T
    nu = rng.normal(size=6)
    C = hydro.added_mass_coriolis(MA, nu)
    p, h = (MA @ nu)[:3], (MA @ nu)[3:]
    v, w = nu[:3], nu[3:]
    assert np.allclose(C @ nu, np.r_[np.cross(w, p), np.cross(w, h) + np.cross(v, p)], atol=TOL_EXACT)
    assert np.allclose(C, -C.T, atol=TOL_EXACT)                # symmetric M_A: C_A skew, no power


def test_correction_reproduces_the_augmented_solve():
    """tau_extra makes M a = rhs + tau_extra hold for the a of the equations with added mass,
    written out here for two links in a current."""
    rng = np.random.default_rng(4)
    n, k = 7, 2
    X = rng.normal(size=(n, n))
    M = X @ X.T + n * np.eye(n)
    Y = rng.normal(size=(k, 6, 6))
    MA = Y @ np.transpose(Y, (0, 2, 1))
    J, dJ = rng.normal(size=(k, 6, n)), rng.normal(size=(k, 6, n))
    R = np.array([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(k)])
    dq, rhs, cur = rng.normal(size=n), rng.normal(size=n), rng.normal(size=3)
    a = np.linalg.solve(M, rhs + hydro.added_mass_correction(M, rhs, dq, J, dJ, R, MA, cur))
    lhs = M @ a
    for i in range(k):
        cb = R[i].T @ cur
        nu = J[i] @ dq - np.r_[cb, 0, 0, 0]                     # relative to the water
        nu_dot = J[i] @ a + dJ[i] @ dq + np.r_[np.cross(nu[3:], cb), 0, 0, 0]
        lhs += J[i].T @ (MA[i] @ nu_dot + hydro.added_mass_coriolis(MA[i], nu) @ nu)
    assert np.allclose(lhs, rhs, atol=TOL_EXACT * 1e3)
