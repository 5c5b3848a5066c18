"""One DART world from a Scene and RobotSpecs: the only module that imports dartpy.

Frames: DART's world is the UWSim/OSG world (z up, surface at oceanSurfaceHeight); the scene
frame maps into it by `world_from_scene` (simParams offsetp/offsetr). Every URDF link is one DART
body (fixed joints stay WeldJoints, so links on fixed joints keep their own hydro); a body's frame
is its URDF link frame. Vehicles and dynamic objects have a FreeJoint root, whose DART 6.20
coordinates are [rotation vector; position] and velocities [w_world; v_world] (measured: generalized
forces are [torque about the body origin; force], world frame).

Speed: each step reads every dynamic skeleton's positions and velocities (one call each), then one
compiled function (numba) does the forward kinematics of all bodies, the hydro of every link
(hydro.link_wrenches) projected onto generalized forces (J^T w, kept as `gen0`), adds thrust,
steering forces and joint efforts on top and checks for divergence; one `setForces` per skeleton
and `world.step(False)` finish the step. No per-body dartpy call in the loop. A controller between
two steps reads `read_state` (one compiled call from those buffers) and hands its output to
`apply_control` (one compiled call that recomputes only the inputs' part on top of `gen0`).

Contacts: FCL (DART's default), chosen by measurement (`benchmarks/bench_physics.py --contacts`;
the figures are in benchmarks/RESULTS.md): with FCL the black box rests on the seabed mesh
exactly and does not drift; Bullet is faster but lets it slide; ODE keeps more contact rows for
the same speed; DART's own detector is much slower. Friction: DART's Coulomb cone with
coefficient FRICTION on every collision shape (DART combines a pair by the minimum),
restitution 0. An object's UWSim `<collisionShape>` mesh collides instead of its
visual mesh: FCL's cost grows with the triangles near each shape inside the mesh's bounding box,
so the demo's seabed collides through a coarse mesh that keeps the visual triangles on the site
(benchmarks/RESULTS.md, bench_run). `contact_counts` matches contacts to links by the identity of
the ShapeNode wrappers (kept alive here), not by name: `getName()` costs 5 us a call.
"""
from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import dartpy as dart
import numpy as np

from uwscene import hydro as _hydro
from uwscene import kernels as _kernels
from uwscene.conventions import gravity_vector
from uwscene.errors import Diagnostics, SceneError, SimulationError, mesh_load_errors
from uwscene.frames import rpy_rotation
from uwscene.meshes import OSG_SUFFIXES, loadable_twin, unloadable_reason
from uwscene.placement import initial_joint_positions, object_mesh_transform, world_from_scene, world_pose
from uwscene.robot import Geometry, Hydro, JointSpec, RobotSpec

FRICTION = 0.8          # Coulomb coefficient of every collision shape (seabed, hulls, box)
DIVERGE_POS_M = 1e4
DIVERGE_VEL_MS = 1e3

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


# ----------------------------------------------------------------------------- small helpers
def _iso(R: np.ndarray, t) -> "dart.math.Isometry3":
    return dart.math.Isometry3(np.asarray(R, float), np.asarray(t, float))


class _MeshCache:
    """Mesh files -> DART MeshShapes: trimesh reads the file, DART loads a temporary STL.

    (A MeshShape needs an aiScene and cannot be built from arrays.)
    """

    def __init__(self):
        self._cache: dict = {}

    def shape(self, path: Path, vertex_map: np.ndarray | None = None, key=None):
        """(MeshShape, trimesh) of `path`, vertices mapped by `vertex_map` (4,4); None if unreadable."""
        import trimesh
        k = (str(path), key)
        if k in self._cache:
            return self._cache[k]
        try:
            mesh = trimesh.load(str(path), force="mesh")
        except mesh_load_errors():
            mesh = None
        if mesh is None or len(getattr(mesh, "faces", ())) == 0:
            self._cache[k] = None
            return None
        if vertex_map is not None:
            mesh = mesh.copy()
            mesh.apply_transform(vertex_map)
        with tempfile.TemporaryDirectory(prefix="uwscene_mesh_") as td:
            stl = Path(td) / "m.stl"
            mesh.export(str(stl))
            urdf = Path(td) / "m.urdf"
            urdf.write_text(f'<robot name="m"><link name="m"><collision><geometry><mesh filename='
                            f'"file://{stl}"/></geometry></collision></link></robot>')
            skel = dart.utils.DartLoader().parseSkeleton(str(urdf))
            shp = None if skel is None else skel.getBodyNode(0).getShapeNode(0).getShape()
        self._cache[k] = (shp, mesh)
        return self._cache[k]


@dataclass
class EntityState:
    """State of one dynamic entity's root link origin, scene frame unless noted.

    position (3,) m; quaternion_xyzw (4,); rpy (3,) URDF order; v_world, w_world (3,) in the
    scene frame; v_body, w_body (3,) in the base-link frame; joint_names: movable non-mimic
    joints in UWSim order; q, qd (nj,); effort (nj,) applied (after clamping); effort_limit (nj,)
    (inf when the URDF gives none).
    """
    position: np.ndarray
    quaternion_xyzw: np.ndarray
    rpy: np.ndarray
    v_world: np.ndarray
    w_world: np.ndarray
    v_body: np.ndarray
    w_body: np.ndarray
    joint_names: tuple[str, ...]
    q: np.ndarray
    qd: np.ndarray
    effort: np.ndarray
    effort_limit: np.ndarray


@dataclass
class _Entity:
    name: str
    skel: object
    dof0: int
    dof1: int
    body0: int                       # global index of its first body
    links: tuple[str, ...]           # link names in body order
    base: int                        # global body index of the base link
    joint_names: tuple[str, ...]
    joint_dofs: np.ndarray           # global dof index per joint name
    effort_limit: np.ndarray
    joints: dict                     # name -> DART joint (movable, non-mimic)
    collision_links: tuple[str, ...]


class PhysicsWorld:
    """A DART world with hydro, thrust and joint efforts, stepped at `physics_rate` (Hz).

    Attributes: time (s), dt (s), steps, entities (dynamic entity names: vehicles then objects
    with physics mass > 0, scene order), world_from_scene (4,4).
    """

    def __init__(self, scene, robots: dict[str, RobotSpec], *, physics_rate: float = 1000.0,
                 diag: Diagnostics | None = None, resolver=None, collision: str = "fcl"):
        self.diag = diag if diag is not None else Diagnostics()
        self.scene = scene
        self.dt = 1.0 / float(physics_rate)
        self.steps = 0
        self.world_from_scene = world_from_scene(scene.sim)
        self._scene_from_world = np.linalg.inv(self.world_from_scene)
        gvec = np.array(gravity_vector(scene.sim.gravity), float)
        self.gravity = gvec
        self.surface_z = float(scene.ocean.ocean_surface_height)
        self._meshes = _MeshCache()
        self._shape_owner: dict[str, tuple[str, str]] = {}
        self._frames: list = []                                # collision ShapeNodes (kept alive)
        self._frame_owner: dict[int, tuple[str, str]] = {}     # id(ShapeNode) -> (entity, link)

        w = dart.simulation.World()
        w.setTimeStep(self.dt)
        w.setGravity(gvec)
        opts = w.getDeactivationOptions()
        opts.mEnabled = False          # DART sleeps slow bodies by default: never under water
        w.setDeactivationOptions(opts)
        det = {"fcl": dart.collision.FCLCollisionDetector,
               "bullet": dart.collision.BulletCollisionDetector,
               "ode": dart.collision.OdeCollisionDetector,
               "dart": dart.collision.DARTCollisionDetector}
        if collision not in det:
            raise ValueError(f"collision detector '{collision}' (expected one of {list(det)})")
        w.getConstraintSolver().setCollisionDetector(det[collision]())
        self.world = w
        self._filter = dart.collision.BodyNodeCollisionFilter()
        w.getConstraintSolver().getCollisionOption().collisionFilter = self._filter

        # global body tables, filled per skeleton
        self._par, self._jt, self._dof, self._Ro, self._po, self._ax = [], [], [], [], [], []
        self._hyd: list = []
        self._ents: list[_Entity] = []
        self._body_owner: list[tuple[str, str]] = []
        ndof = 0
        added_mass = []
        for veh in scene.vehicles:
            spec = robots.get(veh.name)
            if spec is None:
                src = veh.source or veh.path
                if src is None:
                    raise SceneError(scene.path, veh.line, f"vehicle '{veh.name}': robot file "
                                     f"'{veh.file}' not found (a URDF or xacro)")
                from uwscene.robot import load_robot
                spec = load_robot(src, resolver, self.diag)
            ent = self._add_robot(veh, spec, ndof)
            ndof = ent.dof1
            if any(lk.hydro is not None and lk.hydro.added_mass is not None for lk in spec.links):
                added_mass.append((spec, veh))
        for spec, veh in added_mass:
            self.diag.warn(spec.source or scene.path, veh.line,
                           f"vehicle '{veh.name}': added mass is parsed but not simulated")
        for obj in scene.objects:
            ndof = self._add_object(obj, ndof)

        self._ndof = ndof
        self._nb = len(self._par)
        self._hp = _hydro.HydroParams.stack(self._hyd, float(np.linalg.norm(gvec)))
        self._lf_keys: list[tuple[str, str]] = []
        self._info: dict[str, np.ndarray] = {}
        self._state_out: dict[str, np.ndarray] = {}
        self._alloc(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(3),
                    np.zeros((len(self._ents), 6)), np.zeros(ndof))
        self._ent_index = {e.name: i for i, e in enumerate(self._ents)}
        self.entities = tuple(e.name for e in self._ents)
        self._read()
        self._compute()

    # ------------------------------------------------------------------ building
    def _new_body(self, skel, parent_body, jspec: JointSpec | None, name: str, file):
        """Create a joint + body pair; returns (joint, body, joint type code)."""
        if parent_body is None:
            j, b = skel.createFreeJointAndBodyNodePair()
            jt = _FREE
        elif jspec.type in ("revolute", "continuous"):
            j, b = skel.createRevoluteJointAndBodyNodePair(parent_body)
            jt = _REV
        elif jspec.type == "prismatic":
            j, b = skel.createPrismaticJointAndBodyNodePair(parent_body)
            jt = _PRISM
        elif jspec.type == "fixed":
            j, b = skel.createWeldJointAndBodyNodePair(parent_body)
            jt = _WELD
        else:
            raise SceneError(file, jspec.line, f"joint '{jspec.name}': type '{jspec.type}' is not "
                             "simulated (expected revolute, continuous, prismatic or fixed)")
        b.setName(name)
        j.setName(jspec.name if jspec is not None else name + "_root")
        return j, b, jt

    def _add_shapes(self, body, geoms, owner: tuple[str, str], file) -> bool:
        """Collision shapes of one link; returns True when it has at least one."""
        made = False
        for i, g in enumerate(geoms):
            shp = self._make_shape(g, file)
            if shp is None:
                continue
            sn = body.createShapeNode(shp)
            name = f"{owner[0]}/{owner[1]}/{i}"
            sn.setName(name)
            sn.setRelativeTransform(_iso(rpy_rotation(g.origin.rpy), g.origin.xyz))
            sn.createCollisionAspect()
            sn.createDynamicsAspect().setFrictionCoeff(FRICTION)
            self._own_shape(sn, name, owner)
            made = True
        return made

    def _make_shape(self, g: Geometry, file):
        if g.kind == "box":
            return dart.dynamics.BoxShape(np.asarray(g.size, float))
        if g.kind == "sphere":
            return dart.dynamics.SphereShape(float(g.radius))
        if g.kind == "cylinder":
            return dart.dynamics.CylinderShape(float(g.radius), float(g.length))
        if g.kind == "mesh":
            path = Path(g.filename or "")
            path = loadable_twin(path) or path     # an .osg/.ive collides as its twin or conversion
            if path.suffix.lower() in OSG_SUFFIXES and path.is_file():
                self.diag.warn(file, 0, f"collision mesh '{path.name}' cannot be read for physics "
                               f"({unloadable_reason(path)}): link has no collision shape")
                return None
            if not path.is_file():
                self.diag.warn(file, 0, f"collision mesh '{g.filename_as_written or g.filename}' "
                               "not found: link has no collision shape")
                return None
            got = self._meshes.shape(path, np.diag([*g.scale, 1.0]), key=tuple(g.scale))
            if got is None or got[0] is None:
                self.diag.warn(file, 0, f"collision mesh '{path}' could not be loaded "
                               "(formats: .stl .obj .dae .ply .glb)")
                return None
            return got[0]
        raise SceneError(file, 0, f"geometry '{g.kind}' (expected box, cylinder, sphere or mesh)")

    def _add_robot(self, veh, spec: RobotSpec, dof0: int) -> _Entity:
        skel = dart.dynamics.Skeleton(veh.name)
        kids: dict[str, list[JointSpec]] = {}
        for j in spec.joints:
            kids.setdefault(j.parent, []).append(j)
        body0 = len(self._par)
        bodies: dict[str, object] = {}
        djoints: dict[str, object] = {}
        local: dict[str, int] = {}
        links: list[str] = []
        collision_links = []
        src = spec.source or self.scene.path
        # breadth-first so that every parent precedes its children (the compiled FK needs it)
        order: list[tuple[str, JointSpec | None]] = [(spec.root, None)]
        i = 0
        while i < len(order):
            link, _ = order[i]
            for j in sorted(kids.get(link, []), key=lambda j: j.name):
                order.append((j.child, j))
            i += 1
        for link, js in order:
            lk = spec.link(link)
            parent = None if js is None else bodies[js.parent]
            dj, b, jt = self._new_body(skel, parent, js, link, src)
            bodies[link] = b
            local[link] = len(links)
            links.append(link)
            if js is not None:
                djoints[js.name] = dj
                dj.setTransformFromParentBodyNode(_iso(rpy_rotation(js.origin.rpy), js.origin.xyz))
                if jt in (_REV, _PRISM):
                    ax = np.asarray(js.axis, float)
                    ax = ax / np.linalg.norm(ax)
                    dj.setAxis(ax)
                    if js.type != "continuous" and js.lower is not None and js.upper is not None:
                        dj.setPositionLowerLimit(0, float(js.lower))
                        dj.setPositionUpperLimit(0, float(js.upper))
                        dj.setLimitEnforcement(True)
                    if js.damping:
                        dj.setDampingCoefficient(0, float(js.damping))
                    if js.friction:
                        dj.setCoulombFriction(0, float(js.friction))
            # inertia
            if lk.inertial is not None:
                I = lk.inertial
                Rc = rpy_rotation(I.origin.rpy)
                Mi = np.array([[I.ixx, I.ixy, I.ixz], [I.ixy, I.iyy, I.iyz], [I.ixz, I.iyz, I.izz]])
                b.setInertia(dart.dynamics.Inertia(float(I.mass), np.asarray(I.origin.xyz, float),
                                                   Rc @ Mi @ Rc.T))
                mass = float(I.mass)
            else:
                self.diag.warn(src, lk.line, f"link '{link}' has no <inertial>: DART's default "
                               "inertia (1 kg, unit moments) and no buoyancy")
                mass = 0.0
            if self._add_shapes(b, lk.collisions, (veh.name, link), src):
                collision_links.append(link)
            # table rows
            gi = body0 + local[link]
            self._par.append(-1 if js is None else body0 + local[js.parent])
            self._jt.append(jt)
            self._dof.append(-1 if jt == _WELD else dof0 + (b.getParentJoint().getIndexInSkeleton(0)))
            if js is None:
                self._Ro.append(np.eye(3))
                self._po.append(np.zeros(3))
                self._ax.append(np.zeros(3))
            else:
                self._Ro.append(rpy_rotation(js.origin.rpy))
                self._po.append(np.asarray(js.origin.xyz, float))
                a = np.asarray(js.axis, float)
                self._ax.append(a / np.linalg.norm(a) if jt in (_REV, _PRISM) else np.zeros(3))
            self._hyd.append((lk.hydro, mass))
            self._body_owner.append((veh.name, link))
            assert gi == len(self._par) - 1
        # mimic joints: DART's coupler constraint (both joints feel the coupling force)
        for js in spec.joints:
            if js.mimic is not None and js.movable:
                dj, ref = djoints[js.name], djoints.get(js.mimic.joint)
                if ref is None:
                    raise SceneError(src, js.line, f"joint '{js.name}' mimics unknown joint "
                                     f"'{js.mimic.joint}' (expected one of {sorted(djoints)})")
                md = dart.dynamics.MimicDofProperties()
                md.mReferenceJoint = ref
                md.mReferenceDofIndex = 0
                md.mMultiplier = float(js.mimic.multiplier)
                md.mOffset = float(js.mimic.offset)
                md.mConstraintType = dart.dynamics.MimicConstraintType.Coupler
                self._set_mimic(dj, md)
                dj.setUseCouplerConstraint(True)
        # self-collision: arm vs hull, never between bodies joined with at most one moving joint
        skel.enableSelfCollisionCheck()
        skel.disableAdjacentBodyCheck()
        self._blacklist_near(skel, spec, bodies)
        # spawn pose and joint values
        movable = spec.movable_joints
        T = world_pose(self.scene, veh)
        q = skel.getPositions()
        from scipy.spatial.transform import Rotation
        q[0:3] = Rotation.from_matrix(T[:3, :3]).as_rotvec()
        q[3:6] = T[:3, 3]
        # clamped as UWSim does; check gave the warnings
        for name, val in initial_joint_positions(veh, spec).items():
            idx = djoints[name].getIndexInSkeleton(0)
            q[idx] = val
        skel.setPositions(q)
        if abs(np.prod(veh.scale) - 1.0) > 1e-9:
            self.diag.warn(self.scene.path, veh.line, f"vehicle '{veh.name}': scaleFactor is not "
                           "simulated (the robot keeps its URDF size)")
        self.world.addSkeleton(skel)
        n = skel.getNumDofs()
        names = tuple(j.name for j in movable)
        jd = np.array([dof0 + djoints[nm].getIndexInSkeleton(0) for nm in names], np.int64)
        lim = np.array([j.effort if j.effort is not None else np.inf for j in movable], float)
        return self._register(_Entity(veh.name, skel, dof0, dof0 + n, body0, tuple(links),
                                      body0 + local.get(spec.base_link, 0),
                                      names, jd, lim, {nm: djoints[nm] for nm in names},
                                      tuple(collision_links)))

    def _set_mimic(self, dj, md):
        p = dj.getRevoluteJointProperties() if hasattr(dj, "getRevoluteJointProperties") \
            else dj.getPrismaticJointProperties()
        p.mMimicDofProps = [md]
        p.mActuatorType = dart.dynamics.ActuatorType.MIMIC
        dj.setProperties(p)

    def _blacklist_near(self, skel, spec: RobotSpec, bodies: dict):
        """Exclude pairs whose path in the joint tree crosses at most one moving joint."""
        parent = {j.child: j for j in spec.joints}
        names = list(bodies)

        def chain(link):
            out = [link]
            while link in parent:
                link = parent[link].parent
                out.append(link)
            return out
        chains = {n: chain(n) for n in names}
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                ca, cb = chains[a], chains[b]
                common = next(x for x in ca if x in cb)
                path = ca[:ca.index(common)] + cb[:cb.index(common)]
                moving = sum(1 for x in path if parent[x].movable)
                if moving <= 1:
                    self._filter.addBodyNodePairToBlackList(bodies[a], bodies[b])

    def _own_shape(self, sn, name: str, owner: tuple[str, str]) -> None:
        """Name a collision ShapeNode and record its (entity, link); the wrapper is kept alive
        so that contact_counts finds it by identity."""
        self._shape_owner[name] = owner
        self._frames.append(sn)
        self._frame_owner[id(sn)] = owner

    def _register(self, ent: _Entity) -> _Entity:
        self._ents.append(ent)
        return ent

    def _add_object(self, obj, dof0: int) -> int:
        """Terrain (static mesh) and objects with <physics>; returns the next free dof index."""
        ph = obj.physics
        is_terrain = obj.name.strip() == "terrain"
        if ph is None and not is_terrain:
            return dof0                   # visual only
        src = obj.path
        if ph is not None and ph.collision_shape_path is not None:
            src = ph.collision_shape_path      # <collisionShape>: a separate collision mesh
        if src is None:
            self.diag.warn(self.scene.path, obj.line, f"object '{obj.name}': mesh '{obj.file}' "
                           "not found: no collision body")
            return dof0
        named, src = src, loadable_twin(src) or src    # an .osg/.ive collides as its twin or conversion
        if src.suffix.lower() in OSG_SUFFIXES:
            self.diag.warn(self.scene.path, obj.line, f"object '{obj.name}': OSG mesh "
                           f"'{src.name}' cannot be read for physics ({unloadable_reason(src)}): "
                           "no collision body")
            return dof0
        got = self._meshes.shape(src, object_mesh_transform(obj, named),
                                 key=("obj", named.suffix.lower(), tuple(obj.scale), tuple(obj.offsetp),
                                      tuple(obj.offsetr)))
        if got is None or got[0] is None:
            self.diag.warn(self.scene.path, obj.line, f"object '{obj.name}': mesh '{src}' "
                           "could not be loaded (formats: .obj .stl .dae .ply .glb): no collision body")
            return dof0
        mesh_shape, tmesh = got
        T = world_pose(self.scene, obj)
        skel = dart.dynamics.Skeleton(obj.name)
        dynamic = ph is not None and ph.mass > 0 and not ph.is_kinematic
        if not dynamic:
            j, b = skel.createWeldJointAndBodyNodePair()
            j.setTransformFromParentBodyNode(_iso(T[:3, :3], T[:3, 3]))
            shp = mesh_shape
        else:
            j, b = skel.createFreeJointAndBodyNodePair()
            shp = self._object_shape(ph, tmesh, mesh_shape)
        b.setName(obj.name)
        sn = b.createShapeNode(shp)
        sn.setName(f"{obj.name}/{obj.name}/0")
        sn.createCollisionAspect()
        sn.createDynamicsAspect().setFrictionCoeff(FRICTION)
        self._own_shape(sn, f"{obj.name}/{obj.name}/0", (obj.name, obj.name))
        if not dynamic:
            skel.setMobile(False)
            self.world.addSkeleton(skel)
            return dof0
        if any(lo <= hi for lo, hi in zip(ph.min_linear_limit + ph.min_angular_limit,
                                          ph.max_linear_limit + ph.max_angular_limit)):
            self.diag.warn(self.scene.path, ph.line or obj.line, f"object '{obj.name}': "
                           "physics linear/angular limits are not simulated (the body moves freely)")
        inertia = np.asarray(ph.inertia, float)
        if not inertia.any():
            I = shp.computeInertia(float(ph.mass))
        else:
            I = np.diag(inertia)
        b.setInertia(dart.dynamics.Inertia(float(ph.mass), np.zeros(3), I))
        from scipy.spatial.transform import Rotation
        skel.setPositions(np.r_[Rotation.from_matrix(T[:3, :3]).as_rotvec(), T[:3, 3]])
        self.world.addSkeleton(skel)
        gi = len(self._par)
        self._par.append(-1)
        self._jt.append(_FREE)
        self._dof.append(dof0)
        self._Ro.append(np.eye(3))
        self._po.append(np.zeros(3))
        self._ax.append(np.zeros(3))
        # UWSim/Bullet damping d shrinks velocity by (1-d) per second: as viscous drag m*(-ln(1-d))
        cl = ph.mass * -math.log(max(1e-9, 1.0 - min(ph.linear_damping, 0.999999)))
        ca = float(np.max(np.diag(I))) * -math.log(max(1e-9, 1.0 - min(ph.angular_damping, 0.999999)))
        self._hyd.append((Hydro(compensation=0.0, linear=(cl, cl, cl, ca, ca, ca)), ph.mass))
        self._body_owner.append((obj.name, obj.name))
        self._register(_Entity(obj.name, skel, dof0, dof0 + 6, gi, (obj.name,), gi, (),
                               np.zeros(0, np.int64), np.zeros(0), {}, (obj.name,)))
        return dof0 + 6

    @staticmethod
    def _object_shape(ph, tmesh, mesh_shape):
        kind = ph.collision_shape_type.strip().lower()
        lo, hi = tmesh.bounds
        if kind in ("box", "compound box"):
            return dart.dynamics.BoxShape(np.maximum(hi - lo, 1e-3))
        if kind == "sphere":
            return dart.dynamics.SphereShape(float(np.max(np.abs(tmesh.vertices)).max()))
        if kind == "compound cylinder":
            r = float(np.max(np.hypot(tmesh.vertices[:, 0], tmesh.vertices[:, 1])))
            return dart.dynamics.CylinderShape(r, float(hi[2] - lo[2]))
        return mesh_shape                 # trimesh, compound trimesh

    # ------------------------------------------------------------------ stepping
    def _read(self):
        for skel, q, dq in self._qv:
            q[:] = skel.getPositions()
            dq[:] = skel.getVelocities()

    def _alloc(self, lf_body, lf_force, current, ent_wrench, effort):
        """(Re)build the packed buffers of the compiled step and the views the API writes into."""
        nb, ndof, ne, nlf = self._nb, self._ndof, len(self._ents), len(lf_body)
        nf, ni = _buffer_sizes(nb, ndof, ne, nlf)
        self._fbuf, self._ibuf = np.zeros(nf), np.zeros(ni, np.int64)
        self._ibuf[:4] = nb, ndof, ne, nlf
        (self._q, self._dq, self._effort, self._gen, _, elim, Ro, self._R, po, ax, cob, self._p,
         self._w, self._v, buoy, radius, lin, quad, scal, self._ent_wrench, self._lf_force, par, jt,
         dof, ent_base, self._lf_body, used) = _unpack(self._fbuf, self._ibuf)
        assert used == nf
        Ro[:], po[:], ax[:] = np.reshape(self._Ro, (nb, 3, 3)), np.reshape(self._po, (nb, 3)), \
            np.reshape(self._ax, (nb, 3))
        hp = self._hp
        cob[:], buoy[:], radius[:], lin[:], quad[:] = hp.cob, hp.buoy, hp.radius, hp.lin, hp.quad
        par[:], jt[:], dof[:] = self._par, self._jt, self._dof
        ent_base[:] = [e.base for e in self._ents]
        self._lf_body[:] = lf_body
        self._lf_force[:] = lf_force
        self._current = scal[0:3]
        self._current[:] = current
        scal[3:6] = self.surface_z, DIVERGE_POS_M, DIVERGE_VEL_MS
        scal[6:18] = self._scene_from_world[:3].ravel()
        elim[:] = np.inf
        for e in self._ents:
            elim[e.joint_dofs] = e.effort_limit
        self._ent_wrench[:] = ent_wrench
        self._effort[:] = effort
        self._gen_views = [(s, self._gen[a:b]) for s, a, b in
                           [(e.skel, e.dof0, e.dof1) for e in self._ents]]
        self._qv = [(e.skel, self._q[e.dof0:e.dof1], self._dq[e.dof0:e.dof1]) for e in self._ents]
        self._dirty = True
        self._stale_inputs = False

    def _compute(self):
        bad = _world_step(self._fbuf, self._ibuf)
        self._dirty = self._stale_inputs = False
        if bad >= 0:
            ent, link = self._body_owner[bad]
            p, v = self._p[bad], self._v[bad]
            raise SimulationError(f"state diverged (|p| = {np.linalg.norm(p):.3g} m, |v| = "
                                  f"{np.linalg.norm(v):.3g} m/s, limits {DIVERGE_POS_M:g} m and "
                                  f"{DIVERGE_VEL_MS:g} m/s, or non-finite)", entity=ent, link=link,
                                  time=self.time)

    def step(self, n: int = 1, callback=None) -> None:
        """Advance n physics steps. `callback(self)` (optional) runs before each step (benchmarks,
        controllers). Raises SimulationError (entity, link, time) on divergence."""
        world_step = self.world.step
        # the buffers change only in _alloc (a new steering-thruster link, restore): not inside
        # this loop, except through the callback, after which they are looked up again
        fbuf, ibuf, gen_views, qv = self._fbuf, self._ibuf, self._gen_views, self._qv
        for _ in range(n):
            if callback is not None:
                callback(self)
                fbuf, ibuf, gen_views, qv = self._fbuf, self._ibuf, self._gen_views, self._qv
            if self._dirty:
                self._compute()
            elif self._stale_inputs:   # only the inputs changed: hydro's part (gen0) still holds
                _inputs_step(fbuf, ibuf)
                self._stale_inputs = False
            for skel, gen in gen_views:
                skel.setForces(gen)
            world_step(False)          # keeps the forces just set; every step sets all of them
            self.steps += 1
            for skel, q, dq in qv:
                q[:] = skel.getPositions()
                dq[:] = skel.getVelocities()
            if _world_step(fbuf, ibuf) >= 0:
                self._compute()        # raises SimulationError with the details

    @property
    def time(self) -> float:
        return self.world.getTime()

    # ------------------------------------------------------------------ inputs
    def _ent(self, entity: str) -> _Entity:
        i = self._ent_index.get(entity)
        if i is None:
            raise KeyError(f"unknown entity '{entity}' (expected one of {list(self.entities)})")
        return self._ents[i]

    def set_current(self, v_world) -> None:
        """Water current (3,) m/s, world frame; held until changed."""
        self._current[:] = np.asarray(v_world, float)
        self._dirty = True

    def set_body_wrench(self, entity: str, wrench) -> None:
        """(6,) [force; torque] in the base-link frame at its origin; held; applied only while the
        base-link origin is under water."""
        self._ent_wrench[self._ent_index[self._ent(entity).name]] = np.asarray(wrench, float)
        self._stale_inputs = True

    def set_link_force(self, entity: str, link: str, force_local) -> None:
        """(3,) force at a link's origin in its frame (steering thrusters); held; under water only."""
        ent = self._ent(entity)
        if link not in ent.links:
            raise KeyError(f"entity '{entity}' has no link '{link}' (expected one of {list(ent.links)})")
        key = (entity, link)
        if key not in self._lf_keys:
            self._lf_keys.append(key)
            self._alloc(np.append(self._lf_body, ent.body0 + ent.links.index(link)),
                        np.vstack([self._lf_force, np.zeros((1, 3))]), self._current.copy(),
                        self._ent_wrench.copy(), self._effort.copy())
            self._read()
            self._compute()
        self._lf_force[self._lf_keys.index(key)] = np.asarray(force_local, float)
        self._stale_inputs = True

    def set_joint_efforts(self, entity: str, efforts: dict[str, float]) -> None:
        """Joint efforts (N m or N) by joint name, clamped to the URDF effort limits; held."""
        ent = self._ent(entity)
        for name, val in efforts.items():
            if name not in ent.joints:
                raise KeyError(f"entity '{entity}' has no movable joint '{name}' "
                               f"(expected one of {list(ent.joint_names)})")
            k = ent.joint_names.index(name)
            lim = ent.effort_limit[k]
            self._effort[ent.joint_dofs[k]] = min(max(float(val), -lim), lim)
        self._stale_inputs = True

    def apply_control(self, entity: str, wrench: np.ndarray, efforts: np.ndarray) -> None:
        """Fast form of set_body_wrench + set_joint_efforts, one compiled call: wrench (6,)
        [force; torque] base-link frame at its origin; efforts (nj,) float64 in the entity's
        `joint_names` order (EntityState), clamped to the effort limits; both held."""
        info = self._ent_info(entity)
        if wrench.shape != (6,) or efforts.shape != (info[2],):   # the compiled call reads blindly
            raise ValueError(f"apply_control('{entity}'): wrench (6,) and efforts ({info[2]},) expected, "
                             f"got {wrench.shape} and {efforts.shape}")
        _control_inputs(self._fbuf, self._ibuf, info, wrench, efforts)

    def _ent_info(self, entity: str) -> np.ndarray:
        """[entity index, root body, nj, joint dofs (nj)] (int64), the compiled calls' handle."""
        info = self._info.get(entity)
        if info is None:
            ent = self._ent(entity)
            info = np.r_[self._ent_index[ent.name], ent.body0, len(ent.joint_dofs),
                         ent.joint_dofs].astype(np.int64)
            self._info[entity] = info
        return info

    # ------------------------------------------------------------------ outputs
    def read_state(self, entity: str) -> np.ndarray:
        """The state of `entity` as one float64 array (22 + 3 nj,), one compiled call; the same
        array each call for an entity, overwritten by the next call (copy what you keep).

        Layout (EntityState's fields and frames): position [0:3], quaternion_xyzw [3:7], v_body
        [7:10], w_body [10:13], q [13:13+nj], qd [13+nj:13+2nj], effort [13+2nj:13+3nj], rpy
        [13+3nj:16+3nj], v_world [16+3nj:19+3nj], w_world [19+3nj:22+3nj]. The first 13 + 2 nj
        are VehicleController.update_packed's input when the joint orders agree.
        """
        out = self._state_out.get(entity)
        if out is None:
            out = self._state_out[entity] = np.empty(22 + 3 * len(self._ent(entity).joint_names))
        _state_into(self._fbuf, self._ibuf, self._ent_info(entity), out)
        return out

    def entity_state(self, entity: str) -> EntityState:
        """EntityState of `entity` (its arrays are views of one private copy of `read_state`)."""
        ent = self._ent(entity)
        s = self.read_state(entity).copy()
        nj = len(ent.joint_names)
        return EntityState(
            position=s[0:3], quaternion_xyzw=s[3:7], rpy=s[13 + 3 * nj:16 + 3 * nj],
            v_world=s[16 + 3 * nj:19 + 3 * nj], w_world=s[19 + 3 * nj:22 + 3 * nj],
            v_body=s[7:10], w_body=s[10:13], joint_names=ent.joint_names, q=s[13:13 + nj],
            qd=s[13 + nj:13 + 2 * nj], effort=s[13 + 2 * nj:13 + 3 * nj],
            effort_limit=ent.effort_limit.copy())

    def link_poses(self) -> dict[str, dict[str, np.ndarray]]:
        """entity -> link -> (4,4) link frame in the world frame (DART's), every body (views of
        one fresh (nb,4,4) array: later steps do not change them)."""
        T = np.empty((self._nb, 4, 4))
        T[:, :3, :3] = self._R
        T[:, :3, 3] = self._p
        T[:, 3] = (0.0, 0.0, 0.0, 1.0)
        out: dict[str, dict[str, np.ndarray]] = {}
        for i, (ent, link) in enumerate(self._body_owner):
            out.setdefault(ent, {})[link] = T[i]
        return out

    def contact_counts(self) -> dict[str, dict[str, int]]:
        """entity -> collision link -> contact points with any other body during the last step."""
        out = {e.name: {lk: 0 for lk in e.collision_links} for e in self._ents}
        owner = self._frame_owner
        for c in self.world.getLastCollisionResult().getContacts():
            for obj in (c.collisionObject1, c.collisionObject2):
                frame = obj.getShapeFrame()
                # pybind11 hands back the wrapper of a live C++ object, so identity finds it
                # (getName() costs 5 us a call); the name is the fallback
                own = owner.get(id(frame)) or self._shape_owner.get(frame.getName())
                if own is not None and own[0] in out:
                    out[own[0]][own[1]] = out[own[0]].get(own[1], 0) + 1
        return out

    def snapshot(self):
        """Opaque copy of the dynamic state and the held inputs."""
        return (self.world.getTime(), self.steps,
                [(s.getPositions(), s.getVelocities()) for s, _, _ in self._qv],
                self._current.copy(), self._ent_wrench.copy(), self._lf_force.copy(),
                list(self._lf_keys), self._lf_body.copy(), self._effort.copy())

    def restore(self, snap) -> None:
        t, steps, states, cur, wr, lf, keys, lfb, eff = snap
        self.world.setTime(t)
        self.steps = steps
        for (s, _, _), (q, dq) in zip(self._qv, states):
            s.setPositions(q)
            s.setVelocities(dq)
        self._lf_keys = list(keys)
        self._alloc(lfb, lf, cur, wr, eff)
        self._read()
        self._compute()
