"""uwscene.water: the underwater image-formation model in numpy (the shader's reference)."""
import math

import numpy as np
import pytest

from uwscene.scene import Fog, OceanState, Scene, SimParams
from uwscene.water import (AMBIENT, DIFFUSE, JERLOV_TABLE, SPECULAR, SUN_DIRECTION, WaterModel,
                           apply_water, clip_z, jerlov_coefficients, lighting, shade, to_uint8)

TOL = 1e-12
GREY = np.array([[0.5, 0.5, 0.5]])
UP = np.array([[0.0, 0.0, 1.0]])


def _model(kind="uwsim", **ocean):
    return WaterModel.from_scene(Scene(path="x.xml", ocean=OceanState(**ocean), sim=SimParams()), kind)


def _target(distance, model, eye_z=-10.0):
    """Grey horizontal target `distance` m below an eye at eye_z (fog coordinate = distance)."""
    eye = np.array([0.0, 0.0, eye_z])
    p = np.array([[0.0, 0.0, eye_z - distance]])
    return shade(GREY, UP, p, eye, np.array([distance]), model)[0]


def test_sun_direction_is_uwsims():
    assert np.allclose(SUN_DIRECTION * np.linalg.norm([326.573, 1212.99, 1275.19]), [326.573, 1212.99, 1275.19])
    assert abs(np.linalg.norm(SUN_DIRECTION) - 1.0) < TOL


def test_lighting_terms():
    # normal along the sun, eye along the reflection: every term at its maximum
    n = SUN_DIRECTION[None, :]
    p = np.zeros((1, 3))
    lit = lighting(np.ones((1, 3)), n, p, SUN_DIRECTION * 5.0, light_rate=1.0)
    assert np.allclose(lit, AMBIENT + DIFFUSE + SPECULAR, atol=TOL)
    # facing away from the sun: ambient only, no specular
    lit = lighting(np.ones((1, 3)), -n, p, SUN_DIRECTION * 5.0, light_rate=2.0)
    assert np.allclose(lit, 2.0 * AMBIENT, atol=TOL)


def test_uwsim_formula_by_hand():
    m = _model()
    eye = np.array([0.0, 0.0, -5.0])
    p = np.array([[0.0, 3.0, -9.0]])                      # 5 m away, 9 m deep
    lit = np.array([[0.4, 0.5, 0.6]])
    zc = 4.2
    out = apply_water(lit, p, eye, np.array([zc]), m)[0]
    ext = np.exp(-2 * np.array(m.attenuation) * 5.0)
    c = lit[0] * ext + np.array(m.diffuse) * (1 - ext * math.exp(-0.001 * 9.0))
    f = math.exp(-(m.fog_density * zc) ** 2)
    assert np.allclose(out, f * c + (1 - f) * np.array(m.fog_color), atol=TOL)


def test_fog_factor_values_of_the_notes():
    m = _model(attenuation=(0.0, 0.0, 0.0), color=(0.0, 0.0, 0.0), fog=Fog(0.1, (1.0, 1.0, 1.0)))
    lit = np.zeros((1, 3))
    for z, f in ((10.0, 0.37), (20.0, 0.018)):
        out = apply_water(lit, np.array([[0, 0, -1.0]]), np.zeros(3), np.array([z]), m)[0]
        assert abs((1 - out[0]) - f) < 0.005


def test_far_target_nearer_water_colour_and_red_fades_first():
    m = _model()  # UWSim's default attenuation (0.015, 0.0075, 0.005)
    near, far = _target(2.0, m), _target(10.0, m)
    water = np.array(m.fog_color)
    assert np.linalg.norm(far - water) < np.linalg.norm(near - water)
    # without fog (it treats all channels alike) red loses more than blue
    m0 = _model(fog=Fog(0.0, (0.0, 0.05, 0.3)))
    near, far = _target(2.0, m0), _target(10.0, m0)
    ext = np.exp(-2 * np.array(m0.attenuation) * 8.0)
    assert ext[0] < ext[1] < ext[2]
    assert far[0] / near[0] < far[2] / near[2]


def test_jerlov_limits():
    m = _model("jerlov")
    a, b = jerlov_coefficients(0.2)
    assert np.allclose(a, JERLOV_TABLE[0.2][0]) and np.allclose(b, JERLOV_TABLE[0.2][1])
    a1, _ = jerlov_coefficients(0.6)
    assert np.allclose(a1, (np.array(JERLOV_TABLE[0.2][0]) + JERLOV_TABLE[1.0][0]) / 2)
    eye = np.array([0.0, 0.0, -10.0])
    # zero distance: the direct signal, attenuated by the sun's path down to the point
    p = np.array([[0.0, 0.0, -10.0 + 1e-9]])
    out = apply_water(np.ones((1, 3)), p, eye, np.zeros(1), m)[0]
    assert np.allclose(out, np.exp(-(a + b) * (10.0 - 1e-9)), atol=1e-9)
    # infinite distance: the veiling light B = b/c E(h_eye), which is the background
    p = np.array([[0.0, 1e6, -10.0]])
    out = apply_water(np.ones((1, 3)), p, eye, np.zeros(1), m)[0]
    assert np.allclose(out, m.background(-10.0), atol=1e-12)
    assert np.allclose(m.background(-10.0), b / (a + b) * np.exp(-(a + b) * 10.0))
    # red is absorbed most: the deep background is blue-green
    bg = m.background(-10.0)
    assert bg[0] < bg[1] < bg[2]
    with pytest.raises(ValueError):
        jerlov_coefficients(1.5)


def test_clip_z_and_uint8():
    from uwscene.camera import perspective
    P = perspective(50.0, 4 / 3, 0.18, 2000.0)
    z = clip_z(np.array([-0.18, -2000.0]), P)
    w = np.array([0.18, 2000.0])
    assert np.allclose(z / w, [-1.0, 1.0])
    assert to_uint8(np.array([-0.1, 0.5, 1.2])).tolist() == [0, 128, 255]


def test_unknown_model_named():
    with pytest.raises(ValueError, match="uwsim, jerlov"):
        WaterModel(kind="fog")
