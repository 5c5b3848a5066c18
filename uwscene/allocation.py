"""Thruster allocation: the matrix T, controllable axes, T+ and the saturation of the paper's eq. 4/5.

Frames: T (6, n_fixed) maps fixed-thruster efforts u (N) to the wrench [f; tau] in the base-link
frame, torques about the base-link ORIGIN (where the maps are written and where the physics
applies the wrench; freefloating applies it at the CoG, which is a bug not copied here).
Steering thrusters (on a moving link) are not allocated: they are driven directly (thruster mode).
Pure numpy, no DART import.
"""
from __future__ import annotations

import numpy as np

from .robot import RobotSpec, thruster_matrix

AXES: tuple[str, ...] = ("x", "y", "z", "roll", "pitch", "yaw")
ZERO_THRESHOLD = 0.07      # freefloating's threshold: |T_ij| below it is treated as 0
MODES = ("scale", "saturate")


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
        if mode not in MODES:
            raise ValueError(f"allocation mode '{mode}' unknown (expected one of {', '.join(MODES)})")
        self.mode = mode
        fixed = [t for t in robot.thrusters if t.kind == "fixed"]
        self.names: tuple[str, ...] = tuple(t.name for t in fixed)
        n = len(fixed)
        self.T_raw = thruster_matrix(robot)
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
        self._pinv6 = np.zeros((n, 6))
        if rows:
            self._pinv6[:, self.rows] = self.pinv
        self._inv_umax = 1.0 / self.umax if n else self.umax
        self._load_scale = 100.0 * self._inv_umax

    @property
    def n(self) -> int:
        return len(self.names)

    def allocate(self, wrench_des) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """wrench_des (6,) [f; tau] body frame -> (u (n,) N, wrench (6,) = T_raw u, load (n,) %).

        Components on uncontrollable axes are dropped. `load` is the signed 100 u / umax.
        """
        u = self._pinv6 @ wrench_des
        return self._finish(u)

    def apply_direct(self, efforts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Direct efforts (n,) (thruster mode): clip each to +-umax -> (u, wrench, load)."""
        u = np.minimum(np.maximum(np.asarray(efforts, dtype=float), -self.umax), self.umax)
        return u, self.T_raw @ u, u * self._load_scale

    def _finish(self, u: np.ndarray):
        if self.mode == "saturate":                      # eq. 4: clip each thruster
            u = np.minimum(np.maximum(u, -self.umax), self.umax)
        elif u.size:                                     # eq. 5: scale all when any saturates
            ratio = (np.abs(u) * self._inv_umax).max()
            if ratio > 1.0:
                u = u / ratio
        return u, self.T_raw @ u, u * self._load_scale
