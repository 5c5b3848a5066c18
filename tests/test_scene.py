"""Scene model: frames, parse/write round trip, bad input (uwscene.scene)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from uwscene.scene import (SimParams, quat_to_matrix, quat_xyzw, rpy_from_matrix, scene_to_world,
                           transform, urdf_rotation, vehicle_rotation)

TOL_ROT = 1e-12   # rotation matrix entries, exact trigonometry up to rounding
H = math.pi / 2


# --- frames: hand-computed cases -------------------------------------------------------------

def test_vehicle_rotation_order():
    # Rx(90) Rz(90): Rz(90) = [[0,-1,0],[1,0,0],[0,0,1]], Rx(90) = [[1,0,0],[0,0,-1],[0,1,0]]
    expect = np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]], float)
    assert np.allclose(vehicle_rotation((H, 0, H)), expect, atol=TOL_ROT)


def test_urdf_rotation_order():
    # Rz(90) Rx(90) = [[0,0,1],[1,0,0],[0,1,0]]
    expect = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)
    assert np.allclose(urdf_rotation((H, 0, H)), expect, atol=TOL_ROT)
    # pitch alone: Ry(90) maps x to -z
    assert np.allclose(urdf_rotation((0, H, 0)) @ [1, 0, 0], [0, 0, -1], atol=TOL_ROT)


def test_roll_pi_flips_yaw_between_orders():
    # notes section 5: with roll = pi, the vehicle order equals URDF order with yaw negated
    y = 0.7
    assert np.allclose(vehicle_rotation((math.pi, 0, y)), urdf_rotation((math.pi, 0, -y)),
                       atol=TOL_ROT)


def test_scene_to_world_ned_offset():
    # offsetr (pi, 0, -pi/2): Rx(pi) Rz(-pi/2) = [[0,1,0],[1,0,0],[0,0,-1]] (NED scene -> ENU world)
    T = scene_to_world(SimParams(offsetp=(1.0, 2.0, 3.0), offsetr=(math.pi, 0.0, -H)))
    expect = np.array([[0, 1, 0, 1], [1, 0, 0, 2], [0, 0, -1, 3], [0, 0, 0, 1]], float)
    assert np.allclose(T, expect, atol=TOL_ROT)
    assert np.allclose(T @ [1, 0, 0, 1], [1, 3, 3, 1], atol=TOL_ROT)   # north -> +y (east-north-up)
    assert np.allclose(scene_to_world(SimParams()), np.eye(4))


def test_quaternion_helpers():
    # a rotation of 90 deg about z: q = (0, 0, sin 45, cos 45)
    q = quat_xyzw(urdf_rotation((0, 0, H)))
    s = math.sqrt(0.5)
    assert np.allclose(q, (0, 0, s, s), atol=TOL_ROT)
    assert quat_xyzw(urdf_rotation((0, 0, math.pi * 0.999)))[3] >= 0
    assert np.allclose(quat_to_matrix((0, 0, 2 * s, 2 * s)), urdf_rotation((0, 0, H)), atol=TOL_ROT)
    assert np.allclose(rpy_from_matrix(urdf_rotation((0.1, -0.2, 0.3))), (0.1, -0.2, 0.3), atol=1e-12)
    T = transform(urdf_rotation((0, 0, H)), (1, 2, 3))
    assert np.allclose(T @ [1, 0, 0, 1], [1, 3, 3, 1], atol=TOL_ROT)
