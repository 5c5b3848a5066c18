"""Rotations and rigid transforms of the scene and URDF conventions: the ONLY home of this math.

numpy only (no scipy): `uwscene check|sync` start fast; tests compare every function with
scipy's Rotation. Orders: "urdf" R = Rz(y) Ry(p) Rx(r) (URDF, UWSim objects, sensors and
cameras); "vehicle" R = Rx(r) Ry(p) Rz(y) (UWSim vehicles and simParams offsetr:
docs/frames.md, section 3). Quaternions are (x, y, z, w).

The scalar functions (`shepperd_into`, `matrix_rpy`, `axis_angle_into`, `quat_to_rpy`,
`rpy_to_quat`, `orientation_error`, `rotate_inverse`) and the array loops over them
(`quaternions_into`, `relative_poses_into`) are plain math on floats and arrays, so
`uwscene.kernels` compiles these same functions once for the 1 kHz loop; here they serve the
Python callers (and importing this module does not load numba).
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


def matrix_rpy(m) -> tuple[float, float, float]:
    """(r, p, y) with rpy_rotation(rpy, "urdf") == m (3,3); pitch in [-pi/2, pi/2], yaw 0 at
    gimbal lock. Scalar (compiled as kernels.matrix_rpy); pitch from atan2, which stays accurate
    near +-pi/2 where asin loses digits."""
    p = math.atan2(-m[2, 0], math.sqrt(m[0, 0] * m[0, 0] + m[1, 0] * m[1, 0]))
    if abs(m[2, 0]) < 1.0 - 1e-12:
        return math.atan2(m[2, 1], m[2, 2]), p, math.atan2(m[1, 0], m[0, 0])
    return math.atan2(-m[1, 2], m[1, 1]), p, 0.0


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


def quaternions_into(m, out) -> None:
    """out (n,4) = the quaternions (x, y, z, w), w >= 0, of the rotations m (n,3,3)
    (`shepperd_into` of each; compiled as kernels.quaternions_into)."""
    for i in range(m.shape[0]):
        shepperd_into(m[i], out[i])


def relative_poses_into(parents, children, out) -> None:
    """out (n,7) = translation and quaternion (x, y, z, w) of parents[i]^-1 children[i], for
    rigid (n,4,4) transforms (the transpose inverts the rotation; compiled as
    kernels.relative_poses_into)."""
    r = np.empty((3, 3))
    for i in range(parents.shape[0]):
        P, C = parents[i], children[i]
        for a in range(3):
            out[i, a] = (P[0, a] * (C[0, 3] - P[0, 3]) + P[1, a] * (C[1, 3] - P[1, 3])
                         + P[2, a] * (C[2, 3] - P[2, 3]))
            for b in range(3):
                r[a, b] = P[0, a] * C[0, b] + P[1, a] * C[1, b] + P[2, a] * C[2, b]
        shepperd_into(r, out[i, 3:7])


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


def axis_angle_into(k0: float, k1: float, k2: float, th: float, out) -> None:
    """out (3,3) = rotation by th (rad) about the unit axis (k0, k1, k2) (Rodrigues). Scalar."""
    s, c = math.sin(th), math.cos(th)
    t = 1.0 - c
    out[0, 0] = c + k0 * k0 * t
    out[0, 1] = k0 * k1 * t - k2 * s
    out[0, 2] = k0 * k2 * t + k1 * s
    out[1, 0] = k1 * k0 * t + k2 * s
    out[1, 1] = c + k1 * k1 * t
    out[1, 2] = k1 * k2 * t - k0 * s
    out[2, 0] = k2 * k0 * t - k1 * s
    out[2, 1] = k2 * k1 * t + k0 * s
    out[2, 2] = c + k2 * k2 * t


def quat_to_rpy(qx: float, qy: float, qz: float, qw: float) -> tuple[float, float, float]:
    """Unit quaternion -> URDF roll, pitch, yaw (R = Rz Ry Rx). Scalar."""
    r21 = 2.0 * (qy * qz + qw * qx)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    r20 = 2.0 * (qx * qz - qw * qy)
    r10 = 2.0 * (qx * qy + qw * qz)
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    return math.atan2(r21, r22), math.asin(max(-1.0, min(1.0, -r20))), math.atan2(r10, r00)


def rpy_to_quat(r: float, p: float, y: float) -> tuple[float, float, float, float]:
    """URDF roll, pitch, yaw -> quaternion of Rz(y) Ry(p) Rx(r); NaN in, NaN out. Scalar."""
    cr, sr = math.cos(0.5 * r), math.sin(0.5 * r)
    cp, sp = math.cos(0.5 * p), math.sin(0.5 * p)
    cy, sy = math.cos(0.5 * y), math.sin(0.5 * y)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def orientation_error(x1: float, y1: float, z1: float, w1: float,
                      x2: float, y2: float, z2: float, w2: float) -> tuple[float, float, float]:
    """Rotation vector (rad, in frame 1) of R(q1)^T R(q2), the shorter way; unit quaternions.
    Scalar."""
    # conj(q1) * q2
    w = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    x = w1 * x2 - x1 * w2 - y1 * z2 + z1 * y2
    y = w1 * y2 + x1 * z2 - y1 * w2 - z1 * x2
    z = w1 * z2 - x1 * y2 + y1 * x2 - z1 * w2
    if w < 0.0:  # shortest rotation
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return 2.0 * x, 2.0 * y, 2.0 * z
    k = 2.0 * math.atan2(s, w) / s
    return k * x, k * y, k * z


def rotate_inverse(qx: float, qy: float, qz: float, qw: float,
                   vx: float, vy: float, vz: float) -> tuple[float, float, float]:
    """R(q)^T v for a unit quaternion q and a vector v. Scalar."""
    ux, uy, uz, w = -qx, -qy, -qz, qw
    tx = 2.0 * (uy * vz - uz * vy)
    ty = 2.0 * (uz * vx - ux * vz)
    tz = 2.0 * (ux * vy - uy * vx)
    return (vx + w * tx + uy * tz - uz * ty, vy + w * ty + uz * tx - ux * tz,
            vz + w * tz + ux * ty - uy * tx)
