"""The compiled dynamics of PhysicsWorld's step (numba): forward kinematics of every body, hydro
projected onto generalized forces, the inputs' part, divergence check, one entity's state.

No DART: these kernels read and write the packed buffers physics_dart fills from DART once per
step, so they are tested without dartpy (tests/test_physics_kernels.py).
"""
from __future__ import annotations

import math

import numpy as np

from uwscene import hydro as _hydro
from uwscene import kernels as _kernels

_FREE, _REV, _PRISM, _WELD = 0, 1, 2, 3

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
        if jt == _REV or jt == _PRISM:
            z0 = R[a, 0, 0] * ax[a, 0] + R[a, 0, 1] * ax[a, 1] + R[a, 0, 2] * ax[a, 2]  # world axis
            z1 = R[a, 1, 0] * ax[a, 0] + R[a, 1, 1] * ax[a, 1] + R[a, 1, 2] * ax[a, 2]
            z2 = R[a, 2, 0] * ax[a, 0] + R[a, 2, 1] * ax[a, 1] + R[a, 2, 2] * ax[a, 2]
            if jt == _PRISM:
                gen[d] += z0 * f[0] + z1 * f[1] + z2 * f[2]
            else:
                rx = point[0] - p[a, 0]
                ry = point[1] - p[a, 1]
                rz = point[2] - p[a, 2]
                m0 = tau[0] + ry * f[2] - rz * f[1]
                m1 = tau[1] + rz * f[0] - rx * f[2]
                m2 = tau[2] + rx * f[1] - ry * f[0]
                gen[d] += z0 * m0 + z1 * m1 + z2 * m2
        elif jt == _FREE:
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


@_njit
def _unpack(fbuf, ibuf):
    """Views into the two packed buffers (one float64, one int64): the step's only arguments,
    because numba's per-argument dispatch cost (about 0.5 us an array) dominated otherwise."""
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
    scal = fbuf[o:o + 18]   # current xyz, surface z, position and speed limits, scene_from_world[:3]
    o += 18
    ent_wrench = fbuf[o:o + 6 * ne].reshape((ne, 6))
    o += 6 * ne
    lf_force = fbuf[o:o + 3 * nlf].reshape((nlf, 3))
    o += 3 * nlf
    par = ibuf[4:4 + nb]
    jtype = ibuf[4 + nb:4 + 2 * nb]
    dof = ibuf[4 + 2 * nb:4 + 3 * nb]
    ent_base = ibuf[4 + 3 * nb:4 + 3 * nb + ne]
    lf_body = ibuf[4 + 3 * nb + ne:4 + 3 * nb + ne + nlf]
    return (q, dq, effort, gen, gen0, elim, Ro, R, po, ax, cob, p, w, v, buoy, radius, lin, quad,
            scal, ent_wrench, lf_force, par, jtype, dof, ent_base, lf_body, o)


def _buffer_sizes(nb: int, ndof: int, ne: int, nlf: int) -> tuple[int, int]:
    return 6 * ndof + 36 * nb + 2 * nb + 12 * nb + 18 + 6 * ne + 3 * nlf, 4 + 3 * nb + ne + nlf


@_njit
def _world_step(fbuf, ibuf):
    """FK of all bodies into R (nb,3,3), p, w, v (nb,3) world; hydro's generalized forces into
    gen0 (ndof,), gen0 plus the inputs' (`_add_inputs`) into gen.

    Returns -1, or the index of the first body whose state is non-finite or beyond the limits.
    """
    (q, dq, effort, gen, gen0, elim, Ro, R, po, ax, cob, p, w, v, buoy, radius, lin, quad, scal,
     ent_wrench, lf_force, par, jtype, dof, ent_base, lf_body, _) = _unpack(fbuf, ibuf)
    current = scal[0:3]
    surface_z, lim_p, lim_v = scal[3], scal[4], scal[5]
    nb = par.shape[0]
    bad = -1
    M = np.empty((3, 3))
    L = np.empty((3, 3))
    z = np.empty(3)
    for b in range(nb):
        jt = jtype[b]
        d = dof[b]
        if jt == _FREE:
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
            if jt == _REV:
                th = q[d]
                qd = dq[d]
                k0, k1, k2 = ax[b, 0], ax[b, 1], ax[b, 2]
                _axis_angle(k0, k1, k2, th, M)
                _mul33(Ro[b], M, L)
            else:
                L[:, :] = Ro[b]
            if jt == _PRISM:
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
            if jt == _REV or jt == _PRISM:
                _matvec(R[b], ax[b], z)         # the joint axis in the world
                for i in range(3):
                    if jt == _REV:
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
    _add_inputs(effort, gen, gen0, R, p, ax, scal, ent_wrench, lf_force, par, jtype, dof,
                ent_base, lf_body)
    return -1


@_njit
def _add_inputs(effort, gen, gen0, R, p, ax, scal, ent_wrench, lf_force, par, jtype, dof,
                ent_base, lf_body):
    """gen = gen0 + joint efforts + J^T of the thrust wrenches and link forces (under water only),
    at the state `_world_step` last evaluated: the inputs' part, cheap to redo when only they change."""
    surface_z = scal[3]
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
def _inputs_step(fbuf, ibuf):
    """`_add_inputs` on the packed buffers (after set_body_wrench / set_joint_efforts / set_link_force)."""
    (q, dq, effort, gen, gen0, elim, Ro, R, po, ax, cob, p, w, v, buoy, radius, lin, quad, scal,
     ent_wrench, lf_force, par, jtype, dof, ent_base, lf_body, _) = _unpack(fbuf, ibuf)
    _add_inputs(effort, gen, gen0, R, p, ax, scal, ent_wrench, lf_force, par, jtype, dof,
                ent_base, lf_body)


@_njit
def _control_inputs(fbuf, ibuf, ent, wrench, efforts):
    """One entity's held inputs in one call: wrench (6,) base-link frame; efforts (nj,) in its
    joint order, clamped to the effort limits; then `_add_inputs`. ent (int64) = [entity index,
    root body, nj, joint dofs (nj)]."""
    (q, dq, effort, gen, gen0, elim, Ro, R, po, ax, cob, p, w, v, buoy, radius, lin, quad, scal,
     ent_wrench, lf_force, par, jtype, dof, ent_base, lf_body, _) = _unpack(fbuf, ibuf)
    e, nj = ent[0], ent[2]
    for i in range(6):
        ent_wrench[e, i] = wrench[i]
    for k in range(nj):
        d = ent[3 + k]
        effort[d] = min(max(efforts[k], -elim[d]), elim[d])
    _add_inputs(effort, gen, gen0, R, p, ax, scal, ent_wrench, lf_force, par, jtype, dof,
                ent_base, lf_body)


@_njit
def _quat_rpy(R):
    """(x, y, z, w) quaternion with w >= 0 and URDF (roll, pitch, yaw) of a rotation (3,3):
    frames' kernels compiled (entity_state runs at the control and log rates; scipy costs about
    40 us a call)."""
    out = np.empty(7)
    _shepperd(R, out[0:4])
    out[4], out[5], out[6] = _matrix_rpy(R)
    return out


@_njit
def _state_into(fbuf, ibuf, ent, out):
    """One entity's state into out (STATE_SIZE + 3 nj,), layout STATE_* (see PhysicsWorld.read_state);
    ent as in `_control_inputs`."""
    (q, dq, effort, gen, gen0, elim, Ro, R, po, ax, cob, p, w, v, buoy, radius, lin, quad, scal,
     ent_wrench, lf_force, par, jtype, dof, ent_base, lf_body, _) = _unpack(fbuf, ibuf)
    b, nj = ent[1], ent[2]
    W = scal[6:18].reshape((3, 4))          # scene_from_world rows
    Rs = np.empty((3, 3))
    _mul33(W[:, 0:3], R[b], Rs)
    qr = _quat_rpy(Rs)
    for i in range(3):
        out[i] = W[i, 0] * p[b, 0] + W[i, 1] * p[b, 1] + W[i, 2] * p[b, 2] + W[i, 3]
        out[7 + i] = R[b, 0, i] * v[b, 0] + R[b, 1, i] * v[b, 1] + R[b, 2, i] * v[b, 2]   # R^T v
        out[10 + i] = R[b, 0, i] * w[b, 0] + R[b, 1, i] * w[b, 1] + R[b, 2, i] * w[b, 2]
        out[13 + 3 * nj + i] = qr[4 + i]
        out[16 + 3 * nj + i] = W[i, 0] * v[b, 0] + W[i, 1] * v[b, 1] + W[i, 2] * v[b, 2]
        out[19 + 3 * nj + i] = W[i, 0] * w[b, 0] + W[i, 1] * w[b, 1] + W[i, 2] * w[b, 2]
    for i in range(4):
        out[3 + i] = qr[i]
    for k in range(nj):
        d = ent[3 + k]
        out[13 + k] = q[d]
        out[13 + nj + k] = dq[d]
        out[13 + 2 * nj + k] = effort[d]
