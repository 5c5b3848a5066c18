"""uwscene.placement: the one placement rule, and physics, render, sync and check agreeing on it.

For every project scene and every reference scene (../shared/reference, skipped when absent):
PhysicsWorld's link poses after construction, the Renderer's initial link poses, sync's
spawn.json (poses and joints) and the values check warns it clamps to all come out of the same
joint positions and world poses.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from uwscene.check import check_scene
from uwscene.errors import Diagnostics, SceneError
from uwscene.frames import matrix_quaternion, rpy_rotation
from uwscene.placement import (OSG_OBJ_ROTATION, initial_joint_positions, initial_link_poses, joint_values,
                               joint_limits, object_mesh_pose, object_mesh_transform, scene_pose,
                               world_from_scene, world_pose)
from uwscene.resolve import Resolver
from uwscene.robot import JointSpec, link_transforms, load_robot
from uwscene.scene import ObjectPhysics, OceanState, Scene, SceneObject, SimParams, Vehicle

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data"
REF = REPO.parent / "shared" / "reference"
TOL_ROT = 1e-12          # rotation entries, exact trigonometry up to rounding
TOL_POSE = 1e-9          # m / rotation entries: DART's forward kinematics vs link_transforms
TOL_JOINT = 1e-12        # rad or m: a joint value passed through DART
CLAMPED = re.compile(r"joint '([^']+)' value \S+ is outside its limits \[\S+, \S+\] and is "
                     r"clamped to (\S+)$")

PROJECT_SCENES = [
    (REPO / "scenes" / "blackbox_recovery.xml", {}),
    (REPO / "scenes" / "sync_bench_10.xml", {}),
    (REPO / "scenes" / "visual_servoing.xml", {}),
    (DATA / "scenes" / "full.xml", {}),
    (DATA / "scenes" / "flat_seabed.xml", {}),
    (DATA / "scenes" / "macro_scene.xml.xacro", {"package_paths": [DATA]}),
    (DATA / "robots" / "scenes" / "sync_test.xml", {}),
]
REFERENCE_SCENES = [     # (scene, resolver keywords): they need ../shared/reference
    (REF / "uwsim/data/scenes/cirs.xml", {"data_paths": (REF / "uwsim",)}),
    (REF / "uwsim/data/scenes/cirs_stereo.xml", {"data_paths": (REF / "uwsim",)}),
    (REF / "uwsim/data/scenes/g500ARM5.xml", {"data_paths": (REF / "uwsim",)}),
    (REF / "uwsim/data/scenes/shapesTest.xml", {"data_paths": (REF / "uwsim",)}),
    (REF / "freefloating/scenes/g500arm5e_bbox.xml", {"data_paths": (REF / "freefloating",)}),
    (DATA / "scenes" / "reference_macro_scene.xml.xacro", {"package_paths": [REF]}),
]


def test_project_scene_list_is_complete():
    """Every scene the project ships is in PROJECT_SCENES (a new one cannot escape the check)."""
    shipped = {p for p in (REPO / "scenes").glob("*.xml") if b"<UWSimScene" in p.read_bytes()}
    shipped |= {p for p in DATA.rglob("*.xml*") if b"<UWSimScene" in p.read_bytes()}
    assert shipped == {p for p, _ in PROJECT_SCENES + REFERENCE_SCENES if REPO in p.parents}


# --- the clamp rule -----------------------------------------------------------------------------
def _rov():
    return load_robot(DATA / "scenes" / "robots" / "rov.urdf", Resolver(DATA / "scenes"), Diagnostics())


def test_joint_values_clamp_and_warn():
    spec = _rov()
    assert [j.name for j in spec.movable_joints] == ["arm_slide", "yaw_j", "wrist", "jaw1"]
    d = Diagnostics()
    v = Vehicle("rov", "rov.urdf", joint_values=(0.7, -2.0, 5.0, 0.4), joint_values_line=9)
    q = joint_values(v, spec, d, "s.xml")
    assert q == (0.5, -1.0, math.pi, 0.4)        # prismatic 0..0.5, revolute -1..1, no limit: +-pi
    assert len(d.warnings) == 3 and all(w.startswith("s.xml:9: warning:") for w in d.warnings)
    d = Diagnostics()                             # with per-<joint> lines, each warning names its own
    joint_values(replace(v, joint_lines=(10, 11, 12, 13)), spec, d, "s.xml")
    assert [w.split(": warning")[0] for w in d.warnings] == ["s.xml:10", "s.xml:11", "s.xml:12"]
    assert "joint 'arm_slide' value 0.7 is outside its limits [0, 0.5]" in d.warnings[0]
    d = Diagnostics()
    assert joint_values(Vehicle("rov", "f", joint_values=(0.1,)), spec, d) == (0.1, 0, 0, 0)
    assert "1 jointValues for 4 movable joints" in d.warnings[0]
    d = Diagnostics()
    assert joint_values(Vehicle("rov", "f", joint_values=(0,) * 6), spec, d) == (0, 0, 0, 0)
    assert "extra/missing ones are ignored" in d.warnings[0]
    assert joint_values(Vehicle("rov", "f"), spec, d := Diagnostics()) == (0, 0, 0, 0)
    assert d.warnings == []
    with pytest.raises(SceneError):
        joint_values(v, spec, Diagnostics(strict=True), "s.xml")


def test_joint_limits_are_the_urdf_limit_or_pi():
    def joint(kind, lo, hi):
        return JointSpec("j", kind, "a", "b", lower=lo, upper=hi)
    assert joint_limits(joint("revolute", -1.0, 2.0)) == (-1.0, 2.0)
    assert joint_limits(joint("continuous", -0.5, 0.5)) == (-0.5, 0.5)    # urdfdom reads it too
    assert joint_limits(joint("prismatic", 0.0, 0.3)) == (0.0, 0.3)
    for lo, hi in ((None, None), (None, 1.0), (1.0, 1.0), (2.0, -2.0)):    # none or degenerate
        assert joint_limits(joint("revolute", lo, hi)) == (-math.pi, math.pi)


def test_mimic_joints_follow_their_clamped_master():
    spec = _rov()                                  # jaw2 mimics jaw1 (0..0.8) with multiplier -1
    q = initial_joint_positions(Vehicle("rov", "f", joint_values=(0, 0, 0, 2.0)), spec)
    assert q["jaw1"] == 0.8 and q["jaw2"] == -0.8
    assert set(q) == {j.name for j in spec.joints if j.movable}


_UNLIMITED_URDF = """<?xml version="1.0"?>
<robot name="spinner">
  <link name="base"><inertial><mass value="10"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><box size="0.4 0.4 0.4"/></geometry></visual></link>
  <joint name="spin" type="revolute"><parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.5"/><axis xyz="0 0 1"/></joint>
  <link name="arm"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.5 0 0"/><geometry><box size="1 0.1 0.1"/></geometry></visual></link>
</robot>
"""
_UNLIMITED_SCENE = """<?xml version="1.0"?>
<UWSimScene>
  <oceanState><windx>0</windx><windy>0</windy><windSpeed>0</windSpeed><depth>1000</depth>
    <reflectionDamping>0.35</reflectionDamping><waveScale>1e-7</waveScale><isNotChoppy>1</isNotChoppy>
    <choppyFactor>0</choppyFactor><crestFoamHeight>0</crestFoamHeight><oceanSurfaceHeight>0</oceanSurfaceHeight>
    <fog><density>0.1</density><color><r>0</r><g>0.05</g><b>0.3</b></color></fog></oceanState>
  <simParams><offsetp><x>1</x><y>2</y><z>3</z></offsetp><offsetr><x>M_PI</x><y>0</y><z>-M_PI_2</z></offsetr></simParams>
  <vehicle><name>spinner</name><file>spinner.urdf</file>
    <jointValues><joint>4</joint></jointValues>
    <position><x>1</x><y>2</y><z>5</z></position><orientation><r>0.3</r><p>0</p><y>1</y></orientation>
  </vehicle>
</UWSimScene>
"""


def test_unlimited_revolute_joint_at_4_is_pi_everywhere(tmp_path):
    """A revolute joint without <limit> given 4 rad: check warns "clamped to 3.14159", and
    physics, render and sync all start it at pi (UWSim's rule)."""
    (tmp_path / "spinner.urdf").write_text(_UNLIMITED_URDF)
    scene_path = tmp_path / "spinner.xml"
    scene_path.write_text(_UNLIMITED_SCENE)
    got = _four_views(scene_path, Resolver(tmp_path), tmp_path / "out")
    assert got["check"] == {"spinner": {"spin": pytest.approx(math.pi, abs=1e-5)}}   # %g digits
    assert got["sync"]["spinner"]["joints"] == {"spin": math.pi}
    assert got["physics_q"]["spinner"] == pytest.approx([math.pi], abs=TOL_JOINT)
    arm = got["render"]["spinner"]["arm"]
    base = got["render"]["spinner"]["base"]
    assert np.allclose(base[:3, :3].T @ arm[:3, :3], rpy_rotation((0, 0, math.pi)), atol=TOL_ROT)


# --- poses ------------------------------------------------------------------------------------
def test_world_from_scene_ned_offset():
    # offsetr (pi, 0, -pi/2): Rx(pi) Rz(-pi/2) = [[0,1,0],[1,0,0],[0,0,-1]] (NED scene -> ENU world)
    T = world_from_scene(SimParams(offsetp=(1.0, 2.0, 3.0), offsetr=(math.pi, 0.0, -math.pi / 2)))
    expect = np.array([[0, 1, 0, 1], [1, 0, 0, 2], [0, 0, -1, 3], [0, 0, 0, 1]], float)
    assert np.allclose(T, expect, atol=TOL_ROT)
    assert np.allclose(T @ [1, 0, 0, 1], [1, 3, 3, 1], atol=TOL_ROT)   # north -> +y (east-north-up)
    assert np.allclose(world_from_scene(SimParams()), np.eye(4))


def test_vehicles_and_objects_use_their_own_rotation_orders():
    rpy = (0.3, 0.2, 1.0)
    v, o = Vehicle("v", "f", position=(1, 2, 3), orientation=rpy), SceneObject("o", "m", orientation=rpy)
    assert np.allclose(scene_pose(v)[:3, :3], rpy_rotation(rpy, "vehicle"), atol=TOL_ROT)
    assert np.allclose(scene_pose(v)[:3, 3], (1, 2, 3))
    assert np.allclose(scene_pose(o)[:3, :3], rpy_rotation(rpy, "urdf"), atol=TOL_ROT)


def test_object_mesh_transform_applies_offsets_then_scale():
    o = SceneObject("o", "m", scale=(2.0, 2.0, 2.0), offsetp=(0.1, 0.0, 0.0), offsetr=(0.0, 0.0, math.pi / 2))
    M = object_mesh_transform(o)
    # the mesh point at offsetp is the object's origin; x' = 2 Rz(90) (x - offsetp)
    assert np.allclose(M @ [0.1, 0, 0, 1], [0, 0, 0, 1], atol=TOL_ROT)
    assert np.allclose(M @ [1.1, 0, 0, 1], [0, 2, 0, 1], atol=TOL_ROT)


def test_an_obj_mesh_is_turned_as_osg_reads_it():
    """OSG's OBJ reader turns (x, y, z) into (x, -z, y) before UWSim's offsets; other formats are
    not turned; the SDF split (pose after a permuted scale) is the same map."""
    assert np.array_equal(OSG_OBJ_ROTATION @ [1.0, 2.0, 3.0], [1.0, -3.0, 2.0])
    kw = dict(scale=(1.0, 2.0, 0.5), offsetp=(0.1, 0.2, 0.3))
    obj, stl = SceneObject("a", "m.obj", **kw), SceneObject("b", "m.stl", **kw)
    x = np.array([0.4, -0.7, 1.3, 1.0])
    assert np.allclose(object_mesh_transform(obj) @ x,
                       [0.4 - 0.1, 2.0 * (-1.3 - 0.2), 0.5 * (-0.7 - 0.3), 1.0])
    assert np.allclose(object_mesh_transform(stl) @ x, [0.3, 2.0 * -0.9, 0.5 * 1.0, 1.0])
    assert np.allclose(object_mesh_transform(obj, "m.STL"), object_mesh_transform(stl))   # the file placed
    for o in (obj, stl, replace(obj, scale=(1.5,) * 3, offsetr=(0.3, -0.2, 0.9))):
        pose, k, exact = object_mesh_pose(o)
        assert exact and np.allclose(pose[:3, :3] @ np.diag(k), object_mesh_transform(o)[:3, :3], atol=TOL_ROT)
        assert np.allclose(pose[:3, 3], object_mesh_transform(o)[:3, 3])
    assert not object_mesh_pose(replace(obj, offsetr=(0.3, 0.0, 0.0)))[2]   # non-uniform scale + offsetr


def test_obj_objects_are_placed_alike_by_physics_render_and_sync(tmp_path):
    """Objects given as .obj (turned), .stl (not) and an .stl with an .obj <collisionShape>:
    DART's collision shape, the renderer's triangles and sync's SDF visual/collision all put
    the mesh's vertices where placement says (world_pose @ object_mesh_transform)."""
    import trimesh
    from lxml import etree
    from uwscene.meshes import load_mesh_file
    from uwscene.physics_dart import PhysicsWorld
    from uwscene.render_osmesa import Renderer
    from uwscene.sync import object_sdf
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    box.apply_translation((0.5, 0.2, -0.1))                   # off-centre: a turn moves its bounds
    for ext in ("obj", "stl"):
        box.export(tmp_path / f"box.{ext}")
    static = ObjectPhysics(mass=0.0)
    objs = (
        SceneObject("as_obj", "box.obj", path=tmp_path / "box.obj", position=(1.0, 2.0, -3.0),
                    orientation=(0.0, 0.0, 0.7), scale=(1.0, 2.0, 0.5), offsetp=(0.1, 0.0, 0.2), physics=static),
        SceneObject("as_stl", "box.stl", path=tmp_path / "box.stl", position=(1.0, 2.0, -3.0),
                    orientation=(0.0, 0.0, 0.7), scale=(1.0, 2.0, 0.5), offsetp=(0.1, 0.0, 0.2), physics=static),
        SceneObject("turned", "box.obj", path=tmp_path / "box.obj", position=(-2.0, 0.5, -1.0),
                    orientation=(0.2, -0.1, 1.1), scale=(1.5, 1.5, 1.5), offsetr=(0.3, 0.0, -0.4), physics=static),
        SceneObject("coll_obj", "box.stl", path=tmp_path / "box.stl", position=(3.0, -1.0, -2.0),
                    physics=ObjectPhysics(mass=0.0, collision_shape="box.obj",
                                          collision_shape_path=tmp_path / "box.obj")),
    )
    scene = Scene(path=tmp_path / "s.xml", ocean=OceanState(), objects=objs)
    v = np.c_[box.vertices, np.ones(len(box.vertices))]     # the files' vertices, in any order

    def bounds(pts):
        return np.r_[pts[:, :3].min(0), pts[:, :3].max(0)]
    local = {o.name: object_mesh_transform(o) for o in objs}
    collide = {**local, "coll_obj": object_mesh_transform(objs[3], objs[3].physics.collision_shape_path)}
    assert not np.allclose(bounds(v @ local["as_obj"].T), bounds(v @ local["as_stl"].T))
    assert not np.allclose(bounds(v @ collide["coll_obj"].T), bounds(v @ local["coll_obj"].T))
    pw = PhysicsWorld(scene, {}, diag=Diagnostics())
    with Renderer(scene, {}, diag=Diagnostics()) as r:
        drawn = r.draw_list()
    assert len(drawn) == len(objs)
    for o, (pos, _, _, M, _) in zip(objs, drawn):
        T = world_pose(scene, o)
        # render: the file's own vertices, drawn with world @ mesh transform
        (part,) = load_mesh_file(o.path)
        assert np.array_equal(pos, part.positions) and np.allclose(M, T @ local[o.name], atol=TOL_POSE), o.name
        # physics: the collision shape in its body frame, the body at the object's world pose
        body = pw.world.getSkeleton(o.name).getBodyNode(0)
        bb = body.getShapeNode(0).getShape().getBoundingBox()
        assert np.allclose(np.r_[bb.getMin(), bb.getMax()], bounds(v @ collide[o.name].T), atol=1e-5), o.name
        assert np.allclose(body.getWorldTransform().matrix(), T, atol=TOL_POSE), o.name
        # sync: each SDF <pose> after its mesh <scale> is the same map
        sdf = etree.fromstring(object_sdf(o, o.path, Diagnostics(), scene.path))
        for tag, want in (("visual", local[o.name]), ("collision", collide[o.name])):
            g = sdf.find(f"model/link/{tag}")
            nums = [float(t) for t in g.findtext("pose").split()]
            k = [float(t) for t in g.findtext("geometry/mesh/scale").split()]
            S = np.eye(4)
            S[:3, :3] = rpy_rotation(nums[3:], "urdf") @ np.diag(k)
            S[:3, 3] = nums[:3]
            assert np.allclose(S, want, atol=1e-9), (o.name, tag)


# --- physics, render, sync and check agree ------------------------------------------------------
def _four_views(scene_path: Path, resolver, outdir: Path) -> dict:
    """What check warns it clamps, sync's spawn.json entities, the physics joint positions and
    link poses, and the renderer's initial link poses, for one scene."""
    from uwscene.physics_dart import PhysicsWorld
    from uwscene.render_osmesa import Renderer
    from uwscene.sync import sync
    diag = Diagnostics()
    scene, robots = check_scene(scene_path, resolver, diag)
    clamped: dict = {}
    for w in diag.warnings:
        m = CLAMPED.search(w)
        if m:
            veh = re.search(r"vehicle '([^']+)'", w).group(1)
            clamped.setdefault(veh, {})[m.group(1)] = float(m.group(2))
    sync(scene_path, outdir, resolver, Diagnostics())
    spawn = {e["name"]: e for e in json.loads((outdir / "spawn.json").read_text())["entities"]}
    pw = PhysicsWorld(scene, robots, diag=Diagnostics(), resolver=resolver)
    physics_q = {v.name: list(pw.entity_state(v.name).q) for v in scene.vehicles}
    with Renderer(scene, robots, resolver=resolver, width=32, height=24, diag=Diagnostics()) as r:
        render = r.initial_link_poses()
    return {"scene": scene, "robots": robots, "check": clamped, "sync": spawn,
            "physics_q": physics_q, "physics": pw.link_poses(), "render": render}


def _assert_agree(scene_path: Path, resolver, outdir: Path) -> None:
    got = _four_views(scene_path, resolver, outdir)
    scene, robots = got["scene"], got["robots"]
    placed = initial_link_poses(scene, robots)
    drawn = initial_link_poses(scene, robots, scaled=True)
    for v in scene.vehicles:
        spec = robots[v.name]
        q = joint_values(v, spec)
        names = [j.name for j in spec.movable_joints]
        # physics starts the movable joints where sync says and check's clamps say
        assert got["physics_q"][v.name] == pytest.approx(q, abs=TOL_JOINT), v.name
        assert got["sync"][v.name]["joints"] == dict(zip(names, q)), v.name
        for joint, c in got["check"].get(v.name, {}).items():
            assert got["sync"][v.name]["joints"][joint] == pytest.approx(c, rel=1e-5), (v.name, joint)
        # sync's scene-frame pose is placement's
        ent = got["sync"][v.name]
        assert np.allclose(ent["position"], scene_pose(v)[:3, 3])
        assert np.allclose(ent["quaternion_xyzw"], matrix_quaternion(scene_pose(v)[:3, :3]), atol=TOL_ROT)
        # link poses: physics (DART's FK, unscaled) and render (scaleFactor drawn) from one rule
        rel = link_transforms(spec, dict(zip(names, q)))
        root = world_pose(scene, v)
        for link, T in rel.items():
            assert np.allclose(got["physics"][v.name][link], root @ T, atol=TOL_POSE), (v.name, link)
            assert np.allclose(got["physics"][v.name][link], placed[v.name][link], atol=TOL_POSE)
            assert np.allclose(got["render"][v.name][link], drawn[v.name][link], atol=TOL_ROT)
            if np.allclose(v.scale, 1.0):
                assert np.allclose(got["render"][v.name][link], got["physics"][v.name][link], atol=TOL_POSE)
    for o in scene.objects:
        if o.name in got["sync"] and "sdf" in got["sync"][o.name]:
            assert np.allclose(got["sync"][o.name]["quaternion_xyzw"],
                               matrix_quaternion(scene_pose(o)[:3, :3]), atol=TOL_ROT)


@pytest.mark.parametrize("path,kw", PROJECT_SCENES, ids=lambda x: x.name if isinstance(x, Path) else "")
def test_project_scenes_agree(path, kw, tmp_path):
    _assert_agree(path, Resolver(path.parent, **kw), tmp_path / "out")


@pytest.mark.parametrize("path,kw", REFERENCE_SCENES, ids=lambda x: x.name if isinstance(x, Path) else "")
def test_reference_scenes_agree(path, kw, tmp_path):
    if not REF.is_dir():
        pytest.skip("../shared/reference is absent")
    _assert_agree(path, Resolver(path.parent, **kw), tmp_path / "out")
