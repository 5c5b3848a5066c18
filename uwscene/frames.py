"""Rotations and rigid transforms of the scene and URDF conventions, in plain numpy.

One home for the frame math that scene, robot, sync and the renderer share. numpy only (no
scipy): `uwscene check|sync` start fast; tests compare every function with scipy's Rotation.
Orders: "urdf" R = Rz(y) Ry(p) Rx(r) (URDF, UWSim objects, sensors and cameras); "vehicle"
R = Rx(r) Ry(p) Rz(y) (UWSim vehicles and simParams offsetr; notes/uwsim-scene-format.md s. 5).
"""
from __future__ import annotations

import math

import numpy as np


def axis_rotation(axis: int, angle: float) -> np.ndarray:
    """(3,3) rotation by `angle` (rad) about axis 0 (x), 1 (y) or 2 (z)."""
    c, s = math.cos(angle), math.sin(angle)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def rpy_rotation(rpy, order: str = "urdf") -> np.ndarray:
    """(3,3) rotation of (r, p, y): order "urdf" R = Rz(y) Ry(p) Rx(r) (URDF, UWSim objects),
    "vehicle" R = Rx(r) Ry(p) Rz(y) (UWSim vehicles and simParams offsetr)."""
    rx, ry, rz = (axis_rotation(k, float(a)) for k, a in enumerate(rpy))
    if order == "urdf":
        return rz @ ry @ rx
    if order == "vehicle":
        return rx @ ry @ rz
    raise ValueError(f"order '{order}' (expected urdf or vehicle)")


def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """(r, p, y) with rpy_rotation(rpy, "urdf") == R (3,3); pitch in [-pi/2, pi/2], yaw 0 at
    gimbal lock."""
    R = np.asarray(R, dtype=float)
    p = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(R[2, 0]) < 1.0 - 1e-12:
        return math.atan2(R[2, 1], R[2, 2]), p, math.atan2(R[1, 0], R[0, 0])
    return math.atan2(-R[1, 2], R[1, 1]), p, 0.0


def matrix_quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w), w >= 0, of a (3,3) rotation (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    k = int(np.argmax([tr, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        w = math.sqrt(1.0 + tr) / 2.0
        q = ((R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w), w)
    else:
        i = k - 1
        j, m = (i + 1) % 3, (i + 2) % 3
        v = [0.0, 0.0, 0.0]
        v[i] = math.sqrt(max(0.0, 1.0 + R[i, i] - R[j, j] - R[m, m])) / 2.0
        v[j] = (R[j, i] + R[i, j]) / (4 * v[i])
        v[m] = (R[m, i] + R[i, m]) / (4 * v[i])
        q = (v[0], v[1], v[2], (R[m, j] - R[j, m]) / (4 * v[i]))
    n = math.sqrt(sum(c * c for c in q))
    sign = -1.0 if q[3] < 0 else 1.0
    return tuple(sign * c / n for c in q)  # type: ignore[return-value]


def homogeneous(R: np.ndarray, t) -> np.ndarray:
    """(4,4) transform from a (3,3) rotation and a (3,) translation."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def quaternion_matrix(q_xyzw) -> np.ndarray:
    """(3,3) rotation of a quaternion (x, y, z, w), normalised first."""
    x, y, z, w = np.asarray(q_xyzw, dtype=float) / np.linalg.norm(q_xyzw)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
