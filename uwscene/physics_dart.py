"""One DART world from a Scene and RobotSpecs: the only module that imports dartpy.

Frames: DART's world is the UWSim/OSG world (z up, surface at oceanSurfaceHeight); the scene
frame maps into it by `world_from_scene` (simParams offsetp/offsetr). Every URDF link is one DART
body (fixed joints stay WeldJoints, so links on fixed joints keep their own hydro); a body's frame
is its URDF link frame. Vehicles and dynamic objects have a FreeJoint root, whose DART 6.20
coordinates are [rotation vector; position] and velocities [w_world; v_world] (measured: generalized
forces are [torque about the body origin; force], world frame).

Speed: each step reads every dynamic skeleton's positions and velocities (one call each), then one
compiled function (physics_kernels.read_step, numba) copies them in and does the forward
kinematics of all bodies, the hydro of every link (hydro.link_wrenches) projected onto
generalized forces (J^T w, kept as `gen0`), adds thrust, steering forces and joint efforts on
top, checks for divergence and, for the entities with added mass, works out the forces that give
the added-mass acceleration (docs/hydro.md section 7; only added mass below a joint takes a
second call, physics_kernels.general_added_mass_forces); one `setForces` per skeleton and
`world.step(False)` finish the step (`step_bare` is that last part alone, with gen and no added
mass: the benchmarks' baseline). No per-body dartpy call in the loop. A controller between two
steps reads `read_state` (one compiled call from those buffers, laid out by layouts.StateLayout;
`entity_state` names it) and hands its output to `apply_control` (one compiled call that
recomputes only the inputs' part on top of `gen0`): the one input path of wrench and efforts.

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

import contextlib
import math
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import dartpy as dart
import numpy as np

from uwscene import hydro as _hydro
from uwscene.conventions import (INERTIA_FLOOR_KGM2, MASS_FLOOR_KG, PLACEHOLDER_INERTIA_KGM2,
                                 PLACEHOLDER_MASS_KG, gravity_vector)
from uwscene.errors import Diagnostics, SceneError, SimulationError, mesh_load_errors
from uwscene.frames import rpy_rotation
from uwscene.layouts import EntityState, state_layout
from uwscene.meshes import OSG_SUFFIXES, loadable_twin, unloadable_reason
from uwscene.physics_kernels import (AM_BODY0, AM_DOF0, AM_GENERAL, AM_K, AM_LINKS, AM_NB, AM_PATH, AM_RIGID,
                                     AM_ROOT, FREE, H_NJ, PRISMATIC, REVOLUTE, WELD,
                                     added_mass_buffers, added_mass_forces, added_mass_views,
                                     general_added_mass_forces,
                                     control_inputs, inputs_step, read_step, state_into, world_buffers,
                                     world_step)
from uwscene.placement import initial_joint_positions, object_mesh_transform, world_from_scene, world_pose
from uwscene.robot import Geometry, Hydro, JointSpec, RobotSpec, mass_fills

FRICTION = 0.8          # Coulomb coefficient of every collision shape (seabed, hulls, box)
DIVERGE_POS_M = 1e4
DIVERGE_VEL_MS = 1e3
OSG_FORMATS = (".ive", ".osg", ".osgb", ".osgt")
_NO_EFFORTS = np.zeros(0)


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


_FILLS = {   # robot.mass_fills' kinds: (mass kg, principal moment kg m^2 about the link origin)
    "floor": (MASS_FLOOR_KG, INERTIA_FLOOR_KGM2),
    "placeholder": (PLACEHOLDER_MASS_KG, PLACEHOLDER_INERTIA_KGM2),
}


@contextlib.contextmanager
def _native_stderr_silenced():
    """Silence file descriptor 2: DART prints warnings on std::cerr for a zero mass and zero
    moments, which a link without <inertial> on a fixed joint has by definition (URDF)."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _set_link_inertia(body, lk, fill: str | None) -> float:
    """Give a DART body its link's mass and inertia (docs/hydro.md, section 1); returns the mass.

    The URDF <inertial> when there is one; else the floor or placeholder `fill` of
    robot.mass_fills; else nothing at all (a link on a fixed joint adds no mass, so no buoyancy).
    """
    if lk.inertial is not None:
        I = lk.inertial
        Rc = rpy_rotation(I.origin.rpy)
        Mi = np.array([[I.ixx, I.ixy, I.ixz], [I.ixy, I.iyy, I.iyz], [I.ixz, I.iyz, I.izz]])
        body.setInertia(dart.dynamics.Inertia(float(I.mass), np.asarray(I.origin.xyz, float),
                                              Rc @ Mi @ Rc.T))
        return float(I.mass)
    if fill is not None:
        m, i = _FILLS[fill]
        body.setInertia(dart.dynamics.Inertia(m, np.zeros(3), i * np.eye(3)))
        return m
    with _native_stderr_silenced():   # its rigid group has mass elsewhere: DART's warning is moot
        body.setInertia(dart.dynamics.Inertia(0.0, np.zeros(3), np.zeros((3, 3))))
    return 0.0


_FF = np.array([3, 4, 5, 0, 1, 2])   # DART's [angular; linear] rows -> hydro's [linear; angular]


def _state_reader(getters: list):
    """() -> tuple of what each getter returns, for read_step: written out for up to three
    entities (a tuple display measured 1.5 us a step cheaper than tuple() of a comprehension)."""
    if not getters:
        return lambda: (np.zeros(0),)       # no dynamic entity: read_step copies nothing
    if len(getters) == 2:
        g0, g1 = getters
        return lambda: (g0(), g1())
    if len(getters) == 4:
        g0, g1, g2, g3 = getters
        return lambda: (g0(), g1(), g2(), g3())
    if len(getters) == 6:
        g0, g1, g2, g3, g4, g5 = getters
        return lambda: (g0(), g1(), g2(), g3(), g4(), g5())
    return lambda: tuple([g() for g in getters])


@dataclass
class _AddedMass:
    """An entity with added mass: its skeleton, the compiled step's added-mass buffers
    (physics_kernels, added_mass_views) and the links whose Jacobians come from DART (those not
    the free root)."""
    skel: object
    dof0: int
    dof1: int
    ebuf: np.ndarray
    eibuf: np.ndarray
    out: np.ndarray                      # (n,) view: the forces to set
    dart_links: list                     # (BodyNode, cob (3,), J view (6,n), dJ view (6,n))
    dart_slots: list                     # their indices among the entity's added-mass links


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
    with physics mass > 0, scene order), world_from_scene (4,4). `added_mass=False` ignores the
    robots' <added_mass> (for comparisons; the simulation always has it).
    """

    def __init__(self, scene, robots: dict[str, RobotSpec], *, physics_rate: float = 1000.0,
                 diag: Diagnostics | None = None, resolver=None, collision: str = "fcl",
                 added_mass: bool = True):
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
        self._am: list[_AddedMass] = []     # entities with added mass (world_step's abuf, aibuf)
        self._abuf, self._aibuf = np.zeros(0), np.zeros(1, np.int64)
        self._am_jacobians: list = []
        self._am_general = False     # an AM_GENERAL entity: its own compiled call after world_step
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
            if added_mass:            # False: <added_mass> ignored (benchmarks' comparison)
                self._add_added_mass(ent, spec)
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
            jt = FREE
        elif jspec.type in ("revolute", "continuous"):
            j, b = skel.createRevoluteJointAndBodyNodePair(parent_body)
            jt = REVOLUTE
        elif jspec.type == "prismatic":
            j, b = skel.createPrismaticJointAndBodyNodePair(parent_body)
            jt = PRISMATIC
        elif jspec.type == "fixed":
            j, b = skel.createWeldJointAndBodyNodePair(parent_body)
            jt = WELD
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
        fills = mass_fills(spec)      # floors and placeholder; load_robot warned about each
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
                if jt in (REVOLUTE, PRISMATIC):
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
            mass = _set_link_inertia(b, lk, fills.get(link))
            if self._add_shapes(b, lk.collisions, (veh.name, link), src):
                collision_links.append(link)
            # table rows
            gi = body0 + local[link]
            self._par.append(-1 if js is None else body0 + local[js.parent])
            self._jt.append(jt)
            self._dof.append(-1 if jt == WELD else dof0 + (b.getParentJoint().getIndexInSkeleton(0)))
            if js is None:
                self._Ro.append(np.eye(3))
                self._po.append(np.zeros(3))
                self._ax.append(np.zeros(3))
            else:
                self._Ro.append(rpy_rotation(js.origin.rpy))
                self._po.append(np.asarray(js.origin.xyz, float))
                a = np.asarray(js.axis, float)
                self._ax.append(a / np.linalg.norm(a) if jt in (REVOLUTE, PRISMATIC) else np.zeros(3))
            self._hyd.append((lk.hydro, mass))    # buoyancy = simulated mass x compensation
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

    def _add_added_mass(self, ent: _Entity, spec: RobotSpec) -> None:
        """Register `ent` for the compiled step's added mass when a link has a non-zero <added_mass>."""
        links = []
        for i, link in enumerate(ent.links):
            h = spec.link(link).hydro
            Mi = _hydro.added_mass_matrix(h)
            if Mi is not None and Mi.any():      # a zero M_A changes nothing: no work per step
                links.append((i, Mi, np.asarray(h.cob, float), float(h.limit_radius)))
        if not links:
            return
        n, k, nbe = ent.dof1 - ent.dof0, len(links), len(ent.links)
        ebuf, eibuf = added_mass_buffers(n, k, nbe)
        av = added_mass_views(ebuf, n, k, nbe)
        eibuf[AM_DOF0], eibuf[AM_BODY0] = ent.dof0, ent.body0
        av.damping[:] = [ent.skel.getDof(d).getDampingCoefficient() for d in range(n)]
        av.dt[0] = self.dt
        av.gravity[:] = self.gravity
        for i in range(nbe):          # DART's own inertias, so that M and c are DART's
            I = ent.skel.getBodyNode(i).getInertia()
            av.inertia[i] = np.r_[I.getMass(), I.getLocalCOM(), np.ravel(I.getMoment())]
        dart_links, dart_slots = [], []
        for m, (i, Mi, cb, r) in enumerate(links):
            av.MA0[m], av.cob[m], av.radius[m] = Mi, cb, r
            root = self._jt[ent.body0 + i] == FREE      # its Jacobian is analytic (compiled)
            eibuf[AM_LINKS + 2 * m: AM_LINKS + 2 * m + 2] = ent.body0 + i, int(root)
            if not root:
                dart_links.append((ent.skel.getBodyNode(i), cb, av.J[m], av.dJ[m]))
                dart_slots.append(m)
        eibuf[AM_PATH] = self._added_mass_path(ent, links, av)
        self._am_general = self._am_general or bool(eibuf[AM_PATH] == AM_GENERAL)
        self._am.append(_AddedMass(ent.skel, ent.dof0, ent.dof1, ebuf, eibuf, av.out, dart_links, dart_slots))
        self._stack_added_mass()

    def _added_mass_path(self, ent: _Entity, links: list, av) -> int:
        """physics_kernels' AM_* computation for `ent` (its added-mass links, its AMViews): AM_ROOT
        when the free root alone has added mass; AM_RIGID when moreover every body is welded to
        it and the root's dofs have no damping, with av.Mb, av.Mbinv filled (the constant
        inertia at the CoB, link frame, (v; w)); else AM_GENERAL."""
        nbe = len(ent.links)
        if len(links) != 1 or links[0][0] != 0 or self._jt[ent.body0] != FREE:
            return AM_GENERAL
        welded = all(self._jt[ent.body0 + i] == WELD for i in range(1, nbe))
        if not welded or np.any(av.damping[:6]):
            return AM_ROOT
        # each body's pose in the root's frame: the chain of its fixed joints' origins
        Rb, pb = [np.eye(3)], [np.zeros(3)]
        for i in range(1, nbe):
            a = self._par[ent.body0 + i] - ent.body0
            Rb.append(Rb[a] @ np.reshape(self._Ro[ent.body0 + i], (3, 3)))
            pb.append(pb[a] + Rb[a] @ np.reshape(self._po[ent.body0 + i], 3))
        cob = av.cob[0]
        m = float(av.inertia[:, 0].sum())
        mc = np.zeros(3)
        J = np.zeros((3, 3))
        for i in range(nbe):
            mi, lc, Ii = av.inertia[i, 0], av.inertia[i, 1:4], np.reshape(av.inertia[i, 4:13], (3, 3))
            d = pb[i] + Rb[i] @ lc - cob
            mc += mi * d
            J += Rb[i] @ Ii @ Rb[i].T + mi * (d @ d * np.eye(3) - np.outer(d, d))
        S = np.array([[0.0, -mc[2], mc[1]], [mc[2], 0.0, -mc[0]], [-mc[1], mc[0], 0.0]])   # m S(cg)
        av.Mb[:] = np.block([[m * np.eye(3), -S], [S, J]])
        av.Mbinv[:] = np.linalg.inv(av.Mb + av.MA0[0])
        return AM_RIGID

    def _stack_added_mass(self) -> None:
        """The entities' added-mass buffers end to end (physics_kernels.added_mass_forces' abuf,
        aibuf), each entity's ebuf and out re-pointed into the stacked copy."""
        ne = len(self._am)
        fo, io = [], []
        f, i = 0, 1 + 2 * ne
        for am in self._am:
            fo.append(f)
            io.append(i)
            f += am.ebuf.size
            i += am.eibuf.size
        self._abuf = np.concatenate([am.ebuf for am in self._am])
        head = np.ravel(np.column_stack([fo, io])) if ne else np.zeros(0, np.int64)
        self._aibuf = np.concatenate([[ne], head, *[am.eibuf for am in self._am]]).astype(np.int64)
        for am, a in zip(self._am, fo):
            n = am.dof1 - am.dof0
            k, nbe = int(am.eibuf[AM_K]), int(am.eibuf[AM_NB])
            am.ebuf = self._abuf[a:a + am.ebuf.size]
            views = added_mass_views(am.ebuf, n, k, nbe)
            am.out = views.out
            am.dart_links = [(body, cob, views.J[m], views.dJ[m]) for (body, cob, _, _), m in
                             zip(am.dart_links, am.dart_slots)]
        self._am_jacobians = [(am.skel, body, cob, J, dJ) for am in self._am
                              for body, cob, J, dJ in am.dart_links]

    def _read_am_jacobians(self) -> None:
        """Before world_step: DART's CoB Jacobians of the added-mass links that are not a free
        root (the compiled call works out the free roots' own); none on the project's robots."""
        for skel, body, cob, J, dJ in self._am_jacobians:
            J[:] = skel.getJacobian(body, cob)[_FF]          # link frame (a Frame argument: 3x slower)
            dJ[:] = skel.getJacobianSpatialDeriv(body, cob)[_FF]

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

    def link_masses(self, entity: str) -> dict[str, float]:
        """{link: kg} of a dynamic entity as DART simulates it: each link's <inertial> mass, 0
        for a link without one, the floor or placeholder where robot.mass_fills says so."""
        e = self._ent(entity)
        return {link: float(e.skel.getBodyNode(i).getMass()) for i, link in enumerate(e.links)}

    def total_mass(self, entity: str) -> float:
        """The entity's simulated mass (kg), DART's skeleton mass."""
        return float(self._ent(entity).skel.getMass())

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
        self._jt.append(FREE)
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
        self._read_am_jacobians()

    def _alloc(self, lf_body, lf_force, current, ent_wrench, effort):
        """(Re)build the packed buffers of the compiled step and the views the API writes into."""
        nb, ndof = self._nb, self._ndof
        self._fbuf, self._ibuf, bv = world_buffers(nb, ndof, len(self._ents), len(lf_body))
        self._q, self._dq, self._effort, self._gen = bv.q, bv.dq, bv.effort, bv.gen
        self._R, self._p, self._w, self._v = bv.R, bv.p, bv.w, bv.v
        self._ent_wrench, self._lf_force, self._lf_body = bv.ent_wrench, bv.lf_force, bv.lf_body
        bv.Ro[:], bv.po[:], bv.ax[:] = np.reshape(self._Ro, (nb, 3, 3)), np.reshape(self._po, (nb, 3)), \
            np.reshape(self._ax, (nb, 3))
        hp = self._hp
        bv.cob[:], bv.buoy[:], bv.radius[:], bv.lin[:], bv.quad[:] = hp.cob, hp.buoy, hp.radius, hp.lin, hp.quad
        bv.par[:], bv.jtype[:], bv.dof[:] = self._par, self._jt, self._dof
        bv.ent_base[:] = [e.base for e in self._ents]
        self._lf_body[:] = lf_body
        self._lf_force[:] = lf_force
        self._current = bv.current
        self._current[:] = current
        bv.bounds[:] = self.surface_z, DIVERGE_POS_M, DIVERGE_VEL_MS
        bv.scene_from_world[:] = self._scene_from_world[:3]
        bv.elim[:] = np.inf
        for e in self._ents:
            bv.elim[e.joint_dofs] = e.effort_limit
        self._ent_wrench[:] = ent_wrench
        self._effort[:] = effort
        self._gen_views = [(s, self._gen[a:b]) for s, a, b in
                           [(e.skel, e.dof0, e.dof1) for e in self._ents]]
        am_out = {id(am.skel): am.out for am in self._am}     # world_step's forces with added mass
        self._force_views = [(s, am_out.get(id(s), g)) for s, g in self._gen_views]
        self._qv = [(e.skel, self._q[e.dof0:e.dof1], self._dq[e.dof0:e.dof1]) for e in self._ents]
        # the step loop's bound methods: setForces with the array it is given, DART's getters
        # (read_step copies what they return to these offsets)
        self._setters = [(s.setForces, f) for s, f in self._force_views]
        self._read_state = _state_reader([g for e in self._ents for g in (e.skel.getPositions,
                                                                          e.skel.getVelocities)])
        offsets = [o for e in self._ents for o in (e.dof0, ndof + e.dof0)]
        self._read_offsets = np.array(offsets or [0], np.int64)
        self._dirty = True
        self._stale_inputs = False

    def _compute(self):
        bad = world_step(self._fbuf, self._ibuf, self._abuf, self._aibuf)
        if bad < 0 and self._am_general:
            general_added_mass_forces(self._fbuf, self._ibuf, self._abuf, self._aibuf)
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
        dart_step = self.world.step
        # the buffers change only in _alloc (a new steering-thruster link, restore): not inside
        # this loop, except through the callback, after which they are looked up again
        fbuf, ibuf, abuf, aibuf = self._fbuf, self._ibuf, self._abuf, self._aibuf
        setters, read_state, offsets = self._setters, self._read_state, self._read_offsets
        am_jac, am_general = self._am_jacobians, self._am_general
        for _ in range(n):
            if callback is not None:
                callback(self)
                fbuf, ibuf, setters, read_state, offsets = self._fbuf, self._ibuf, self._setters, \
                    self._read_state, self._read_offsets
            if self._dirty:
                self._compute()
            elif self._stale_inputs:   # only the inputs changed: hydro's part (gen0) still holds
                inputs_step(fbuf, ibuf, abuf, aibuf)
                if am_general:
                    general_added_mass_forces(fbuf, ibuf, abuf, aibuf)
                self._stale_inputs = False
            for set_forces, forces in setters:     # gen, or gen + the added-mass correction
                set_forces(forces)
            dart_step(False)           # keeps the forces just set; every step sets all of them
            self.steps += 1
            if am_jac:
                self._read_am_jacobians()
            # read-back, FK, hydro, inputs and the added-mass forces of the next step: one call
            if read_step(fbuf, ibuf, abuf, aibuf, offsets, read_state()) >= 0:
                self._compute()        # raises SimulationError with the details
            if am_general:
                general_added_mass_forces(fbuf, ibuf, abuf, aibuf)

    def step_bare(self, n: int = 1) -> None:
        """DART's bare step, the benchmarks' baseline: n `world.step` calls with the generalized
        forces of the current state and inputs held, without the hydro update, state read-back
        and divergence check that `step` adds to each; then the state is read back once (so the
        outputs hold DART's state). Not a simulation: the hydro forces do not follow the motion."""
        if self._dirty or self._stale_inputs:
            self._compute()
        for skel, gen in self._gen_views:
            skel.setForces(gen)
        dart_step = self.world.step
        for _ in range(n):
            dart_step(False)
        self.steps += n
        self._read()
        self._compute()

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

    def apply_control(self, entity: str, wrench, efforts=_NO_EFFORTS) -> None:
        """The one input path of a controller (one compiled call): wrench (6,) [force; torque] in
        the base-link frame at its origin, applied only while that origin is under water; efforts
        (nj,) N m or N in the entity's `joint_names` order (EntityState; empty for an entity
        without joints), clamped to the URDF effort limits. Both held until the next call."""
        info = self._ent_info(entity)
        if not isinstance(wrench, np.ndarray):   # a controller's arrays pass as they are (1 us saved)
            wrench = np.asarray(wrench, dtype=float)
        if not isinstance(efforts, np.ndarray):
            efforts = np.asarray(efforts, dtype=float)
        if wrench.shape != (6,) or efforts.shape != (info[H_NJ],):   # the compiled call reads blindly
            raise ValueError(f"apply_control('{entity}'): wrench (6,) and efforts ({info[H_NJ]},) expected, "
                             f"got {wrench.shape} and {efforts.shape}")
        control_inputs(self._fbuf, self._ibuf, self._abuf, self._aibuf, info, wrench, efforts)
        if self._am_general:
            general_added_mass_forces(self._fbuf, self._ibuf, self._abuf, self._aibuf)

    def _ent_info(self, entity: str) -> np.ndarray:
        """The compiled calls' handle of `entity` (int64, physics_kernels.H_*)."""
        info = self._info.get(entity)
        if info is None:
            ent = self._ent(entity)
            info = np.r_[self._ent_index[ent.name], ent.body0, len(ent.joint_dofs),
                         ent.joint_dofs].astype(np.int64)
            self._info[entity] = info
        return info

    # ------------------------------------------------------------------ outputs
    def read_state(self, entity: str) -> np.ndarray:
        """The state of `entity` as one float64 array laid out by layouts.StateLayout(nj), one
        compiled call; the same array each call for an entity, overwritten by the next call (copy
        what you keep). VehicleController.update reads it as it is."""
        out = self._state_out.get(entity)
        if out is None:
            out = self._state_out[entity] = np.empty(state_layout(len(self._ent(entity).joint_names)).size)
        state_into(self._fbuf, self._ibuf, self._ent_info(entity), out)
        return out

    def entity_state(self, entity: str) -> EntityState:
        """`read_state` with names: an EntityState whose arrays are views of one private copy."""
        ent = self._ent(entity)
        return EntityState.of(self.read_state(entity).copy(), ent.joint_names, ent.effort_limit.copy())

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

    def link_twists(self) -> dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]:
        """entity -> link -> (w (3,), v (3,)): world-frame angular velocity and linear velocity of
        the link origin, as the compiled step computed them (copies)."""
        out: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
        for i, (ent, link) in enumerate(self._body_owner):
            out.setdefault(ent, {})[link] = (self._w[i].copy(), self._v[i].copy())
        return out

    def profile_parts(self) -> dict[str, "callable"]:
        """The full step's parts as callables, for profiling (benchmarks/bench_physics.py
        --breakdown): DART state read, the compiled step (kinematics, hydro, projection, added
        mass), setForces, and the added-mass part of the compiled step alone."""
        return {"read": self._read, "compute": self._compute,
                "set_forces": lambda: [s.setForces(g) for s, g in self._force_views],
                "added_mass": lambda: added_mass_forces(self._fbuf, self._ibuf, self._abuf, self._aibuf)}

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

    def contact_wrenches(self, entity: str) -> dict[str, np.ndarray]:
        """collision link -> (6,) [force (3,); torque about the link origin (3,)], world frame, N
        and N m: the wrench of the contacts on that link during the last step (the ForceSensor).

        DART 6.20 leaves Contact.force at zero and does not bind the bodies' constraint impulses,
        so the entity's total contact wrench comes from its root's equations of motion: the root
        rows of M ddq + h - tau (ddq includes the constraint velocity change over the step,
        joint-limit and joint-friction impulses do not reach the root rows; M and h are read after
        the step: O(dt) off while the configuration moves, exact at rest). That total is a link's
        when all the entity's contact points are on that link; with contacts on several links the
        split is not observable from the root, and those links read NaN."""
        ent = self._ent(entity)
        counts = self.contact_counts().get(entity, {})
        out = {lk: np.zeros(6) for lk in ent.collision_links}
        touching = [lk for lk, n in counts.items() if n > 0]
        if not touching:
            return out
        if len(touching) > 1:
            for lk in touching:
                out[lk] = np.full(6, np.nan)
            return out
        skel = ent.skel
        tau_c = (skel.getMassMatrix() @ skel.getAccelerations() + skel.getCoriolisAndGravityForces()
                 - skel.getForces())[:6]
        torque_root, force = tau_c[:3], tau_c[3:]   # FreeJoint rows: [torque about the origin; force], world
        lk = touching[0]
        i = ent.links.index(lk) + ent.body0
        r = self._p[i] - self._p[ent.body0]       # body0: the root (bodies are breadth first)
        out[lk] = np.concatenate((force, torque_root - np.cross(r, force)))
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
