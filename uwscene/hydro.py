"""Buoyancy with freefloating's surface fall-off and hydrodynamic damping, for all links at once.

numpy arrays in, numpy arrays out; no DART. The paper's eq. (1)-(3) as freefloating_gazebo codes them
(docs/hydro.md, sections 3 and 4): per link, at its centre of buoyancy (CoB),

- buoyancy F_b = |g| m comp density * k along world +z, with k = 1 for d <= -r, 0 for d > r,
  cos(pi/4 (d/r + 1)) in between, d = z_cob - z_surface (a step at d = 0 when r = 0);
- damping tau = -(D_l nu + D_q nu |nu|) * density on nu = [R^T (v_origin - v_current); w_body]:
  the velocity of the link ORIGIN (Gazebo's WorldLinearVel), not of the CoB (the current has no
  angular part); the force part is applied at the CoB, the torque part is a pure torque.

Added mass is parsed (robot.Hydro.added_mass) but not simulated: physics_dart warns.

`link_wrenches` evaluates all links of the world at once from stacked arrays ((n,3), (n,3,3)):
one call per step, compiled by numba (a project dependency) and called from physics_dart's
compiled step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uwscene.conventions import G_STD
from uwscene.kernels import njit
from uwscene.robot import Hydro


def _k(d: float, r: float) -> float:
    """Fall-off of one link (see surface_factor); r = 0 is a step at the surface (k = 1 at d = 0)."""
    if d <= -r:
        return 1.0
    if d > r:
        return 0.0
    return math.cos(math.pi / 4.0 * (d / r + 1.0))


def surface_factor(d: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Buoyancy fall-off k(d, r) (n,): 1 deep under, 0 above, cosine in |d| < r; step when r = 0.

    d (n,) = z_cob - z_surface (m, > 0 above the surface); r (n,) limit radius (m, >= 0).
    """
    out = np.empty(d.shape[0])
    for i in range(d.shape[0]):
        out[i] = _k(d[i], r[i])
    return out


def link_wrenches(R: np.ndarray, p: np.ndarray, v: np.ndarray, w: np.ndarray,
                  cob: np.ndarray, buoy: np.ndarray, radius: np.ndarray,
                  lin: np.ndarray, quad: np.ndarray, current: np.ndarray,
                  surface_z: float):
    """Hydro wrenches of n links, all world frame.

    R (n,3,3) link rotations, p (n,3) link origins, v (n,3) linear velocities of the link
    origins, w (n,3) angular velocities; cob (n,3) CoB in the link frame; buoy (n,) = |g| m
    comp density (N); radius (n,) fall-off radius (m); lin, quad (n,6) damping already scaled
    by density, on (x y z roll pitch yaw) of the link frame; current (3,) world m/s.
    Returns (p_cob (n,3), force (n,3) applied at p_cob, torque (n,3)).

    A plain loop over links: compiled by numba it costs well under a microsecond for a vehicle
    with its arm, where numpy's per-call overhead would cost tens.
    """
    n = R.shape[0]
    p_cob = np.empty((n, 3))
    force = np.empty((n, 3))
    torque = np.empty((n, 3))
    rc = np.empty(3)
    vr = np.empty(3)
    fl = np.empty(3)
    tl = np.empty(3)
    for i in range(n):
        for a in range(3):
            rc[a] = R[i, a, 0] * cob[i, 0] + R[i, a, 1] * cob[i, 1] + R[i, a, 2] * cob[i, 2]
            p_cob[i, a] = p[i, a] + rc[a]
        # the link origin's velocity relative to the water, as freefloating damps it (its
        # fluid plugin reads Gazebo's WorldLinearVel, the origin's, not the CoB's)
        for a in range(3):
            vr[a] = v[i, a] - current[a]
        for a in range(3):   # link frame: nu = R^T vr, w_body = R^T w
            nl = R[i, 0, a] * vr[0] + R[i, 1, a] * vr[1] + R[i, 2, a] * vr[2]
            na = R[i, 0, a] * w[i, 0] + R[i, 1, a] * w[i, 1] + R[i, 2, a] * w[i, 2]
            fl[a] = -(lin[i, a] * nl + quad[i, a] * nl * abs(nl))
            tl[a] = -(lin[i, 3 + a] * na + quad[i, 3 + a] * na * abs(na))
        for a in range(3):
            force[i, a] = R[i, a, 0] * fl[0] + R[i, a, 1] * fl[1] + R[i, a, 2] * fl[2]
            torque[i, a] = R[i, a, 0] * tl[0] + R[i, a, 1] * tl[1] + R[i, a, 2] * tl[2]
        force[i, 2] += buoy[i] * _k(p_cob[i, 2] - surface_z, radius[i])
    return p_cob, force, torque


# compiled for the 1 kHz loop (physics_dart calls them from compiled code)
_k = njit(_k)
surface_factor = njit(surface_factor)
link_wrenches = njit(link_wrenches)


@dataclass(frozen=True)
class HydroParams:
    """Per-link hydro parameters stacked for `link_wrenches` (n links)."""
    cob: np.ndarray       # (n,3) link frame
    buoy: np.ndarray      # (n,) |g| m comp density, N
    radius: np.ndarray    # (n,)
    lin: np.ndarray       # (n,6) density-scaled
    quad: np.ndarray      # (n,6) density-scaled

    @staticmethod
    def stack(items: list[tuple[Hydro | None, float]], gravity: float = G_STD) -> "HydroParams":
        """From (hydro tags or None, link mass kg) per link; None gives a link with no hydro."""
        n = len(items)
        cob = np.zeros((n, 3))
        buoy = np.zeros(n)
        radius = np.zeros(n)
        lin = np.zeros((n, 6))
        quad = np.zeros((n, 6))
        for i, (h, mass) in enumerate(items):
            if h is None:
                continue
            cob[i] = h.cob
            buoy[i] = gravity * mass * h.compensation * h.density
            radius[i] = h.limit_radius
            lin[i] = np.asarray(h.linear, float) * h.density
            quad[i] = np.asarray(h.quadratic, float) * h.density
        return HydroParams(cob, buoy, radius, lin, quad)
