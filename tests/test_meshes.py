"""uwscene.meshes: the twin rule (and physics, the renderer and sync applying the same one), mesh
loading and primitives."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uwscene.errors import Diagnostics
from uwscene.meshes import MESH_SUFFIXES, TWIN_SUFFIXES, load_mesh_file, loadable_twin, primitive_mesh
from uwscene.robot import Geometry
from uwscene.scene import OceanState, Scene, SceneObject


def _box(path: Path, extents=(1.0, 2.0, 0.5)) -> Path:
    import trimesh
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


@pytest.mark.parametrize("with_twin", [True, False])
def test_physics_render_and_sync_share_the_twin_rule(tmp_path, with_twin):
    """A terrain given as .osg: with a twin beside it, physics collides with the twin, the renderer
    draws the twin's triangles and sync names it; without one, each says so and skips it."""
    from uwscene.physics_dart import PhysicsWorld
    from uwscene.render_osmesa import Renderer
    from uwscene.resolve import Resolver
    from uwscene.sync import loadable_mesh
    osg = _touch(tmp_path / "terrain.osg")
    twin = _box(tmp_path / "terrain.stl") if with_twin else None
    obj = SceneObject("terrain", "terrain.osg", path=osg)
    scene = Scene(path=tmp_path / "s.xml", ocean=OceanState(), objects=(obj,))
    diag = Diagnostics()
    pw = PhysicsWorld(scene, {}, diag=diag)
    with Renderer(scene, {}, diag=diag) as r:
        drawn = r.draw_list()
    synced = loadable_mesh(obj, Resolver(tmp_path), scene.path)
    if with_twin:
        assert not diag.warnings, diag.warnings
        assert pw.world.getNumSkeletons() == 1
        (part,) = load_mesh_file(twin)
        assert len(drawn) == 1 and np.array_equal(drawn[0][0], part.positions)
        assert synced == twin.resolve()
    else:
        assert pw.world.getNumSkeletons() == 0 and drawn == [] and synced is None
        assert any("OSG mesh 'terrain.osg' cannot be read for physics" in w for w in diag.warnings)
        assert any("terrain.osg' not drawn: format .osg is not supported" in w for w in diag.warnings)
