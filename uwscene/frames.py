"""Rotations and rigid transforms of the scene and URDF conventions, in plain numpy.

One home for the frame math that scene, robot, sync and the renderer share. numpy only (no
scipy): `uwscene check|sync` start fast; tests compare every function with scipy's Rotation.
Orders: "urdf" R = Rz(y) Ry(p) Rx(r) (URDF, UWSim objects, sensors and cameras); "vehicle"
R = Rx(r) Ry(p) Rz(y) (UWSim vehicles and simParams offsetr): docs/frames.md, section 3.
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


def shepperd_into(m, out) -> None:
    """out (4,) = unit quaternion (x, y, z, w), w >= 0, of the rotation m (3,3): Shepperd's method
    (the largest of the four diagonal candidates, for stability). Plain math on scalars, so
    `uwscene.kernels` compiles this same function for the loops."""
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr >= m[0, 0] and tr >= m[1, 1] and tr >= m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + tr)
        x, y, z, w = (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s
    elif m[0, 0] >= m[1, 1] and m[0, 0] >= m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        x, y, z, w = 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s
    elif m[1, 1] >= m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        x, y, z, w = (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        x, y, z, w = (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        n = -n
    out[0], out[1], out[2], out[3] = x / n, y / n, z / n, w / n


def matrix_quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w), w >= 0, of a (3,3) rotation (Shepperd's method)."""
    out = np.empty(4)
    shepperd_into(np.asarray(R, dtype=float), out)
    return (float(out[0]), float(out[1]), float(out[2]), float(out[3]))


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
