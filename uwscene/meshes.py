"""Mesh files and primitives as CPU geometry (numpy; trimesh + pycollada imported when a mesh is
loaded, no OpenGL), and UWSim's mesh rule that physics, the renderer and sync share.

Twin rule (UWSim's meshes are .osg/.ive, which neither trimesh, DART nor Gazebo reads): a mesh
in a format the reader does not load stands for the file of the same stem beside it with a
TWIN_SUFFIXES suffix (.dae, .stl, .obj, .ply, in that order). Without a twin, an OSG mesh is
converted once with OpenSceneGraph's osgconv (apt `openscenegraph`) into an OBJ in a cache keyed
by content (`osg_converted`); without osgconv it is not drawn, collided with or synced, and the
caller's warning says why (`unloadable_reason`). docs/scene_format.md, section 7.
"""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import tempfile
from contextlib import suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from uwscene.errors import mesh_load_errors

#: What load_mesh_file reads (trimesh; .dae through pycollada).
MESH_SUFFIXES = (".obj", ".stl", ".dae", ".ply", ".glb", ".gltf", ".off")
#: The twins looked for beside a mesh, in order: the formats that Gazebo and trimesh both load.
TWIN_SUFFIXES = (".dae", ".stl", ".obj", ".ply")
#: OpenSceneGraph's own formats (UWSim's meshes), which neither trimesh nor DART reads.
OSG_SUFFIXES = (".ive", ".osg", ".osgb", ".osgt")
PRIMITIVE_SECTIONS = 32
#: The apt package that gives osgconv.
OSGCONV_APT = "openscenegraph"
#: Environment variable naming the conversion cache (default ~/.cache/uwscene/meshes).
CACHE_ENV = "UWSCENE_MESH_CACHE"
#: Part of every cache key: bump it when the conversion recipe changes, so old entries miss.
_RECIPE = b"uwscene osgconv -> obj, recipe 1"
#: Seconds one osgconv run may take: a generous bound (the project's rock converts in 0.05 s).
OSGCONV_TIMEOUT_S = 600.0
# file names an OSG file references (images, sub-files): text .osg/.osgt quote them, binary
# .ive/.osgb store them length-prefixed (the length bytes may precede the name: see _references)
_REF_EXT = (rb"(?:png|jpe?g|bmp|tga|gif|tiff?|dds|rgba?|int|inta|sgi|ktx|hdr"
            rb"|osg|osgt|osgb|osgx|ive|obj|3ds|flt|stl|ply|dae)")
_REF = re.compile(rb'"([^"\x00-\x1f]+\.' + _REF_EXT + rb')"'
                  rb"|([\w./\\+~:-]+\." + _REF_EXT + rb")(?![\w.])", re.I)
# the texture lines of the .mtl that osgconv's OBJ writer makes: "map_Kd NAME" (no options)
_MTL_MAP = re.compile(r"^([ \t]*map_\w+[ \t]+)(.+?)[ \t]*$", re.M)
_failed: dict[Path, str] = {}   # OSG file -> why its last conversion failed (unloadable_reason)


def loadable_twin(path: Path | None, accept=MESH_SUFFIXES,
                  resolve: Callable[[str], Path | str | None] | None = None) -> Path | None:
    """The file to load for mesh `path`: `path` itself when its format is in `accept` (None if
    it does not exist), else its first twin: the same stem with a TWIN_SUFFIXES suffix beside
    it or, per suffix after the one beside it, the file `resolve(suffix)` finds; else, for an
    existing OSG file, its osgconv conversion (`osg_converted`); None if none of these."""
    if path is not None and path.suffix.lower() in accept:
        return path if path.is_file() else None
    for ext in TWIN_SUFFIXES:
        if path is not None and path.name and path.with_suffix(ext).is_file():
            return path.with_suffix(ext)
        found = resolve(ext) if resolve is not None else None
        if found is not None and Path(found).is_file():
            return Path(found)
    if path is not None and path.suffix.lower() in OSG_SUFFIXES and path.is_file():
        return osg_converted(path)
    return None


def unloadable_reason(path: Path | None) -> str:
    """Why loadable_twin found nothing for `path`, for the caller's one warning: osgconv
    missing (naming the apt package) or failing, or no twin and not an OSG file."""
    twins = "/".join(TWIN_SUFFIXES)
    if path is None or not path.is_file():
        return "file not found"
    if path.suffix.lower() not in OSG_SUFFIXES:
        return f"no {twins} twin beside it"
    if shutil.which("osgconv") is None:
        return (f"no {twins} twin beside it and osgconv is not installed "
                f"(apt-get install {OSGCONV_APT})")
    return f"no {twins} twin beside it and {_failed.get(path.resolve(), 'osgconv failed')}"


# -- osgconv conversion cache ------------------------------------------------------------------
def mesh_cache_dir() -> Path:
    """Where converted meshes live: $UWSCENE_MESH_CACHE, else ~/.cache/uwscene/meshes."""
    env = os.environ.get(CACHE_ENV)
    return Path(env) if env else Path.home() / ".cache" / "uwscene" / "meshes"


_versions: dict[str, str] = {}


def osgconv_version(osgconv: str) -> str:
    """What identifies the converter in the cache key: `osgversion --version-number` from the
    same package when it runs, else the osgconv executable's SHA-256 (memoised per path)."""
    if osgconv not in _versions:
        ver = None
        tool = shutil.which("osgversion")
        if tool is not None:
            try:
                run = subprocess.run([tool, "--version-number"], capture_output=True, text=True, timeout=30)
                ver = run.stdout.strip() if run.returncode == 0 and run.stdout.strip() else None
            except (OSError, subprocess.SubprocessError):
                ver = None
        _versions[osgconv] = (f"OpenSceneGraph {ver}" if ver else
                              "osgconv sha256 " + hashlib.sha256(Path(osgconv).read_bytes()).hexdigest())
    return _versions[osgconv]


def _candidates(name: str, base: Path) -> list[Path]:
    p = Path(name.replace("\\", "/"))
    return [p] if p.is_absolute() else [base / p, base / p.name]


def _references(path: Path, seen: set[Path] | None = None) -> list[tuple[str, Path]]:
    """(name as written, file) of every existing file `path` names, recursively through the OSG
    sub-files it names: quoted names in .osg/.osgt text, length-prefixed names in binary
    .ive/.osgb (a name's length bytes may read as leading characters, so up to 4 are dropped
    until a file is found), looked up at their absolute path, relative to the file's folder,
    or by their bare name in that folder (as osgDB's findDataFile does; OSG_FILE_PATH is not
    searched). Names that match no file add nothing."""
    seen = seen if seen is not None else {path.resolve()}
    out = []
    for m in _REF.finditer(path.read_bytes()):
        raw = (m.group(1) or m.group(2)).decode("latin-1")
        starts = (raw,) if m.group(1) else tuple(raw[k:] for k in range(5) if len(raw) > k)
        hit = next(((n, c) for n in starts for c in _candidates(n, path.parent) if c.is_file()), None)
        if hit is None or hit[1].resolve() in seen:
            continue
        seen.add(hit[1].resolve())
        out.append(hit)
        if hit[1].suffix.lower() in OSG_SUFFIXES:
            out.extend(_references(hit[1], seen))
    return out


def _stat_id(path: Path) -> tuple:
    st = path.stat()
    return st.st_mtime_ns, st.st_size, st.st_ino


# (osgconv, resolved path) -> (stat ids of the file and every reference, key): a scene names the
# same terrain from physics, rendering and sync, and hashing a large .ive each time costs more
# than the conversion lookup itself
_keys: dict[tuple[str, Path], tuple[tuple, tuple, str]] = {}


def osg_cache_key(path: Path, osgconv: str) -> str:
    """SHA-256 over the recipe, the converter's version, the file's bytes and the name and bytes
    of every file it references (`_references`): any change to one of them is a new entry.
    Memoised per file while its and its references' mtime, size and inode stay the same."""
    memo = _keys.get((osgconv, path.resolve()))
    if memo is not None:
        with suppress(OSError):
            if memo[0] == tuple(_stat_id(p) for p in memo[1]):
                return memo[2]
    h = hashlib.sha256(_RECIPE + b"\0" + osgconv_version(osgconv).encode() + b"\0")
    h.update(hashlib.sha256(path.read_bytes()).digest())
    refs = _references(path)
    for name, ref in refs:
        h.update(name.encode("utf-8", "surrogateescape") + b"\0" + hashlib.sha256(ref.read_bytes()).digest())
    files = (path, *(ref for _, ref in refs))
    key = h.hexdigest()
    _keys[(osgconv, path.resolve())] = (tuple(_stat_id(p) for p in files), files, key)
    return key


def osg_converted(path: Path) -> Path | None:
    """The OBJ that osgconv makes of OSG file `path` (positions, normals, texture coordinates,
    materials and textures in OSG's frame, as UWSim shows it; osgconv's OBJ writer drops vertex
    colours): from the cache when its key (`osg_cache_key`) is there, else converted once into
    a temporary folder renamed into place, so that parallel runs never see half an entry. None
    when osgconv is missing or fails (the reason is kept for `unloadable_reason`)."""
    path = Path(path)
    osgconv = shutil.which("osgconv")
    if osgconv is None:
        return None
    cache = mesh_cache_dir()
    entry = cache / osg_cache_key(path, osgconv)
    out = entry / (path.stem + ".obj")
    if out.is_file():
        return out
    try:
        cache.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{entry.name[:16]}-", dir=cache))
    except OSError as exc:
        _failed[path.resolve()] = f"the mesh cache {cache} is not writable ({exc.strerror or exc})"
        return None
    try:
        problem = _convert(osgconv, path, tmp / out.name)
        if problem is not None:
            _failed[path.resolve()] = problem
            return None
        try:
            tmp.rename(entry)          # atomic; another run may have made the same entry first
        except OSError:
            if not out.is_file():
                raise
        return out
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _convert(osgconv: str, src: Path, obj: Path) -> str | None:
    """Run `osgconv src obj` (OSG's OBJ writer does not rotate; its reader is not involved), then
    copy the textures the .mtl names beside it and point the .mtl at the copies. None when done,
    else what went wrong, in one line."""
    try:
        run = subprocess.run([osgconv, str(src.resolve()), str(obj)], cwd=src.parent, capture_output=True,
                             text=True, errors="replace", timeout=OSGCONV_TIMEOUT_S)
    except (OSError, subprocess.SubprocessError) as exc:
        return f"osgconv failed to run ({exc})"
    if run.returncode != 0 or not obj.is_file():
        said = " ".join((run.stderr + " " + run.stdout).split())[:200] or f"exit status {run.returncode}"
        return f"osgconv could not convert it ({said})"
    mtl = obj.with_suffix(".mtl")
    if mtl.is_file():
        copied: dict[str, str] = {}

        def local(m: re.Match) -> str:
            name = m.group(2)
            if name not in copied:     # unique names: two folders may hold the same file name
                found = next((c for c in _candidates(name, src.parent) if c.is_file()), None)
                copied[name] = name if found is None else f"tex{len(copied)}_{found.name}"
                if found is not None:
                    shutil.copyfile(found, obj.parent / copied[name])
            return m.group(1) + copied[name]
        mtl.write_text(_MTL_MAP.sub(local, mtl.read_text(errors="replace")))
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


def load_mesh_cached(path: Path, cache: dict, warn: Callable[[Path, str], None]) -> list[MeshData]:
    """The sub-meshes of mesh `path` through its loadable twin (an .osg/.ive: its twin or its
    osgconv conversion), loaded once per `cache` ({str path: parts}); a missing or unreadable
    file calls `warn(the file tried, reason)` once and gives []."""
    path = loadable_twin(path) or path
    key = str(path)
    if key not in cache:
        try:
            if path.suffix.lower() in OSG_SUFFIXES and path.is_file():
                raise ValueError(unloadable_reason(path))
            cache[key] = load_mesh_file(path)
        except mesh_load_errors() as exc:
            warn(path, str(exc))
            cache[key] = []
    return cache[key]
