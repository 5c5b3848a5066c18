"""The compiled dynamics of PhysicsWorld's step (numba): forward kinematics of every body, hydro
projected onto generalized forces, the inputs' part, divergence check, one entity's state.

No DART: these kernels read and write the packed buffers physics_dart fills from DART once per
step, so they are tested without dartpy (tests/test_physics_kernels.py).
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from uwscene import hydro as _hydro
from uwscene import kernels as _kernels
from uwscene.layouts import JOINTS, POSITION, QUATERNION_XYZW, RPY, V_BODY, V_WORLD, W_BODY, W_WORLD

FREE, REVOLUTE, PRISMATIC, WELD = 0, 1, 2, 3     # joint type codes of a body's parent joint

# an entity's handle (int64): [entity index, root body, nj, then the joint dofs (nj)]
H_ENTITY, H_BODY, H_NJ, H_DOFS = 0, 1, 2, 3

_njit = _kernels.njit
_as2, _as3, _borrow = _kernels.as2, _kernels.as3, _kernels.borrow
_shepperd = _kernels.shepperd
_axis_angle = _kernels.axis_angle
_matrix_rpy = _kernels.matrix_rpy


# ----------------------------------------------------------------------------- compiled step
@_njit
def _mul33(A, B, out):
    """out = A @ B for (3,3) arrays (BLAS dispatch costs more than the product at this size)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@_njit
def _matvec(A, x, out):
    """out (3,) = A (3,3) @ x (3,)."""
    for i in range(3):
        out[i] = A[i, 0] * x[0] + A[i, 1] * x[1] + A[i, 2] * x[2]


@_njit
def _project(b, point, f, tau, par, jtype, dof, ax, R, p, gen):
    """Add the world wrench (force f at world point, pure torque tau) on body b to gen (J^T w)."""
    a = b
    while a >= 0:
        jt = jtype[a]
        d = dof[a]
        if jt == REVOLUTE or jt == PRISMATIC:
            z0 = R[a, 0, 0] * ax[a, 0] + R[a, 0, 1] * ax[a, 1] + R[a, 0, 2] * ax[a, 2]  # world axis
            z1 = R[a, 1, 0] * ax[a, 0] + R[a, 1, 1] * ax[a, 1] + R[a, 1, 2] * ax[a, 2]
            z2 = R[a, 2, 0] * ax[a, 0] + R[a, 2, 1] * ax[a, 1] + R[a, 2, 2] * ax[a, 2]
            if jt == PRISMATIC:
                gen[d] += z0 * f[0] + z1 * f[1] + z2 * f[2]
            else:
                rx = point[0] - p[a, 0]
                ry = point[1] - p[a, 1]
                rz = point[2] - p[a, 2]
                m0 = tau[0] + ry * f[2] - rz * f[1]
                m1 = tau[1] + rz * f[0] - rx * f[2]
                m2 = tau[2] + rx * f[1] - ry * f[0]
                gen[d] += z0 * m0 + z1 * m1 + z2 * m2
        elif jt == FREE:
            rx = point[0] - p[a, 0]
            ry = point[1] - p[a, 1]
            rz = point[2] - p[a, 2]
            gen[d] += tau[0] + ry * f[2] - rz * f[1]
            gen[d + 1] += tau[1] + rz * f[0] - rx * f[2]
            gen[d + 2] += tau[2] + rx * f[1] - ry * f[0]
            gen[d + 3] += f[0]
            gen[d + 4] += f[1]
            gen[d + 5] += f[2]
        a = par[a]


# The step's two packed buffers, one float64 and one int64: the compiled calls' only arguments,
# because numba's per-argument dispatch cost (about 0.5 us an array) dominated otherwise.
# `world_views` names their parts (nb bodies, ndof dofs, ne entities, nlf link forces):
#   q, dq, effort, gen, gen0, elim (ndof,): positions, velocities, held joint efforts, the
#     generalized forces set into DART (gen) and hydro's part of them (gen0), effort limits;
#   Ro (nb,3,3), po, ax (nb,3): parent joint origin rotation and offset, joint axis (local);
#   R (nb,3,3), p, w, v (nb,3): world rotation, origin, angular and linear velocity (the FK);
#   cob (nb,3), buoy, radius (nb,), lin, quad (nb,6): hydro.HydroParams;
#   current (3,) world m/s; bounds (3,): surface z, |p| and |v| limits; scene_from_world (3,4);
#   ent_wrench (ne,6) held base-link wrenches; lf_force (nlf,3) held link forces (link frame);
#   wcob, wforce, wtorque (nb,3), tmp (24,): the step's scratch (no allocation per step);
#   int64: par, jtype, dof (nb,) parent body, joint type code, first dof; ent_base (ne,) base
#   body per entity; lf_body (nlf,) body of each link force; size: floats used.
WorldViews = namedtuple("WorldViews", (
    "q", "dq", "effort", "gen", "gen0", "elim", "Ro", "R", "po", "ax", "cob", "p", "w", "v",
    "buoy", "radius", "lin", "quad", "current", "bounds", "scene_from_world", "ent_wrench",
    "lf_force", "wcob", "wforce", "wtorque", "tmp", "par", "jtype", "dof", "ent_base", "lf_body",
    "size"))
WORLD_TMP = 24
IHEAD = 4      # int64 header: nb, ndof, ne, nlf


@_njit
def world_views(fbuf, ibuf):
    """WorldViews of the two packed buffers (views, nothing copied)."""
    nb, ndof, ne, nlf = ibuf[0], ibuf[1], ibuf[2], ibuf[3]
    # straight slices: building them through lists measured 3 us a call
    q = fbuf[0:ndof]
    dq = fbuf[ndof:2 * ndof]
    effort = fbuf[2 * ndof:3 * ndof]
    gen = fbuf[3 * ndof:4 * ndof]
    gen0 = fbuf[4 * ndof:5 * ndof]
    elim = fbuf[5 * ndof:6 * ndof]
    o = 6 * ndof
    Ro = _as3(fbuf[o:o + 9 * nb], nb, 3, 3)
    o += 9 * nb
    R = _as3(fbuf[o:o + 9 * nb], nb, 3, 3)
    o += 9 * nb
    po = _as2(fbuf[o:o + 3 * nb], nb, 3)
    ax = _as2(fbuf[o + 3 * nb:o + 6 * nb], nb, 3)
    cob = _as2(fbuf[o + 6 * nb:o + 9 * nb], nb, 3)
    p = _as2(fbuf[o + 9 * nb:o + 12 * nb], nb, 3)
    w = _as2(fbuf[o + 12 * nb:o + 15 * nb], nb, 3)
    v = _as2(fbuf[o + 15 * nb:o + 18 * nb], nb, 3)
    o += 18 * nb
    buoy = fbuf[o:o + nb]
    o += nb
    radius = fbuf[o:o + nb]
    o += nb
    lin = _as2(fbuf[o:o + 6 * nb], nb, 6)
    o += 6 * nb
    quad = _as2(fbuf[o:o + 6 * nb], nb, 6)
    o += 6 * nb
    current = fbuf[o:o + 3]
    bounds = fbuf[o + 3:o + 6]
    scene_from_world = _as2(fbuf[o + 6:o + 18], 3, 4)
    o += 18
    ent_wrench = _as2(fbuf[o:o + 6 * ne], ne, 6)
    o += 6 * ne
    lf_force = _as2(fbuf[o:o + 3 * nlf], nlf, 3)
    o += 3 * nlf
    wcob = _as2(fbuf[o:o + 3 * nb], nb, 3)
    wforce = _as2(fbuf[o + 3 * nb:o + 6 * nb], nb, 3)
    wtorque = _as2(fbuf[o + 6 * nb:o + 9 * nb], nb, 3)
    o += 9 * nb
    tmp = fbuf[o:o + WORLD_TMP]
    o += WORLD_TMP
    i = IHEAD
    par = ibuf[i:i + nb]
    jtype = ibuf[i + nb:i + 2 * nb]
    dof = ibuf[i + 2 * nb:i + 3 * nb]
    ent_base = ibuf[i + 3 * nb:i + 3 * nb + ne]
    lf_body = ibuf[i + 3 * nb + ne:i + 3 * nb + ne + nlf]
    return WorldViews(q, dq, effort, gen, gen0, elim, Ro, R, po, ax, cob, p, w, v, buoy, radius,
                      lin, quad, current, bounds, scene_from_world, ent_wrench, lf_force, wcob,
                      wforce, wtorque, tmp, par, jtype, dof, ent_base, lf_body, o)


@_njit
def _views(fbuf, ibuf):
    """world_views of the buffers borrowed (kernels.borrow: no reference counting on the views),
    for the compiled calls, whose caller keeps fbuf and ibuf alive; nothing of it goes back to
    Python."""
    return world_views(_borrow(fbuf), _borrow(ibuf))


def world_buffers(nb: int, ndof: int, ne: int, nlf: int):
    """(fbuf, ibuf, WorldViews): zeroed buffers for nb bodies, ndof dofs, ne entities, nlf link
    forces, their header written."""
    nf = 6 * ndof + 36 * nb + 2 * nb + 12 * nb + 18 + 6 * ne + 3 * nlf + 9 * nb + WORLD_TMP
    fbuf, ibuf = np.zeros(nf), np.zeros(IHEAD + 3 * nb + ne + nlf, np.int64)
    ibuf[:IHEAD] = nb, ndof, ne, nlf
    views = world_views(fbuf, ibuf)
    assert views.size == nf
    return fbuf, ibuf, views


@_njit
def world_step(fbuf, ibuf, abuf, aibuf):
    """FK of all bodies into R, p, w, v (world) from q, dq; hydro's generalized forces into
    gen0, gen0 plus the inputs' (`_add_inputs`) into gen (WorldViews' names); then the forces
    of the entities with added mass (abuf, aibuf: `added_mass_forces`; aibuf [0] for none).

    Returns -1, or the index of the first body whose state is non-finite or beyond the limits.
    """
    bv = _views(fbuf, ibuf)
    # unpacked whole, in WorldViews' order: picking fields by name measured 0.4 us (7 %) slower here
    (q, dq, effort, gen, gen0, elim, Ro, R, po, ax, cob, p, w, v, buoy, radius, lin, quad, current,
     bounds, scene_from_world, ent_wrench, lf_force, wcob, wforce, wtorque, tmp, par, jtype, dof,
     ent_base, lf_body, size) = bv
    surface_z, lim_p, lim_v = bounds[0], bounds[1], bounds[2]
    nb = par.shape[0]
    bad = -1
    M = _as2(tmp[0:9], 3, 3)
    L = _as2(tmp[9:18], 3, 3)
    z = tmp[18:21]
    for b in range(nb):
        jt = jtype[b]
        d = dof[b]
        if jt == FREE:
            rv0, rv1, rv2 = q[d], q[d + 1], q[d + 2]
            th = math.sqrt(rv0 * rv0 + rv1 * rv1 + rv2 * rv2)
            if th > 1e-12:
                k0, k1, k2 = rv0 / th, rv1 / th, rv2 / th
            else:
                k0, k1, k2 = 1.0, 0.0, 0.0
            _axis_angle(k0, k1, k2, th, R[b])
            for i in range(3):
                p[b, i] = q[d + 3 + i]
                w[b, i] = dq[d + i]
                v[b, i] = dq[d + 3 + i]
        else:
            a = par[b]
            # local rotation Ro (joint origin) times the joint's own motion
            tl0, tl1, tl2 = po[b, 0], po[b, 1], po[b, 2]
            qd = 0.0
            if jt == REVOLUTE:
                th = q[d]
                qd = dq[d]
                k0, k1, k2 = ax[b, 0], ax[b, 1], ax[b, 2]
                _axis_angle(k0, k1, k2, th, M)
                _mul33(Ro[b], M, L)
            else:
                L[:, :] = Ro[b]
            if jt == PRISMATIC:
                qd = dq[d]
                _matvec(Ro[b], ax[b], z)
                tl0 += z[0] * q[d]
                tl1 += z[1] * q[d]
                tl2 += z[2] * q[d]
            _mul33(R[a], L, R[b])
            for i in range(3):
                p[b, i] = p[a, i] + R[a, i, 0] * tl0 + R[a, i, 1] * tl1 + R[a, i, 2] * tl2
            rx, ry, rz = p[b, 0] - p[a, 0], p[b, 1] - p[a, 1], p[b, 2] - p[a, 2]
            v[b, 0] = v[a, 0] + w[a, 1] * rz - w[a, 2] * ry
            v[b, 1] = v[a, 1] + w[a, 2] * rx - w[a, 0] * rz
            v[b, 2] = v[a, 2] + w[a, 0] * ry - w[a, 1] * rx
            for i in range(3):
                w[b, i] = w[a, i]
            if jt == REVOLUTE or jt == PRISMATIC:
                _matvec(R[b], ax[b], z)         # the joint axis in the world
                for i in range(3):
                    if jt == REVOLUTE:
                        w[b, i] += z[i] * qd
                    else:
                        v[b, i] += z[i] * qd
        if bad < 0:
            sp = p[b, 0] ** 2 + p[b, 1] ** 2 + p[b, 2] ** 2
            sv = v[b, 0] ** 2 + v[b, 1] ** 2 + v[b, 2] ** 2
            fin = math.isfinite(sp) and math.isfinite(sv) and math.isfinite(
                w[b, 0] + w[b, 1] + w[b, 2] + R[b, 0, 0] + R[b, 1, 1] + R[b, 2, 2])
            if (not fin) or sp > lim_p * lim_p or sv > lim_v * lim_v:
                bad = b
    if bad >= 0:
        return bad
    gen0[:] = 0.0
    _hydro.link_wrenches_into(R, p, v, w, cob, buoy, radius, lin, quad, current, surface_z,
                              wcob, wforce, wtorque)
    for b in range(nb):
        if buoy[b] != 0.0 or lin[b].any() or quad[b].any():
            _project(b, wcob[b], wforce[b], wtorque[b], par, jtype, dof, ax, R, p, gen0)
    _add_inputs(effort, gen, gen0, R, p, ax, surface_z, ent_wrench, lf_force, par, jtype, dof,
                ent_base, lf_body, tmp)
    _added_mass_all(bv, abuf, aibuf)
    return -1


@_njit
def read_step(fbuf, ibuf, abuf, aibuf, offsets, states):
    """world_step after copying DART's state into q and dq: states (2 ne arrays) each skeleton's
    getPositions() and getVelocities(), in that order, copied at offsets (int64 (2 ne,), their
    first index in fbuf): the step's read-back in the compiled call (numpy's slice assignments
    measured 2 to 5 us a step more)."""
    for k in range(len(states)):
        a = states[k]
        o = offsets[k]
        for i in range(a.shape[0]):
            fbuf[o + i] = a[i]
    return world_step(fbuf, ibuf, abuf, aibuf)


@_njit
def _add_inputs(effort, gen, gen0, R, p, ax, surface_z, ent_wrench, lf_force, par, jtype, dof,
                ent_base, lf_body, tmp):
    """gen = gen0 + joint efforts + J^T of the thrust wrenches and link forces (under water only),
    at the state `world_step` last evaluated: the inputs' part, cheap to redo when only they change.
    tmp (>= 9,): scratch."""
    for i in range(gen.shape[0]):
        gen[i] = gen0[i] + effort[i]
    fw = tmp[0:3]
    tw = tmp[3:6]
    zero = tmp[6:9]
    zero[:] = 0.0
    for e in range(ent_base.shape[0]):
        b = ent_base[e]
        if p[b, 2] >= surface_z:        # thrusters push only under water
            continue
        _matvec(R[b], ent_wrench[e, 0:3], fw)
        _matvec(R[b], ent_wrench[e, 3:6], tw)
        _project(b, p[b], fw, tw, par, jtype, dof, ax, R, p, gen)
    for m in range(lf_body.shape[0]):
        b = lf_body[m]
        if p[b, 2] >= surface_z:
            continue
        _matvec(R[b], lf_force[m], fw)
        _project(b, p[b], fw, zero, par, jtype, dof, ax, R, p, gen)


@_njit
def inputs_step(fbuf, ibuf, abuf, aibuf):
    """`_add_inputs` on the packed buffers (after set_link_force), then the added-mass forces."""
    bv = _views(fbuf, ibuf)
    _add_inputs(bv.effort, bv.gen, bv.gen0, bv.R, bv.p, bv.ax, bv.bounds[0], bv.ent_wrench, bv.lf_force,
                bv.par, bv.jtype, bv.dof, bv.ent_base, bv.lf_body, bv.tmp)
    _added_mass_all(bv, abuf, aibuf)


@_njit
def control_inputs(fbuf, ibuf, abuf, aibuf, ent, wrench, efforts):
    """One entity's held inputs in one call: wrench (6,) base-link frame; efforts (nj,) in its
    joint order, clamped to the effort limits; then `_add_inputs` and the added-mass forces
    (abuf, aibuf as for world_step). ent: the entity's handle (H_*)."""
    bv = _views(fbuf, ibuf)
    effort, elim, ent_wrench = bv.effort, bv.elim, bv.ent_wrench
    e, nj = ent[H_ENTITY], ent[H_NJ]
    for i in range(6):
        ent_wrench[e, i] = wrench[i]
    for k in range(nj):
        d = ent[H_DOFS + k]
        effort[d] = min(max(efforts[k], -elim[d]), elim[d])
    _add_inputs(effort, bv.gen, bv.gen0, bv.R, bv.p, bv.ax, bv.bounds[0], ent_wrench, bv.lf_force,
                bv.par, bv.jtype, bv.dof, bv.ent_base, bv.lf_body, bv.tmp)
    _added_mass_all(bv, abuf, aibuf)


@_njit
def _quat_rpy(R):
    """(x, y, z, w) quaternion with w >= 0 and URDF (roll, pitch, yaw) of a rotation (3,3):
    frames' kernels compiled (read_state runs at the control and log rates; scipy costs about
    40 us a call)."""
    out = np.empty(7)
    _shepperd(R, out[0:4])
    out[4], out[5], out[6] = _matrix_rpy(R)
    return out


@_njit
def state_into(fbuf, ibuf, ent, out):
    """One entity's state into out (layouts.StateLayout(nj).size,); ent: its handle (H_*)."""
    bv = _views(fbuf, ibuf)
    q, dq, effort, R, p, w, v = bv.q, bv.dq, bv.effort, bv.R, bv.p, bv.w, bv.v
    b, nj = ent[H_BODY], ent[H_NJ]
    W = bv.scene_from_world
    Rs = np.empty((3, 3))
    _mul33(W[:, 0:3], R[b], Rs)
    qr = _quat_rpy(Rs)
    for i in range(3):
        out[POSITION + i] = W[i, 0] * p[b, 0] + W[i, 1] * p[b, 1] + W[i, 2] * p[b, 2] + W[i, 3]
        out[V_BODY + i] = R[b, 0, i] * v[b, 0] + R[b, 1, i] * v[b, 1] + R[b, 2, i] * v[b, 2]   # R^T v
        out[W_BODY + i] = R[b, 0, i] * w[b, 0] + R[b, 1, i] * w[b, 1] + R[b, 2, i] * w[b, 2]
        out[RPY + i] = qr[4 + i]
        out[V_WORLD + i] = W[i, 0] * v[b, 0] + W[i, 1] * v[b, 1] + W[i, 2] * v[b, 2]
        out[W_WORLD + i] = W[i, 0] * w[b, 0] + W[i, 1] * w[b, 1] + W[i, 2] * w[b, 2]
    for i in range(4):
        out[QUATERNION_XYZW + i] = qr[i]
    for k in range(nj):
        d = ent[H_DOFS + k]
        out[JOINTS + k] = q[d]
        out[JOINTS + nj + k] = dq[d]
        out[JOINTS + 2 * nj + k] = effort[d]


# ----------------------------------------------------------------------------- added mass
# One entity with added mass (docs/hydro.md, section 7) has its own two buffers: float64
# `ebuf` laid out by `added_mass_views` (AMViews): M (n,n) and c (n,) its mass matrix and
# Coriolis + gravity forces (entity_dynamics: the same as DART's getMassMatrix and
# getCoriolisAndGravityForces, without their two calls); damping (n,) DART's joint damping; out
# (n,) the forces to set; MA0 (k,6,6), cob (k,3), radius (k,) per link; J, dJ (k,6,n) per link,
# filled from DART for a link that is not the free root; dt (1,); gravity (3,); inertia (nbe,13)
# per body of the entity: mass, CoM (3,) and moment about it (3,3), link frame (DART's); then
# the scratch of the per-step computation (al ... accw), so that it allocates nothing.
# int64 `eibuf`: [first dof, n, k, first body, nbe, path (AM_GENERAL, AM_ROOT or AM_RIGID: which
# computation `_entity_added_mass_forces` runs), then per link: body index, 1 if it is the
# entity's free root else 0]. Mb (6,6), Mbinv: AM_RIGID's constant inertia (below).
AM_DOF0, AM_N, AM_K, AM_BODY0, AM_NB, AM_PATH, AM_LINKS = 0, 1, 2, 3, 4, 5, 6
AM_GENERAL, AM_ROOT, AM_RIGID = 0, 1, 2
AMViews = namedtuple("AMViews", (
    "M", "c", "damping", "out", "MA0", "cob", "radius", "J", "dJ", "dt", "gravity", "inertia",
    "al", "ao", "Jc", "MJ", "A", "A0", "r", "r0", "acc", "kf", "MA", "small", "accw", "IA", "pA",
    "K6", "T6", "KT", "v6", "Mb", "Mbinv", "size"))


@_njit
def added_mass_views(ebuf, n, k, nbe):
    """AMViews of an added-mass entity's ebuf (views, nothing copied)."""
    o = 0
    M = _as2(ebuf[o:o + n * n], n, n)
    o += n * n
    c = ebuf[o:o + n]
    damping = ebuf[o + n:o + 2 * n]
    out = ebuf[o + 2 * n:o + 3 * n]
    o += 3 * n
    MA0 = _as3(ebuf[o:o + 36 * k], k, 6, 6)
    o += 36 * k
    cob = _as2(ebuf[o:o + 3 * k], k, 3)
    o += 3 * k
    radius = ebuf[o:o + k]
    o += k
    J = _as3(ebuf[o:o + 6 * n * k], k, 6, n)
    o += 6 * n * k
    dJ = _as3(ebuf[o:o + 6 * n * k], k, 6, n)
    o += 6 * n * k
    dt = ebuf[o:o + 1]
    gravity = ebuf[o + 1:o + 4]
    o += 4
    inertia = _as2(ebuf[o:o + 13 * nbe], nbe, 13)
    o += 13 * nbe
    al = _as2(ebuf[o:o + 3 * nbe], nbe, 3)
    ao = _as2(ebuf[o + 3 * nbe:o + 6 * nbe], nbe, 3)
    o += 6 * nbe
    Jc = _as2(ebuf[o:o + 6 * n], 6, n)
    MJ = _as2(ebuf[o + 6 * n:o + 12 * n], 6, n)
    o += 12 * n
    A = _as2(ebuf[o:o + n * n], n, n)
    A0 = _as2(ebuf[o + n * n:o + 2 * n * n], n, n)
    o += 2 * n * n
    r = ebuf[o:o + n]
    r0 = ebuf[o + n:o + 2 * n]
    acc = ebuf[o + 2 * n:o + 3 * n]
    o += 3 * n
    kf = ebuf[o:o + k]
    o += k
    MA = _as2(ebuf[o:o + 36], 6, 6)
    small = ebuf[o + 36:o + 72]
    o += 72
    accw = ebuf[o:o + _hydro.ACCUMULATE_WORK + 6 * n]
    o += _hydro.ACCUMULATE_WORK + 6 * n
    IA = _as3(ebuf[o:o + 36 * nbe], nbe, 6, 6)
    pA = _as2(ebuf[o + 36 * nbe:o + 42 * nbe], nbe, 6)
    o += 42 * nbe
    K6 = _as2(ebuf[o:o + 36], 6, 6)
    T6 = _as2(ebuf[o + 36:o + 72], 6, 6)
    KT = _as2(ebuf[o + 72:o + 108], 6, 6)
    v6 = ebuf[o + 108:o + 156]
    o += 156
    Mb = _as2(ebuf[o:o + 36], 6, 6)
    Mbinv = _as2(ebuf[o + 36:o + 72], 6, 6)
    o += 72
    return AMViews(M, c, damping, out, MA0, cob, radius, J, dJ, dt, gravity, inertia, al, ao, Jc,
                   MJ, A, A0, r, r0, acc, kf, MA, small, accw, IA, pA, K6, T6, KT, v6, Mb, Mbinv, o)


def added_mass_buffers(n: int, k: int, nbe: int):
    """(ebuf, eibuf) zeroed for an entity of n dofs, nbe bodies and k links with added mass,
    header written (the first dof and body stay 0)."""
    size = 3 * n * n + 24 * n + 41 * k + 12 * n * k + 61 * nbe + 304 + _hydro.ACCUMULATE_WORK
    ebuf = np.zeros(size)
    eibuf = np.zeros(AM_LINKS + 2 * k, np.int64)
    eibuf[AM_N], eibuf[AM_K], eibuf[AM_NB] = n, k, nbe
    assert added_mass_views(ebuf, n, k, nbe).size == size
    return ebuf, eibuf


@_njit
def _cross_into(a0, a1, a2, b0, b1, b2, out):
    out[0] = a1 * b2 - a2 * b1
    out[1] = a2 * b0 - a0 * b2
    out[2] = a0 * b1 - a1 * b0


@_njit
def _point_jacobian(b, point, d0, par, jtype, dof, ax, R, p, J):
    """J (6,n) = [v; w] world Jacobian of the world point `point` (3,) moving with body b, over
    the entity's dofs (global dof - d0); the transpose of `_project`'s map."""
    J[:, :] = 0.0
    a = b
    while a >= 0:
        jt = jtype[a]
        d = dof[a] - d0
        rx, ry, rz = point[0] - p[a, 0], point[1] - p[a, 1], point[2] - p[a, 2]
        if jt == REVOLUTE or jt == PRISMATIC:
            z0 = R[a, 0, 0] * ax[a, 0] + R[a, 0, 1] * ax[a, 1] + R[a, 0, 2] * ax[a, 2]
            z1 = R[a, 1, 0] * ax[a, 0] + R[a, 1, 1] * ax[a, 1] + R[a, 1, 2] * ax[a, 2]
            z2 = R[a, 2, 0] * ax[a, 0] + R[a, 2, 1] * ax[a, 1] + R[a, 2, 2] * ax[a, 2]
            if jt == PRISMATIC:
                J[0, d], J[1, d], J[2, d] = z0, z1, z2
            else:
                J[0, d] = z1 * rz - z2 * ry
                J[1, d] = z2 * rx - z0 * rz
                J[2, d] = z0 * ry - z1 * rx
                J[3, d], J[4, d], J[5, d] = z0, z1, z2
        elif jt == FREE:     # DART's [w_world; v_world] of the root origin
            J[1, d], J[2, d] = -rz, ry            # e_x x r
            J[0, d + 1], J[2, d + 1] = rz, -rx    # e_y x r
            J[0, d + 2], J[1, d + 2] = -ry, rx    # e_z x r
            for i in range(3):
                J[3 + i, d + i] = 1.0
                J[i, d + 3 + i] = 1.0
        a = par[a]


@_njit
def entity_dynamics(fbuf, ibuf, ebuf, eibuf):
    """`_entity_dynamics` on the packed world buffers (its test entry point)."""
    _entity_dynamics(_kin(_views(fbuf, ibuf)), added_mass_views(_borrow(ebuf), eibuf[AM_N], eibuf[AM_K],
                                                          eibuf[AM_NB]), eibuf)


@_njit
def _entity_dynamics(bv, av, eibuf):
    """M (n,n) and c (n,) of one entity into its ebuf (bv: the world's KinViews, av: the
    entity's AMViews): M ddq + c = tau, c the Coriolis, centripetal and gravity forces (DART's getMassMatrix and getCoriolisAndGravityForces), from
    the world's FK (R, p, w of its bodies, in parent-first order) and its bodies' inertias.

    M = sum_b J_b^T diag(m_b, I_b) J_b and c = sum_b J_b^T [m_b (a_b - g); I_b al_b + w_b x I_b
    w_b], J_b the world Jacobian at body b's CoM and a_b, al_b its CoM's acceleration and its
    angular acceleration at ddq = 0 (a recursion from the root, whose ddq = 0 is zero
    acceleration: DART's free-joint velocities are world [w; v] of its origin).
    """
    d0, n, b0, nbe = eibuf[AM_DOF0], eibuf[AM_N], eibuf[AM_BODY0], eibuf[AM_NB]
    M, c, g, inertia, al, ao, Jc, MJ = av.M, av.c, av.gravity, av.inertia, av.al, av.ao, av.Jc, av.MJ
    R, p, w, dq, ax, par, jtype, dof = bv.R, bv.p, bv.w, bv.dq, bv.ax, bv.par, bv.jtype, bv.dof
    M[:, :] = 0.0
    c[:] = 0.0
    al[:, :] = 0.0     # angular acceleration at ddq = 0, world
    ao[:, :] = 0.0     # the body origin's acceleration at ddq = 0, world
    small = av.small
    z = small[0:3]
    t = small[3:6]
    rc = small[6:9]
    pc = small[9:12]
    Iw = _as2(small[12:21], 3, 3)
    T = _as2(small[21:30], 3, 3)
    f = small[30:36]
    for e in range(nbe):
        b = b0 + e
        a = par[b]
        jt = jtype[b]
        if jt != FREE:
            ea = a - b0
            rx, ry, rz = p[b, 0] - p[a, 0], p[b, 1] - p[a, 1], p[b, 2] - p[a, 2]
            _cross_into(al[ea, 0], al[ea, 1], al[ea, 2], rx, ry, rz, t)     # al_a x r
            _cross_into(w[a, 0], w[a, 1], w[a, 2], rx, ry, rz, z)           # w_a x r
            for i in range(3):
                ao[e, i] = ao[ea, i] + t[i]
                al[e, i] = al[ea, i]
            _cross_into(w[a, 0], w[a, 1], w[a, 2], z[0], z[1], z[2], t)     # w_a x (w_a x r)
            for i in range(3):
                ao[e, i] += t[i]
            if jt == REVOLUTE or jt == PRISMATIC:
                _matvec(R[b], ax[b], z)            # the joint axis, world: fixed in the parent
                qd = dq[dof[b]]
                _cross_into(w[a, 0], w[a, 1], w[a, 2], z[0], z[1], z[2], t)  # d/dt z = w_a x z
                for i in range(3):
                    if jt == REVOLUTE:
                        al[e, i] += t[i] * qd
                    else:
                        ao[e, i] += 2.0 * t[i] * qd
        m = inertia[e, 0]
        if m == 0.0:
            continue
        _matvec(R[b], inertia[e, 1:4], rc)
        for i in range(3):
            pc[i] = p[b, i] + rc[i]
        # CoM acceleration: a_o + al x rc + w x (w x rc)
        _cross_into(w[b, 0], w[b, 1], w[b, 2], rc[0], rc[1], rc[2], z)
        _cross_into(w[b, 0], w[b, 1], w[b, 2], z[0], z[1], z[2], t)
        _cross_into(al[e, 0], al[e, 1], al[e, 2], rc[0], rc[1], rc[2], z)
        for i in range(3):
            f[i] = m * (ao[e, i] + z[i] + t[i] - g[i])
        _mul33(R[b], _as2(inertia[e, 4:13], 3, 3), T)        # I_w = R I R^T
        for i in range(3):
            for j in range(3):
                Iw[i, j] = T[i, 0] * R[b, j, 0] + T[i, 1] * R[b, j, 1] + T[i, 2] * R[b, j, 2]
        _matvec(Iw, w[b], z)
        _cross_into(w[b, 0], w[b, 1], w[b, 2], z[0], z[1], z[2], t)
        _matvec(Iw, al[e], z)
        for i in range(3):
            f[3 + i] = z[i] + t[i]
        _point_jacobian(b, pc, d0, par, jtype, dof, ax, R, p, Jc)
        for j in range(n):
            for i in range(3):
                MJ[i, j] = m * Jc[i, j]
                MJ[3 + i, j] = Iw[i, 0] * Jc[3, j] + Iw[i, 1] * Jc[4, j] + Iw[i, 2] * Jc[5, j]
        for i in range(n):
            s = 0.0
            for q in range(6):
                s += Jc[q, i] * f[q]
            c[i] += s
            for j in range(i, n):
                s = 0.0
                for q in range(6):
                    s += Jc[q, i] * MJ[q, j]
                M[i, j] += s
    for i in range(n):
        for j in range(i):
            M[i, j] = M[j, i]


@_njit
def free_root_jacobian(R, w, cob, J, dJ):
    """J and dJ/dt (6, >=6) of the CoB point `cob` (3,) of a body on a FreeJoint, in its frame,
    rows [v; w], columns DART's [w_world; v_world] (the other columns are left as they are).

    nu = [R^T (v + w x R cob); R^T w], so J = [[-S(cob) R^T, R^T], [R^T, 0]], constant in the
    body frame but for R^T, whose derivative is -S(w_b) R^T (w_b = R^T w): no DART call needed.
    """
    wb0 = R[0, 0] * w[0] + R[1, 0] * w[1] + R[2, 0] * w[2]
    wb1 = R[0, 1] * w[0] + R[1, 1] * w[1] + R[2, 1] * w[2]
    wb2 = R[0, 2] * w[0] + R[1, 2] * w[1] + R[2, 2] * w[2]
    for col in range(3):
        rt0, rt1, rt2 = R[col, 0], R[col, 1], R[col, 2]      # column col of R^T
        # -S(w_b) R^T column: -(w_b x rt)
        d0 = -(wb1 * rt2 - wb2 * rt1)
        d1 = -(wb2 * rt0 - wb0 * rt2)
        d2 = -(wb0 * rt1 - wb1 * rt0)
        # -S(cob) R^T column = -(cob x rt); its derivative -(cob x d)
        J[0, col] = -(cob[1] * rt2 - cob[2] * rt1)
        J[1, col] = -(cob[2] * rt0 - cob[0] * rt2)
        J[2, col] = -(cob[0] * rt1 - cob[1] * rt0)
        dJ[0, col] = -(cob[1] * d2 - cob[2] * d1)
        dJ[1, col] = -(cob[2] * d0 - cob[0] * d2)
        dJ[2, col] = -(cob[0] * d1 - cob[1] * d0)
        J[0, 3 + col], J[1, 3 + col], J[2, 3 + col] = rt0, rt1, rt2
        J[3, col], J[4, col], J[5, col] = rt0, rt1, rt2
        dJ[0, 3 + col], dJ[1, 3 + col], dJ[2, 3 + col] = d0, d1, d2
        dJ[3, col], dJ[4, col], dJ[5, col] = d0, d1, d2
        for a in range(3):
            J[3 + a, 3 + col] = 0.0
            dJ[3 + a, 3 + col] = 0.0




# The part of WorldViews the added-mass computations read: passed instead of the whole (numba
# passes a tuple's arrays as separate arguments, about ten each: the smaller, the cheaper a call).
KinViews = namedtuple("KinViews", ("R", "p", "w", "v", "dq", "ax", "par", "jtype", "dof", "gen",
                                   "current", "bounds"))


@_njit
def _kin(bv):
    """KinViews of WorldViews bv."""
    return KinViews(bv.R, bv.p, bv.w, bv.v, bv.dq, bv.ax, bv.par, bv.jtype, bv.dof, bv.gen,
                    bv.current, bv.bounds)


@_njit
def _entity_buffers(abuf, aibuf, e):
    """(ebuf, eibuf) of the e-th entity with added mass: abuf and aibuf are their ebuf and eibuf
    end to end, aibuf prefixed by [count, then per entity its ebuf offset, its eibuf offset]
    (physics_dart builds them; [0] when no entity has added mass)."""
    ne = aibuf[0]
    fo, io = aibuf[1 + 2 * e], aibuf[2 + 2 * e]
    fe = abuf[fo:abuf.shape[0]] if e == ne - 1 else abuf[fo:aibuf[3 + 2 * e]]
    ie = aibuf[io:aibuf.shape[0]] if e == ne - 1 else aibuf[io:aibuf[4 + 2 * e]]
    return fe, ie


@_njit
def _added_mass_all(bv, abuf, aibuf):
    """`_entity_added_mass_forces` of every entity with added mass but the AM_GENERAL ones."""
    abuf, aibuf = _borrow(abuf), _borrow(aibuf)
    kv = _kin(bv)
    for e in range(aibuf[0]):
        fe, ie = _entity_buffers(abuf, aibuf, e)
        if ie[AM_PATH] != AM_GENERAL:
            _entity_added_mass_forces(kv, fe, ie)


@_njit
def _entity_added_mass_forces(bv, ebuf, eibuf):
    """The forces (ebuf's `out`, (n,)) to set on an entity with added mass before DART's step:
    its gen plus hydro.added_mass_correction of DART's own system (M + dt D) a = gen - c - D dq
    (D the joint damping, which DART integrates implicitly), each link's M_A times its
    buoyancy's surface factor; links out of the water are skipped. Reads the world's buffers
    (bv: dq, R, p, w, gen, current) as world_step left them.

    eibuf[AM_PATH] chooses (physics_dart, at build): the free root the entity's only link with
    added mass, AM_ROOT, `_root_added_mass_forces` (articulated inertia of the root, O(bodies)),
    or AM_RIGID, `_rigid_added_mass_forces`, when moreover every other body is welded to it
    (the black box: its inertia is constant in its frame); these two run inside world_step.
    Otherwise AM_GENERAL, `_general_added_mass_forces` (M and c, O(bodies n^2)), in its own
    compiled call (`general_added_mass_forces`), so that only a world that needs it compiles it
    (each path adds 10 to 15 s to the first run's compilation). The three agree to rounding
    (tested)."""
    d0, n, k, nbe = eibuf[AM_DOF0], eibuf[AM_N], eibuf[AM_K], eibuf[AM_NB]
    av = added_mass_views(ebuf, n, k, nbe)
    if not _surface_factors(bv, av, eibuf):      # every link out of the water: DART's own step
        for i in range(n):
            av.out[i] = bv.gen[d0 + i]
    elif eibuf[AM_PATH] == AM_RIGID:
        _rigid_added_mass_forces(bv, av, eibuf)
    else:
        _root_added_mass_forces(bv, av, eibuf)


@_njit
def _surface_factors(bv, av, eibuf):
    """av.kf (k,): each added-mass link's buoyancy fall-off at its CoB; True when one is wet."""
    R, p, cob, radius, kf = bv.R, bv.p, av.cob, av.radius, av.kf
    surface_z = bv.bounds[0]
    wet = False
    for i in range(eibuf[AM_K]):
        b = eibuf[AM_LINKS + 2 * i]
        z = p[b, 2] + R[b, 2, 0] * cob[i, 0] + R[b, 2, 1] * cob[i, 1] + R[b, 2, 2] * cob[i, 2]
        kf[i] = _hydro._k(z - surface_z, radius[i])
        wet = wet or kf[i] != 0.0
    return wet


@_njit
def general_added_mass_forces(fbuf, ibuf, abuf, aibuf):
    """The AM_GENERAL entities' forces (`_general_added_mass_forces`), after world_step,
    inputs_step or control_inputs (which leave them out), on the packed buffers."""
    abuf, aibuf = _borrow(abuf), _borrow(aibuf)
    kv = _kin(_views(fbuf, ibuf))
    for e in range(aibuf[0]):
        fe, ie = _entity_buffers(abuf, aibuf, e)
        if ie[AM_PATH] != AM_GENERAL:
            continue
        d0, n = ie[AM_DOF0], ie[AM_N]
        av = added_mass_views(fe, n, ie[AM_K], ie[AM_NB])
        if _surface_factors(kv, av, ie):
            _general_added_mass_forces(kv, av, ie)
        else:
            for i in range(n):
                av.out[i] = kv.gen[d0 + i]


@_njit
def _root_water_terms(R0, Jr, dJr, dq, current, MA0, kf, MA, Vb, nu, bb, ph, cn):
    """MA (6,6) = kf MA0, then hydro.added_mass_twist_into for the free root (Jr, dJr (6,n) its
    CoB Jacobian and derivative, dq (n,) the entity's velocities): Vb, nu, bb, ph, cn (6,)."""
    for i in range(6):
        for j in range(6):
            MA[i, j] = MA0[i, j] * kf
    _hydro.added_mass_twist_into(Jr, dJr, dq, R0, MA, current, Vb, nu, bb, ph, cn)


@_njit
def _root_forces_out(gen, d0, Jr, MA, nud, cn, f, out):
    """out (n,) = the entity's gen plus J^T f on the root's six dofs, f (6,) = -M_A nu_dot -
    C_A(nu) nu the water's force on the CoB (written into f): the free-root paths' last step."""
    for i in range(6):
        s0 = -cn[i]
        for j in range(6):
            s0 -= MA[i, j] * nud[j]
        f[i] = s0
    for i in range(out.shape[0]):
        out[i] = gen[d0 + i]
    for j in range(6):
        s0 = 0.0
        for i in range(6):
            s0 += Jr[i, j] * f[i]
        out[j] += s0


@_njit
def _root_added_mass_forces(bv, av, eibuf):
    """`_entity_added_mass_forces` when the free root is the only link with added mass: the
    correction acts on the root's 6 dofs only, so the root's articulated inertia K (6,6) and
    bias pA (6,) of DART's system (M + dt D) suffice, from one inward pass of the articulated-body
    algorithm (Featherstone, RBDA ch. 7) instead of M (n,n), c and an n x n solve.

    Spatial vectors are in world axes about O = the root's origin (fixed at this instant), so
    that the root's velocity is DART's [w; v] and its joint force DART's [torque; force]: motion
    V = (w; v_O), force (n_O; f). With T = J^-1 (J the CoB Jacobian, free_root_jacobian) and
    Kb = T^T K T the root's articulated inertia at the CoB in the link frame, the CoB's
    acceleration solves (Kb + M_A) nu_dot = Kb b + T^T (K e + tau - pA) - C_A(nu) nu, with
    e = (0; w x v) (DART's root acceleration minus the spatial one) and b as in
    hydro.added_mass_accumulate; the root's force adds J^T (-M_A nu_dot - C_A(nu) nu).
    """
    d0, n, b0, nbe = eibuf[AM_DOF0], eibuf[AM_N], eibuf[AM_BODY0], eibuf[AM_NB]
    R, p, w, v, dq, ax, par, jtype, dof = bv.R, bv.p, bv.w, bv.v, bv.dq, bv.ax, bv.par, bv.jtype, bv.dof
    gen, current = bv.gen, bv.current
    inertia, damping, dt, g = av.inertia, av.damping, av.dt[0], av.gravity
    IA, pA, vO, K, T, KT, v6 = av.IA, av.pA, av.ao, av.K6, av.T6, av.KT, av.v6
    small = av.small
    Ic = _as2(small[0:9], 3, 3)
    Tm = _as2(small[9:18], 3, 3)
    ox, oy, oz = p[b0, 0], p[b0, 1], p[b0, 2]
    # bodies: spatial inertia about O and bias force V x* I V - I (0; g)
    for e in range(nbe):
        b = b0 + e
        rx, ry, rz = p[b, 0] - ox, p[b, 1] - oy, p[b, 2] - oz
        w0, w1, w2 = w[b, 0], w[b, 1], w[b, 2]
        vO[e, 0] = v[b, 0] - (w1 * rz - w2 * ry)        # v_O = v - w x r
        vO[e, 1] = v[b, 1] - (w2 * rx - w0 * rz)
        vO[e, 2] = v[b, 2] - (w0 * ry - w1 * rx)
        m = inertia[e, 0]
        I = IA[e]
        if m == 0.0:
            I[:, :] = 0.0
            pA[e, :] = 0.0
            continue
        lc = inertia[e, 1:4]
        cx = rx + R[b, 0, 0] * lc[0] + R[b, 0, 1] * lc[1] + R[b, 0, 2] * lc[2]
        cy = ry + R[b, 1, 0] * lc[0] + R[b, 1, 1] * lc[1] + R[b, 1, 2] * lc[2]
        cz = rz + R[b, 2, 0] * lc[0] + R[b, 2, 1] * lc[1] + R[b, 2, 2] * lc[2]
        _mul33(R[b], _as2(inertia[e, 4:13], 3, 3), Tm)
        for i in range(3):
            for j in range(3):
                Ic[i, j] = Tm[i, 0] * R[b, j, 0] + Tm[i, 1] * R[b, j, 1] + Tm[i, 2] * R[b, j, 2]
        cc = cx * cx + cy * cy + cz * cz
        I[0, 0] = Ic[0, 0] + m * (cc - cx * cx)
        I[1, 1] = Ic[1, 1] + m * (cc - cy * cy)
        I[2, 2] = Ic[2, 2] + m * (cc - cz * cz)
        I[0, 1] = I[1, 0] = Ic[0, 1] - m * cx * cy
        I[0, 2] = I[2, 0] = Ic[0, 2] - m * cx * cz
        I[1, 2] = I[2, 1] = Ic[1, 2] - m * cy * cz
        # m S(c) top right, its transpose bottom left, m 1 bottom right
        I[0, 3], I[0, 4], I[0, 5] = 0.0, -m * cz, m * cy
        I[1, 3], I[1, 4], I[1, 5] = m * cz, 0.0, -m * cx
        I[2, 3], I[2, 4], I[2, 5] = -m * cy, m * cx, 0.0
        for i in range(3):
            for j in range(3):
                I[3 + i, j] = I[j, 3 + i]
                I[3 + i, 3 + j] = m if i == j else 0.0
        V3, V4, V5 = vO[e, 0], vO[e, 1], vO[e, 2]
        h = v6[0:6]
        for i in range(6):
            h[i] = I[i, 0] * w0 + I[i, 1] * w1 + I[i, 2] * w2 + I[i, 3] * V3 + I[i, 4] * V4 + I[i, 5] * V5
        # V x* h = (w x h_n + v x h_f; w x h_f), minus gravity's (m c x g; m g)
        pA[e, 0] = w1 * h[2] - w2 * h[1] + V4 * h[5] - V5 * h[4] - m * (cy * g[2] - cz * g[1])
        pA[e, 1] = w2 * h[0] - w0 * h[2] + V5 * h[3] - V3 * h[5] - m * (cz * g[0] - cx * g[2])
        pA[e, 2] = w0 * h[1] - w1 * h[0] + V3 * h[4] - V4 * h[3] - m * (cx * g[1] - cy * g[0])
        pA[e, 3] = w1 * h[5] - w2 * h[4] - m * g[0]
        pA[e, 4] = w2 * h[3] - w0 * h[5] - m * g[1]
        pA[e, 5] = w0 * h[4] - w1 * h[3] - m * g[2]
    # inward pass: each body's articulated inertia and bias into its parent's
    S = v6[6:12]
    U = v6[12:18]
    cv = v6[18:24]
    for e in range(nbe - 1, 0, -1):
        b = b0 + e
        ea = par[b] - b0
        jt = jtype[b]
        I = IA[e]
        if jt == REVOLUTE or jt == PRISMATIC:
            z0 = R[b, 0, 0] * ax[b, 0] + R[b, 0, 1] * ax[b, 1] + R[b, 0, 2] * ax[b, 2]
            z1 = R[b, 1, 0] * ax[b, 0] + R[b, 1, 1] * ax[b, 1] + R[b, 1, 2] * ax[b, 2]
            z2 = R[b, 2, 0] * ax[b, 0] + R[b, 2, 1] * ax[b, 1] + R[b, 2, 2] * ax[b, 2]
            if jt == REVOLUTE:        # (z; r x z), the axis through the body origin r
                rx, ry, rz = p[b, 0] - ox, p[b, 1] - oy, p[b, 2] - oz
                S[0], S[1], S[2] = z0, z1, z2
                S[3], S[4], S[5] = ry * z2 - rz * z1, rz * z0 - rx * z2, rx * z1 - ry * z0
            else:
                S[0], S[1], S[2], S[3], S[4], S[5] = 0.0, 0.0, 0.0, z0, z1, z2
            d = dof[b]
            dd = damping[d - d0]
            qd = dq[d]
            D = dt * dd
            u = gen[d] - dd * qd
            for i in range(6):
                U[i] = I[i, 0] * S[0] + I[i, 1] * S[1] + I[i, 2] * S[2] + I[i, 3] * S[3] + \
                    I[i, 4] * S[4] + I[i, 5] * S[5]
                D += S[i] * U[i]
                u -= S[i] * pA[e, i]
            # velocity-product acceleration V_parent x S qd (motion cross product)
            a0, a1, a2 = w[par[b], 0], w[par[b], 1], w[par[b], 2]
            a3, a4, a5 = vO[ea, 0], vO[ea, 1], vO[ea, 2]
            cv[0] = (a1 * S[2] - a2 * S[1]) * qd
            cv[1] = (a2 * S[0] - a0 * S[2]) * qd
            cv[2] = (a0 * S[1] - a1 * S[0]) * qd
            cv[3] = (a1 * S[5] - a2 * S[4] + a4 * S[2] - a5 * S[1]) * qd
            cv[4] = (a2 * S[3] - a0 * S[5] + a5 * S[0] - a3 * S[2]) * qd
            cv[5] = (a0 * S[4] - a1 * S[3] + a3 * S[1] - a4 * S[0]) * qd
            iD = 1.0 / D                  # one division (and one zero check), not 42
            for i in range(6):
                for j in range(6):
                    I[i, j] -= U[i] * U[j] * iD
            for i in range(6):
                pA[e, i] += I[i, 0] * cv[0] + I[i, 1] * cv[1] + I[i, 2] * cv[2] + I[i, 3] * cv[3] + \
                    I[i, 4] * cv[4] + I[i, 5] * cv[5] + U[i] * u * iD
        for i in range(6):           # a weld passes its body's inertia and bias on as they are
            pA[ea, i] += pA[e, i]
            for j in range(6):
                IA[ea, i, j] += I[i, j]
    # the root (its dofs the entity's first six): K a_O + pA = tau - D_r (dq + dt ddq), ddq = a_O + e
    w0, w1, w2 = w[b0, 0], w[b0, 1], w[b0, 2]
    ev = v6[24:30]
    ev[0], ev[1], ev[2] = 0.0, 0.0, 0.0
    ev[3] = w1 * v[b0, 2] - w2 * v[b0, 1]
    ev[4] = w2 * v[b0, 0] - w0 * v[b0, 2]
    ev[5] = w0 * v[b0, 1] - w1 * v[b0, 0]
    rr = v6[30:36]
    for i in range(6):
        for j in range(6):
            K[i, j] = IA[0, i, j]
        K[i, i] += dt * damping[i]
    for i in range(6):
        dd = damping[i]
        rr[i] = gen[d0 + i] - dd * dq[d0 + i] - dt * dd * ev[i] - pA[0, i]
        for j in range(6):
            rr[i] += K[i, j] * ev[j]
    # T = J^-1 = [[0, R], [R, R S(cob)]] (rows w, v; columns nu_v, nu_w)
    cb = av.cob[0]
    Jr, dJr = av.J[0], av.dJ[0]
    free_root_jacobian(R[b0], w[b0], cb, Jr, dJr)
    for i in range(3):
        for j in range(3):
            T[i, j] = 0.0
            T[i, 3 + j] = R[b0, i, j]
            T[3 + i, j] = R[b0, i, j]
        T[3 + i, 3] = R[b0, i, 1] * cb[2] - R[b0, i, 2] * cb[1]      # R S(cob), column by column
        T[3 + i, 4] = R[b0, i, 2] * cb[0] - R[b0, i, 0] * cb[2]
        T[3 + i, 5] = R[b0, i, 0] * cb[1] - R[b0, i, 1] * cb[0]
    for i in range(6):
        for j in range(6):
            s = 0.0
            for q in range(6):
                s += K[i, q] * T[q, j]
            KT[i, j] = s
    for i in range(6):               # Kb = T^T K T, into K
        for j in range(6):
            s = 0.0
            for q in range(6):
                s += T[q, i] * KT[q, j]
            K[i, j] = s
    MA = av.MA
    nu, bb, ph, cn = v6[36:42], v6[42:48], v6[0:6], v6[6:12]
    _root_water_terms(R[b0], Jr, dJr, dq[d0:d0 + n], current, av.MA0[0], av.kf[0], MA, small[18:24],
                      nu, bb, ph, cn)
    # (Kb + M_A) nu_dot = Kb b + T^T rr - C_A nu
    rhs = v6[12:18]
    for i in range(6):
        s0 = -cn[i]
        for j in range(6):
            s0 += K[i, j] * bb[j] + T[j, i] * rr[j]
        rhs[i] = s0
    for i in range(6):
        for j in range(6):
            K[i, j] += MA[i, j]
    nud = v6[18:24]
    _hydro.solve_into(K, rhs, nud)
    _root_forces_out(gen, d0, Jr, MA, nud, cn, v6[24:30], av.out)


@_njit
def _rigid_added_mass_forces(bv, av, eibuf):
    """`_root_added_mass_forces` for an entity whose bodies are all welded to its free root:
    its spatial inertia Mb (6,6) at the CoB in the root's frame, rows and columns (v; w), is
    constant (physics_dart computes it, and Mbinv = (Mb + M_A)^-1, once), so
    (Mb + M_A) nu_dot = Mb (b + J e) + tau_b - nu x* Mb nu + g_b - C_A(nu) nu, with tau_b the
    root's force at the CoB in its frame and g_b gravity's (the same system as the articulated
    one, whose inertia is then Mb: no per-body work and no solve under water)."""
    d0, n, b0 = eibuf[AM_DOF0], eibuf[AM_N], eibuf[AM_BODY0]
    R, w, v, dq, gen, current, g = bv.R, bv.w, bv.v, bv.dq, bv.gen, bv.current, av.gravity
    Mb, v6, cb = av.Mb, av.v6, av.cob[0]
    Jr, dJr = av.J[0], av.dJ[0]
    R0 = R[b0]
    free_root_jacobian(R0, w[b0], cb, Jr, dJr)
    MA = av.MA
    kf = av.kf[0]
    Vb, nu, bb = v6[0:6], v6[6:12], v6[12:18]     # the CoB's twist (v; w), link frame; ...
    ph, cn = v6[30:36], v6[36:42]
    _root_water_terms(R0, Jr, dJr, dq[d0:d0 + n], current, av.MA0[0], kf, MA, Vb, nu, bb, ph, cn)
    # J e, e = (0; w x v) on DART's root coordinates (its linear part: columns 3..5)
    w0, w1, w2 = w[b0, 0], w[b0, 1], w[b0, 2]
    e3 = w1 * v[b0, 2] - w2 * v[b0, 1]
    e4 = w2 * v[b0, 0] - w0 * v[b0, 2]
    e5 = w0 * v[b0, 1] - w1 * v[b0, 0]
    for i in range(6):
        bb[i] += Jr[i, 3] * e3 + Jr[i, 4] * e4 + Jr[i, 5] * e5
    h = v6[18:24]         # Mb Vb: momentum (p; h)
    for i in range(6):
        s0 = 0.0
        for j in range(6):
            s0 += Mb[i, j] * Vb[j]
        h[i] = s0
    # gravity in the link frame, and the root's force: (f; n - cob x f) at the CoB
    gb0 = R0[0, 0] * g[0] + R0[1, 0] * g[1] + R0[2, 0] * g[2]
    gb1 = R0[0, 1] * g[0] + R0[1, 1] * g[1] + R0[2, 1] * g[2]
    gb2 = R0[0, 2] * g[0] + R0[1, 2] * g[1] + R0[2, 2] * g[2]
    tf0 = R0[0, 0] * gen[d0 + 3] + R0[1, 0] * gen[d0 + 4] + R0[2, 0] * gen[d0 + 5]
    tf1 = R0[0, 1] * gen[d0 + 3] + R0[1, 1] * gen[d0 + 4] + R0[2, 1] * gen[d0 + 5]
    tf2 = R0[0, 2] * gen[d0 + 3] + R0[1, 2] * gen[d0 + 4] + R0[2, 2] * gen[d0 + 5]
    tn0 = R0[0, 0] * gen[d0] + R0[1, 0] * gen[d0 + 1] + R0[2, 0] * gen[d0 + 2]
    tn1 = R0[0, 1] * gen[d0] + R0[1, 1] * gen[d0 + 1] + R0[2, 1] * gen[d0 + 2]
    tn2 = R0[0, 2] * gen[d0] + R0[1, 2] * gen[d0 + 1] + R0[2, 2] * gen[d0 + 2]
    rhs = v6[24:30]
    rhs[0], rhs[1], rhs[2] = tf0, tf1, tf2
    rhs[3] = tn0 - (cb[1] * tf2 - cb[2] * tf1)
    rhs[4] = tn1 - (cb[2] * tf0 - cb[0] * tf2)
    rhs[5] = tn2 - (cb[0] * tf1 - cb[1] * tf0)
    # - Vb x* (p; h) = -(w x p; w x h + v x p)
    rhs[0] -= Vb[4] * h[2] - Vb[5] * h[1]
    rhs[1] -= Vb[5] * h[0] - Vb[3] * h[2]
    rhs[2] -= Vb[3] * h[1] - Vb[4] * h[0]
    rhs[3] -= Vb[4] * h[5] - Vb[5] * h[4] + Vb[1] * h[2] - Vb[2] * h[1]
    rhs[4] -= Vb[5] * h[3] - Vb[3] * h[5] + Vb[2] * h[0] - Vb[0] * h[2]
    rhs[5] -= Vb[3] * h[4] - Vb[4] * h[3] + Vb[0] * h[1] - Vb[1] * h[0]
    for i in range(6):    # + Mb (b + J e) + Mb (g_b; 0) - C_A nu
        s0 = Mb[i, 0] * gb0 + Mb[i, 1] * gb1 + Mb[i, 2] * gb2 - cn[i]
        for j in range(6):
            s0 += Mb[i, j] * bb[j]
        rhs[i] += s0
    nud = v6[42:48]
    if kf == 1.0:
        for i in range(6):
            s0 = 0.0
            for j in range(6):
                s0 += av.Mbinv[i, j] * rhs[j]
            nud[i] = s0
    else:                 # near the surface: M_A scaled by the buoyancy's fall-off
        K = av.K6
        for i in range(6):
            for j in range(6):
                K[i, j] = Mb[i, j] + MA[i, j]
        _hydro.solve_into(K, rhs, nud)
    _root_forces_out(gen, d0, Jr, MA, nud, cn, ph, av.out)


@_njit
def added_mass_forces_path(fbuf, ibuf, ebuf, eibuf, path):
    """One entity's added-mass forces by the computation `path` (AM_GENERAL, AM_ROOT, AM_RIGID),
    its surface factors as `_entity_added_mass_forces` left them: the test entry point that
    holds the fast paths to the general one."""
    bv = _kin(_views(fbuf, ibuf))
    av = added_mass_views(_borrow(ebuf), eibuf[AM_N], eibuf[AM_K], eibuf[AM_NB])
    if path == AM_RIGID:
        _rigid_added_mass_forces(bv, av, eibuf)
    elif path == AM_ROOT:
        _root_added_mass_forces(bv, av, eibuf)
    else:
        _general_added_mass_forces(bv, av, eibuf)


@_njit
def added_mass_forces(fbuf, ibuf, abuf, aibuf):
    """Every entity's added-mass forces on the packed buffers, as world_step (the others) and
    general_added_mass_forces (AM_GENERAL) leave them: the entry point of tests and profiling."""
    _added_mass_all(_views(fbuf, ibuf), abuf, aibuf)
    general_added_mass_forces(fbuf, ibuf, abuf, aibuf)


@_njit
def _general_added_mass_forces(bv, av, eibuf):
    """`_entity_added_mass_forces` for any links: (M + dt D + sum J^T M_A J) a = gen - c - D dq
    - sum J^T (M_A b + C_A nu), M and c from `_entity_dynamics` (av.kf: the links' surface factors)."""
    d0, n, k = eibuf[AM_DOF0], eibuf[AM_N], eibuf[AM_K]
    M, c, damping, out, MA0, cob, J, dJ, dt = av.M, av.c, av.damping, av.out, av.MA0, \
        av.cob, av.J, av.dJ, av.dt
    A, A0, r, r0, acc, kf, MA = av.A, av.A0, av.r, av.r0, av.acc, av.kf, av.MA
    R, w, current = bv.R, bv.w, bv.current
    gen = bv.gen[d0:d0 + n]
    dq = bv.dq[d0:d0 + n]
    _entity_dynamics(bv, av, eibuf)
    A[:, :] = M
    for i in range(n):
        A[i, i] += dt[0] * damping[i]
        r[i] = gen[i] - c[i] - damping[i] * dq[i]
    A0[:, :] = A
    r0[:] = r
    for i in range(k):
        if kf[i] == 0.0:
            continue
        b = eibuf[AM_LINKS + 2 * i]
        if eibuf[AM_LINKS + 2 * i + 1] == 1:
            free_root_jacobian(R[b], w[b], cob[i], J[i], dJ[i])
        for a in range(6):
            for m in range(6):
                MA[a, m] = MA0[i, a, m] * kf[i]
        _hydro.added_mass_accumulate(A, r, dq, J[i], dJ[i], R[b], MA, current, av.accw)
    _hydro.solve_into(A, r, acc)
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += A0[i, j] * acc[j]
        out[i] = gen[i] + s - r0[i]
