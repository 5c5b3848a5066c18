"""uwscene.meshes: the twin rule, osgconv's conversion of UWSim's .osg/.ive meshes and its
cache (and physics, the renderer and sync applying the same one rule), mesh loading and
primitives.

The .osg/.ive files are made here from the project's own meshes with the real osgconv (apt
`openscenegraph`, installed by `make setup`): without it these tests fail, they do not skip.
"""
from __future__ import annotations

import os
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from uwscene.errors import Diagnostics
from uwscene.meshes import (CACHE_ENV, MESH_SUFFIXES, TWIN_SUFFIXES, load_mesh_file, loadable_twin,
                            osg_cache_key, primitive_mesh)
from uwscene.placement import OSG_OBJ_ROTATION
from uwscene.robot import Geometry, LinkSpec, Material, RobotSpec
from uwscene.scene import OceanState, Scene, SceneObject, Vehicle, VirtualCamera

REPO = Path(__file__).resolve().parents[1]
PROJECT_MESHES = (REPO / "scenes" / "objects" / "rock.obj", REPO / "scenes" / "objects" / "pipe.obj")
OSGCONV = shutil.which("osgconv")
APT_HINT = "apt-get install openscenegraph"
TOL_BOUNDS_M = 1e-6       # OSG stores positions as float32: the 4-decimal OBJ values come back
                          # within one float32 step (<= 3e-8 m at 0.5 m), measured
TOL_RENDER_MEAN = 0.01    # levels (0..255), the rock from its .ive vs from its OBJ at 64x48:
TOL_RENDER_MAX = 2        # measured one pixel of 3,072 off by 1 level (mean 1e-4): float32
                          # positions and normals round-tripped through OSG


@pytest.fixture(autouse=True)
def mesh_cache(tmp_path, monkeypatch) -> Path:
    """Each test converts into its own cache folder."""
    cache = tmp_path / "mesh-cache"
    monkeypatch.setenv(CACHE_ENV, str(cache))
    return cache


def _osgconv(*args, cwd: Path) -> None:
    """The real osgconv (installed by make setup)."""
    assert OSGCONV is not None, f"osgconv is missing: run make setup ({APT_HINT})"
    run = subprocess.run([OSGCONV, *map(str, args)], cwd=cwd, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


def _osg_of(src: Path, out: Path, rotate: bool = False) -> Path:
    """`out` (.osg/.ive) made from OBJ `src` by osgconv, with `-O noRotation` unless `rotate`."""
    out.parent.mkdir(parents=True, exist_ok=True)
    _osgconv(*(() if rotate else ("-O", "noRotation")), src.resolve(), out.name, cwd=out.parent)
    return out


def _shim(tmp_path: Path, monkeypatch) -> Path:
    """An osgconv first on PATH that logs each call and runs the real one; returns the log."""
    assert OSGCONV is not None, f"osgconv is missing: run make setup ({APT_HINT})"
    log, bin_dir = tmp_path / "osgconv-calls.log", tmp_path / "shim-bin"
    bin_dir.mkdir()
    shim = bin_dir / "osgconv"
    shim.write_text(f'#!/bin/sh\necho "$@" >> "{log}"\nexec "{OSGCONV}" "$@"\n')
    shim.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    return log


def _calls(log: Path) -> int:
    return len(log.read_text().splitlines()) if log.is_file() else 0


def _entries(cache: Path) -> list[Path]:
    return sorted(cache.iterdir()) if cache.is_dir() else []


def _box(path: Path, extents=(1.0, 2.0, 0.5)) -> Path:
    import trimesh
    path.parent.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(extents=extents).export(path)
    return path


def _touch(path: Path) -> Path:
    path.write_bytes(b"osg")   # content never read: an OSG file is only a name for its twin
    return path


def test_twin_rule(tmp_path):
    osg = _touch(tmp_path / "rock.osg")
    assert loadable_twin(osg) is None                                  # no twin: nothing to load
    stl = _box(tmp_path / "rock.stl")
    assert loadable_twin(osg) == stl
    dae = _box(tmp_path / "rock.dae")
    assert loadable_twin(osg) == dae                                   # TWIN_SUFFIXES order: .dae first
    assert TWIN_SUFFIXES[0] == ".dae"
    assert loadable_twin(stl) == stl                                   # a loadable file is itself
    assert loadable_twin(tmp_path / "gone.stl") is None                # ... and has no twin when missing
    glb = _box(tmp_path / "rock.glb")
    assert loadable_twin(glb) == glb                                   # the renderer/physics read .glb
    assert loadable_twin(glb, TWIN_SUFFIXES) == dae                    # sync (Gazebo) does not
    assert loadable_twin(Path("")) is None                             # an empty URDF filename


def test_twin_found_by_the_resolver_per_suffix(tmp_path):
    """After the file beside it, each suffix is also asked of `resolve` (sync's search folders),
    in TWIN_SUFFIXES order: a .dae elsewhere wins over an .stl beside."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    osg = _touch(tmp_path / "a" / "m.osg")
    _box(tmp_path / "a" / "m.stl")
    far = _box(tmp_path / "b" / "m.dae")
    asked = []

    def resolve(ext):
        asked.append(ext)
        p = tmp_path / "b" / f"m{ext}"
        return p if p.is_file() else None

    assert loadable_twin(osg, TWIN_SUFFIXES, resolve) == far and asked == [".dae"]
    assert loadable_twin(None, TWIN_SUFFIXES, resolve) == far           # the .osg itself not found


def test_load_mesh_file_and_format_errors(tmp_path):
    parts = load_mesh_file(_box(tmp_path / "b.obj", (1.0, 2.0, 0.5)))
    assert len(parts) == 1 and len(parts[0].indices) == 12
    assert np.allclose(np.ptp(parts[0].positions, axis=0), (1.0, 2.0, 0.5))
    with pytest.raises(ValueError, match=r"format \.osg is not supported \(supported: " + " ".join(MESH_SUFFIXES)):
        load_mesh_file(_touch(tmp_path / "x.osg"))


def test_primitive_meshes():
    box = primitive_mesh(Geometry("box", size=(1.0, 2.0, 3.0)))
    assert np.allclose(np.ptp(box.positions, axis=0), (1.0, 2.0, 3.0)) and len(box.indices) == 12
    assert len(box.positions) == 36                                     # flat shaded: unshared vertices
    ball = primitive_mesh(Geometry("sphere", radius=0.5))
    assert np.allclose(np.linalg.norm(ball.positions, axis=1), 0.5, atol=1e-6)
    with pytest.raises(ValueError, match="not a primitive: mesh"):
        primitive_mesh(Geometry("mesh", filename="x.stl"))


@pytest.mark.parametrize("case", ["twin", "converted", "no-osgconv"])
def test_physics_render_and_sync_share_the_twin_rule(tmp_path, monkeypatch, mesh_cache, case):
    """A terrain given as .osg: with a twin beside it, physics collides with the twin, the renderer
    draws the twin's triangles and sync names it; without one, all three use osgconv's
    conversion; without osgconv each skips it with one warning naming the apt package."""
    from uwscene.physics_dart import PhysicsWorld
    from uwscene.render_osmesa import Renderer
    from uwscene.resolve import Resolver
    from uwscene.sync import loadable_mesh
    box = _box(tmp_path / "src" / "terrain.obj") if case != "twin" else None
    osg = _osg_of(box, tmp_path / "terrain.osg") if box is not None else _touch(tmp_path / "terrain.osg")
    twin = _box(tmp_path / "terrain.stl") if case == "twin" else None
    if case == "no-osgconv":
        monkeypatch.setenv("PATH", str(tmp_path / "empty-bin"))
    obj = SceneObject("terrain", "terrain.osg", path=osg)
    scene = Scene(path=tmp_path / "s.xml", ocean=OceanState(), objects=(obj,))
    diag = Diagnostics()
    pw = PhysicsWorld(scene, {}, diag=diag)
    with Renderer(scene, {}, diag=diag) as r:
        drawn = r.draw_list()
    synced = loadable_mesh(obj, Resolver(tmp_path), scene.path)
    if case == "no-osgconv":
        assert pw.world.getNumSkeletons() == 0 and drawn == [] and synced is None
        assert len(diag.warnings) == 2 and all(APT_HINT in w for w in diag.warnings), diag.warnings
        assert any("OSG mesh 'terrain.osg' cannot be read for physics" in w for w in diag.warnings)
        assert any("terrain.osg' not drawn" in w for w in diag.warnings)
        assert not mesh_cache.exists()
        return
    assert not diag.warnings, diag.warnings
    used = twin if case == "twin" else loadable_twin(osg)
    assert used.parent.parent == mesh_cache if case == "converted" else used == twin
    assert pw.world.getNumSkeletons() == 1
    (part,) = load_mesh_file(used)
    assert len(drawn) == 1 and np.array_equal(drawn[0][0], part.positions)
    assert synced == used.resolve()


@pytest.mark.parametrize("ext", [".osg", ".ive"])
@pytest.mark.parametrize("src", PROJECT_MESHES, ids=lambda p: p.name)
def test_project_meshes_as_osg_and_ive_convert_back(tmp_path, mesh_cache, src, ext):
    """The project's rock and pipe, made into .osg/.ive by osgconv -O noRotation: the conversion
    has the OBJ's triangles and vertices (OSG keeps positions as float32)."""
    osg = _osg_of(src, tmp_path / (src.stem + ext))
    got = loadable_twin(osg)
    assert got is not None and got.parent.parent == mesh_cache and got.suffix == ".obj"
    (orig,), parts = load_mesh_file(src), load_mesh_file(got)
    assert sum(len(p.indices) for p in parts) == len(orig.indices)      # 320 rock, 256 pipe
    pos = np.concatenate([p.positions for p in parts])
    assert np.allclose(pos.min(0), orig.positions.min(0), atol=TOL_BOUNDS_M)
    assert np.allclose(pos.max(0), orig.positions.max(0), atol=TOL_BOUNDS_M)
    nearest = np.linalg.norm(pos[:, None, :] - orig.positions[None, :, :], axis=2).min(axis=1)
    assert nearest.max() < TOL_BOUNDS_M                                 # every vertex is an original one


def test_osg_turns_obj_on_read_not_on_write(tmp_path):
    """osgconv's OBJ reader maps (x, y, z) to (x, -z, y) (placement.OSG_OBJ_ROTATION) unless
    `-O noRotation`; its OBJ writer (the conversion) keeps OSG's coordinates."""
    import trimesh
    v = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0], [1.0, 2.0, 3.0]])
    four = tmp_path / "src" / "four.obj"
    four.parent.mkdir()
    four.write_text("".join(f"v {x:g} {y:g} {z:g}\n" for x, y, z in v) + "f 1 2 3\nf 1 2 4\n")
    for rotate, expect in ((True, v @ OSG_OBJ_ROTATION.T), (False, v)):
        osgt = _osg_of(four, tmp_path / f"four_{rotate}.osgt", rotate=rotate)
        back = trimesh.load(loadable_twin(osgt), force="mesh", process=False)
        assert np.array_equal(back.vertices, expect), rotate


def _textured_quad(root: Path) -> tuple[Path, Path]:
    """(quad.osg, sand.png): a textured square, the .osg naming its texture beside it."""
    import cv2
    src = root / "src"
    src.mkdir(parents=True)
    cv2.imwrite(str(src / "sand.png"), np.full((4, 4, 3), (40, 120, 200), np.uint8))
    (src / "quad.mtl").write_text("newmtl m\nKd 1 1 1\nmap_Kd sand.png\n")
    (src / "quad.obj").write_text("mtllib quad.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\n"
                                  "vt 1 1\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")
    scene = root / "scene"
    scene.mkdir()
    for ext in (".osg", ".ive"):   # converted where the texture is, so they name it "sand.png"
        _osgconv("-O", "noRotation", "quad.obj", "quad" + ext, cwd=src)
        shutil.move(src / ("quad" + ext), scene / ("quad" + ext))
    shutil.copyfile(src / "sand.png", scene / "sand.png")
    return scene / "quad.osg", scene / "sand.png"


def test_conversion_is_cached_by_content_and_references(tmp_path, monkeypatch, mesh_cache):
    """One osgconv call per content: a second load reuses the entry; a changed texture (the
    file the .osg names) is a new entry, whose copy of the texture is the new one."""
    import cv2
    log = _shim(tmp_path, monkeypatch)
    osg, png = _textured_quad(tmp_path)
    first = loadable_twin(osg)
    assert _calls(log) == 1 and loadable_twin(osg) == first and _calls(log) == 1
    (part,) = load_mesh_file(first)
    assert part.image is not None and tuple(part.image[0, 0]) == (200, 120, 40, 255)   # RGBA
    ive = osg.with_suffix(".ive")
    key_ive = osg_cache_key(ive, OSGCONV)
    cv2.imwrite(str(png), np.full((4, 4, 3), (10, 20, 30), np.uint8))
    assert osg_cache_key(ive, OSGCONV) != key_ive             # the .ive names it too (binary)
    second = loadable_twin(osg)
    assert second != first and _calls(log) == 2
    (part,) = load_mesh_file(second)
    assert tuple(part.image[0, 0]) == (30, 20, 10, 255)
    assert [e.name for e in _entries(mesh_cache)] == sorted([first.parent.name, second.parent.name])


def test_parallel_conversions_share_one_complete_entry(tmp_path, mesh_cache):
    """Four threads converting one file at once: each gets the same complete OBJ, the cache
    holds one entry and no temporary folder."""
    ive = _osg_of(PROJECT_MESHES[0], tmp_path / "rock.ive")
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda _: loadable_twin(ive), range(4)))
    assert len(set(got)) == 1 and got[0] is not None
    assert sum(len(p.indices) for p in load_mesh_file(got[0])) == 320
    assert _entries(mesh_cache) == [got[0].parent]


def _looking_down(mesh_robot: RobotSpec, res=(64, 48)) -> tuple[Scene, dict]:
    """A camera 1.5 m above `mesh_robot`'s link, looking straight down."""
    cam = VirtualCamera("cam", "base", resw=res[0], resh=res[1])
    scene = Scene(path=Path("look.xml"), ocean=OceanState(), vehicles=(
        Vehicle("thing", "t.urdf", position=(0.0, 0.0, -11.5)),
        Vehicle("rov", "r.urdf", position=(0.0, 0.0, -10.0), virtual_cameras=(cam,))))
    carrier = RobotSpec("carrier", (LinkSpec("base"),), (), root="base", base_link="base")
    return scene, {"thing": mesh_robot, "rov": carrier}


def test_converted_mesh_renders_as_the_obj(tmp_path):
    """The project's rock drawn from its .ive conversion and from the OBJ itself (one colour:
    osgconv's OBJ writer drops vertex colours) give the same image."""
    from uwscene.render_osmesa import Renderer
    ive = _osg_of(PROJECT_MESHES[0], tmp_path / "rock.ive")
    imgs = []
    for mesh in (PROJECT_MESHES[0], ive):
        g = Geometry("mesh", filename=str(mesh), material=Material("m", (0.8, 0.5, 0.3, 1.0)))
        scene, robots = _looking_down(RobotSpec("rock", (LinkSpec("l", visuals=(g,)),), (), root="l", base_link="l"))
        with Renderer(scene, robots, particles=False) as r:
            assert not r.diag.warnings, r.diag.warnings
            imgs.append(r.render("cam").astype(int))
    covered = (np.abs(imgs[0] - imgs[0][0, 0]).sum(axis=2) > 30).mean()
    assert 0.1 < covered < 0.9                                          # the rock fills part of the view
    diff = np.abs(imgs[0] - imgs[1])
    assert diff.mean() < TOL_RENDER_MEAN and diff.max() <= TOL_RENDER_MAX, (diff.mean(), diff.max())


def test_obj_object_is_placed_as_osg_shows_it(tmp_path):
    """The rule: an <object> given as .obj is drawn as OSG (UWSim) shows it, i.e. like the .ive
    osgconv makes of it without -O noRotation; a URDF mesh is not turned."""
    from uwscene.render_osmesa import Renderer
    src = PROJECT_MESHES[1]           # the pipe: long along x, so a turn about x shows in y/z
    ive = _osg_of(src, tmp_path / "pipe.ive", rotate=True)
    objs = tuple(SceneObject(n, p.name, path=p, position=(1.0, 2.0, -5.0), orientation=(0.0, 0.0, 0.5))
                 for n, p in (("as_obj", src), ("as_ive", ive)))
    with Renderer(Scene(path=tmp_path / "s.xml", ocean=OceanState(), objects=objs), {}) as r:
        world = [(np.c_[pos, np.ones(len(pos))] @ M.T)[:, :3] for pos, _, _, M, _ in r.draw_list()]
    assert len(world) == 2
    assert np.allclose(world[0].min(0), world[1].min(0), atol=TOL_BOUNDS_M)
    assert np.allclose(world[0].max(0), world[1].max(0), atol=TOL_BOUNDS_M)
    (orig,) = load_mesh_file(src)
    assert np.allclose(np.ptp(orig.positions, 0), [2.0, 0.3, 0.3], atol=1e-3)   # y up in the file
    turned = orig.positions @ OSG_OBJ_ROTATION.T
    assert np.allclose(np.ptp(world[0], 0)[2], np.ptp(turned, 0)[2], atol=TOL_BOUNDS_M)


def test_cache_key_is_memoised_until_a_file_changes(tmp_path, monkeypatch):
    """The key is computed once per file while it and its references are unchanged; a rewrite
    of a referenced texture with the same size (a new mtime) computes it again."""
    import uwscene.meshes as meshes
    osg, png = _textured_quad(tmp_path)
    reads = []
    real = Path.read_bytes
    monkeypatch.setattr(Path, "read_bytes", lambda self: reads.append(self.name) or real(self))
    key = osg_cache_key(osg, OSGCONV)
    n = len(reads)
    assert n >= 2 and osg_cache_key(osg, OSGCONV) == key and len(reads) == n
    data = real(png)
    png.write_bytes(data[:-1] + bytes([data[-1] ^ 1]))     # same size, other bytes
    st = png.stat()
    os.utime(png, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert osg_cache_key(osg, OSGCONV) != key and len(reads) > n
    meshes._keys.clear()
