"""Buoyancy with freefloating's surface fall-off and hydrodynamic damping, for all links at once.

numpy arrays in, numpy arrays out; no DART. The paper's eq. (1)-(3) as freefloating_gazebo codes them
(docs/hydro.md, sections 3 and 4): per link, at its centre of buoyancy (CoB),

- buoyancy F_b = |g| m comp density * k along world +z, with k = 1 for d <= -r, 0 for d > r,
  cos(pi/4 (d/r + 1)) in between, d = z_cob - z_surface (a step at d = 0 when r = 0);
- damping tau = -(D_l nu + D_q nu |nu|) * density on nu = [R^T (v_origin - v_current); w_body]:
  the velocity of the link ORIGIN (Gazebo's WorldLinearVel), not of the CoB (the current has no
  angular part); the force part is applied at the CoB, the torque part is a pure torque.

Added mass (section 7): `added_mass_matrix`, its Coriolis term `added_mass_coriolis` and the
implicit correction force `added_mass_correction`, built from `added_mass_accumulate` (one
link's terms) and `solve_into`, which physics_kernels' general added-mass path calls per step
(its faster paths, for added mass on a free root, are held to this one by the tests).

`link_wrenches` evaluates all links of the world at once from stacked arrays ((n,3), (n,3,3)):
one call per step, compiled by numba (a project dependency) and called from physics_dart's
compiled step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uwscene.conventions import G_STD
from uwscene.kernels import as2, njit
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
    """
    n = R.shape[0]
    p_cob = np.empty((n, 3))
    force = np.empty((n, 3))
    torque = np.empty((n, 3))
    link_wrenches_into(R, p, v, w, cob, buoy, radius, lin, quad, current, surface_z, p_cob, force, torque)
    return p_cob, force, torque


def link_wrenches_into(R, p, v, w, cob, buoy, radius, lin, quad, current, surface_z, p_cob, force, torque):
    """`link_wrenches` into p_cob, force, torque (n,3) given: a plain loop over links with
    scalar temporaries, compiled by numba it costs well under a microsecond for a vehicle with
    its arm (the step calls it at 1 kHz; numpy's per-call overhead, or an allocation, would cost
    more than the arithmetic)."""
    n = R.shape[0]
    for i in range(n):
        for a in range(3):
            p_cob[i, a] = p[i, a] + (R[i, a, 0] * cob[i, 0] + R[i, a, 1] * cob[i, 1] + R[i, a, 2] * cob[i, 2])
        # the link origin's velocity relative to the water, as freefloating damps it (its
        # fluid plugin reads Gazebo's WorldLinearVel, the origin's, not the CoB's)
        vr0, vr1, vr2 = v[i, 0] - current[0], v[i, 1] - current[1], v[i, 2] - current[2]
        w0, w1, w2 = w[i, 0], w[i, 1], w[i, 2]
        # link frame: nu = R^T vr, w_body = R^T w; then the damping force and torque there
        nl = R[i, 0, 0] * vr0 + R[i, 1, 0] * vr1 + R[i, 2, 0] * vr2
        na = R[i, 0, 0] * w0 + R[i, 1, 0] * w1 + R[i, 2, 0] * w2
        fl0 = -(lin[i, 0] * nl + quad[i, 0] * nl * abs(nl))
        tl0 = -(lin[i, 3] * na + quad[i, 3] * na * abs(na))
        nl = R[i, 0, 1] * vr0 + R[i, 1, 1] * vr1 + R[i, 2, 1] * vr2
        na = R[i, 0, 1] * w0 + R[i, 1, 1] * w1 + R[i, 2, 1] * w2
        fl1 = -(lin[i, 1] * nl + quad[i, 1] * nl * abs(nl))
        tl1 = -(lin[i, 4] * na + quad[i, 4] * na * abs(na))
        nl = R[i, 0, 2] * vr0 + R[i, 1, 2] * vr1 + R[i, 2, 2] * vr2
        na = R[i, 0, 2] * w0 + R[i, 1, 2] * w1 + R[i, 2, 2] * w2
        fl2 = -(lin[i, 2] * nl + quad[i, 2] * nl * abs(nl))
        tl2 = -(lin[i, 5] * na + quad[i, 5] * na * abs(na))
        for a in range(3):
            force[i, a] = R[i, a, 0] * fl0 + R[i, a, 1] * fl1 + R[i, a, 2] * fl2
            torque[i, a] = R[i, a, 0] * tl0 + R[i, a, 1] * tl1 + R[i, a, 2] * tl2
        force[i, 2] += buoy[i] * _k(p_cob[i, 2] - surface_z, radius[i])


# compiled for the 1 kHz loop (physics_dart calls them from compiled code)
_k = njit(_k)
surface_factor = njit(surface_factor)
link_wrenches_into = njit(link_wrenches_into)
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


# ----------------------------------------------------------------------------- added mass
# docs/hydro.md, section 7. Called only for entities whose links carry <added_mass>, so that
# every other entity costs nothing extra; compiled like link_wrenches (below).

def added_mass_matrix(h: Hydro | None) -> np.ndarray | None:
    """M_A (6,6) of a link: its <added_mass> (row-major) times <density>, on nu = [v; w] of the
    CoB in the link frame (x y z roll pitch yaw); None when the link has no such tag."""
    if h is None or h.added_mass is None:
        return None
    return np.reshape(np.asarray(h.added_mass, float), (6, 6)) * h.density


def _neg_skew_into(C, r0, c0, a0, a1, a2):
    """C[r0:r0+3, c0:c0+3] = -S(a), S(a) x = a x x."""
    C[r0, c0 + 1], C[r0, c0 + 2] = a2, -a1
    C[r0 + 1, c0], C[r0 + 1, c0 + 2] = -a2, a0
    C[r0 + 2, c0], C[r0 + 2, c0 + 1] = a1, -a0


def added_mass_coriolis(MA: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C_A(nu) (6,6), the Coriolis-centripetal matrix of the added mass (Fossen's skew form).

    With [p; h] = M_A nu: C_A = [[0, -S(p)], [-S(p), -S(h)]], so C_A nu = [w x p; w x h + v x p]
    (Kirchhoff's equations in the body frame) and nu^T C_A nu = 0. The water's wrench on the
    body is -(M_A nu_dot + C_A(nu) nu); its moment with w = 0 is the Munk moment p x v.
    """
    ph = MA @ nu
    C = np.zeros((6, 6))
    _neg_skew_into(C, 0, 3, ph[0], ph[1], ph[2])
    _neg_skew_into(C, 3, 0, ph[0], ph[1], ph[2])
    _neg_skew_into(C, 3, 3, ph[3], ph[4], ph[5])
    return C


ACCUMULATE_WORK = 36        # added_mass_accumulate's scratch: six (6,) vectors


def added_mass_twist_into(J, dJ, dq, R, MA, current, v, nu, b, ph, cn) -> None:
    """One link's added-mass terms into the (6,) arrays given: v = J dq, the CoB's twist (v; w)
    in the link frame; nu = v - [R^T v_c; 0], relative to the water; b = dJ dq + [w x R^T v_c; 0]
    (so that nu_dot = J a + b: d/dt R^T v_c = -w x R^T v_c); ph = [p; h] = M_A nu; cn =
    C_A(nu) nu = [w x p; w x h + v x p]. J, dJ (6,n), dq (n,), R (3,3), MA (6,6), current (3,)."""
    n = dq.shape[0]
    for i in range(6):
        s0 = 0.0
        s1 = 0.0
        for j in range(n):
            s0 += J[i, j] * dq[j]
            s1 += dJ[i, j] * dq[j]
        v[i] = s0
        nu[i] = s0
        b[i] = s1
    cb0 = R[0, 0] * current[0] + R[1, 0] * current[1] + R[2, 0] * current[2]
    cb1 = R[0, 1] * current[0] + R[1, 1] * current[1] + R[2, 1] * current[2]
    cb2 = R[0, 2] * current[0] + R[1, 2] * current[1] + R[2, 2] * current[2]
    nu[0] -= cb0
    nu[1] -= cb1
    nu[2] -= cb2
    b[0] += nu[4] * cb2 - nu[5] * cb1
    b[1] += nu[5] * cb0 - nu[3] * cb2
    b[2] += nu[3] * cb1 - nu[4] * cb0
    for i in range(6):
        s0 = 0.0
        for j in range(6):
            s0 += MA[i, j] * nu[j]
        ph[i] = s0
    cn[0] = nu[4] * ph[2] - nu[5] * ph[1]
    cn[1] = nu[5] * ph[0] - nu[3] * ph[2]
    cn[2] = nu[3] * ph[1] - nu[4] * ph[0]
    cn[3] = nu[4] * ph[5] - nu[5] * ph[4] + nu[1] * ph[2] - nu[2] * ph[1]
    cn[4] = nu[5] * ph[3] - nu[3] * ph[5] + nu[2] * ph[0] - nu[0] * ph[2]
    cn[5] = nu[3] * ph[4] - nu[4] * ph[3] + nu[0] * ph[1] - nu[1] * ph[0]


def added_mass_accumulate(A: np.ndarray, r: np.ndarray, dq: np.ndarray, J: np.ndarray,
                          dJ: np.ndarray, R: np.ndarray, MA: np.ndarray, current: np.ndarray,
                          work: np.ndarray) -> None:
    """Add one link's added mass to the system A a = r, in place: A += J^T M_A J and
    r -= J^T (M_A b + C_A(nu) nu) (see added_mass_correction for J, dJ, R, nu and b).

    A (n,n), r (n,), dq (n,); J, dJ (6,n); R (3,3); MA (6,6); current (3,) world; work
    (>= ACCUMULATE_WORK + 6 n,) scratch, overwritten. Plain loops: compiled, these 6 x n products
    cost less than BLAS's dispatch (measured 10 us with `@`); no allocation (it runs per step).
    """
    n = dq.shape[0]
    nu, b, ph, cn, f = work[0:6], work[6:12], work[12:18], work[18:24], work[24:30]
    added_mass_twist_into(J, dJ, dq, R, MA, current, work[30:36], nu, b, ph, cn)
    for i in range(6):                             # M_A b + C_A(nu) nu
        s = 0.0
        for j in range(6):
            s += MA[i, j] * b[j]
        f[i] = s + cn[i]
    MJ = as2(work[ACCUMULATE_WORK:ACCUMULATE_WORK + 6 * n], 6, n)
    MJ[:, :] = 0.0
    for i in range(6):
        for m in range(6):
            if MA[i, m] != 0.0:
                for j in range(n):
                    MJ[i, j] += MA[i, m] * J[m, j]
    for i in range(n):
        for j in range(n):
            s = 0.0
            for m in range(6):
                s += J[m, i] * MJ[m, j]
            A[i, j] += s
        s = 0.0
        for m in range(6):
            s += J[m, i] * f[m]
        r[i] -= s


def solve_into(A: np.ndarray, r: np.ndarray, out: np.ndarray) -> None:
    """out (n,) = A^-1 r by Gaussian elimination with partial pivoting; A (n,n) and r (n,) are
    overwritten. For the few dofs of one entity: LAPACK's call overhead exceeds the work."""
    n = r.shape[0]
    for c in range(n):
        piv = c
        for i in range(c + 1, n):
            if abs(A[i, c]) > abs(A[piv, c]):
                piv = i
        if piv != c:
            for j in range(c, n):
                A[c, j], A[piv, j] = A[piv, j], A[c, j]
            r[c], r[piv] = r[piv], r[c]
        d = A[c, c]
        for i in range(c + 1, n):
            f = A[i, c] / d
            if f != 0.0:
                for j in range(c + 1, n):
                    A[i, j] -= f * A[c, j]
                r[i] -= f * r[c]
    for i in range(n - 1, -1, -1):
        s = r[i]
        for j in range(i + 1, n):
            s -= A[i, j] * out[j]
        out[i] = s / A[i, i]


def added_mass_correction(M: np.ndarray, rhs: np.ndarray, dq: np.ndarray, J: np.ndarray,
                          dJ: np.ndarray, R: np.ndarray, MA: np.ndarray,
                          current: np.ndarray) -> np.ndarray:
    """Generalized force (n,) that makes an explicit solver (M a = rhs + tau_extra) return the
    acceleration with added mass, solved implicitly (no finite-difference acceleration).

    M (n,n), rhs (n,): the solver's own system for the entity, M a = rhs (rhs = tau - c - ...);
    dq (n,) its velocities. Per link with added mass (k of them): J, dJ (k,6,n) its Jacobian at
    the CoB in the link frame, rows [v; w], and its time derivative; R (k,3,3) its rotation;
    MA (k,6,6); current (3,) world. nu = J dq - [R^T v_c; 0] is the CoB's velocity relative to
    the water and nu_dot = J a + b with b = dJ dq + [w x R^T v_c; 0]; then
    (M + sum J^T M_A J) a = rhs - sum J^T (M_A b + C_A(nu) nu), and tau_extra = M a - rhs.
    physics_kernels._general_added_mass_forces is the same per-step computation on the world's
    buffers.
    """
    A = M.copy()
    r = rhs.copy()
    work = np.empty(ACCUMULATE_WORK + 6 * rhs.shape[0])
    for i in range(J.shape[0]):
        added_mass_accumulate(A, r, dq, J[i], dJ[i], R[i], MA[i], current, work)
    a = np.empty(rhs.shape[0])
    solve_into(A, r, a)
    return M @ a - rhs


_neg_skew_into = njit(_neg_skew_into)
added_mass_coriolis = njit(added_mass_coriolis)
added_mass_twist_into = njit(added_mass_twist_into)
added_mass_accumulate = njit(added_mass_accumulate)
solve_into = njit(solve_into)
added_mass_correction = njit(added_mass_correction)
