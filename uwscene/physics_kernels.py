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
#   int64: par, jtype, dof (nb,) parent body, joint type code, first dof; ent_base (ne,) base
#   body per entity; lf_body (nlf,) body of each link force; size: floats used.
WorldViews = namedtuple("WorldViews", (
    "q", "dq", "effort", "gen", "gen0", "elim", "Ro", "R", "po", "ax", "cob", "p", "w", "v",
    "buoy", "radius", "lin", "quad", "current", "bounds", "scene_from_world", "ent_wrench",
    "lf_force", "par", "jtype", "dof", "ent_base", "lf_body", "size"))
IHEAD = 4      # int64 header: nb, ndof, ne, nlf


@_njit
def world_views(fbuf, ibuf):
    """WorldViews of the two packed buffers (views, nothing copied)."""
    nb, ndof, ne, nlf = ibuf[0], ibuf[1], ibuf[2], ibuf[3]
    o = 0
    out = []
    for size in (ndof, ndof, ndof, ndof, ndof, ndof):
        out.append(fbuf[o:o + size])
        o += size
    q, dq, effort, gen, gen0, elim = out[0], out[1], out[2], out[3], out[4], out[5]
    Ro = fbuf[o:o + 9 * nb].reshape((nb, 3, 3))
    o += 9 * nb
    R = fbuf[o:o + 9 * nb].reshape((nb, 3, 3))
    o += 9 * nb
    v3 = []
    for _ in range(6):
        v3.append(fbuf[o:o + 3 * nb].reshape((nb, 3)))
        o += 3 * nb
    po, ax, cob, p, w, v = v3[0], v3[1], v3[2], v3[3], v3[4], v3[5]
    buoy = fbuf[o:o + nb]
    o += nb
    radius = fbuf[o:o + nb]
    o += nb
    lin = fbuf[o:o + 6 * nb].reshape((nb, 6))
    o += 6 * nb
    quad = fbuf[o:o + 6 * nb].reshape((nb, 6))
    o += 6 * nb
    current = fbuf[o:o + 3]
    bounds = fbuf[o + 3:o + 6]
    scene_from_world = fbuf[o + 6:o + 18].reshape((3, 4))
    o += 18
    ent_wrench = fbuf[o:o + 6 * ne].reshape((ne, 6))
    o += 6 * ne
    lf_force = fbuf[o:o + 3 * nlf].reshape((nlf, 3))
    o += 3 * nlf
    i = IHEAD
    par = ibuf[i:i + nb]
    jtype = ibuf[i + nb:i + 2 * nb]
    dof = ibuf[i + 2 * nb:i + 3 * nb]
    ent_base = ibuf[i + 3 * nb:i + 3 * nb + ne]
    lf_body = ibuf[i + 3 * nb + ne:i + 3 * nb + ne + nlf]
    return WorldViews(q, dq, effort, gen, gen0, elim, Ro, R, po, ax, cob, p, w, v, buoy, radius,
                      lin, quad, current, bounds, scene_from_world, ent_wrench, lf_force, par,
                      jtype, dof, ent_base, lf_body, o)


def world_buffers(nb: int, ndof: int, ne: int, nlf: int):
    """(fbuf, ibuf, WorldViews): zeroed buffers for nb bodies, ndof dofs, ne entities, nlf link
    forces, their header written."""
    nf = 6 * ndof + 36 * nb + 2 * nb + 12 * nb + 18 + 6 * ne + 3 * nlf
    fbuf, ibuf = np.zeros(nf), np.zeros(IHEAD + 3 * nb + ne + nlf, np.int64)
    ibuf[:IHEAD] = nb, ndof, ne, nlf
    views = world_views(fbuf, ibuf)
    assert views.size == nf
    return fbuf, ibuf, views


@_njit
def world_step(fbuf, ibuf):
    """FK of all bodies into R, p, w, v (world) from q, dq; hydro's generalized forces into
    gen0, gen0 plus the inputs' (`_add_inputs`) into gen (WorldViews' names).

    Returns -1, or the index of the first body whose state is non-finite or beyond the limits.
    """
    # unpacked whole, in WorldViews' order: picking fields by name measured 0.4 us (7 %) slower here
    (q, dq, effort, gen, gen0, elim, Ro, R, po, ax, cob, p, w, v, buoy, radius, lin, quad, current,
     bounds, scene_from_world, ent_wrench, lf_force, par, jtype, dof, ent_base, lf_body,
     size) = world_views(fbuf, ibuf)
    surface_z, lim_p, lim_v = bounds[0], bounds[1], bounds[2]
    nb = par.shape[0]
    bad = -1
    M = np.empty((3, 3))
    L = np.empty((3, 3))
    z = np.empty(3)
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
    p_cob, force, torque = _hydro.link_wrenches(R, p, v, w, cob, buoy, radius, lin, quad,
                                                current, surface_z)
    for b in range(nb):
        if buoy[b] != 0.0 or lin[b].any() or quad[b].any():
            _project(b, p_cob[b], force[b], torque[b], par, jtype, dof, ax, R, p, gen0)
    _add_inputs(effort, gen, gen0, R, p, ax, surface_z, ent_wrench, lf_force, par, jtype, dof,
                ent_base, lf_body)
    return -1


@_njit
def _add_inputs(effort, gen, gen0, R, p, ax, surface_z, ent_wrench, lf_force, par, jtype, dof,
                ent_base, lf_body):
    """gen = gen0 + joint efforts + J^T of the thrust wrenches and link forces (under water only),
    at the state `world_step` last evaluated: the inputs' part, cheap to redo when only they change."""
    for i in range(gen.shape[0]):
        gen[i] = gen0[i] + effort[i]
    fw = np.empty(3)
    tw = np.empty(3)
    zero = np.zeros(3)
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
def inputs_step(fbuf, ibuf):
    """`_add_inputs` on the packed buffers (after set_link_force)."""
    bv = world_views(fbuf, ibuf)
    _add_inputs(bv.effort, bv.gen, bv.gen0, bv.R, bv.p, bv.ax, bv.bounds[0], bv.ent_wrench, bv.lf_force,
                bv.par, bv.jtype, bv.dof, bv.ent_base, bv.lf_body)


@_njit
def control_inputs(fbuf, ibuf, ent, wrench, efforts):
    """One entity's held inputs in one call: wrench (6,) base-link frame; efforts (nj,) in its
    joint order, clamped to the effort limits; then `_add_inputs`. ent: the entity's handle (H_*)."""
    bv = world_views(fbuf, ibuf)
    effort, elim, ent_wrench = bv.effort, bv.elim, bv.ent_wrench
    e, nj = ent[H_ENTITY], ent[H_NJ]
    for i in range(6):
        ent_wrench[e, i] = wrench[i]
    for k in range(nj):
        d = ent[H_DOFS + k]
        effort[d] = min(max(efforts[k], -elim[d]), elim[d])
    _add_inputs(effort, bv.gen, bv.gen0, bv.R, bv.p, bv.ax, bv.bounds[0], ent_wrench, bv.lf_force,
                bv.par, bv.jtype, bv.dof, bv.ent_base, bv.lf_body)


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
    bv = world_views(fbuf, ibuf)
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
