"""Tests of uwscene.sync (`uwscene sync`): every output, round trip, determinism, atomicity."""
from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from uwscene.errors import Diagnostics, SceneError
from uwscene.resolve import Resolver
from uwscene.robot import load_robot
from uwscene.scene import parse_scene
from uwscene.sync import sync
from handcalc import rx as _rx, ry as _ry, rz as _rz

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "robots"
SCENE = DATA / "scenes" / "sync_test.xml"
REF = ROOT.parent / "shared" / "reference"
TOL = 1e-12          # poses and quaternions: float rounding of a few products only

EXPECTED_FILES = ["auv.urdf", "auv_uwsim.urdf", "fin_osg.sdf", "fin_rock.sdf", "scene.xml",
                  "second.urdf", "second_uwsim.urdf", "spawn.json", "spawner.launch",
                  "underwater.world"]



def _abs_scene_text() -> str:
    """The test scene's text with its relative robot and mesh paths made absolute."""
    return SCENE.read_text().replace("../", f"{DATA}/")


def _qaxis(axis: int, a: float) -> np.ndarray:
    q = np.zeros(4)                      # x y z w
    q[axis], q[3] = math.sin(a / 2), math.cos(a / 2)
    return q


def _qmul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def _canon(q):
    q = np.asarray(q, dtype=float)
    return -q if q[3] < 0 else q


@pytest.fixture(scope="module")
def synced(tmp_path_factory):
    out = tmp_path_factory.mktemp("sync") / "out"
    diag = Diagnostics()
    res = sync(SCENE, out, Resolver(SCENE.parent), diag)
    return out, res, diag


def test_every_output_is_written(synced):
    out, res, diag = synced
    assert sorted(p.name for p in out.iterdir()) == EXPECTED_FILES == list(res.files)
    # the terrain has no loadable mesh: warned, no SDF, kept in spawn.json as a mesh
    assert any("terrain" in w and "no loadable mesh" in w for w in diag.warnings)
    assert not list(out.parent.glob(".out.*")), "temporary folders left behind"


def test_full_urdf_keeps_everything_with_absolute_meshes(synced):
    out, _, _ = synced
    root = etree.parse(str(out / "auv.urdf")).getroot()
    assert root.find("gazebo/plugin") is not None and root.find("link/fluid") is not None
    assert root.find("link/inertial") is not None and root.find("link/collision") is not None
    meshes = [m.get("filename") for m in root.iter("mesh")]
    assert "file://" + str((DATA / "meshes" / "fin.stl").resolve()) in meshes
    assert "meshes/not_there.dae" in meshes              # unresolved: kept as written
    tex = root.find("material/texture").get("filename")
    assert tex == "file://" + str((DATA / "meshes" / "hull.png").resolve())
    spec_full = load_robot(out / "auv.urdf", Resolver(out), Diagnostics())
    spec_src = load_robot(DATA / "auv.urdf", Resolver(DATA), Diagnostics())
    assert spec_full.thrusters == spec_src.thrusters
    assert [lk.hydro for lk in spec_full.links] == [lk.hydro for lk in spec_src.links]
    # the X_uwsim.urdf vehicle came from auv.xacro (xacro preferred over a .urdf beside it)
    second = load_robot(out / "second.urdf", Resolver(out), Diagnostics())
    assert second.name == "auv_x" and "xacro" not in (out / "second.urdf").read_text().split("-->", 1)[1]


def test_lean_urdf_has_links_joints_visuals_only(synced):
    out, _, _ = synced
    root = etree.parse(str(out / "auv_uwsim.urdf")).getroot()
    assert {e.tag for e in root} <= {"link", "joint", "material"}
    for tag in ("collision", "inertial", "buoyancy", "fluid", "gazebo"):
        assert not list(root.iter(tag)), tag
    # UWSim's native format is preferred when an .osg twin sits beside the mesh (fin.stl/fin.osg)
    lean_meshes = [m.get("filename") for m in root.iter("mesh")]
    assert "file://" + str((DATA / "meshes" / "fin.osg").resolve()) in lean_meshes
    lean = load_robot(out / "auv_uwsim.urdf", Resolver(out), Diagnostics())
    src = load_robot(DATA / "auv.urdf", Resolver(DATA), Diagnostics())
    assert [j.name for j in lean.movable_joints] == [j.name for j in src.movable_joints]
    for a, b in zip(lean.links, src.links):
        assert a.name == b.name and a.hydro is None and a.inertial is None
        assert [(v.kind, v.filename.replace("fin.osg", "fin.stl") if v.filename else None,
                 v.origin, v.material) for v in a.visuals] == \
               [(v.kind, v.filename, v.origin, v.material) for v in b.visuals]
    for a, b in zip(lean.joints, src.joints):
        assert (a.name, a.type, a.origin, a.axis, a.lower, a.upper, a.mimic) == \
               (b.name, b.type, b.origin, b.axis, b.lower, b.upper, b.mimic)


def test_spawn_json_round_trip_and_quaternions(synced):
    out, _, _ = synced
    spawn = json.loads((out / "spawn.json").read_text())
    scene = parse_scene(SCENE, Resolver(SCENE.parent), Diagnostics())
    assert spawn["scene"] == str(SCENE.resolve())
    assert spawn["offsetp"] == [1.0, 2.0, 3.0]
    assert np.allclose(spawn["offsetr"], [math.pi, 0, -math.pi / 2], atol=TOL)
    ents = {e["name"]: e for e in spawn["entities"]}
    assert [e["name"] for e in spawn["entities"]] == ["auv", "second", "fin_rock", "fin_osg", "terrain"]
    for v in scene.vehicles:
        e = ents[v.name]
        assert e["kind"] == "vehicle" and e["urdf"] == f"{v.name}.urdf"
        assert e["position"] == list(v.position) and e["rpy"] == list(v.orientation)
        r, p, y = v.orientation     # vehicles: R = Rx(r) Ry(p) Rz(y)
        q = _qmul(_qmul(_qaxis(0, r), _qaxis(1, p)), _qaxis(2, y))
        assert np.allclose(e["quaternion_xyzw"], _canon(q), atol=TOL)
    for o in scene.objects:
        e = ents[o.name]
        assert e["kind"] == "object" and e["position"] == list(o.position)
        assert e["rpy"] == list(o.orientation) and e["scale"] == list(o.scale)
        assert e["offsetp"] == list(o.offsetp) and e["offsetr"] == list(o.offsetr)
        r, p, y = o.orientation     # objects: URDF order R = Rz(y) Ry(p) Rx(r)
        q = _qmul(_qmul(_qaxis(2, y), _qaxis(1, p)), _qaxis(0, r))
        assert np.allclose(e["quaternion_xyzw"], _canon(q), atol=TOL)
    # the two orders really differ for this pose (the test would not tell them apart otherwise)
    r, p, y = scene.vehicles[0].orientation
    assert not np.allclose(_rx(r) @ _ry(p) @ _rz(y), _rz(y) @ _ry(p) @ _rx(r), atol=1e-3)
    assert ents["auv"]["joints"] == {"j1": 0.5, "j2": -0.25, "finger": 0.125, "rudder": 0.3}
    assert ents["second"]["joints"] == {"arm_joint": 0.0}
    assert ents["fin_rock"]["sdf"] == "fin_rock.sdf" and "mesh" not in ents["fin_rock"]
    assert ents["terrain"]["mesh"] == "terrain/nowhere/terrain.ive" and "sdf" not in ents["terrain"]


def test_spawner_launch_world_poses_in_gazebo_rpy(synced):
    out, _, _ = synced
    launch = etree.parse(str(out / "spawner.launch")).getroot()
    nodes = {n.get("name"): n.get("args").split() for n in launch.iter("node")}
    assert sorted(nodes) == ["auv_spawner", "fin_osg_spawner", "fin_rock_spawner", "second_spawner"]
    params = {p.get("name"): p.get("textfile") for p in launch.iter("param")}
    assert params["auv/robot_description"] == str(out / "auv.urdf")
    assert params["fin_rock_description"] == str(out / "fin_rock.sdf")
    a = nodes["auv_spawner"]
    assert a[:6] == ["-urdf", "-model", "auv", "-param", "auv/robot_description", "-x"]
    val = {a[i][1:]: float(a[i + 1]) for i in range(5, len(a), 2)}
    # world = Rx(pi) Rz(-pi/2) scene + (1, 2, 3): (3, 6.5, -10) -> (6.5, -3, -10) -> (6.5, 3, 10) + offset
    assert np.allclose([val["x"], val["y"], val["z"]], [7.5, 5.0, 13.0], atol=1e-9)
    R_sw = _rx(math.pi) @ _rz(-math.pi / 2)
    R_expected = R_sw @ _rx(0.3) @ _ry(0.2) @ _rz(1.0)
    R_gazebo = _rz(val["Y"]) @ _ry(val["P"]) @ _rx(val["R"])       # Gazebo's RPY convention
    assert np.allclose(R_gazebo, R_expected, atol=1e-9)
    assert nodes["fin_rock_spawner"][0] == "-sdf"


def test_object_sdf(synced):
    out, _, _ = synced
    rock = etree.parse(str(out / "fin_rock.sdf")).getroot()
    assert rock.findtext("model/static") == "false" and rock.findtext("model/link/inertial/mass") == "2"
    assert rock.findtext("model/link/collision/surface/friction/ode/mu") == "100"   # freefloating
    assert rock.findtext("model/link/collision/surface/friction/ode/mu2") == "50"
    assert rock.findtext("model/link/visual/geometry/mesh/uri") == "file://" + str((DATA / "meshes" / "fin.stl").resolve())
    assert rock.findtext("model/link/visual/geometry/mesh/scale") == "2 2 2"
    # <physics><collisionShape> names a separate collision mesh
    assert rock.findtext("model/link/collision/geometry/mesh/uri") == "file://" + str((DATA / "meshes" / "fin_hull.stl").resolve())
    # mesh offsets: x' = Rz(pi/2) (x - (0.1, 0, 0)), then scaled 2: translation -2 Rz(pi/2) (0.1,0,0)
    pose = [float(v) for v in rock.findtext("model/link/visual/pose").split()]
    assert np.allclose(pose, [0, -0.2, 0, 0, 0, math.pi / 2], atol=1e-12)
    osg = etree.parse(str(out / "fin_osg.sdf")).getroot()     # .osg traced to its .stl twin
    assert osg.findtext("model/static") == "true" and osg.find("model/link/inertial") is None
    assert osg.findtext("model/link/collision/geometry/mesh/uri").endswith("meshes/fin.stl")


def test_world_file(synced):
    out, _, _ = synced
    w = etree.parse(str(out / "underwater.world")).getroot()
    plugin = w.find("world/plugin")
    assert plugin.get("name") == "freefloating_gazebo_fluid"
    assert plugin.findtext("surface") == "0 0 1.5" and plugin.findtext("fluidTopic") == "current"
    assert w.findtext("world/gravity") == "0 0 -9.81"


def test_rewritten_scene_names_the_lean_urdfs(synced):
    out, _, _ = synced
    orig = parse_scene(SCENE, Resolver(SCENE.parent), Diagnostics())
    new = parse_scene(out / "scene.xml", Resolver(out), Diagnostics())
    assert [Path(v.file).name for v in new.vehicles] == ["auv_uwsim.urdf", "second_uwsim.urdf"]
    assert all(Path(v.path) == out / Path(v.file).name for v in new.vehicles)
    for a, b in zip(new.vehicles, orig.vehicles):
        assert (a.name, a.position, a.orientation, a.joint_values) == (b.name, b.position, b.orientation, b.joint_values)
    assert [o.position for o in new.objects] == [o.position for o in orig.objects]


def test_rerun_is_byte_identical(tmp_path):
    out = tmp_path / "o"
    sync(SCENE, out, Resolver(SCENE.parent), Diagnostics())
    first = {p.name: p.read_bytes() for p in out.iterdir()}
    sync(SCENE, out, Resolver(SCENE.parent), Diagnostics())
    assert {p.name: p.read_bytes() for p in out.iterdir()} == first
    assert not re.search(rb"-0\.0\b(?!\d)", first["spawn.json"])     # no negative zeros


def test_failed_sync_leaves_outdir_intact(tmp_path):
    out = tmp_path / "o"
    sync(SCENE, out, Resolver(SCENE.parent), Diagnostics())
    (out / "keep.txt").write_text("mine")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    bad = tmp_path / "bad.xml"
    bad.write_text(_abs_scene_text().replace(f"{DATA}/auv.urdf", str(DATA / "bad" / "dangling_parent.urdf")))
    with pytest.raises(SceneError) as ei:
        sync(bad, out, Resolver(bad.parent), Diagnostics())
    assert "dangling_parent.urdf" in ei.value.file and "vehicle 'auv'" in ei.value.message
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.xml", "o"]
    # a strict sync failing on a warning also leaves it as it was
    with pytest.raises(SceneError):
        sync(SCENE, out, Resolver(SCENE.parent), Diagnostics(strict=True))
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    # and a successful sync replaces OUTDIR as a whole
    sync(SCENE, out, Resolver(SCENE.parent), Diagnostics())
    assert "keep.txt" not in {p.name for p in out.iterdir()}


def test_duplicate_entity_names_are_errors(tmp_path):
    bad = tmp_path / "dup.xml"
    bad.write_text(_abs_scene_text().replace("<name>fin_osg</name>", "<name>auv</name>"))
    with pytest.raises(SceneError, match="duplicate"):
        sync(bad, tmp_path / "o", Resolver(tmp_path), Diagnostics())
    assert not (tmp_path / "o").exists()


def test_launch_file_input(tmp_path):
    launch = DATA / "launch" / "sync_test.launch"
    r = Resolver(launch.parent, package_paths=[DATA.parent])
    res = sync(launch, tmp_path / "o", r, Diagnostics())
    assert res.scene == SCENE.resolve() and list(res.files) == EXPECTED_FILES
    direct = tmp_path / "d"
    sync(SCENE, direct, Resolver(SCENE.parent), Diagnostics())
    assert json.loads((tmp_path / "o" / "spawn.json").read_text())["entities"] == \
           json.loads((direct / "spawn.json").read_text())["entities"]


def test_sync_imports_no_engine_renderer_mesh_library_or_scipy(tmp_path):
    code = ("import sys; from uwscene.sync import sync; "
            f"sync({str(SCENE)!r}, {str(tmp_path / 'o')!r}); "
            "bad = [m for m in ('dartpy', 'OpenGL', 'yourdfpy', 'trimesh') if m in sys.modules]; "
            "bad += [m for m in sys.modules if m.split('.')[0] == 'scipy'][:1]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


def test_cli_sync_and_bad_input_exit_codes(tmp_path):
    exe = Path(sys.executable).with_name("uwscene")     # `make setup` installs it (pip -e)
    r = subprocess.run([str(exe), "sync", str(SCENE), "-o", str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == EXPECTED_FILES
    bad = tmp_path / "bad.xml"
    bad.write_text(_abs_scene_text().replace(f"{DATA}/auv.urdf", str(DATA / "bad" / "map_5.urdf")))
    r = subprocess.run([str(exe), "sync", str(bad), "-o", str(tmp_path / "b")], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    err = [ln for ln in r.stderr.splitlines() if ": error: " in ln]
    assert len(err) == 1 and err[0].startswith(f"{DATA / 'bad' / 'map_5.urdf'}:6: error: ")
    assert not (tmp_path / "b").exists()


# -- the project's own scenes (always) and the reference scenes (skipped when absent) -----------
OWN_SCENES = sorted(p for p in (ROOT / "scenes").glob("*.xml") if "<UWSimScene" in p.read_text())


@pytest.mark.parametrize("scene", OWN_SCENES, ids=[p.name for p in OWN_SCENES])
def test_project_scenes_sync(scene, tmp_path):
    diag = Diagnostics()
    res = sync(scene, tmp_path / "o", Resolver(scene.parent, data_paths=[ROOT]), diag)
    spawn = json.loads((tmp_path / "o" / "spawn.json").read_text())
    parsed = parse_scene(scene, Resolver(scene.parent, data_paths=[ROOT]), Diagnostics())
    assert len(spawn["entities"]) == len(parsed.vehicles) + len(parsed.objects)
    for v in parsed.vehicles:
        assert f"{v.name}.urdf" in res.files and f"{v.name}_uwsim.urdf" in res.files


def test_blackbox_recovery_scene_syncs_the_papers_setup(tmp_path):
    """The paper's scene: the g500 (its absent g500_arm_uwsim.urdf written from the xacro beside
    it), the black box as a vehicle with a URDF (as in freefloating) and the terrain object."""
    scene = ROOT / "scenes" / "blackbox_recovery.xml"
    res = sync(scene, tmp_path / "o", Resolver(scene.parent, data_paths=[ROOT]), Diagnostics())
    assert sorted(res.files) == ["blackbox.urdf", "blackbox_uwsim.urdf", "g500.urdf", "g500_uwsim.urdf",
                                 "scene.xml", "spawn.json", "spawner.launch", "terrain.sdf", "underwater.world"]
    spawn = json.loads((tmp_path / "o" / "spawn.json").read_text())
    got = [(e["name"], e["kind"], e.get("urdf") or e.get("sdf"), e["position"]) for e in spawn["entities"]]
    assert got == [("g500", "vehicle", "g500.urdf", [3.0, 6.5, -10.0]),
                   ("blackbox", "vehicle", "blackbox.urdf", [5.0, 7.0, -13.33]),
                   ("terrain", "object", "terrain.sdf", [0.0, 0.0, 0.0])]
    assert spawn["entities"][0]["joints"] == {"Slew": 0.0, "Shoulder": 0.5, "Elbow": -1.2}
    # the lean URDF UWSim opens has the full one's movable joints
    full = load_robot(tmp_path / "o" / "g500.urdf", Resolver(tmp_path), Diagnostics())
    lean = load_robot(tmp_path / "o" / "g500_uwsim.urdf", Resolver(tmp_path), Diagnostics())
    assert [j.name for j in lean.movable_joints] == [j.name for j in full.movable_joints] == \
        ["Slew", "Shoulder", "Elbow"]


def _ref_or_skip(rel: str) -> Path:
    p = REF / rel
    if not p.exists():
        pytest.skip(f"reference {rel} absent")
    return p


REF_UWSIM_SCENES = (sorted(p.name for p in (REF / "uwsim" / "data" / "scenes").glob("*.xml"))
                    or ["cirs.xml"])     # the test skips when the reference is absent


@pytest.mark.parametrize("name", REF_UWSIM_SCENES)
def test_reference_uwsim_scenes_sync(name, tmp_path):
    scene = _ref_or_skip(f"uwsim/data/scenes/{name}")
    r = Resolver(scene.parent, data_paths=[REF / "uwsim"])
    diag = Diagnostics()
    res = sync(scene, tmp_path / "o", r, diag)
    parsed = parse_scene(scene, r, Diagnostics())
    spawn = json.loads((tmp_path / "o" / "spawn.json").read_text())
    assert [e["name"] for e in spawn["entities"]] == [v.name for v in parsed.vehicles] + [o.name for o in parsed.objects]
    for v in parsed.vehicles:
        lean = load_robot(tmp_path / "o" / f"{v.name}_uwsim.urdf", Resolver(tmp_path), Diagnostics())
        assert lean.movable_joints == load_robot(tmp_path / "o" / f"{v.name}.urdf", Resolver(tmp_path), Diagnostics()).movable_joints
    # UWSim needs the DTD beside the rewritten scene: copied from beside the source
    assert (tmp_path / "o" / "UWSimScene.dtd").read_bytes() == (scene.parent / "UWSimScene.dtd").read_bytes()
    # the reference meshes live in ~/.uwsim/data, which is not here: warnings, not errors
    assert all(not f.endswith(".sdf") for f in res.files)


def _demo_package(tmp_path) -> Path:
    ff = _ref_or_skip("freefloating")
    pk = tmp_path / "pk"
    pk.mkdir()
    (pk / "freefloating_gazebo_demo").symlink_to(ff, target_is_directory=True)
    return pk


def test_reference_freefloating_scene_syncs_directly(tmp_path):
    pk = _demo_package(tmp_path)
    scene = REF / "freefloating" / "scenes" / "g500arm5e_bbox.xml"
    r = Resolver(scene.parent, data_paths=[REF / "freefloating"], package_paths=[pk])
    res = sync(scene, tmp_path / "o", r, Diagnostics())
    assert "g500arm5e_uwsim.urdf" in res.files and "blackbox_uwsim.urdf" in res.files
    bb = load_robot(tmp_path / "o" / "blackbox.urdf", Resolver(tmp_path), Diagnostics())
    assert bb.link("link").inertial.mass == 4.0 and bb.link("link").hydro.compensation == 0.0


def test_reference_freefloating_launch_syncs(tmp_path):
    pk = _demo_package(tmp_path)
    launch = REF / "freefloating" / "config" / "g500arm5e.launch"
    r = Resolver(launch.parent, package_paths=[pk])
    diag = Diagnostics()
    res = sync(launch, tmp_path / "o", r, diag)
    assert res.scene.name == "g500arm5e_bbox.xml"
    assert list(res.files) == ["UWSimScene.dtd", "blackbox.urdf", "blackbox_uwsim.urdf", "g500arm5e.urdf",
                               "g500arm5e_uwsim.urdf", "scene.xml", "spawn.json",
                               "spawner.launch", "underwater.world"]
    full = load_robot(tmp_path / "o" / "g500arm5e.urdf", Resolver(tmp_path), Diagnostics())
    assert len(full.thrusters) == 5 and full.link("base_link").hydro.compensation == 1.01
    lean = etree.parse(str(tmp_path / "o" / "g500arm5e_uwsim.urdf")).getroot()
    assert not list(lean.iter("fluid")) and not list(lean.iter("buoyancy")) and not list(lean.iter("gazebo"))
    spawn = json.loads((tmp_path / "o" / "spawn.json").read_text())
    g = spawn["entities"][0]
    assert g["name"] == "g500arm5e" and g["position"] == [3.0, 6.5, -10.0]
    # five jointValues for four movable joints (JawRotate is movable in the xacro): warned
    assert g["joints"] == {"Slew": 0.0, "Shoulder": 0.7, "Elbow": 1.57, "JawRotate": 0.0}
    assert any("5 jointValues for 4 movable joints" in w for w in diag.warnings)
    # freefloating's spawner writes -R 3.1415 -P 0 -Y 0 for this vehicle: same rotation here
    args = etree.parse(str(tmp_path / "o" / "spawner.launch")).getroot().find("group/node").get("args").split()
    val = {args[i][1:]: float(args[i + 1]) for i in range(5, len(args), 2)}
    assert np.allclose(_rz(val["Y"]) @ _ry(val["P"]) @ _rx(val["R"]), _rx(3.1415), atol=1e-9)


def test_outdir_holding_an_input_is_refused(tmp_path):
    work = tmp_path / "w"
    (work / "scenes").mkdir(parents=True)
    scene = work / "scenes" / "s.xml"
    scene.write_text(_abs_scene_text())
    before = sorted(p.name for p in work.rglob("*"))
    for out in (work / "scenes", work):
        with pytest.raises(SceneError, match="contains the input"):
            sync(scene, out, Resolver(scene.parent), Diagnostics())
    assert sorted(p.name for p in work.rglob("*")) == before


def test_rewritten_scene_validates_against_uwsim_dtd(synced):
    dtd_path = _ref_or_skip("uwsim/data/scenes/UWSimScene.dtd")
    out, _, _ = synced
    dtd = etree.DTD(str(dtd_path))
    doc = etree.parse(str(out / "scene.xml"), etree.XMLParser(load_dtd=False, no_network=True))
    assert dtd.validate(doc), dtd.error_log.filter_from_errors()
