"""Mesh files and primitives as CPU geometry (numpy; trimesh + pycollada imported when a mesh is
loaded, no OpenGL), and UWSim's mesh twin rule that physics, the renderer and sync share.

Twin rule (UWSim's meshes are .osg/.ive, which neither trimesh, DART nor Gazebo reads): a mesh
in a format the reader does not load stands for the file of the same stem beside it with a
TWIN_SUFFIXES suffix (.dae, .stl, .obj, .ply, in that order); without one it is not drawn,
collided with or synced, and a warning says so.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

#: What load_mesh_file reads (trimesh; .dae through pycollada).
MESH_SUFFIXES = (".obj", ".stl", ".dae", ".ply", ".glb", ".gltf", ".off")
#: The twins looked for beside a mesh, in order: the formats that Gazebo and trimesh both load.
TWIN_SUFFIXES = (".dae", ".stl", ".obj", ".ply")
#: OpenSceneGraph's own formats (UWSim's meshes), which neither trimesh nor DART reads.
OSG_SUFFIXES = (".ive", ".osg", ".osgb", ".osgt")
PRIMITIVE_SECTIONS = 32


def loadable_twin(path: Path | None, accept=MESH_SUFFIXES,
                  resolve: Callable[[str], Path | str | None] | None = None) -> Path | None:
    """The file to load for mesh `path`: `path` itself when its format is in `accept` (None if
    it does not exist), else its first twin: the same stem with a TWIN_SUFFIXES suffix beside
    it or, per suffix after the one beside it, the file `resolve(suffix)` finds; None if none."""
    if path is not None and path.suffix.lower() in accept:
        return path if path.is_file() else None
    for ext in TWIN_SUFFIXES:
        if path is not None and path.name and path.with_suffix(ext).is_file():
            return path.with_suffix(ext)
        found = resolve(ext) if resolve is not None else None
        if found is not None and Path(found).is_file():
            return Path(found)
    return None


@dataclass
class MeshData:
    """CPU geometry: positions (n,3), normals (n,3), uv (n,2), colors (n,4) float, indices (m,3)."""
    positions: np.ndarray
    normals: np.ndarray
    uv: np.ndarray
    colors: np.ndarray
    indices: np.ndarray
    has_vertex_colors: bool = False
    image: np.ndarray | None = None   # (H,W,4) uint8, row 0 = top
    base_rgba: tuple | None = None    # the mesh file's own material colour

    def key(self) -> str:
        h = hashlib.sha1()
        for a in (self.positions, self.normals, self.uv, self.colors, self.indices):
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()


def _from_trimesh(m, flat: bool = False) -> MeshData:
    if flat:
        m = m.copy()
        m.unmerge_vertices()
    n = len(m.vertices)
    uv = np.zeros((n, 2), np.float32)
    colors = np.ones((n, 4), np.float32)
    has_vc, image, base = False, None, None
    vis = getattr(m, "visual", None)
    if vis is not None and vis.kind == "texture":
        mat = getattr(vis, "material", None)
        if vis.uv is not None and len(vis.uv) == n:
            uv = np.asarray(vis.uv, np.float32)
            img = getattr(mat, "image", None) or getattr(mat, "baseColorTexture", None)
            if img is not None:
                image = np.asarray(img.convert("RGBA"), dtype=np.uint8)
        col = getattr(mat, "diffuse", None)
        if col is None:
            col = getattr(mat, "baseColorFactor", None)
        if col is not None:
            base = tuple(float(x) / 255.0 for x in np.asarray(col).ravel()[:4])
    elif vis is not None and vis.kind in ("vertex", "face"):
        colors = np.asarray(vis.vertex_colors, np.float32)[:, :4] / 255.0
        has_vc = True
    normals = np.asarray(m.vertex_normals, np.float32) if n else np.zeros((0, 3), np.float32)
    return MeshData(np.asarray(m.vertices, np.float32), normals, uv, colors,
                     np.asarray(m.faces, np.uint32), has_vc, image, base)


def primitive_mesh(geom) -> MeshData:
    """A URDF box / cylinder / sphere as flat-shaded triangles in its own frame."""
    import trimesh
    if geom.kind == "box":
        return _from_trimesh(trimesh.creation.box(extents=geom.size), flat=True)
    if geom.kind == "cylinder":
        return _from_trimesh(trimesh.creation.cylinder(radius=geom.radius, height=geom.length,
                                                       sections=PRIMITIVE_SECTIONS), flat=True)
    if geom.kind == "sphere":
        return _from_trimesh(trimesh.creation.icosphere(subdivisions=2, radius=geom.radius))
    raise ValueError(f"not a primitive: {geom.kind}")


def load_mesh_file(path: Path) -> list[MeshData]:
    """Every sub-mesh of a mesh file (trimesh + pycollada), in the file's frame. Raises
    ValueError for a format not in MESH_SUFFIXES or a file without triangles, and what the
    loaders raise (errors.mesh_load_errors)."""
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ValueError(f"format {path.suffix} is not supported (supported: {' '.join(MESH_SUFFIXES)})")
    import trimesh
    loaded = trimesh.load(str(path))
    if isinstance(loaded, trimesh.Scene):
        meshes = loaded.dump() if hasattr(loaded, "dump") else list(loaded.geometry.values())
        if isinstance(meshes, trimesh.Trimesh):
            meshes = [meshes]
    else:
        meshes = [loaded]
    out = [_from_trimesh(m) for m in meshes if isinstance(m, trimesh.Trimesh) and len(m.faces)]
    if not out:
        raise ValueError("no triangles")
    return out
