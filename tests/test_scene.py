"""Scene model: parse/write round trip, bad input (uwscene.scene); the frames are test_frames'."""
from __future__ import annotations

import math

import pytest

# --- parsing the project's own scenes ----------------------------------------------------------

import subprocess
import sys
import time
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lxml import etree

from uwscene.check import check_scene
from uwscene.errors import Diagnostics, SceneError
from uwscene.resolve import Resolver
from uwscene.scene import (ELEMENT_ORDER, CameraImageInterface, OceanState,
                           Scene, SensorTopicInterface, SimulatedDeviceROS, VehicleTopicInterface,
                           parse_scene, scene_to_xml, write_scene)

DATA = Path(__file__).parent / "data" / "scenes"
FULL = DATA / "full.xml"
ROV = DATA / "robots" / "rov.urdf"
REF = Path(__file__).parents[2] / "shared" / "reference"
REF_DTD = REF / "uwsim" / "data" / "scenes" / "UWSimScene.dtd"
TOL = 1e-12


def data_resolver(**kw) -> Resolver:
    return Resolver(DATA, env={"HOME": str(DATA / "no_home")}, **kw)


def _parse(path=FULL, **kw) -> tuple[Scene, Diagnostics]:
    d = Diagnostics(strict=kw.pop("strict", False))
    return parse_scene(path, kw.pop("resolver", None) or data_resolver(**kw), d), d


def test_full_scene_every_element():
    s, d = _parse()
    assert d.warnings == []
    o = s.ocean
    assert (o.windx, o.windy, o.wind_speed, o.depth) == (0.05, -0.03, 11.0, 900.0)   # tabs trimmed
    assert (o.is_not_choppy, o.choppy_factor, o.ocean_surface_height) == (1, -2.0, 0.5)
    assert o.fog.density == 0.08 and o.fog.color == (0.01, 0.04, 0.25)
    assert o.attenuation == (0.02, 0.01, 0.006)
    sim = s.sim
    assert sim.offsetr == (math.pi, 0.0, -math.pi / 2) and sim.offsetp == (1.0, 2.0, 3.0)
    assert sim.gravity == (0.0, 0.0, 9.81) and sim.physics_solver == "SequentialImpulse"
    assert (sim.physics_frequency, sim.physics_sub_steps, sim.light_rate) == (120.0, 2, 0.8)
    t0, t1 = sim.show_trajectory
    assert (t0.target, t0.color, t0.line_style, t0.time_window) == ("rov", (1.0, 0.0, 0.0), 1, -1.0)
    assert (t1.target, t1.color, t1.line_style, t1.time_window) == ("buoy", (0.0, 1.0, 0.0), 2, 30.0)
    c = s.camera
    assert (c.free_motion, c.object_to_track, c.near, c.far, c.look_at) == (0, "rov/base_link", 0.1, 500.0, (0.0, 0.0, 4.0))
    assert [r.tag for r in s.raw] == ["nedOrigin"] and "<lat>39.99</lat>" in s.raw[0].xml

    rov, buoy = s.vehicles
    assert rov.name == "rov" and rov.path == ROV and rov.source == ROV
    assert rov.joint_values == (0.2, -math.pi / 4, 0.5, 0.4)
    assert rov.orientation == (0.0, 0.0, math.pi / 2) and [r.tag for r in rov.raw] == ["tf"]
    front, down = rov.virtual_cameras
    assert front.parameters.fx == 260 and front.parameters.y0 == 118 and front.grayscale == 1
    assert (front.baseline, front.frame_id, front.fovy, front.showpath, front.std) == (0.12, "front_optical", 60.0, 2.0, 0.01)
    assert (down.resw, down.resh, down.fovy, down.std, down.parameters) == (160, 120, 50.0, 0.005, None)
    sls = rov.structured_light_projectors[0]
    assert sls.laser == 0 and sls.image_path == DATA / "textures" / "laser.png"
    assert rov.range_sensors[0].visible == 1 and rov.object_pickers[0].range == 0.3
    assert [x.name for x in rov.imus + rov.pressure_sensors + rov.gps_sensors + rov.dvl_sensors] == ["imu", "pressure", "gps", "dvl"]
    assert rov.range_images[0].underwater_particles is True
    mb = rov.multibeam_sensors[0]
    assert (mb.init_angle, mb.final_angle, mb.angle_incr, mb.range, mb.underwater_particles) == (-60, 60, 0.5, 30, False)
    assert rov.simulated_devices[0].name == "echo_in" and rov.echo_devices[0].info == "directly under vehicle"
    assert rov.force_sensors[0].target == "wrist_link" and rov.dredge_tools[0].offsetr == (0, math.pi / 2, 0)
    assert rov.led_array.radio == 0.03 and rov.led_array.space == 0.1
    assert len(rov.sensors()) == 12
    # X_uwsim.urdf absent, X.xacro beside it: accepted, the xacro is the robot's source
    assert buoy.path is None and buoy.source == DATA / "robots" / "buoy.xacro"

    crate, seabed = s.objects
    assert crate.buried == 30.0 and crate.scale == (0.5, 0.4, 0.3)
    assert crate.offsetp == (0, 0, -0.5) and crate.path == DATA / "objects" / "box.stl"
    p = crate.physics
    assert (p.mass, p.inertia, p.collision_shape_type, p.is_kinematic) == (15, (0.5, 0.6, 0.7), "compound box", 0)
    assert p.min_angular_limit == (0, 0, -3) and p.collision_shape_path == DATA / "objects" / "box.stl"
    assert seabed.physics is None and seabed.buried is None

    kinds = [r.kind for r in s.ros_interfaces]
    assert kinds == [k for k in ELEMENT_ORDER["rosInterfaces"] if k in kinds] and len(kinds) == 22
    by = {r.kind: r for r in s.ros_interfaces}
    assert by["PATToROSOdom"] == VehicleTopicInterface("PATToROSOdom", "/rov/pose", "rov", 20)
    assert by["PressureSensorToROS"].rate == 10          # UWSim's default rate
    assert by["VirtualCameraToROSImage"] == CameraImageInterface(
        "VirtualCameraToROSImage", "front", "/rov/front", "/rov/front_info", 5, 1)
    assert by["SimulatedDeviceROS"] == SimulatedDeviceROS(
        "SimulatedDeviceROS", (SensorTopicInterface("echoROS", "echo_in", "/rov/echo", 2),))
    assert by["ROSPointCloudLoader"].del_last_pcd is False
    assert by["ROSImageToHUD"].scale == 0.5 and by["ROSImageToHUD"].black_white == 1
    assert s.vehicle("buoy") is buoy
    with pytest.raises(KeyError):
        s.vehicle("ghost")


def test_minimal_scene_defaults(tmp_path):
    f = tmp_path / "empty.xml"
    f.write_text("<UWSimScene/>")
    s, d = _parse(f)
    assert s == Scene(path=f) and s.ocean == OceanState() and s.camera is None
    assert d.warnings == []


def _own_scenes():
    return [FULL, DATA / "macro_scene.xml.xacro"]


@pytest.mark.parametrize("path", _own_scenes(), ids=lambda p: p.name)
def test_round_trip_own_scenes(path, tmp_path):
    s, _ = _parse(path, package_paths=[DATA.parent])
    out = tmp_path / "rt.xml"
    write_scene(s, out)
    s2, d2 = _parse(out)
    assert s2 == s and d2.warnings == []
    # written twice -> byte-identical
    text = out.read_text()
    write_scene(s2, out)
    assert out.read_text() == text
    assert text.startswith('<?xml version="1.0"?>\n<!DOCTYPE UWSimScene SYSTEM "UWSimScene.dtd">')


def _dtd():
    if not REF_DTD.exists():
        pytest.skip("../shared/reference absent (UWSim's DTD)")
    return etree.DTD(str(REF_DTD))


@pytest.mark.parametrize("path", _own_scenes(), ids=lambda p: p.name)
def test_written_scene_is_dtd_valid(path):
    dtd = _dtd()
    s, _ = _parse(path, package_paths=[DATA.parent])
    ok = dtd.validate(etree.fromstring(scene_to_xml(s).encode()))
    assert ok, dtd.error_log.filter_from_errors()


def test_full_scene_file_itself_is_dtd_valid():
    dtd = _dtd()
    assert dtd.validate(etree.parse(str(FULL))), dtd.error_log.filter_from_errors()


def test_xacro_scene_own_macro_library():
    s, d = _parse(DATA / "macro_scene.xml.xacro", package_paths=[DATA.parent])
    assert d.warnings == [] and s.path == DATA / "macro_scene.xml.xacro"
    assert s.ocean.fog.density == 0.05 and s.ocean.ocean_surface_height == 1.0
    assert s.ocean.windx == OceanState().windx          # absent -> std default
    assert s.sim.offsetr == pytest.approx((math.pi, 0, -math.pi / 2), abs=TOL)
    v = s.vehicle("rov")
    assert v.position == (1.0, 2.0, 5.0) and v.orientation[2] == pytest.approx(math.pi / 2, abs=TOL)
    assert v.virtual_cameras[0].fovy == 70.0 and v.virtual_cameras[0].relative_to == "camera_link"
    assert s.objects[0].physics.mass == 15.0
    assert s.ros_interfaces == (VehicleTopicInterface("ROSOdomToPAT", "/rov/odom", "rov"),)


def test_xacro_scene_reference_macro_library():
    if not (REF / "uwsim" / "data" / "scenes" / "common.xacro").exists():
        pytest.skip("../shared/reference absent (common.xacro)")
    s, robots = check_scene(DATA / "reference_macro_scene.xml.xacro",
                            data_resolver(package_paths=[REF]), d := Diagnostics())
    assert d.warnings == []
    assert s.ocean == OceanState()                       # default_oceanState == the std values
    assert s.sim.offsetr == pytest.approx((math.pi, 0, -math.pi / 2), abs=1e-8)
    v = s.vehicle("rov")
    assert v.virtual_cameras[0].name == "front" and v.imus[0].std == 0.001
    assert s.camera.free_motion == 0 and s.camera.object_to_track == "rov/base_link"
    assert [r.kind for r in s.ros_interfaces] == ["ROSOdomToPAT", "VirtualCameraToROSImage"]
    assert "rov" in robots


def test_xacro_scene_failure_names_file(tmp_path):
    f = tmp_path / "bad.xml.xacro"
    f.write_text('<?xml version="1.0"?>\n<UWSimScene xmlns:xacro="http://www.ros.org/wiki/xacro">\n'
                 '<xacro:no_such_macro/>\n</UWSimScene>')
    with pytest.raises(SceneError) as ei:
        _parse(f)
    assert ei.value.file == str(f) and "xacro failed" in ei.value.message
    assert "no_such_macro" in ei.value.message


def test_xacro_scene_error_after_expansion_says_so(tmp_path):
    f = tmp_path / "nan.xml.xacro"
    f.write_text('<UWSimScene xmlns:xacro="http://www.ros.org/wiki/xacro">\n<xacro:property '
                 'name="w" value="nan"/>\n<oceanState>\n<windx>${w}</windx></oceanState></UWSimScene>')
    with pytest.raises(SceneError) as ei:
        _parse(f)
    assert ei.value.file == str(f) and "xacro-expanded" in ei.value.message
    # the line is that of the text the xacro command prints
    xacro_cli = Path(sys.executable).parent / "xacro"
    if xacro_cli.exists():
        out = subprocess.run([str(xacro_cli), str(f)], capture_output=True, text=True).stdout
        assert "<windx>nan</windx>" in out.splitlines()[ei.value.line - 1]


# --- warnings and bad input ----------------------------------------------------------------------

def scene_text(body: str, vehicle: bool = True) -> str:
    v = (f"<vehicle><name>rov</name><file>{ROV}</file></vehicle>" if vehicle else "")
    return f'<?xml version="1.0"?>\n<UWSimScene>\n{body}\n{v}\n</UWSimScene>\n'


def write_file(tmp_path, text: str, name="s.xml") -> Path:
    f = tmp_path / name
    f.write_text(text)
    return f


def test_unknown_and_misordered_elements_warn(tmp_path):
    f = write_file(tmp_path, scene_text("<simParams>\n<eye_in_hand>1</eye_in_hand>\n<resh>10</resh>\n"
                                     "<resw>20</resw>\n</simParams>\n<camera foo='1'/>\n<bogus/>"))
    s, d = _parse(f)
    assert s.sim.resw == 20 and s.sim.resh == 10
    text = "\n".join(d.warnings)
    assert f"{f}:4: warning: unknown element <eye_in_hand> in <simParams>" in text
    assert "valid children: disableShaders, resw" in text
    assert f"{f}:6: warning: <resw> is out of order" in text
    assert "unknown attribute 'foo' on <camera>" in text
    assert f"{f}:9: warning: unknown element <bogus> in <UWSimScene>" in text
    with pytest.raises(SceneError) as ei:
        _parse(f, strict=True)
    assert ei.value.line == 9 and "--strict" in ei.value.message


def test_missing_mesh_is_a_warning_and_duplicates(tmp_path):
    obj = ("<object><name>a</name><file>objects/nothere.osg</file>"
           "<position><x>0</x><y>0</y><z>0</z></position>"
           "<orientation><r>0</r><p>0</p><y>0</y></orientation></object>")
    f = write_file(tmp_path, scene_text("", vehicle=True).replace("</UWSimScene>", obj + "\n" + obj + "\n</UWSimScene>"))
    s, d = _parse(f)
    assert s.objects[0].path is None
    assert any("mesh 'objects/nothere.osg' not found" in w for w in d.warnings)
    assert any("object name 'a' is used twice" in w for w in d.warnings)


BAD = [  # (body, line of the fault, words of the message)
    ("<oceanState>\n<windx>nan</windx></oceanState>", 4, "not finite"),
    ("<oceanState>\n<windx>-inf</windx></oceanState>", 4, "not finite"),
    ("<oceanState>\n<windx>fast</windx></oceanState>", 4, "not a number"),
    ("<oceanState>\n<windx>1\n2</windx></oceanState>", 4, "is not a number"),
    ("<simParams>\n<resw>1.5</resw></simParams>", 4, "not an integer"),
    ("<simParams>\n<physicsSolver>Euler</physicsSolver></simParams>", 4, "Dantzig"),
    ("<camera>\n<position><x>1</x><y>2</y></position></camera>", 4, "<z>"),
    ("<oceanState><fog>\n<density>1</density></fog></oceanState>", 3, "<color>"),
    ("<vehicle>\n<name>x</name></vehicle>", 3, "<file>"),
    ("<vehicle>\n<name> </name><file>a.urdf</file></vehicle>", 4, "empty vehicle"),
    ("<vehicle>\n<name>x</name>\n<file>nowhere/robot.urdf</file></vehicle>", 5, "robot file 'nowhere/robot.urdf' not found"),
    ("<vehicle>\n<name>x</name>\n<file>ghost_uwsim.urdf</file></vehicle>", 5, "X.xacro"),
    (f"<vehicle>\n<name>rov</name><file>{ROV}</file></vehicle>", 5, "duplicate vehicle name 'rov'"),
    (f"<vehicle><name>y</name><file>{ROV}</file>\n<jointValues></jointValues></vehicle>", 4, "<joint>"),
    (f"<vehicle><name>y</name><file>{ROV}</file>\n<jointValues><joint>M_PI_3</joint></jointValues></vehicle>", 4, "M_PI_2"),
    ("<object>\n<name>o</name><file>x.osg</file></object>", 3, "<position>"),
    ('<object buried="lots">\n<name>o</name><file>x.osg</file><position><x>0</x><y>0</y><z>0</z></position>'
     "<orientation><r>0</r><p>0</p><y>0</y></orientation></object>", 3, "buried"),
    ("<object><name>o</name><file>x.osg</file><position><x>0</x><y>0</y><z>0</z></position>"
     "<orientation><r>0</r><p>0</p><y>0</y></orientation>\n<physics><collisionShapeType>cone"
     "</collisionShapeType></physics></object>", 4, "compound cylinder"),
    ("<rosInterfaces>\n<ROSOdomToPAT><topic>/a</topic></ROSOdomToPAT></rosInterfaces>", 4, "<vehicleName>"),
    ('<rosInterfaces>\n<ROSPointCloudLoader delLastPCD="maybe"><topic>/a</topic>'
     "</ROSPointCloudLoader></rosInterfaces>", 4, "true or false"),
    ('<vehicle><name>z</name><file>$(env UWSCENE_UNSET_VAR)/r.urdf</file></vehicle>', 3, "UWSCENE_UNSET_VAR"),
    ("<simParams>\n<resw>0</resw></simParams>", 4, "expected a positive value"),
    ("<camera>\n<fov>180</fov></camera>", 4, "expected 0 < fov < 180"),
    (f"<vehicle><name>v</name><file>{ROV}</file><virtualCamera><name>c</name><relativeTo>base_link"
     "</relativeTo>\n<parameters><fx>1</fx><fy>1</fy><x0>0</x0><y0>0</y0><f>0.1</f><n>1</n><k>0</k>"
     "</parameters></virtualCamera></vehicle>", 4, "0 < n < f"),
    (f"<vehicle>\n<name>../../etc/x</name><file>{ROV}</file></vehicle>", 4, "not usable as a file"),
    ("<object>\n<name>a/b</name><file>x.osg</file></object>", 4, "not usable as a file"),
    ("<simParams>\n<physicsFrequency>-60</physicsFrequency></simParams>", 4, "positive"),
    ("<rosInterfaces><ImuToROSImu><name>i</name><topic>/i</topic>\n<rate>0</rate></ImuToROSImu>"
     "</rosInterfaces>", 4, "<rate> is 0"),
]


@pytest.mark.parametrize("body,line,words", BAD, ids=[w for _, _, w in BAD])
def test_bad_input(tmp_path, body, line, words):
    f = write_file(tmp_path, scene_text(body))
    with pytest.raises(SceneError) as ei:
        _parse(f)
    e = ei.value
    assert (e.file, e.line) == (str(f), line) and words in e.message, str(e)
    assert str(e).startswith(f"{f}:{line}: error: ") and "\n" not in str(e)


@pytest.mark.parametrize("text,line,words", [
    ("<UWSimScene>\n<oceanState>\n", 3, "Premature end"),
    ("<UWSimScene>\n<oceanState></simParams>\n</UWSimScene>", 2, "mismatch"),
    ('<?xml version="1.0"?>\n<robot name="r"/>', 2, "expected <UWSimScene>"),
    ('<?xml version="1.0"?>\n<!DOCTYPE UWSimScene [\n<!ENTITY x SYSTEM "file:///etc/passwd">]>\n'
     "<UWSimScene>&x;</UWSimScene>", 3, "entity"),
])
def test_bad_documents(tmp_path, text, line, words):
    f = write_file(tmp_path, text)
    with pytest.raises(SceneError) as ei:
        _parse(f)
    assert ei.value.line == line and words in ei.value.message


def test_entity_bomb_refused_fast(tmp_path):
    ents = "".join(f'<!ENTITY e{i} "{("&e%d;" % (i - 1)) * 10}">' for i in range(1, 12))
    f = write_file(tmp_path, f'<?xml version="1.0"?>\n<!DOCTYPE UWSimScene [<!ENTITY e0 "ha">{ents}]>\n'
                         "<UWSimScene><vehicle><name>&e11;</name></vehicle></UWSimScene>")
    t0 = time.perf_counter()
    with pytest.raises(SceneError):
        _parse(f)
    assert time.perf_counter() - t0 < 1.0


def test_write_is_atomic_and_leaves_nothing_on_failure(tmp_path):
    s, _ = _parse()
    bad = Scene(path=FULL, ros_interfaces=("not a record",))
    out = tmp_path / "x.xml"
    with pytest.raises((TypeError, AttributeError)):
        write_scene(bad, out)
    assert list(tmp_path.iterdir()) == []
    write_scene(s, out)
    assert [p.name for p in tmp_path.iterdir()] == ["x.xml"]


# --- property test: mutations of a valid scene raise nothing but SceneError ----------------------

_TEXTS = st.sampled_from(["nan", "inf", "-inf", "", " ", "1e999", "M_PI", "-M_PI_4", "abc", "1 2",
                          "0", "-1", "2", "1.5", "true", "x\ny", "99999999999999999999", "robots/rov.urdf",
                          "package://nowhere/x", "$(env NOPE_NOT_SET)", "$(find ghost)/a", "/", "."])
_BASE_TEXT = FULL.read_text()
_TAGS = sorted({t for kids in ELEMENT_ORDER.values() for t in kids} | {"bogus"})


@st.composite
def _mutated(draw) -> str:
    root = etree.fromstring(_BASE_TEXT.encode())
    elems = list(root.iter(tag=etree.Element))
    for _ in range(draw(st.integers(1, 4))):
        e = elems[draw(st.integers(0, len(elems) - 1))]
        op = draw(st.sampled_from(["text", "drop", "dup", "move", "rename", "attr"]))
        parent = e.getparent()
        if op == "text":
            e.text = draw(_TEXTS)
        elif op == "drop" and parent is not None:
            parent.remove(e)
        elif op == "dup" and parent is not None:
            parent.insert(parent.index(e), etree.fromstring(etree.tostring(e)))
        elif op == "move" and parent is not None:
            parent.remove(e)
            parent.insert(draw(st.integers(0, len(parent))), e)
        elif op == "rename":
            e.tag = draw(st.sampled_from(_TAGS))
        elif op == "attr":
            e.set(draw(st.sampled_from(["buried", "underwaterParticles", "delLastPCD", "x"])), draw(_TEXTS))
    text = etree.tostring(root, encoding="unicode")
    if draw(st.booleans()):   # raw damage too: truncate or splice a character
        i = draw(st.integers(0, len(text)))
        text = text[:i] + draw(st.sampled_from(["", "<", "&", "]]>", '"'])) + (text[i:] if draw(st.booleans()) else "")
    return text


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(text=_mutated())
def test_mutated_scenes_raise_only_scene_error(tmp_path, text):
    f = tmp_path / "m.xml"
    f.write_text(text)
    res = data_resolver()
    try:
        s = parse_scene(f, res, Diagnostics())
    except SceneError as e:
        assert "\n" not in str(e) and e.file == str(f)
        return
    # whatever parsed must round-trip exactly, and checking it against the robots raises
    # nothing but SceneError either
    out = tmp_path / "m_rt.xml"
    write_scene(s, out)
    assert parse_scene(out, res, Diagnostics()) == s
    try:
        check_scene(f, res, Diagnostics())
    except SceneError as e:
        assert "\n" not in str(e)


# --- reference scenes (skipped when ../shared/reference is absent) -------------------------------

def _reference_scenes():
    out = []
    for sub, data in (("uwsim/data/scenes", "uwsim"), ("freefloating/scenes", "freefloating")):
        for p in sorted((REF / sub).glob("*.xml")):
            out.append(pytest.param(p, REF / data, id=f"{data}/{p.name}"))
    return out or [pytest.param(None, None, id="absent")]


# the only warnings a reference scene may raise: missing meshes (the UWSim data archive is not
# here), jointValues that do not fit (clamped, or more values than movable joints: freefloating's
# scene gives 5 for an arm whose jaw joints are commented out), links without <inertial>
# (docs/hydro.md section 1: a warning), and freefloating's camera tracking 'g500/base_link' while the vehicle
# is named 'g500arm5e' (UWSim silently falls back to a free trackball)
_ALLOWED_WARNINGS = ("not found", "clamped", "jointValues for", "no <inertial>",
                     "objectToTrack 'g500/base_link'")


@pytest.mark.parametrize("path,data_path", _reference_scenes())
def test_reference_scene(path, data_path, tmp_path):
    if path is None:
        pytest.skip("../shared/reference absent")
    res = Resolver(path.parent, data_paths=[data_path], env={"HOME": str(tmp_path)})
    d = Diagnostics()
    s = parse_scene(path, res, d)
    out = tmp_path / path.name
    write_scene(s, out)
    assert parse_scene(out, res, Diagnostics()) == s
    dtd = etree.DTD(str(path.parent / "UWSimScene.dtd"))
    # the newest DTD (UWSim's) validates every rewrite; freefloating ships an older one
    assert _dtd().validate(etree.fromstring(scene_to_xml(s).encode()))
    assert dtd.validate(etree.parse(str(path)))
    d = Diagnostics()
    check_scene(path, res, d)
    bad = [w for w in d.warnings if not any(a in w for a in _ALLOWED_WARNINGS)]
    assert bad == []


def test_reference_cirs_values():
    f = REF / "uwsim" / "data" / "scenes" / "cirs.xml"
    if not f.exists():
        pytest.skip("../shared/reference absent")
    s, d = _parse(f, resolver=Resolver(f.parent, data_paths=[REF / "uwsim"]))
    v = s.vehicle("girona500")
    assert v.joint_values == (0, 0, 2.2, 0, 0.3) and v.path.name == "g500ARM5.urdf"
    assert [c.name for c in v.virtual_cameras] == ["bowtech1", "bowtech2"]
    assert s.sim.offsetr == (3.14, 0.0, -1.57) and s.sim.enable_physics == 1
    assert s.vehicle("girona500").multibeam_sensors[0].angle_incr > 0
    bb = [o for o in s.objects if o.name == "blackbox"][0]
    assert bb.physics is not None and bb.physics.mass == 15 and bb.position[2] == 4.7
    d = Diagnostics()
    check_scene(f, Resolver(f.parent, data_paths=[REF / "uwsim"]), d)
    # UWSim's g500ARM5 Elbow limit is 2.15294: the scene's 2.2 is clamped, as UWSim does
    assert any("joint 'Elbow' value 2.2" in w and "clamped to 2.15294" in w for w in d.warnings)


def test_network_dtd_in_scene_never_fetched(tmp_path):
    import socket
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    srv.settimeout(0.2)
    f = write_file(tmp_path, f'<?xml version="1.0"?>\n<!DOCTYPE UWSimScene SYSTEM "http://127.0.0.1:'
                         f'{srv.getsockname()[1]}/UWSimScene.dtd">\n<UWSimScene/>')
    try:
        assert _parse(f)[0] == Scene(path=f)
        with pytest.raises(socket.timeout):
            srv.accept()
    finally:
        srv.close()


COMMS = f"""<?xml version="1.0"?>
<UWSimScene>
  <nedOrigin><lat>1</lat><lon>2</lon></nedOrigin>
  <AcousticCommsChannel><id>2</id><bandwidth>5</bandwidth></AcousticCommsChannel>
  <CustomCommsChannel><id>1</id><minPropTime>3</minPropTime></CustomCommsChannel>
  <vehicle>
    <name>rov</name><file>{ROV}</file>
    <fdm>fdm1</fdm>
    <vr>vr1</vr>
    <CustomCommsDevice><dccommsId>d</dccommsId><txChannelId>1</txChannelId><rxChannelId>1</rxChannelId>
      <relativeTo>base_link</relativeTo><mac>7</mac><bitrate>100</bitrate>
      <txPacketBuilder><className>A</className></txPacketBuilder>
      <rxPacketBuilder><className>B</className></rxPacketBuilder></CustomCommsDevice>
  </vehicle>
  <rosInterfaces><CustomCommsDeviceROS><name>d</name><topic>/d</topic></CustomCommsDeviceROS></rosInterfaces>
</UWSimScene>
"""


def test_unmodelled_networking_elements_kept_in_dtd_order(tmp_path):
    s, d = _parse(write_file(tmp_path, COMMS))   # its two channels are out of DTD order on purpose
    assert len(d.warnings) == 1 and "<CustomCommsChannel> is out of order" in d.warnings[0]
    assert [r.tag for r in s.raw] == ["nedOrigin", "CustomCommsChannel", "AcousticCommsChannel"]
    assert [r.tag for r in s.vehicles[0].raw] == ["fdm", "vr", "CustomCommsDevice"]
    assert s.ros_interfaces == (SensorTopicInterface("CustomCommsDeviceROS", "d", "/d"),)
    out = tmp_path / "rt.xml"
    write_scene(s, out)
    assert _parse(out)[0] == s
    if REF_DTD.exists():
        dtd = _dtd()
        assert dtd.validate(etree.parse(str(out))), dtd.error_log.filter_from_errors()
