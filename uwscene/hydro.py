"""Buoyancy with freefloating's surface fall-off and hydrodynamic damping, vectorized over links.

Pure numpy (no DART). The paper's eq. (1)-(3) as freefloating_gazebo codes them
(notes/freefloating-gazebo.md section 2): per link, at its centre of buoyancy (CoB),

- buoyancy F_b = |g| m comp density * k along world +z, with k = 1 for d <= -r, 0 for d > r,
  cos(pi/4 (d/r + 1)) in between, d = z_cob - z_surface (a step at d = 0 when r = 0);
- damping tau = -(D_l nu + D_q nu |nu|) * density on nu = [R^T (v_cob - v_current); w_body]
  (the current has no angular part), force part applied at the CoB, torque part about it.

Added mass is parsed (robot.Hydro.added_mass) but not simulated: physics_dart warns.

`link_wrenches` is written with plain array expressions so that the same source runs as numpy
and, inside the physics step, compiled by numba (`link_wrenches_jit`): one evaluation per step
for all links of the world.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uwscene.robot import Hydro

G_STD = 9.81


def surface_factor(d: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Buoyancy fall-off k(d, r) (n,): 1 deep under, 0 above, cosine in |d| < r; step when r = 0.

    d (n,) = z_cob - z_surface (m, > 0 above the surface); r (n,) limit radius (m, >= 0).
    """
    rs = np.where(r > 0.0, r, 1.0)
    k = np.cos(np.pi / 4.0 * (d / rs + 1.0))
    k = np.where(d <= -r, 1.0, k)
    k = np.where(d > r, 0.0, k)
    return k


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
    """
    rc = (R * cob[:, None, :]).sum(axis=2)                 # R cob, world
    p_cob = p + rc
    k = surface_factor(p_cob[:, 2] - surface_z, radius)
    # v_cob = v + w x (R cob), relative to the water
    vr = np.empty_like(v)
    vr[:, 0] = v[:, 0] + w[:, 1] * rc[:, 2] - w[:, 2] * rc[:, 1] - current[0]
    vr[:, 1] = v[:, 1] + w[:, 2] * rc[:, 0] - w[:, 0] * rc[:, 2] - current[1]
    vr[:, 2] = v[:, 2] + w[:, 0] * rc[:, 1] - w[:, 1] * rc[:, 0] - current[2]
    nu_l = (R * vr[:, :, None]).sum(axis=1)                # R^T vr, link frame
    nu_a = (R * w[:, :, None]).sum(axis=1)                 # R^T w
    f_l = -(lin[:, :3] * nu_l + quad[:, :3] * nu_l * np.abs(nu_l))
    t_l = -(lin[:, 3:] * nu_a + quad[:, 3:] * nu_a * np.abs(nu_a))
    force = (R * f_l[:, None, :]).sum(axis=2)
    force[:, 2] += buoy * k
    torque = (R * t_l[:, None, :]).sum(axis=2)
    return p_cob, force, torque


try:  # numba compiles the same source for the 1 kHz loop; plain numpy otherwise
    import numba as _numba
    surface_factor = _numba.njit(cache=True)(surface_factor)  # link_wrenches calls it by name
    link_wrenches_jit = _numba.njit(cache=True)(link_wrenches)
except ImportError:  # pragma: no cover
    _numba = None
    link_wrenches_jit = link_wrenches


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
