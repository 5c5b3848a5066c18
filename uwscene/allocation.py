"""Thruster allocation: the matrix T, controllable axes, T+ and the saturation of the paper's eq. 4/5.

Frames: T (6, n_fixed) maps fixed-thruster efforts u (N) to the wrench [f; tau] in the base-link
frame, torques about the base-link ORIGIN (where the maps are written and where the physics
applies the wrench; freefloating applies it at the CoG, which is a bug not copied here).
Steering thrusters (on a moving link) are not allocated: they are driven directly (thruster mode).
Pure numpy + numba (no DART): `allocate_into` / `direct_into` are the one implementation of eq.
4/5, called by `Allocator` from Python and by the controller's compiled tick (pid.py).
"""
from __future__ import annotations

import numpy as np

from .conventions import ALLOCATION_MODES, AXES
from .kernels import njit
from .robot import RobotSpec, thruster_matrix

ZERO_THRESHOLD = 0.07      # freefloating's threshold: |T_ij| below it is treated as 0

@njit
def _finish_into(T_raw, umax, u, wrench, load):
    """wrench (6,) = T_raw (6,n) u (n,); load (n,) = signed 100 u / umax."""
    n = u.shape[0]
    for a in range(6):
        s = 0.0
        for j in range(n):
            s += T_raw[a, j] * u[j]
        wrench[a] = s
    for j in range(n):
        load[j] = 100.0 * u[j] / umax[j]


@njit
def allocate_into(pinv6, T_raw, umax, scale, wrench_des, u, wrench, load):
    """u (n,) = pinv6 (n,6) wrench_des (6,), then eq. 5 (`scale` true: all scaled by
    min_i umax_i / |u_i| when any saturates) or eq. 4 (clip each to +-umax); fills wrench, load."""
    n = u.shape[0]
    ratio = 0.0
    for j in range(n):
        s = 0.0
        for a in range(6):
            s += pinv6[j, a] * wrench_des[a]
        u[j] = s
        r = abs(s) / umax[j]
        if r > ratio:
            ratio = r
    if scale:
        if ratio > 1.0:
            for j in range(n):
                u[j] = u[j] / ratio
    else:
        for j in range(n):
            u[j] = min(max(u[j], -umax[j]), umax[j])
    _finish_into(T_raw, umax, u, wrench, load)


@njit
def direct_into(T_raw, umax, efforts, u, wrench, load):
    """Thruster mode: u (n,) = efforts (n,) clipped to +-umax; fills wrench, load."""
    for j in range(u.shape[0]):
        u[j] = min(max(efforts[j], -umax[j]), umax[j])
    _finish_into(T_raw, umax, u, wrench, load)


class Allocator:
    """Maps a desired body wrench to fixed-thruster efforts (paper eq. 4 or 5).

    Attributes:
      names: fixed thruster names, in the robot's thruster order.
      T_raw (6, n): the maps as written (the wrench the thrusters physically apply).
      T (6, n): T_raw with |entries| < 0.07 zeroed, used for the allocation.
      umax (n,): max |effort| per thruster (N).
      controllable (6,) bool: axes with a non-zero row, kept while T restricted to them has
        full row rank (greedily in the order x y z roll pitch yaw).
      axes: names of the controllable axes.
      max_wrench (6,): sum_j umax_j |T_aj| per axis (N or N m).
      pinv (n, k): Moore-Penrose pseudo-inverse (SVD) of T restricted to the k controllable rows.
    """

    def __init__(self, robot: RobotSpec, mode: str = "scale"):
        if mode not in ALLOCATION_MODES:
            raise ValueError(f"allocation mode '{mode}' unknown (expected one of "
                             f"{', '.join(ALLOCATION_MODES)})")
        self.mode = mode
        fixed = [t for t in robot.thrusters if t.kind == "fixed"]
        self.names: tuple[str, ...] = tuple(t.name for t in fixed)
        n = len(fixed)
        self.T_raw = np.ascontiguousarray(thruster_matrix(robot))
        self.T = np.where(np.abs(self.T_raw) < ZERO_THRESHOLD, 0.0, self.T_raw)
        self.umax = np.array([t.effort for t in fixed], dtype=float)
        self.max_wrench = np.abs(self.T) @ self.umax if n else np.zeros(6)
        rows: list[int] = []
        for a in range(6):
            if not np.any(self.T[a]):
                continue
            trial = rows + [a]
            if np.linalg.matrix_rank(self.T[trial]) == len(trial):
                rows = trial
        self.controllable = np.zeros(6, dtype=bool)
        self.controllable[rows] = True
        self.rows = np.array(rows, dtype=int)
        self.axes: tuple[str, ...] = tuple(AXES[a] for a in rows)
        self.pinv = (np.linalg.pinv(self.T[self.rows]) if rows else np.zeros((n, 0)))
        # full-size (n, 6) inverse with zero columns for the uncontrollable axes: one matmul a tick
        self.pinv6 = np.zeros((n, 6))
        if rows:
            self.pinv6[:, self.rows] = self.pinv

    @property
    def n(self) -> int:
        return len(self.names)

    def allocate(self, wrench_des) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """wrench_des (6,) [f; tau] body frame -> (u (n,) N, wrench (6,) = T_raw u, load (n,) %).

        Components on uncontrollable axes are dropped. `load` is the signed 100 u / umax.
        """
        u, wrench, load = np.empty(self.n), np.empty(6), np.empty(self.n)
        allocate_into(self.pinv6, self.T_raw, self.umax, self.mode == "scale",
                      np.asarray(wrench_des, dtype=float), u, wrench, load)
        return u, wrench, load

    def apply_direct(self, efforts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Direct efforts (n,) (thruster mode): clip each to +-umax -> (u, wrench, load)."""
        u, wrench, load = np.empty(self.n), np.empty(6), np.empty(self.n)
        direct_into(self.T_raw, self.umax, np.asarray(efforts, dtype=float), u, wrench, load)
        return u, wrench, load
