"""Ray casts against the scene's VISUAL triangles (what UWSim's range sensor and multibeam hit).

UWSim intersects its OSG scene graph, i.e. the drawn geometry: the terrain, the objects and every
vehicle's visual meshes and primitives (docs/sensors.md, section 8). DART 6's raycast needs
the Bullet detector, which the world does not use, and the collision meshes are coarser than the
visual relief (the project's seabed collision mesh is up to 0.46 m off away from the site), so
this module keeps its own bounding-volume hierarchies (Embree through trimesh's backend,
embreex):

- static geometry (objects without dynamic <physics>, the terrain) in one BVH built once, in world
  coordinates;
- each moving part (a vehicle link's visuals, a dynamic object) in its own BVH in its own frame,
  built once; a cast maps the rays into that frame instead of moving the triangles.

Frames: everything is in the world (z up, the renderer's and physics' frame); link poses are
`entity -> link -> (4,4)` as `PhysicsWorld.link_poses()` gives them (a dynamic object:
`{object name: {any key: (4,4) object frame}}`). Distances are metres along unit directions.

Which geometry is drawn is the renderer's rule (uwscene.render_osmesa `_build_draws`): the same
mesh files (twins of .osg/.ive), the same visual origins, mesh scales and object mesh transforms.
The pure-numpy `backend="numpy"` (trimesh's ray_triangle) is the reference the tests compare with:
it is over 1000x slower (docs/sensors.md, section 8).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import Diagnostics
from .frames import homogeneous, rpy_rotation
from .meshes import load_mesh_cached, primitive_mesh
from .placement import object_mesh_transform, world_pose

BACKENDS = ("embree", "numpy")
_F32 = np.float32


@dataclass
class _Part:
    """One BVH: triangles in the frame of `source` (None: the world, static); a bounding sphere
    (centre (3,), radius) in that frame prunes the rays that cannot reach it."""
    entity: str | None
    link: str | None
    source: tuple | None          # ("link", entity, link) | ("object", name) | None (static)
    vertices: np.ndarray          # (n,3) float64, in the part's frame
    faces: np.ndarray             # (m,3) int
    centre: np.ndarray
    radius: float
    bvh: object = None


def _bvh(vertices: np.ndarray, faces: np.ndarray, backend: str):
    """A first-hit intersector over one triangle set: embree (float32, coordinates taken about
    the set's centre to keep float32 precision far from the origin) or trimesh's ray_triangle."""
    if backend == "embree":
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh
        centre = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
        sc = rtcore_scene.EmbreeScene()
        TriangleMesh(sc, (vertices - centre).astype(_F32), np.asarray(faces, np.int32))
        return sc, centre
    import trimesh
    from trimesh.ray.ray_triangle import RayMeshIntersector
    return RayMeshIntersector(trimesh.Trimesh(vertices, faces, process=False))


def _first_hits(bvh, backend: str, o: np.ndarray, d: np.ndarray, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
    """(n,) distance of the first hit with t0 <= t <= t1 along unit d from o, inf when none."""
    if backend == "embree":
        sc, centre = bvh
        start = (o - centre + d * t0[:, None]).astype(_F32)
        res = sc.run(start, d.astype(_F32), dists=(t1 - t0).astype(_F32), output=1)
        return np.where(res["primID"] >= 0, res["tfar"].astype(float) + t0, np.inf)
    out = np.full(len(o), np.inf)
    loc, ray, _ = bvh.intersects_location(o, d, multiple_hits=True)
    if len(ray):
        t = np.einsum("ij,ij->i", loc - o[ray], d[ray])
        ok = (t >= t0[ray]) & (t <= t1[ray])
        np.minimum.at(out, ray[ok], t[ok])
    return out


class RayScene:
    """The scene's visual triangles, ready for ray casts.

    scene: uwscene.scene.Scene; robots: vehicle name -> RobotSpec (their links' visuals);
    backend: "embree" (default) or "numpy" (trimesh's pure-numpy ray_triangle, the reference);
    resolver: unused today, kept symmetrical with the Renderer's signature. A mesh that cannot
    be loaded is a warning on `diag` (it is not hit), as the renderer does not draw it.
    """

    def __init__(self, scene, robots: dict, *, backend: str = "embree", diag: Diagnostics | None = None):
        if backend not in BACKENDS:
            raise ValueError(f"unknown ray-cast backend {backend!r} (valid: {', '.join(BACKENDS)})")
        self.backend = backend
        self.diag = diag if diag is not None else Diagnostics()
        self.scene = scene
        self._files: dict[str, list] = {}
        self.parts: list[_Part] = []
        groups: dict = {}            # source -> (entity, link, [vertices], [faces], count)
        for entity, link, source, T, meshes in self._geometry(scene, robots):
            ent, lk, vs, fs, k = groups.setdefault(source, [entity, link, [], [], 0])
            for md in meshes:
                vs.append(np.asarray(md.positions, float) @ T[:3, :3].T + T[:3, 3])
                fs.append(np.asarray(md.indices, np.int64) + k)
                k += len(vs[-1])
            groups[source][4] = k
        # one BVH per link or moving object, and one for every static object (merged)
        for source, (entity, link, vs, fs, _) in groups.items():
            if vs:
                self.parts.append(self._part(None if source is None else entity, link, source,
                                             np.vstack(vs), np.vstack(fs)))
        self.n_triangles = sum(len(p.faces) for p in self.parts)
        self._static = next((p for p in self.parts if p.source is None), None)
        self._moving = [p for p in self.parts if p.source is not None]

    def _part(self, entity, link, source, v, f) -> _Part:
        centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
        radius = float(np.linalg.norm(v - centre, axis=1).max())
        return _Part(entity, link, source, v, f, centre, radius, _bvh(v, f, self.backend))

    def _mesh_file(self, path: Path, line: int) -> list:
        """Sub-meshes of a mesh file, loaded once (a loadable twin stands in for .osg/.ive)."""
        return load_mesh_cached(path, self._files, lambda p, why: self.diag.warn(
            self.scene.path, line, f"mesh '{p}' is not hit by ray casts: {why}"))

    def _geometry(self, scene, robots):
        """(entity, link, source, (4,4) mesh -> part frame, [MeshData]) of every drawn element."""
        for v in scene.vehicles:
            spec = robots.get(v.name)
            if spec is None:
                continue
            for lk in spec.links:
                for g in lk.visuals:
                    origin = homogeneous(rpy_rotation(g.origin.rpy), g.origin.xyz)
                    if g.kind == "mesh":
                        if not g.filename or not Path(g.filename).is_file():
                            continue       # the renderer warns about it already
                        meshes = self._mesh_file(Path(g.filename), v.line)
                        origin = origin @ np.diag((*g.scale, 1.0))
                    else:
                        meshes = [primitive_mesh(g)]
                    yield v.name, lk.name, ("link", v.name, lk.name), origin, meshes
        for obj in scene.objects:
            if obj.path is None:
                continue
            ph = obj.physics
            moving = ph is not None and ph.mass > 0 and not ph.is_kinematic
            local = object_mesh_transform(obj)
            meshes = self._mesh_file(Path(obj.path), obj.file_line or obj.line)
            if moving:
                yield obj.name, None, ("object", obj.name), local, meshes
            else:
                yield obj.name, None, None, world_pose(scene, obj) @ local, meshes

    @staticmethod
    def _pose(part: _Part, poses: dict, initial: dict):
        """(4,4) part frame -> world now, or None when the poses lack the link (not hit)."""
        kind = part.source[0]
        if kind == "object":
            moved = poses.get(part.source[1]) or initial.get(part.source[1])
            return None if not moved else next(iter(moved.values()))
        lp = poses.get(part.entity) or initial.get(part.entity) or {}
        return lp.get(part.link)

    def cast(self, origins, directions, far, link_poses: dict, *, near=0.0, exclude: str | None = None,
             initial: dict | None = None) -> np.ndarray:
        """(n,) distance (m) to the first visual triangle along each ray, inf where none lies in
        [near, far].

        origins (n,3), directions (n,3) world frame (normalised here); near, far: scalars or (n,)
        m; link_poses: entity -> link -> (4,4) world (see the module docstring); exclude: an
        entity (vehicle or object name) the rays go through, e.g. the sensor's own vehicle;
        initial: poses for the entities `link_poses` leaves out (default: they are not hit).
        """
        o = np.atleast_2d(np.asarray(origins, float))
        d = np.atleast_2d(np.asarray(directions, float))
        d = d / np.sqrt((d * d).sum(axis=1))[:, None]
        n = len(o)
        t0 = np.broadcast_to(np.asarray(near, float), (n,))
        t1 = np.broadcast_to(np.asarray(far, float), (n,))
        # the static BVH first (no transform): its hits cut the moving parts' far limits
        best = np.full(n, np.inf)
        if self._static is not None:
            best = _first_hits(self._static.bvh, self.backend, o, d, t0, t1)
        initial = initial or {}
        parts, mats = [], []
        for part in self._moving:
            if part.entity != exclude:
                M = self._pose(part, link_poses, initial)
                if M is not None:
                    parts.append(part)
                    mats.append(M)
        if not parts:
            return best
        # one numpy pass: which rays pass within which part's bounding sphere (world frame)
        M = np.array(mats, float)                                        # (P,4,4)
        R = M[:, :3, :3]
        centres = (R @ np.array([p.centre for p in parts])[:, :, None])[:, :, 0] + M[:, :3, 3]
        radii = np.array([p.radius for p in parts]) * np.sqrt((R * R).sum(axis=1)).max(axis=1)
        rel = centres[None, :, :] - o[:, None, :]                        # (n,P,3)
        along = (rel * d[:, None, :]).sum(axis=2)                        # (n,P)
        tc = np.clip(along, t0[:, None], np.minimum(t1, best)[:, None])
        gap2 = (rel * rel).sum(axis=2) - 2 * tc * along + tc * tc
        near_part = gap2 <= radii * radii
        cand = np.flatnonzero(near_part.any(axis=0))
        if not len(cand):
            return best
        # nearest candidate parts first, so later ones can cut their rays' far limit
        cand = cand[np.argsort(np.where(near_part[:, cand], tc[:, cand], np.inf).min(axis=0))]
        inv = np.linalg.inv(M[cand])                                     # one call for every part
        for j, k in enumerate(cand):
            live = np.flatnonzero(near_part[:, k] & (t0 <= np.minimum(t1, best)))
            if not len(live):
                continue
            A = inv[j, :3, :3]
            lo = o[live] @ A.T + inv[j, :3, 3]
            ld = d[live] @ A.T
            sc = np.sqrt((ld * ld).sum(axis=1))            # local length of a world metre
            a1 = np.minimum(t1[live], best[live])
            t = _first_hits(parts[k].bvh, self.backend, lo, ld / sc[:, None], t0[live] * sc, a1 * sc) / sc
            best[live] = np.minimum(best[live], t)
        return best
