"""Tests of uwscene.robot: URDF/xacro loading, hydro tags, thrusters, validation, kinematics."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from uwscene.errors import Diagnostics, SceneError
from uwscene.resolve import Resolver
from uwscene.robot import (VALID_JOINT_TYPES, fixed_chain_transform, link_transforms, load_robot,
                           thruster_matrix)

DATA = Path(__file__).parent / "data" / "robots"
REF = Path(__file__).resolve().parents[2] / "shared" / "reference"
TOL = 1e-12           # exact arithmetic on hand-computed values (floating-point rounding only)
TOL_KIN = 1e-9        # chained 4x4 products of sines and cosines


def _load(name: str, **kw):
    diag = Diagnostics()
    spec = load_robot(DATA / name, Resolver(DATA), diag, **kw)
    return spec, diag


# -- the project's own test robots (always run) -------------------------------------------------
def test_auv_structure_and_uwsim_joint_order():
    spec, _ = _load("auv.urdf")
    assert spec.name == "auv" and spec.root == "base_link" and spec.base_link == "base_link"
    assert len(spec.links) == 8 and len(spec.joints) == 7
    # depth-first, children sorted by joint name: j1 (-> j2 -> finger), then rudder; file order
    # lists rudder first, mimic and fixed joints are skipped
    assert [j.name for j in spec.movable_joints] == ["j1", "j2", "finger", "rudder"]
    j1 = spec.joint("j1")
    assert (j1.lower, j1.upper, j1.effort, j1.velocity) == (-1.5, 1.5, 50.0, 0.8)
    assert (j1.damping, j1.friction) == (0.7, 0.1)
    assert spec.joint("j2").type == "continuous" and spec.joint("j2").lower is None
    m = spec.joint("finger_mimic").mimic
    assert (m.joint, m.multiplier, m.offset) == ("finger", -1.0, 0.1)
    assert spec.body_command_topic == "body_command" and spec.joint_command_topic == "joint_command"


def test_auv_inertial_visuals_materials_and_missing_mesh_warning():
    spec, diag = _load("auv.urdf")
    base = spec.link("base_link")
    assert base.inertial.mass == 50.0 and base.inertial.origin.xyz == (0.0, 0.0, -0.05)
    assert (base.inertial.ixx, base.inertial.iyy, base.inertial.izz) == (2.0, 3.0, 4.0)
    cyl, fin, lost = base.visuals
    assert (cyl.kind, cyl.radius, cyl.length) == ("cylinder", 0.2, 1.4)
    assert cyl.material.name == "yellow" and cyl.material.rgba == (1.0, 0.8, 0.0, 1.0)  # global
    assert cyl.material.texture == str((DATA / "meshes" / "hull.png").resolve())
    assert fin.material.rgba == (0.5, 0.5, 0.5, 1.0)                                   # inline
    assert fin.filename == str((DATA / "meshes" / "fin.stl").resolve())
    assert fin.filename_as_written == "meshes/fin.stl" and fin.scale == (2.0, 2.0, 2.0)
    assert lost.filename == lost.filename_as_written == "meshes/not_there.dae"
    assert base.collisions[0].kind == "box" and base.collisions[0].size == (1.4, 0.4, 0.4)
    assert any("not_there.dae" in w and "warning" in w for w in diag.warnings)
    # thr_port has no <inertial> on a fixed joint: no mass, as URDF says, and nothing to warn about
    assert spec.link("thr_port").inertial is None and not any("thr_port" in w for w in diag.warnings)


def test_fluid_tags_and_fixed_link_keeps_its_own_hydro():
    spec, _ = _load("auv.urdf")
    h = spec.link("base_link").hydro
    assert (h.density, h.compensation, h.limit_radius, h.cob) == (1.025, 1.02, 0.2, (0.0, 0.0, 0.05))
    assert h.linear == (30.0, 60.0, 60.0, 5.0, 10.0, 10.0) and h.quadratic == (0.0,) * 6
    assert np.array_equal(np.reshape(h.added_mass, (6, 6)), np.diag([1.0, 2, 3, 4, 5, 6]))
    assert h.source == "fluid"
    mount = spec.link("mount").hydro          # on a fixed joint: kept (freefloating drops it)
    assert mount.compensation == 0.5 and mount.cob == (0.0, 0.0, 0.0) and mount.limit_radius == 0.0
    l1 = spec.link("l1").hydro                # legacy form, defaults elsewhere
    assert (l1.source, l1.compensation, l1.linear, l1.quadratic) == ("buoyancy", 1.0, (0.0,) * 6, (0.0,) * 6)
    assert spec.link("l2").hydro is None


def test_legacy_buoyancy_is_quadratic_and_both_forms_merge():
    spec, _ = _load("legacy.urdf")
    h = spec.link("hull").hydro
    assert (h.compensation, h.cob, h.limit_radius) == (1.05, (0.1, 0.0, 0.2), 0.15)
    assert h.quadratic == (40.0, 100.0, 100.0, 20.0, 50.0, 50.0) and h.linear == (0.0,) * 6
    both = spec.link("slider").hydro
    # <buoyancy> gives compensation and a linear damping; <fluid> then states its own
    # quadratic drag and density: both kinds act, as in freefloating; compensation survives
    assert both.source == "both" and both.compensation == 0.9 and both.density == 1.2
    assert both.quadratic == (4.0, 5.0, 6.0, 7.0, 8.0, 9.0) and both.linear == (1.0, 2.0, 3.0, 0, 0, 0)
    assert spec.joint("j").type == "prismatic"


def test_legacy_density_and_several_drag_elements_as_freefloating():
    from uwscene.hydro import HydroParams
    spec, _ = _load("drag_elements.urdf")
    hull, fin = spec.link("hull").hydro, spec.link("fin").hydro
    # <buoyancy><density> scales buoyancy and drag, as freefloating's readDensity on that tag
    assert (hull.source, hull.density, hull.compensation) == ("buoyancy", 1.5, 1.0)
    assert hull.linear == (10.0, 20.0, 30.0, 1.0, 2.0, 3.0) and hull.quadratic == (0.0,) * 6
    hp = HydroParams.stack([(hull, 10.0)], gravity=9.8)
    assert hp.buoy[0] == pytest.approx(9.8 * 10 * 1.0 * 1.5, rel=1e-15)
    assert np.allclose(hp.lin[0], 1.5 * np.array([10, 20, 30, 1, 2, 3]), rtol=1e-15, atol=0)
    # each element sets the parts it states of its own kind; a part stated twice keeps the last
    assert fin.density == 1.0
    assert fin.linear == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    assert fin.quadratic == (10.0, 11.0, 12.0, 1.0, 1.0, 1.0)


def test_thrusters_map_fixed_by_name_and_steering():
    spec, _ = _load("auv.urdf")
    names = [t.name for t in spec.thrusters]
    assert names == ["thr0", "thr_port", "steer", "thr3"]     # auto names use the file index
    t0, port, steer, t3 = spec.thrusters
    assert (t0.kind, t0.effort, t0.map) == ("fixed", 40.0, (1.0, 0.0, 0.0, 0.0, 0.0, -0.25))
    assert t3.effort == 100.0                                  # freefloating's default
    # thr_port: base -> mount (0, 0.3, 0) -> thr_port (-0.5, 0, 0), Ry(pi/2): d = Ry(pi/2)(0,0,-1)
    # = (-1, 0, 0), t = (-0.5, 0.3, 0), t x d = (0, 0, 0.3)
    assert port.kind == "fixed" and port.link == "thr_port" and port.effort == 25.0
    assert np.allclose(port.map, (-1.0, 0.0, 0.0, 0.0, 0.0, 0.3), atol=TOL)
    assert steer.kind == "steering" and steer.link == "steer" and steer.map is None
    T = thruster_matrix(spec)
    assert T.shape == (6, 3) and np.allclose(T[:, 1], port.map, atol=TOL)


def test_fixed_chain_transform():
    spec, _ = _load("auv.urdf")
    T = fixed_chain_transform(spec, "thr_port")
    assert np.allclose(T[:3, 3], (-0.5, 0.3, 0.0), atol=TOL)
    assert np.allclose(T[:3, :3], [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=TOL)
    assert np.allclose(fixed_chain_transform(spec, "base_link"), np.eye(4))
    assert fixed_chain_transform(spec, "steer") is None        # revolute joint in between
    assert fixed_chain_transform(spec, "finger_a") is None
    inv = fixed_chain_transform(spec, "base_link", base="thr_port")
    assert np.allclose(inv @ T, np.eye(4), atol=TOL)


def test_link_transforms_two_link_hand_computed():
    spec, _ = _load("two_link.urdf")
    q1, q2 = math.pi / 2, math.pi / 2
    Ts = link_transforms(spec, {"j1": q1, "j2": q2})
    # l1 = Tz(0.5) Rz(q1); l2 = l1 Tx(1) Ry(q2) (axis (0,2,0) normalised)
    assert np.allclose(Ts["l1"][:3, 3], (0, 0, 0.5), atol=TOL_KIN)
    assert np.allclose(Ts["l2"][:3, 3], (0, 1, 0.5), atol=TOL_KIN)
    Rz90 = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    Ry90 = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
    assert np.allclose(Ts["l2"][:3, :3], Rz90 @ Ry90, atol=TOL_KIN)
    # prismatic mimic: s = 2 q2 + 0.1 along l2's x = R_l2 (1,0,0) = (0, 0, -1)
    s = 2 * q2 + 0.1
    assert np.allclose(Ts["l3"][:3, 3], (0, 1, 0.5 - s), atol=TOL_KIN)
    assert np.allclose(link_transforms(spec)["l2"][:3, 3], (1, 0, 0.5), atol=TOL_KIN)
    with pytest.raises(KeyError, match="valid joints"):
        link_transforms(spec, {"nope": 1.0})


def test_xacro_with_include_and_macros():
    spec, _ = _load("auv.xacro")
    assert spec.name == "auv_x" and [lk.name for lk in spec.links] == ["base_link", "arm"]
    assert [j.name for j in spec.movable_joints] == ["arm_joint"]
    assert [t.map[5] for t in spec.thrusters] == [-0.25, 0.25]
    base = spec.link("base_link")
    assert math.isclose(base.inertial.ixx, 50 * (0.4 ** 2 + 0.4 ** 2) / 12, rel_tol=1e-12)
    assert base.hydro.quadratic == (10.0, 20.0, 30.0, 1.0, 2.0, 3.0)
    assert base.visuals[0].filename == str((DATA / "meshes" / "fin.stl").resolve())
    assert "<robot" in spec.urdf_xml and "xacro:" not in spec.urdf_xml


def _marked_line(path: Path) -> int:
    for i, line in enumerate(path.read_text().splitlines(), 1):
        if "<!-- ERR -->" in line:
            return i
    raise AssertionError(f"{path} has no ERR marker")


BAD = {
    "dangling_parent.urdf": r"parent link 'nope', which does not exist \(valid links: a\)",
    "dangling_child.urdf": r"child link 'nope', which does not exist",
    "duplicate_link.urdf": r"duplicate link name 'a'",
    "duplicate_joint.urdf": r"duplicate joint name 'j'",
    "cycle.urdf": r"cycle",
    "cycle_detached.urdf": r"closes a cycle through links c, d",
    "two_roots.urdf": r"2 root links \(a, b",
    "two_parents.urdf": r"link 'c' is the child of two joints",
    "no_link.urdf": r"no <link>",
    "bad_joint_type.urdf": r"type 'hinge' \(expected one of " + ", ".join(VALID_JOINT_TYPES),
    "mass_zero.urdf": r"mass 0.0 kg is not positive",
    "nonfinite.urdf": r"'inf' is not (a number|finite)",
    "nan_mass.urdf": r"'nan' is not (a number|finite)",
    "compensation_negative.urdf": r"compensation -0.5 is negative",
    "added_mass_35.urdf": r"has 35 numbers \(expected 36\)",
    "map_5.urdf": r"<map>: '1 0 0 0 0' has 5 numbers \(expected 6\)",
    "thruster_effort_zero.urdf": r"thruster effort 0.0 N is not positive",
    "joint_effort_negative.urdf": r"effort limit -5.0 is not positive",
    "thruster_no_link.urdf": r"link 'ghost', which does not exist \(valid links: a\)",
    "thruster_empty.urdf": r"neither <map> nor <name>",
    "dangling.xacro": r"parent link 'nowhere'",
    "mass_xacro.xacro": r"mass 0(\.0)? kg is not positive",
    "no_geometry.xacro": r"<visual> lacks its required child <geometry>",
    "density_negative.urdf": r"density -1.0 is negative",
    "damping_negative.urdf": r"<damping> has a negative coefficient",
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_validation_errors_point_at_the_element(name):
    path = DATA / "bad" / name
    with pytest.raises(SceneError) as ei:
        load_robot(path, Resolver(path.parent), Diagnostics())
    e = ei.value
    assert Path(e.file).resolve() == path.resolve()
    assert e.line == _marked_line(path), str(e)
    assert re.search(BAD[name], e.message), e.message
    assert "\n" not in str(e) and str(e).startswith(f"{e.file}:{e.line}: error: ")


def test_strict_mode_turns_missing_mesh_into_error():
    with pytest.raises(SceneError, match="not_there.dae"):
        load_robot(DATA / "auv.urdf", Resolver(DATA), Diagnostics(strict=True))


def test_missing_file_is_scene_error():
    with pytest.raises(SceneError, match="not found"):
        load_robot(DATA / "absent.urdf", Resolver(DATA), Diagnostics())


# -- reference robots (skipped when ../shared/reference is absent) ------------------------------
def _ref(rel: str) -> Path:
    p = REF / rel
    if not p.exists():
        pytest.skip(f"reference file {rel} absent")
    return p


G500_MAPS = [(-1, 0, 0, 0, 0, -0.35), (-1, 0, 0, 0, 0, 0.35), (0, 1, 0, 0, 0, 0),
             (0, 0, -1, 0, 0, 0), (0, 0, -1, 0, 1.1, 0)]


def _check_g500_body(spec, linear: bool):
    base = spec.link("base_link")
    assert base.inertial.mass == 100.0 and base.inertial.origin.xyz == (-0.55, 0.0, 0.35)
    assert [t.effort for t in spec.thrusters] == [30.0] * 5
    assert [t.name for t in spec.thrusters] == [f"thr{i}" for i in range(5)]
    assert np.allclose([t.map for t in spec.thrusters], G500_MAPS, atol=TOL)
    h = base.hydro
    assert h.compensation == 1.01 and h.limit_radius == 0.5
    assert np.allclose(h.cob, (-0.55, 0.0, 0.175), atol=TOL)
    drag = (60.0, 100.0, 100.0, 20.0, 50.0, 50.0)
    assert (h.linear, h.quadratic) == ((drag, (0.0,) * 6) if linear else ((0.0,) * 6, drag))


def test_reference_g500_xacro():
    p = _ref("freefloating/urdf/g500.xacro")
    diag = Diagnostics()
    spec = load_robot(p, Resolver(p.parent), diag)
    assert len(spec.links) == 1 and spec.movable_joints == () and len(spec.thrusters) == 5
    _check_g500_body(spec, linear=True)
    assert spec.link("base_link").hydro.source == "fluid"
    assert any("g500_March11.stl" in w for w in diag.warnings)     # meshes live in ~/.uwsim


def test_reference_g500_legacy_buoyancy_2017():
    p = _ref("freefloating/legacy/g500_buoyancy_tag_2017.xacro")
    spec = load_robot(p, Resolver(p.parent), Diagnostics())
    _check_g500_body(spec, linear=False)        # <damping> without type: quadratic
    assert spec.link("base_link").hydro.source == "buoyancy"


def test_reference_g500arm5e_xacro():
    p = _ref("freefloating/urdf/g500arm5e.xacro")
    spec = load_robot(p, Resolver(p.parent), Diagnostics())
    assert len(spec.links) == 9 and len(spec.joints) == 8
    assert [j.name for j in spec.movable_joints] == ["Slew", "Shoulder", "Elbow", "JawRotate"]
    _check_g500_body(spec, linear=True)
    slew = spec.joint("Slew")
    assert (slew.axis, slew.damping, slew.effort, slew.velocity) == ((0.0, 0.0, -1.0), 0.8, 500.0, 1.0)
    assert math.isclose(slew.upper, math.pi / 2, rel_tol=1e-15)
    arm_links = [lk for lk in spec.links if lk.name.startswith("part")]
    assert all(lk.hydro.compensation == 1.0 and lk.hydro.source == "buoyancy" for lk in arm_links)
    assert spec.link("part5").hydro is not None       # on a fixed joint, kept
    assert spec.link("part4_base").inertial.mass == 0.5


def test_reference_arm5e_alone_has_a_dangling_parent():
    # arm5e.xacro is meant to be included beside g500.xacro: alone, its first joint's parent
    # base_link does not exist, which is a validation error at that joint's line
    p = _ref("freefloating/urdf/arm5e.xacro")
    with pytest.raises(SceneError) as ei:
        load_robot(p, Resolver(p.parent), Diagnostics())
    line = next(i for i, t in enumerate(p.read_text().splitlines(), 1) if 'name="baselink_to_part0"' in t)
    assert ei.value.line == line and "parent link 'base_link'" in ei.value.message


def test_reference_bbox_xacro():
    p = _ref("freefloating/urdf/bbox.xacro")
    spec = load_robot(p, Resolver(p.parent), Diagnostics())
    assert spec.name == "blackbox" and [lk.name for lk in spec.links] == ["link"]
    lk = spec.link("link")
    assert lk.inertial.mass == 4.0 and lk.hydro.compensation == 0.0
    assert lk.hydro.quadratic == (0.0,) * 6 and spec.thrusters == ()
    assert lk.collisions[0].filename_as_written.endswith("blackbox_uib_trimesh.dae")


def test_reference_uwsim_g500arm5_urdf():
    p = _ref("uwsim/data/scenes/g500ARM5.urdf")
    spec = load_robot(p, Resolver(p.parent), Diagnostics())
    assert spec.name == "girona500" and len(spec.links) == 10 and len(spec.joints) == 9
    # UWSim's order (docs/scene_format.md, section 4): the mimic joint part4_to_link4_jaw2 is skipped
    assert [j.name for j in spec.movable_joints] == ["Slew", "Shoulder", "Elbow", "JawRotate", "JawOpening"]
    assert spec.thrusters == () and all(lk.hydro is None for lk in spec.links)
    assert spec.link("base_link").inertial.mass == 95.0
    assert spec.joint("part4_to_link4_jaw2").mimic.joint == "JawOpening"


# -- writing: round trip ------------------------------------------------------------------------
def _same_model(a, b) -> None:
    assert (a.name, a.root, a.base_link, a.body_command_topic, a.joint_command_topic) == \
           (b.name, b.root, b.base_link, b.body_command_topic, b.joint_command_topic)
    assert a.links == b.links and a.joints == b.joints and a.thrusters == b.thrusters


ROUND_TRIP = ["auv.urdf", "legacy.urdf", "two_link.urdf", "auv.xacro", "drag_elements.urdf"]


@pytest.mark.parametrize("name", ROUND_TRIP)
def test_write_urdf_round_trip(name):
    from uwscene.robot import parse_robot_xml, write_urdf
    from uwscene.xmlutil import parse_xml_string
    spec, _ = _load(name)
    text = write_urdf(spec)
    back = parse_robot_xml(parse_xml_string(text, DATA / name), DATA / name, Resolver(DATA), Diagnostics())
    _same_model(back, spec)


def test_write_urdf_lean_and_absolute(tmp_path):
    from uwscene.robot import write_urdf
    spec, _ = _load("auv.urdf")
    out = tmp_path / "lean.urdf"          # elsewhere: only absolute mesh paths still resolve
    out.write_text(write_urdf(spec, lean=True, absolute_paths=True))
    lean = load_robot(out, Resolver(tmp_path), Diagnostics())
    assert [lk.name for lk in lean.links] == [lk.name for lk in spec.links]
    assert all(lk.inertial is None and lk.hydro is None and lk.collisions == () for lk in lean.links)
    assert lean.thrusters == () and lean.joints == spec.joints
    fin = lean.link("base_link").visuals[1]
    assert fin.filename == spec.link("base_link").visuals[1].filename
    assert fin.filename_as_written == "file://" + fin.filename


def test_write_urdf_round_trip_reference_g500arm5e():
    from uwscene.robot import parse_robot_xml, write_urdf
    from uwscene.xmlutil import parse_xml_string
    p = _ref("freefloating/urdf/g500arm5e.xacro")
    spec = load_robot(p, Resolver(p.parent), Diagnostics())
    back = parse_robot_xml(parse_xml_string(write_urdf(spec), p), p, Resolver(p.parent), Diagnostics())
    _same_model(back, spec)
