"""Off-screen underwater renderer (OpenGL 3.3 core on OSMesa): virtual cameras, depth, CameraInfo.

Frames: everything is drawn in the OSG world (z up, the main camera's and the shaders' frame);
entities are placed from the scene frame by `uwscene.placement`. A camera looks along -Z
of its frame with +Y up; the ROS optical frame is that frame rotated by Rx(pi). Images come back
with a top-left origin (the projection is flipped vertically, so no copy is needed).

The water stage is the GLSL twin of `uwscene.water` (same formulas and order of operations; the
distance/depth terms per vertex as osgOcean evaluates them, lighting and fog per pixel).
GL resources belong to the Renderer (meshes cached by content hash), never to data objects.
Cameras come from `uwscene.camera`, geometry from `uwscene.meshes`, GLSL from uwscene/shaders/.
"""
from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import math
import re
import struct
import zlib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from . import render_backend_osmesa as _backend  # sets PYOPENGL_PLATFORM before OpenGL loads
from .camera import CameraInfo, CameraSpec, scene_cameras
from .errors import Diagnostics, SceneError, writing
from .frames import homogeneous, rpy_rotation
from .meshes import MeshData, load_mesh_cached, primitive_mesh
from .placement import initial_link_poses, object_mesh_transform, world_pose
from .water import (AMBIENT, DIFFUSE, INSCATTER_DEPTH_K, SPECULAR, SPECULAR_EXPONENT,
                    SUN_DIRECTION, WATER_MODELS, WaterModel)

GL = _backend.GL
from OpenGL.error import GLError  # noqa: E402
# unchecked entry points for the per-draw hot loop (PyOpenGL's wrappers cost ~10 us a call)
from OpenGL.raw.GL.VERSION.GL_1_0 import glReadPixels as _raw_read_pixels  # noqa: E402
from OpenGL.raw.GL.VERSION.GL_1_1 import glDrawElements as _raw_draw_elements  # noqa: E402
from OpenGL.raw.GL.VERSION.GL_2_0 import glUniform1f as _raw_uniform_1f  # noqa: E402
from OpenGL.raw.GL.VERSION.GL_2_0 import glUniform1i as _raw_uniform_1i  # noqa: E402
from OpenGL.raw.GL.VERSION.GL_2_0 import glUniform3f as _raw_uniform_3f  # noqa: E402
from OpenGL.raw.GL.VERSION.GL_2_0 import glUniform4f as _raw_uniform_4f  # noqa: E402
from OpenGL.raw.GL.VERSION.GL_2_0 import glUniformMatrix3fv as _raw_uniform_m3  # noqa: E402
from OpenGL.raw.GL.VERSION.GL_2_0 import glUniformMatrix4fv as _raw_uniform_m4  # noqa: E402
from OpenGL.raw.GL.VERSION.GL_3_0 import glBindVertexArray as _raw_bind_vao  # noqa: E402
from OpenGL.raw.GL.VERSION.GL_3_0 import glUniform1ui as _raw_uniform_1ui  # noqa: E402

#: osgOcean SiltEffect at UWSim's intensity (docs/image_formation.md, section 4).
SILT_INTENSITY = 0.07
SILT_SIZE_M = 0.02 + 0.03 * SILT_INTENSITY
SILT_GREY = 0.85 - 0.1 * SILT_INTENSITY
SILT_DENSITY_PER_M3 = 8.2 * SILT_INTENSITY
#: Side of the particle cube that travels with the eye (m): osgOcean's near transition (25 m)
#: bounds where silt is drawn as sprites; beyond it fog hides them anyway.
SILT_BOX_M = 25.0
#: Every draw is frustum-culled by its bounding sphere; meshes of more than 2x this many
#: triangles are also split into tiles of about this size, culled one by one.
CHUNK_FACES = 256
DEFAULT_RGBA = (0.7, 0.7, 0.7, 1.0)


# ----------------------------------------------------------------------------------- shaders
# uwscene/shaders/*.glsl, read when a Renderer starts. The mesh and particle vertex shaders
# include water_vertex.glsl: the water terms that depend on distance and depth only, evaluated
# per vertex and interpolated as osgOcean's computeScattering does; fog stays per fragment
# (gl_FogFragCoord). c = lit * v_ext + v_insc:
#   uwsim  v_ext = lightRate exp(-2 att d), v_insc = diffuse (1 - ext e^-kd h);
#   jerlov v_ext = lightRate e^-c h e^-c d, v_insc = B (1 - e^-c d);
#   none   v_ext = lightRate, v_insc = 0.
_INCLUDE = re.compile(r'^#include "([\w.]+)"\n', re.M)
#: program -> (vertex shader, fragment shader, the fragment shader's MODE)
PROGRAMS = {
    "surface": ("mesh_vertex.glsl", "fragment.glsl", 0),
    "particle": ("particle_vertex.glsl", "fragment.glsl", 1),
    "background": ("background_vertex.glsl", "fragment.glsl", 2),
    "depth": ("mesh_vertex.glsl", "fragment.glsl", 3),
    "depth_particle": ("particle_vertex.glsl", "depth_particle_fragment.glsl", 0),
}


def _shader_file(name: str) -> str:
    """shaders/NAME with each `#include "X"` line replaced by shaders/X (recursively)."""
    text = (resources.files("uwscene") / "shaders" / name).read_text(encoding="utf-8")
    return _INCLUDE.sub(lambda m: _shader_file(m.group(1)), text)


def shader_source(name: str, mode: int = 0) -> str:
    """GLSL text of shaders/NAME, includes expanded and its `%(field)` slots filled: MODE and
    the lighting and water constants of uwscene.water (a literal % is written %%)."""
    return _shader_file(name) % {
        "mode": mode, "sun": ", ".join(f"{x:.9f}" for x in SUN_DIRECTION),
        "amb": f"{AMBIENT:.9f}", "dif": f"{DIFFUSE:.9f}", "spec": f"{SPECULAR:.9f}",
        "spec_exp": f"{SPECULAR_EXPONENT:.3f}", "kd": f"{INSCATTER_DEPTH_K:.6f}"}


def program_sources() -> dict[str, tuple[str, str]]:
    """program -> (vertex, fragment) GLSL text, as the Renderer compiles them (see PROGRAMS)."""
    return {k: (shader_source(v), shader_source(f, mode)) for k, (v, f, mode) in PROGRAMS.items()}


def _compile(vert: str, frag: str) -> int:
    prog = GL.glCreateProgram()
    for src, kind in ((vert, GL.GL_VERTEX_SHADER), (frag, GL.GL_FRAGMENT_SHADER)):
        sh = GL.glCreateShader(kind)
        GL.glShaderSource(sh, src)
        GL.glCompileShader(sh)
        if not GL.glGetShaderiv(sh, GL.GL_COMPILE_STATUS):
            raise RuntimeError("shader compile failed: " + GL.glGetShaderInfoLog(sh).decode())
        GL.glAttachShader(prog, sh)
        GL.glDeleteShader(sh)
    GL.glLinkProgram(prog)
    if not GL.glGetProgramiv(prog, GL.GL_LINK_STATUS):
        raise RuntimeError("shader link failed: " + GL.glGetProgramInfoLog(prog).decode())
    return prog


class _Program:
    def __init__(self, vert: str, frag: str):
        self.id = _compile(vert, frag)
        self._loc: dict[str, int] = {}
        self.static_for: str | None = None   # camera whose constant uniforms are loaded
        self.particle_for: str | None = None  # camera whose constant particle uniforms are loaded

    def loc(self, name: str) -> int:
        if name not in self._loc:
            self._loc[name] = GL.glGetUniformLocation(self.id, name)
        return self._loc[name]

    # raw (unchecked) calls: these run several times a frame; render() checks glGetError once
    def mat4(self, name, m):
        _raw_uniform_m4(self.loc(name), 1, 1, np.ascontiguousarray(m, np.float32))

    def mat3(self, name, m):
        _raw_uniform_m3(self.loc(name), 1, 1, np.ascontiguousarray(m, np.float32))

    def vec3(self, name, v):
        x, y, z = (float(c) for c in v)
        _raw_uniform_3f(self.loc(name), x, y, z)

    def vec4(self, name, v):
        _raw_uniform_4f(self.loc(name), *(float(c) for c in v))

    def f(self, name, x):
        _raw_uniform_1f(self.loc(name), float(x))

    def i(self, name, x):
        _raw_uniform_1i(self.loc(name), int(x))

    def u(self, name, x):
        _raw_uniform_1ui(self.loc(name), int(x) & 0xFFFFFFFF)


def _chunk_faces(pos: np.ndarray, faces: np.ndarray):
    """Faces sorted into a grid of tiles over the mesh's two widest axes (for frustum culling);
    a mesh of fewer than 2 * CHUNK_FACES faces is one tile.

    -> (indices (m*3,) uint32 C-order, chunks (k,2) [first index, index count] int64,
    centres (k,3), radii (k,) bounding spheres in the mesh frame)."""
    n = len(faces)
    if n < 2 * CHUNK_FACES:
        tile = np.zeros(n, int)
    else:
        cen = pos[faces].mean(axis=1)
        axes = np.argsort(np.ptp(cen, axis=0))[::-1][:2]
        g = int(math.ceil(math.sqrt(n / CHUNK_FACES)))
        cell = []
        for a in axes:
            lo, hi = cen[:, a].min(), cen[:, a].max()
            cell.append(np.minimum(((cen[:, a] - lo) / max(hi - lo, 1e-9) * g).astype(int), g - 1))
        tile = cell[0] * g + cell[1]
        order = np.argsort(tile, kind="stable")
        faces, tile = faces[order], tile[order]
    starts = np.flatnonzero(np.r_[True, tile[1:] != tile[:-1]])
    counts = np.diff(np.r_[starts, n])
    chunks, centres, radii = [], [], []
    for s0, c in zip(starts, counts):
        v = pos[faces[s0:s0 + c].ravel()]
        lo, hi = v.min(axis=0), v.max(axis=0)
        centres.append((lo + hi) / 2)
        radii.append(np.linalg.norm(hi - lo) / 2)
        chunks.append((s0 * 3, c * 3))
    return (np.ascontiguousarray(faces.ravel()), np.array(chunks, np.int64).reshape(-1, 2),
            np.array(centres, float).reshape(-1, 3), np.array(radii, float))


_ALL_SPACE = np.array([[0.0, 0.0, 0.0, 1.0]] * 6)   # six planes every point is inside


def _frustum_planes(view_proj: np.ndarray) -> np.ndarray:
    """(6,4) inward planes (a,b,c,d), unit normals, of a (4,4) view-projection (Gribb-Hartmann)."""
    m = view_proj
    planes = np.array([m[3] + m[0], m[3] - m[0], m[3] + m[1], m[3] - m[1], m[3] + m[2], m[3] - m[2]])
    return planes / np.linalg.norm(planes[:, :3], axis=1, keepdims=True)


@dataclass
class _GpuMesh:
    vao: int
    buffers: tuple
    count: int
    texture: int
    has_vertex_colors: bool
    base_rgba: tuple | None
    # spatial tiles (one for a small mesh), culled against the view frustum: chunks (k,2)
    # [first index, index count], bounding spheres' centres (k,3) and radii (k,) in the mesh frame
    chunks: np.ndarray
    centres: np.ndarray
    radii: np.ndarray


@dataclass
class _Draw:
    gpu: _GpuMesh
    entity: str | None        # vehicle name (posed by link_poses) or None for a fixed object
    link: str | None
    local: np.ndarray         # (4,4) mesh -> link frame (or -> world for objects)
    rgba: tuple
    use_vertex_colors: bool
    object_name: str | None = None
    mesh: MeshData | None = None   # CPU copy, for exporting the drawn geometry (draw_list)
    fixed: np.ndarray | None = None  # (4,4) world of a static object's mesh


_TARGET_BYTES_PER_PIXEL = 4 + 4 + 4 + 4    # RGBA8, R32F and two 24-bit depth buffers (4 bytes each)


class _OutOfMemory(Exception):
    """GL_OUT_OF_MEMORY while allocating a _Target."""


def gl_size_limits() -> dict[str, tuple[int, int]]:
    """The largest framebuffer (width, height) the current GL context allows, per limit name:
    our targets are renderbuffers read back as images, the viewport must cover them, and a
    texture of the same size must be possible for a backend that renders to textures."""
    rb = int(GL.glGetIntegerv(GL.GL_MAX_RENDERBUFFER_SIZE))
    tex = int(GL.glGetIntegerv(GL.GL_MAX_TEXTURE_SIZE))
    vw, vh = (int(x) for x in np.ravel(GL.glGetIntegerv(GL.GL_MAX_VIEWPORT_DIMS)))
    return {"GL_MAX_RENDERBUFFER_SIZE": (rb, rb), "GL_MAX_TEXTURE_SIZE": (tex, tex),
            "GL_MAX_VIEWPORT_DIMS": (vw, vh)}


class _Target:
    """A framebuffer of one size: RGBA8 colour + R32F metric depth + a depth buffer.
    Raises _OutOfMemory (nothing left allocated) when GL cannot allocate it."""

    def __init__(self, w: int, h: int):
        self.w, self.h = w, h
        GL.glGetError()   # start from a clean error flag: only this allocation's error counts
        self.fbo_color = GL.glGenFramebuffers(1)
        self.fbo_depth = GL.glGenFramebuffers(1)
        self.rbs = GL.glGenRenderbuffers(4)
        rb_color, rb_z1, rb_float, rb_z2 = (int(x) for x in self.rbs)
        try:
            for fbo, rb, fmt, rbz in ((self.fbo_color, rb_color, GL.GL_RGBA8, rb_z1),
                                      (self.fbo_depth, rb_float, GL.GL_R32F, rb_z2)):
                for buf, f in ((rb, fmt), (rbz, GL.GL_DEPTH_COMPONENT24)):
                    GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, buf)
                    GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, f, w, h)
                    # Mesa reports a failed allocation by GL_OUT_OF_MEMORY or, as llvmpipe does
                    # when malloc fails, by leaving the renderbuffer 0x0 without an error
                    if (GL.glGetError() == GL.GL_OUT_OF_MEMORY or GL.glGetRenderbufferParameteriv(
                            GL.GL_RENDERBUFFER, GL.GL_RENDERBUFFER_WIDTH) != w):
                        raise _OutOfMemory
                GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fbo)
                GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_RENDERBUFFER, rb)
                GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT, GL.GL_RENDERBUFFER, rbz)
                if GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER) != GL.GL_FRAMEBUFFER_COMPLETE:
                    raise RuntimeError(f"incomplete framebuffer {w}x{h}")
        except GLError as e:   # PyOpenGL's error checking reports it before glGetError can
            self.delete()
            if e.err == GL.GL_OUT_OF_MEMORY:
                raise _OutOfMemory from None
            raise
        except BaseException:
            self.delete()
            raise

    def delete(self):
        GL.glDeleteFramebuffers(2, [self.fbo_color, self.fbo_depth])
        GL.glDeleteRenderbuffers(4, self.rbs)


_FIXED = object()   # marks a static object's pose in the draw-plan key


def _pose_source(d: "_Draw") -> tuple:
    return ("object", d.object_name) if d.entity is None else ("link", d.entity, d.link)


def _read_into(arr: np.ndarray, w: int, h: int, fmt, typ) -> np.ndarray:
    """Read the bound framebuffer into arr; raises RuntimeError on any GL error of the frame
    (the per-frame calls are unchecked raw entry points, so this is where errors surface)."""
    _raw_read_pixels(0, 0, w, h, fmt, typ, arr.ctypes.data_as(ctypes.c_void_p))
    err = GL.glGetError()
    if err:
        raise RuntimeError(f"OpenGL error 0x{err:04x} while rendering")
    return arr


class Renderer:
    """Renders a scene's cameras at any state. GL 3.3 core on OSMesa; owns every GL resource.

    scene: uwscene.scene.Scene; robots: vehicle name -> RobotSpec (visuals drawn per link);
    width/height override every camera's resolution (intrinsics scale with it); particles: silt
    on/off; water_model: "uwsim" (osgOcean's look) or "jerlov" (physically based, see water.py);
    seed: particle layout and the per-frame noise sequence. Use as a context manager.
    """

    def __init__(self, scene, robots: dict, *, resolver=None, width: int | None = None,
                 height: int | None = None, particles: bool = True, water_model: str = "uwsim",
                 seed: int = 0, diag: Diagnostics | None = None, jerlov_type: float = 0.2,
                 culling: bool = True):
        if water_model not in WATER_MODELS:
            raise SceneError(scene.path, 0, f"unknown water model {water_model!r} (valid: {', '.join(WATER_MODELS)})")
        self.scene, self.robots, self.resolver = scene, dict(robots), resolver
        self.diag = diag if diag is not None else Diagnostics()
        self.water = WaterModel.from_scene(scene, water_model, jerlov_type)
        # silt is one of the shader effects that disableShaders=1 turns off in UWSim
        self.particles = bool(particles) and self.water.kind != "none"
        self.seed = int(seed)
        self.culling = bool(culling)   # False draws every tile (tests: culling changes no pixel)
        self._closed = True
        self._cameras = scene_cameras(scene, self.robots, width, height, self.diag)
        self._meshes: dict[str, _GpuMesh] = {}
        self._file_cache: dict[str, list[MeshData]] = {}
        self._targets: dict[tuple[int, int], _Target] = {}
        self._initial_poses: dict | None = None
        self._backend = _backend.OSMesaBackend()
        self._closed = False
        try:
            self._init_gl()
            self._draws = self._build_draws()
            self._index_tiles()
        except BaseException:
            self.close()   # no context left behind by a failed set-up
            raise

    # ---- set-up
    def _init_gl(self) -> None:
        src = program_sources()
        self._prog = _Program(*src["surface"])
        self._prog_particle = _Program(*src["particle"])
        self._prog_bg = _Program(*src["background"])
        self._prog_depth = _Program(*src["depth"])
        self._prog_depth_particle = _Program(*src["depth_particle"])
        self._empty_vao = GL.glGenVertexArrays(1)
        GL.glEnable(GL.GL_DEPTH_TEST)
        GL.glEnable(GL.GL_PROGRAM_POINT_SIZE)
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)
        GL.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
        self._gl_limits = gl_size_limits()
        rng = np.random.default_rng(self.seed)
        self._n_particles = int(round(SILT_DENSITY_PER_M3 * SILT_BOX_M ** 3))
        pts = rng.random((self._n_particles, 3), dtype=np.float64).astype(np.float32)
        self._particle_vao = GL.glGenVertexArrays(1)
        GL.glBindVertexArray(self._particle_vao)
        self._particle_vbo = GL.glGenBuffers(1)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self._particle_vbo)
        GL.glBufferData(GL.GL_ARRAY_BUFFER, pts.nbytes, pts, GL.GL_STATIC_DRAW)
        GL.glEnableVertexAttribArray(0)
        GL.glVertexAttribPointer(0, 3, GL.GL_FLOAT, GL.GL_FALSE, 12, ctypes.c_void_p(0))
        GL.glBindVertexArray(0)

    def _upload(self, md: MeshData) -> _GpuMesh:
        key = md.key() + ("" if md.image is None else hashlib.sha1(md.image.tobytes()).hexdigest())
        if key in self._meshes:
            return self._meshes[key]
        inter = np.hstack([md.positions, md.normals, md.uv, md.colors]).astype(np.float32)
        idx, chunks, centres, radii = _chunk_faces(md.positions, np.asarray(md.indices, np.uint32))
        vao = GL.glGenVertexArrays(1)
        GL.glBindVertexArray(vao)
        vbo, ebo = (int(b) for b in GL.glGenBuffers(2))
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, vbo)
        GL.glBufferData(GL.GL_ARRAY_BUFFER, inter.nbytes, inter, GL.GL_STATIC_DRAW)
        GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, ebo)
        GL.glBufferData(GL.GL_ELEMENT_ARRAY_BUFFER, idx.nbytes, idx, GL.GL_STATIC_DRAW)
        stride = 12 * 4
        for loc, size, off in ((0, 3, 0), (1, 3, 12), (2, 2, 24), (3, 4, 32)):
            GL.glEnableVertexAttribArray(loc)
            GL.glVertexAttribPointer(loc, size, GL.GL_FLOAT, GL.GL_FALSE, stride, ctypes.c_void_p(off))
        GL.glBindVertexArray(0)
        tex = 0
        if md.image is not None:
            tex = int(GL.glGenTextures(1))
            GL.glBindTexture(GL.GL_TEXTURE_2D, tex)
            img = np.ascontiguousarray(md.image[::-1])  # GL rows start at the bottom (v = 0)
            GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGBA8, img.shape[1], img.shape[0], 0,
                            GL.GL_RGBA, GL.GL_UNSIGNED_BYTE, img)
            GL.glGenerateMipmap(GL.GL_TEXTURE_2D)
            GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MIN_FILTER, GL.GL_LINEAR_MIPMAP_LINEAR)
            GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MAG_FILTER, GL.GL_LINEAR)
        gm = _GpuMesh(int(vao), (vbo, ebo), int(idx.size), tex, md.has_vertex_colors, md.base_rgba,
                      chunks, centres, radii)
        self._meshes[key] = gm
        return gm

    def _texture_image(self, name: str | None) -> np.ndarray | None:
        if not name:
            return None
        p = Path(name)
        if not p.is_file() and self.resolver is not None:
            p = self.resolver.resolve(name) or p
        if not p.is_file():
            return None
        import cv2
        img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
        if img is None:
            return None
        if img.ndim == 2:
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2RGBA)
        elif img.shape[2] == 3:
            img = cv2.cvtColor(img, cv2.COLOR_BGR2RGBA)
        else:
            img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGBA)
        return img

    def _mesh_file(self, path: Path, where, line: int) -> list[MeshData]:
        # an .osg/.ive is drawn from its twin or conversion; a missing/unreadable mesh is a warning
        return load_mesh_cached(path, self._file_cache,
                                lambda p, why: self.diag.warn(where, line, f"mesh '{p}' not drawn: {why}"))

    def _geometry_draws(self, g, entity: str, link: str, where) -> list[_Draw]:
        origin = homogeneous(rpy_rotation(g.origin.rpy), g.origin.xyz)
        mat = g.material
        rgba = tuple(mat.rgba) if (mat is not None and mat.rgba is not None) else None
        image = self._texture_image(mat.texture) if mat is not None else None
        if g.kind == "mesh":
            path = Path(g.filename) if g.filename else None
            if path is None or not path.is_file():
                self.diag.warn(where, 0, f"link '{link}' of '{entity}': mesh "
                                         f"'{g.filename_as_written or g.filename}' not found (not drawn)")
                return []
            parts = self._mesh_file(path, where, 0)
            local = origin @ np.diag((*g.scale, 1.0))
        else:
            parts = [primitive_mesh(g)]
            local = origin
        out = []
        for md in parts:
            if image is not None and md.image is None:
                md = dataclasses.replace(md, image=image)
            gm = self._upload(md)
            use_vc = gm.has_vertex_colors and rgba is None
            color = rgba or gm.base_rgba or (DEFAULT_RGBA if gm.texture == 0 else (1.0, 1.0, 1.0, 1.0))
            out.append(_Draw(gm, entity, link, local, tuple(color), use_vc, mesh=md))
        return out

    def _build_draws(self) -> list[_Draw]:
        # vehicles first, big objects (the terrain) last: early depth rejection then skips the
        # terrain fragments hidden behind the robots
        draws: list[_Draw] = []
        for v in self.scene.vehicles:
            spec = self.robots.get(v.name)
            if spec is None:
                continue
            for lk in spec.links:
                for g in lk.visuals:
                    draws.extend(self._geometry_draws(g, v.name, lk.name, spec.source or v.file))
        for obj in self.scene.objects:
            if obj.path is None:
                self.diag.warn(self.scene.path, obj.file_line or obj.line,
                               f"object '{obj.name}': mesh '{obj.file}' not found (not drawn)")
                continue
            local = object_mesh_transform(obj)
            fixed = world_pose(self.scene, obj) @ local
            for md in self._mesh_file(Path(obj.path), self.scene.path, obj.file_line or obj.line):
                gm = self._upload(md)
                color = gm.base_rgba or (DEFAULT_RGBA if gm.texture == 0 else (1.0, 1.0, 1.0, 1.0))
                draws.append(_Draw(gm, None, None, local, tuple(color), gm.has_vertex_colors,
                                   object_name=obj.name, mesh=md, fixed=fixed))
        return draws

    def _index_tiles(self) -> None:
        """Every draw's tiles in flat arrays, for culling all of them in one numpy pass."""
        spans, owner, centres, radii, k0 = [], [], [], [], 0
        for k, d in enumerate(self._draws):
            n = len(d.gpu.chunks)
            spans.append((k0, k0 + n))
            owner.append(np.full(n, k))
            centres.append(d.gpu.centres)
            radii.append(d.gpu.radii)
            k0 += n
        self._tile_span = spans
        self._tile_owner = np.concatenate(owner) if owner else np.zeros(0, int)
        self._tile_centres = np.concatenate(centres) if centres else np.zeros((0, 3))
        self._tile_radii = np.concatenate(radii) if radii else np.zeros(0)
        self._sources = list(dict.fromkeys(_pose_source(d) for d in self._draws))
        self._plan_cache = None

    def _source_pose(self, src: tuple, poses: dict):
        """The pose a group of draws hangs on: (4,4) float, _FIXED (a static object) or None
        (a link the poses do not have: not drawn); mirrors _link_world."""
        if src[0] == "object":
            moved = poses.get(src[1])
            return _FIXED if moved is None else np.asarray(next(iter(moved.values())), float)
        lp = poses.get(src[1])
        if lp is None:
            lp = self.initial_link_poses().get(src[1], {})
        m = lp.get(src[2])
        return None if m is None else np.asarray(m, float)

    # ---- public API
    @property
    def camera_names(self) -> tuple[str, ...]:
        return tuple(self._cameras)

    def _camera(self, name: str) -> CameraSpec:
        if name not in self._cameras:
            valid = ", ".join(self._cameras) or "none (the scene defines no camera)"
            raise SceneError(self.scene.path, 0, f"unknown camera '{name}' (valid: {valid})")
        return self._cameras[name]

    def add_camera(self, spec: CameraSpec) -> None:
        """Render one more camera, e.g. a multibeam's depth cameras (uwscene.ray_sensors); a
        spec with the name of an existing camera replaces it."""
        self._cameras[spec.name] = spec

    def initial_link_poses(self) -> dict[str, dict[str, np.ndarray]]:
        """entity -> link -> (4,4) world at the scene's initial state (cached)."""
        if self._initial_poses is None:
            self._initial_poses = initial_link_poses(self.scene, self.robots, scaled=True)
        return self._initial_poses

    def camera_pose(self, camera: str, link_poses: dict | None = None) -> np.ndarray:
        """(4,4) camera frame in the OSG world (-Z forward, +Y up; optical frame = this @ Rx(pi));
        link_poses as for render (its entity left out: its initial state)."""
        cam = self._camera(camera)
        if cam.entity is None:
            return cam.pose()
        poses = link_poses if link_poses is not None else {}
        return cam.pose(poses.get(cam.entity) or self.initial_link_poses()[cam.entity])

    def draw_list(self, link_poses: dict | None = None) -> list[tuple]:
        """What is drawn: [(positions (n,3), normals (n,3), indices (m,3), world (4,4), rgba (4,))].

        For handing the same geometry to another renderer (benchmarks) or to inspection."""
        poses = link_poses if link_poses is not None else self.initial_link_poses()
        out = []
        for d in self._draws:
            m = self._link_world(d, poses)
            if m is not None:
                out.append((d.mesh.positions, d.mesh.normals, d.mesh.indices, m, d.rgba))
        return out

    def projection(self, camera: str) -> np.ndarray:
        """(4,4) GL projection of a camera (bottom-left image origin, as UWSim builds it)."""
        return self._camera(camera).projection.copy()

    def camera_info(self, camera: str) -> CameraInfo:
        """CameraInfo of a camera; see CameraInfo for the conventions (cy = h - y0 after the flip)."""
        return self._camera(camera).info()

    def _target(self, cam: CameraSpec) -> _Target:
        """The framebuffer for `cam`'s size; SceneError (one line naming the limit) when the size
        is beyond what GL allows, checked before allocating, or GL cannot allocate it."""
        w, h = cam.width, cam.height
        if (w, h) not in self._targets:
            where = ("--width/--height" if cam.resized else
                     "the scene's <resw>/<resh>" if cam.kind == "main" else "its <resw>/<resh>")
            for limit, (mw, mh) in self._gl_limits.items():
                if w > mw or h > mh:
                    raise SceneError(self.scene.path, cam.line,
                                     f"camera '{cam.name}' is {w}x{h} pixels ({where}), beyond this "
                                     f"OpenGL's {limit} = {mw}x{mh} (expected a width of at most "
                                     f"{mw} and a height of at most {mh})")
            try:
                self._targets[(w, h)] = _Target(w, h)
            except _OutOfMemory:
                mib = w * h * _TARGET_BYTES_PER_PIXEL / 2 ** 20
                raise SceneError(self.scene.path, cam.line,
                                 f"camera '{cam.name}' is {w}x{h} pixels ({where}): OpenGL cannot "
                                 f"allocate its {mib:.0f} MiB of framebuffers (GL_OUT_OF_MEMORY; "
                                 "expected a smaller size)") from None
        return self._targets[(w, h)]

    def _link_world(self, d: _Draw, poses: dict) -> np.ndarray | None:
        if d.entity is None:
            if d.object_name in poses:     # an object moved by physics: its frame's pose
                return np.asarray(next(iter(poses[d.object_name].values())), float) @ d.local
            return d.fixed
        lp = poses.get(d.entity)
        if lp is None:                     # an entity the caller does not move: its spawn pose
            lp = self.initial_link_poses().get(d.entity, {})
        if d.link not in lp:
            return None
        return np.asarray(lp[d.link], float) @ d.local

    def _begin(self, cam: CameraSpec, link_poses):
        if self._closed:
            raise RuntimeError("the renderer is closed")
        self._backend.make_current()
        poses = link_poses if link_poses is not None else self.initial_link_poses()
        pose = self.camera_pose(cam.name, poses)
        view = np.linalg.inv(pose)
        flip = np.diag([1.0, -1.0, 1.0, 1.0])  # top-left image origin straight from glReadPixels
        return poses, pose, view, flip @ cam.projection

    def _plan(self, poses, view_proj: np.ndarray) -> list[tuple]:
        """[(draw, model (4,4) f32, normal matrix (3,3) f32, index ranges (j,2) or None = all)] of
        the draws whose bounding spheres meet the view frustum, in draw order.

        Culling is vectorised over every tile of every draw (one numpy pass, no per-draw numpy),
        and the plan is reused while the models and the view-projection stay the same."""
        # the key is built from the few link/object poses the draws hang on, not from the draws
        bases = [self._source_pose(src, poses) for src in self._sources]
        key = (view_proj.tobytes(), *(b if b is None or b is _FIXED else b.tobytes() for b in bases))
        if self._plan_cache is not None and self._plan_cache[0] == key:
            return self._plan_cache[1]
        mats = [self._link_world(d, poses) for d in self._draws]
        live = [k for k, m in enumerate(mats) if m is not None]
        if not live:
            self._plan_cache = (key, [])
            return []
        models = np.stack([mats[k] for k in live])
        slot = np.full(len(self._draws), -1)
        slot[live] = np.arange(len(live))
        owner = slot[self._tile_owner]                   # (K,) row in models, -1: not drawn
        m = models[np.maximum(owner, 0)]
        centres = np.einsum("kij,kj->ki", m[:, :3, :3], self._tile_centres) + m[:, :3, 3]
        scale = np.linalg.norm(models[:, :3, :3], axis=1).max(axis=1)   # largest column norm
        planes = _frustum_planes(view_proj) if self.culling else _ALL_SPACE
        reach = -(self._tile_radii * scale[np.maximum(owner, 0)])
        visible = np.all(centres @ planes[:, :3].T + planes[:, 3] > reach[:, None], axis=1) & (owner >= 0)
        models32 = np.ascontiguousarray(models, dtype=np.float32)
        # C-contiguous: the raw uniform calls read the memory as it lies
        normals32 = np.ascontiguousarray(np.linalg.inv(models32[:, :3, :3]).transpose(0, 2, 1), np.float32)
        plan = []
        for k, (t0, t1) in enumerate(self._tile_span):
            vis = visible[t0:t1]
            if not vis.any():
                continue
            i = slot[k]
            d = self._draws[k]
            if vis.all():
                ranges = None
            else:   # runs of visible tiles are contiguous in the index buffer: one call per run
                ch = d.gpu.chunks[vis]
                ends = ch[:, 0] + ch[:, 1]
                brk = np.flatnonzero(ch[1:, 0] != ends[:-1]) + 1
                firsts = ch[np.r_[0, brk], 0]
                lasts = ends[np.r_[brk - 1, len(ch) - 1]]
                ranges = [(int(a) * 4, int(b - a)) for a, b in zip(firsts, lasts)]
            plan.append((d, models32[i], normals32[i], ranges))
        self._plan_cache = (key, plan)
        return plan

    def _draw_meshes(self, prog: _Program, poses, with_material: bool, view_proj: np.ndarray) -> None:
        # the per-draw loop only issues raw GL calls (PyOpenGL's checked wrappers cost ~10 us
        # each, which is most of a 160x120 frame)
        plan = self._plan(poses, view_proj)
        loc_m, loc_n = prog.loc("u_model"), prog.loc("u_normal_mat")
        loc_c, loc_v, loc_t = prog.loc("u_rgba"), prog.loc("u_use_vcolor"), prog.loc("u_has_tex")
        last_vao, last_tex = None, None
        for d, model, normal, ranges in plan:
            g = d.gpu
            _raw_uniform_m4(loc_m, 1, 1, model)
            if with_material:
                _raw_uniform_m3(loc_n, 1, 1, normal)
                _raw_uniform_4f(loc_c, *d.rgba)
                _raw_uniform_1i(loc_v, 1 if d.use_vertex_colors else 0)
                _raw_uniform_1i(loc_t, 1 if g.texture else 0)
                if g.texture and g.texture != last_tex:
                    GL.glBindTexture(GL.GL_TEXTURE_2D, g.texture)
                    last_tex = g.texture
            if g.vao != last_vao:
                _raw_bind_vao(g.vao)
                last_vao = g.vao
            if ranges is None:
                _raw_draw_elements(GL.GL_TRIANGLES, g.count, GL.GL_UNSIGNED_INT, None)
                continue
            for offset, count in ranges:
                _raw_draw_elements(GL.GL_TRIANGLES, count, GL.GL_UNSIGNED_INT, ctypes.c_void_p(offset))

    def _water_uniforms(self, prog: _Program, cam: CameraSpec, eye: np.ndarray, seed: int) -> None:
        w = self.water
        prog.vec3("u_eye", eye)
        prog.vec3("u_background", w.background(float(eye[2])))
        prog.u("u_seed", seed)
        if prog.static_for == cam.name:   # the rest only changes with the camera
            return
        prog.static_for = cam.name
        prog.i("u_water", (*WATER_MODELS, "none").index(w.kind))
        prog.f("u_light_rate", w.light_rate)
        prog.f("u_fog_density", w.fog_density)
        prog.vec3("u_fog_color", w.fog_color)
        prog.vec3("u_diffuse", w.diffuse)
        prog.vec3("u_att", w.attenuation)
        prog.f("u_surface_z", w.surface_z)
        prog.vec3("u_absorb", w.absorption)
        prog.vec3("u_scatter", w.scattering)
        prog.f("u_noise_std", cam.std)
        prog.i("u_gray", 1 if cam.grayscale else 0)

    def _particle_uniforms(self, prog: _Program, cam: CameraSpec, view, proj, eye, time, current):
        prog.mat4("u_view", view)
        prog.vec3("u_eye", eye)
        prog.vec3("u_drift", np.asarray(current, float) * float(time))
        if prog.particle_for == cam.name:   # the rest only changes with the camera
            return
        prog.particle_for = cam.name
        prog.mat4("u_proj", proj)
        prog.f("u_box", SILT_BOX_M)
        prog.f("u_size", SILT_SIZE_M)
        prog.f("u_px_per_m", abs(proj[1, 1]) * cam.height / 2.0)
        prog.f("u_surface_z", self.water.surface_z)

    def render(self, camera: str, link_poses: dict | None = None, time: float = 0.0,
               current=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Image of `camera`: (h,w,3) uint8 RGB, or (h,w) uint8 for a grayscale camera; row 0 = top.

        link_poses: entity -> link -> (4,4) world (None, or an entity left out: its initial
        state; an object moved by physics: {object name: {any key: (4,4) object frame}}); time (s) and current
        ((3,) m/s world) drift the particles; the noise is seeded by (seed, camera, time).
        """
        cam = self._camera(camera)
        poses, pose, view, proj = self._begin(cam, link_poses)
        eye = pose[:3, 3]
        seed = zlib.crc32(struct.pack("<q16sd", self.seed, cam.name.encode()[:16], float(time)))
        tgt = self._target(cam)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, tgt.fbo_color)
        GL.glViewport(0, 0, cam.width, cam.height)
        GL.glDepthMask(GL.GL_TRUE)
        GL.glClear(GL.GL_DEPTH_BUFFER_BIT)
        GL.glDepthFunc(GL.GL_LESS)
        p = self._prog
        GL.glUseProgram(p.id)
        p.mat4("u_view", view)
        p.mat4("u_proj", proj)
        p.i("u_tex", 0)
        self._water_uniforms(p, cam, eye, seed)
        GL.glActiveTexture(GL.GL_TEXTURE0)
        self._draw_meshes(p, poses, True, proj @ view)
        # llvmpipe rasterises a flushed scene on its worker threads: the meshes are shaded there
        # while this thread runs the particles' vertex stage (same result, overlapped work)
        GL.glFlush()
        # background on the far plane after the meshes: only pixels nothing covered are shaded
        bg = self._prog_bg
        GL.glUseProgram(bg.id)
        self._water_uniforms(bg, cam, eye, seed)
        GL.glDepthFunc(GL.GL_LEQUAL)
        GL.glBindVertexArray(self._empty_vao)
        GL.glDrawArrays(GL.GL_TRIANGLES, 0, 3)
        GL.glDepthFunc(GL.GL_LESS)
        if self.particles and self._n_particles:
            pp = self._prog_particle
            GL.glUseProgram(pp.id)
            self._particle_uniforms(pp, cam, view, proj, eye, time, current)
            self._water_uniforms(pp, cam, eye, seed ^ 0x9E3779B9)
            pp.f("u_particle_grey", SILT_GREY)
            GL.glEnable(GL.GL_BLEND)
            GL.glBlendFunc(GL.GL_SRC_ALPHA, GL.GL_ONE_MINUS_SRC_ALPHA)
            GL.glDepthMask(GL.GL_FALSE)
            GL.glBindVertexArray(self._particle_vao)
            GL.glDrawArrays(GL.GL_POINTS, 0, self._n_particles)
            GL.glDepthMask(GL.GL_TRUE)
            GL.glDisable(GL.GL_BLEND)
        if cam.grayscale:
            return _read_into(np.empty((cam.height, cam.width), np.uint8), cam.width, cam.height,
                              GL.GL_RED, GL.GL_UNSIGNED_BYTE)
        return _read_into(np.empty((cam.height, cam.width, 3), np.uint8), cam.width, cam.height,
                          GL.GL_RGB, GL.GL_UNSIGNED_BYTE)

    def render_depth(self, camera: str, link_poses: dict | None = None, time: float = 0.0,
                     current=(0.0, 0.0, 0.0)) -> np.ndarray:
        """(h,w) float32 metric depth: z along the optical axis (m), +inf where nothing is hit.

        Particles are included only for a virtualRangeImage with underwaterParticles="true".
        """
        cam = self._camera(camera)
        poses, pose, view, proj = self._begin(cam, link_poses)
        tgt = self._target(cam)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, tgt.fbo_depth)
        GL.glViewport(0, 0, cam.width, cam.height)
        GL.glDepthMask(GL.GL_TRUE)
        GL.glClearBufferfv(GL.GL_COLOR, 0, np.full(4, np.inf, np.float32))
        GL.glClear(GL.GL_DEPTH_BUFFER_BIT)
        p = self._prog_depth
        GL.glUseProgram(p.id)
        p.mat4("u_view", view)
        p.mat4("u_proj", proj)
        self._draw_meshes(p, poses, False, proj @ view)
        if cam.particles_in_depth and self.particles and self._n_particles:
            pp = self._prog_depth_particle
            GL.glUseProgram(pp.id)
            self._particle_uniforms(pp, cam, view, proj, pose[:3, 3], time, current)
            GL.glBindVertexArray(self._particle_vao)
            GL.glDrawArrays(GL.GL_POINTS, 0, self._n_particles)
        return _read_into(np.empty((cam.height, cam.width), np.float32), cam.width, cam.height,
                          GL.GL_RED, GL.GL_FLOAT)

    def resource_counts(self) -> dict[str, int]:
        """What the renderer holds: GPU meshes, draws, framebuffer targets, and the draws the
        last frame's plan kept after culling (tests and profiling)."""
        return {"meshes": len(self._meshes), "draws": len(self._draws), "targets": len(self._targets),
                "drawn_last": len(self._plan_cache[1]) if self._plan_cache is not None else 0}

    def close(self) -> None:
        """Free every GL resource and the context; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            self._backend.make_current()
            for t in self._targets.values():
                t.delete()
            for gm in self._meshes.values():
                GL.glDeleteVertexArrays(1, [gm.vao])
                GL.glDeleteBuffers(2, list(gm.buffers))
                if gm.texture:
                    GL.glDeleteTextures(1, [gm.texture])
            if hasattr(self, "_particle_vbo"):
                GL.glDeleteBuffers(1, [self._particle_vbo])
                GL.glDeleteVertexArrays(2, [self._particle_vao, self._empty_vao])
            for name in ("_prog", "_prog_particle", "_prog_bg", "_prog_depth", "_prog_depth_particle"):
                if hasattr(self, name):   # a set-up that failed half-way has only some of them
                    GL.glDeleteProgram(getattr(self, name).id)
        finally:
            self._targets.clear()
            self._meshes.clear()
            self._backend.close()

    def __enter__(self) -> "Renderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ------------------------------------------------------- one image to a file (`uwscene render`)
def render_image(scene_path: str | Path, camera: str, output: str | Path, depth: str | Path | None = None,
                 width: int | None = None, height: int | None = None, resolver=None,
                 diag: Diagnostics | None = None) -> np.ndarray:
    """Render `camera` of the scene at its initial state into `output` (.png, .jpg, .bmp, .tif,
    .ppm or .pgm) and, when `depth` is given, its metric depth into that .npy; `width`/`height`
    override the camera's resolution. Returns the image ((h,w,3) uint8 RGB, or (h,w) grayscale).

    Both are written only after both rendered, through temporary files, so a failure leaves
    nothing behind. SceneError for bad input (an unknown camera lists the valid ones); an
    output that cannot be written is an OutputError naming it.
    """
    import os
    import cv2
    from .outdir import make_parent
    from .resolve import Resolver
    from .check import check_scene
    scene_path = Path(scene_path)
    resolver = resolver if resolver is not None else Resolver(scene_path.parent)
    diag = diag if diag is not None else Diagnostics()
    scene, robots = check_scene(scene_path, resolver, diag)
    out = Path(output)
    if out.suffix.lower() not in (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm"):
        raise SceneError(out, 0, "unknown image type (expected .png, .jpg, .bmp, .tif, .ppm or .pgm)")
    with Renderer(scene, robots, resolver=resolver, width=width, height=height, diag=diag) as r:
        img = r.render(camera).copy()   # an unknown camera: SceneError listing the valid ones
        dimg = r.render_depth(camera).copy() if depth is not None else None
    bgr = img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    # imencode + write, not imwrite: imwrite only returns False, the OS's reason is lost
    ok, encoded = cv2.imencode(out.suffix.lower(), bgr)
    if not ok:
        raise SceneError(out, 0, f"OpenCV cannot encode a {img.shape[1]}x{img.shape[0]} image as "
                         f"{out.suffix} (expected .png for large images)")
    make_parent(out)
    tmp_img = out.with_name(f".{out.stem}.tmp{out.suffix}")
    dpath = Path(depth) if depth is not None else None
    tmp_d = dpath.with_name(f".{dpath.stem}.tmp.npy") if dpath is not None else None
    try:
        with writing(out):
            tmp_img.write_bytes(encoded)
        if dpath is not None:
            make_parent(dpath)
            with writing(dpath):
                np.save(tmp_d, dimg)
                os.replace(tmp_d, dpath)
        with writing(out):
            os.replace(tmp_img, out)
    finally:
        for t in (tmp_img, tmp_d):
            if t is not None and t.exists():
                t.unlink()
    return img
