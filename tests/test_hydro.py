"""hydro.py against hand-computed values: fall-off, buoyancy, damping relative to the current."""
import math

import numpy as np
import pytest

from uwscene import hydro
from uwscene.robot import Hydro

TOL = 1e-12


def _one(R=np.eye(3), p=(0, 0, -10.0), v=(0, 0, 0), w=(0, 0, 0), cob=(0, 0, 0), buoy=0.0,
         radius=0.0, lin=(0,) * 6, quad=(0,) * 6, current=(0, 0, 0), surface=0.0):
    a = lambda x, s: np.asarray(x, float).reshape(s)  # noqa: E731
    return hydro.link_wrenches(a(R, (1, 3, 3)), a(p, (1, 3)), a(v, (1, 3)), a(w, (1, 3)),
                               a(cob, (1, 3)), a(buoy, (1,)), a(radius, (1,)), a(lin, (1, 6)),
                               a(quad, (1, 6)), a(current, (3,)), float(surface))


def test_surface_factor_cosine_and_step():
    r = np.full(7, 0.4)
    d = np.array([-1.0, -0.4, -0.2, 0.0, 0.2, 0.4, 1.0])
    k = hydro.surface_factor(d, r)
    expect = [1.0, 1.0, math.cos(math.pi / 4 * 0.5), math.cos(math.pi / 4), math.cos(math.pi / 4 * 1.5),
              0.0, 0.0]
    assert np.allclose(k, expect, atol=TOL)
    # at d = r the cosine is cos(pi/2) = 0: continuous at both ends
    assert abs(math.cos(math.pi / 2)) < 1e-15
    step = hydro.surface_factor(np.array([-1e-9, 0.0, 1e-9]), np.zeros(3))
    assert list(step) == [1.0, 1.0, 0.0]


def test_buoyancy_deep_is_world_up_at_cob():
    R = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]) @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0.0]])
    p_cob, f, t = _one(R=R, p=(1, 2, -5), cob=(0.1, 0.2, 0.3), buoy=981.0, radius=0.5)
    assert np.allclose(p_cob[0], np.array([1, 2, -5]) + R @ [0.1, 0.2, 0.3], atol=TOL)
    assert np.allclose(f[0], [0, 0, 981.0], atol=TOL)
    assert np.allclose(t[0], 0, atol=TOL)


def test_buoyancy_near_surface_uses_cob_height():
    # CoB 0.1 m above the surface with r = 0.2: k = cos(pi/4 * 1.5)
    _, f, _ = _one(p=(0, 0, 0.05), cob=(0, 0, 0.05), buoy=100.0, radius=0.2)
    assert f[0, 2] == pytest.approx(100.0 * math.cos(math.pi / 4 * 1.5), abs=1e-9)


def test_damping_relative_to_current_in_link_frame():
    # link yawed 90 deg: world x is link -y; moving with world v = (1, 0, 0) in a current (0.2, 0, 0)
    R = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    lin = (10, 20, 30, 1, 2, 3)
    quad = (0, 5, 0, 0, 0, 4)
    _, f, t = _one(R=R, v=(1, 0, 0), w=(0, 0, 0.5), lin=lin, quad=quad, current=(0.2, 0, 0))
    nu = R.T @ np.array([0.8, 0, 0])                         # (0, -0.8, 0) in the link frame
    f_link = -(np.array(lin[:3]) * nu + np.array(quad[:3]) * nu * np.abs(nu))
    wb = R.T @ np.array([0, 0, 0.5])
    t_link = -(np.array(lin[3:]) * wb + np.array(quad[3:]) * wb * np.abs(wb))
    assert np.allclose(f[0], R @ f_link, atol=TOL)
    assert np.allclose(t[0], R @ t_link, atol=TOL)
    assert f[0, 0] == pytest.approx(-(20 * 0.8 + 5 * 0.64), abs=1e-12)   # drag opposes relative motion


def test_damping_uses_velocity_of_link_origin_not_cob():
    # spinning about z at 1 rad/s, origin at rest, CoB 0.5 m along x: the CoB moves at (0, 0.5, 0)
    # but freefloating damps the origin's velocity (0): no linear damping force, only the torque
    lin = (10, 10, 10, 0, 0, 3)
    quad = (4, 4, 4, 0, 0, 0)
    p_cob, f, t = _one(w=(0, 0, 1.0), cob=(0.5, 0, 0), lin=lin, quad=quad)
    assert np.allclose(f[0], 0, atol=TOL)                    # -D v_origin = 0, not -D (w x r_cob)
    assert np.allclose(t[0], [0, 0, -3.0], atol=TOL)
    assert np.allclose(p_cob[0], [0.5, 0, -10], atol=TOL)
    # the origin moving at v: force -D_l v - D_q v|v| at the CoB, whatever the spin
    _, f, _ = _one(v=(0, 0.2, 0), w=(0, 0, 1.0), cob=(0.5, 0, 0), lin=lin, quad=quad)
    assert np.allclose(f[0], [0, -(10 * 0.2 + 4 * 0.04), 0], atol=TOL)


def test_stack_scales_by_density_and_gravity():
    h = Hydro(compensation=1.02, density=1.5, cob=(0, 0, 0.1), limit_radius=0.3,
              linear=(1, 2, 3, 4, 5, 6), quadratic=(6, 5, 4, 3, 2, 1))
    hp = hydro.HydroParams.stack([(h, 10.0), (None, 3.0)], gravity=9.8)
    assert hp.buoy[0] == pytest.approx(9.8 * 10 * 1.02 * 1.5)
    assert np.allclose(hp.lin[0], 1.5 * np.arange(1, 7)) and np.allclose(hp.quad[0], 1.5 * np.arange(6, 0, -1))
    assert hp.buoy[1] == 0 and not hp.lin[1].any() and hp.radius[0] == 0.3


def test_vectorized_matches_per_link():
    rng = np.random.default_rng(3)
    n = 6
    from scipy.spatial.transform import Rotation
    R = Rotation.random(n, random_state=4).as_matrix()
    args = [R, rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), rng.normal(size=(n, 3)),
            rng.normal(size=(n, 3)), rng.uniform(0, 50, n), rng.uniform(0, 1, n),
            rng.uniform(0, 20, (n, 6)), rng.uniform(0, 20, (n, 6))]
    cur = np.array([0.1, -0.2, 0.05])
    allp, allf, allt = hydro.link_wrenches(*args, cur, 0.3)
    for i in range(n):
        one = _one(*[a[i] for a in args], current=cur, surface=0.3)
        assert np.allclose(one[0][0], allp[i]) and np.allclose(one[1][0], allf[i]) \
            and np.allclose(one[2][0], allt[i])
