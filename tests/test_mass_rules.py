"""Links without <inertial> (docs/hydro.md, section 1): no mass on a fixed joint, a floor on a
moving joint, a placeholder at the root; the simulated mass (read back from DART) of every
project and reference robot, the vectored AUV that must rise, and sync writing no made-up mass."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from uwscene.conventions import (INERTIA_FLOOR_KGM2, MASS_FLOOR_KG, PLACEHOLDER_INERTIA_KGM2,
                                 PLACEHOLDER_MASS_KG)
from uwscene.errors import Diagnostics
from uwscene.physics_dart import PhysicsWorld
from uwscene.resolve import Resolver
from uwscene.robot import (Geometry, Hydro, Inertial, JointSpec, LinkSpec, Origin, RobotSpec,
                           link_transforms, load_robot, mass_fills)
from uwscene.scene import OceanState, Scene, SimParams, Vehicle
from uwscene.sync import sync

from test_physics_dart import box_inertial, seabed_mesh, terrain

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "robots"
REF = ROOT.parent / "shared" / "reference"
VECTORED = DATA / "vectored_frames.urdf"
G = 9.81

TOL_MASS_REL = 1e-12       # DART's skeleton mass is a plain sum of the body masses
TOL_TERMINAL_REL = 0.02    # terminal rise speed after 8 s (the quadratic-drag time constant is 0.7 s)
TOL_FREE_FALL = 1e-9       # m/s, semi-implicit Euler is exact for a constant acceleration
TOL_REST_M = 1e-3          # resting on the seabed mesh (its height is 0 at the origin)


def _world(spec: RobotSpec, depth: float = -20.0) -> PhysicsWorld:
    scene = Scene(path=Path("/nonexistent/mass.xml"), ocean=OceanState(ocean_surface_height=0.0),
                  sim=SimParams(), vehicles=(Vehicle("v", "v.urdf", position=(0.0, 0.0, depth)),),
                  objects=())
    return PhysicsWorld(scene, {"v": spec}, diag=Diagnostics())


def _spec(links: dict[str, bool], joints: list[tuple[str, str, str]]) -> RobotSpec:
    """links {name: has an <inertial>}, joints (parent, child, type); the first link is the root."""
    ls = tuple(LinkSpec(n, inertial=Inertial(mass=2.0, ixx=1, iyy=1, izz=1) if has else None)
               for n, has in links.items())
    js = tuple(JointSpec(f"{p}_{c}", t, p, c, axis=(0.0, 0.0, 1.0)) for p, c, t in joints)
    root = next(iter(links))
    return RobotSpec("r", ls, js, root=root, base_link=root)


# ----------------------------------------------------------------------------- the rule
def test_fills_only_rigid_groups_without_any_inertial():
    spec = _spec({"base": True, "frame": False, "moving": False, "tip": False,
                  "carrier": False, "payload": True},
                 [("base", "frame", "fixed"), ("base", "moving", "revolute"),
                  ("moving", "tip", "fixed"), ("base", "carrier", "prismatic"),
                  ("carrier", "payload", "fixed")])
    # frame: fixed, adds nothing; moving+tip: no mass anywhere -> floor on the moving link;
    # carrier: moving but its fixed child carries mass -> nothing
    assert mass_fills(spec) == {"moving": "floor"}
    visual_only = _spec({"base": False, "deco": False, "arm": False},
                        [("base", "deco", "fixed"), ("base", "arm", "continuous")])
    assert mass_fills(visual_only) == {"base": "placeholder", "arm": "floor"}
    dummy_root = _spec({"footprint": False, "hull": True}, [("footprint", "hull", "fixed")])
    assert mass_fills(dummy_root) == {}


def test_loading_warns_where_mass_is_filled_and_only_there():
    d = Diagnostics()
    load_robot(DATA / "two_link.urdf", Resolver(DATA), d)     # no <inertial> anywhere
    filled = [w for w in d.warnings if "no <inertial>" in w]
    assert len(filled) == 4
    assert sum("placeholder" in w and "dynamics are not meaningful" in w for w in filled) == 1
    assert sum(f"{MASS_FLOOR_KG:g} kg" in w and "moving joint" in w for w in filled) == 3
    d = Diagnostics()
    load_robot(VECTORED, Resolver(DATA), d)    # frames on fixed joints: nothing to say
    assert d.warnings == []


# ----------------------------------------------------------------------------- simulated mass
# (file, links given the floor, placeholder root): counted by hand from each file
PROJECT_ROBOTS = [
    (ROOT / "robots" / "g500" / "g500.xacro", 0, 0),
    (ROOT / "robots" / "g500" / "g500_arm.xacro", 0, 0),
    (ROOT / "robots" / "blackbox" / "blackbox.xacro", 0, 0),
    (DATA / "auv.urdf", 0, 0),             # thr_port: fixed, no mass
    (DATA / "auv.xacro", 0, 0),
    (DATA / "legacy.urdf", 0, 0),
    (DATA / "two_link.urdf", 3, 1),        # l1 l2 l3 move; base is the root
    (VECTORED, 0, 0),                      # thr2..thr4: fixed, no mass
]
REFERENCE_ROBOTS = [
    ("uwsim/data/scenes/g500ARM5.urdf", 6, 0),          # part1..3, part4_base, both jaws
    ("uwsim/data/scenes/r2d2.urdf", 0, 1),              # all fixed: the root carries it
    ("uwsim/data/scenes/ujione.urdf", 2, 1),            # two jaws
    ("freefloating/urdf/g500arm5e.xacro", 0, 0),
    ("freefloating/urdf/g500.xacro", 0, 0),
    ("freefloating/urdf/bbox.xacro", 0, 0),
    ("freefloating/urdf/g500arm5e_uwsim.urdf", 3, 1),   # UWSim's lean file: Slew, Shoulder, Elbow
    ("freefloating/urdf/bbox_uwsim.urdf", 0, 1),
    ("freefloating/legacy/g500_buoyancy_tag_2017.xacro", 0, 0),
]


def _robot_params():
    out = [pytest.param(p, n, r, id=f"{p.parent.name}/{p.name}") for p, n, r in PROJECT_ROBOTS]
    out += [pytest.param(REF / p, n, r, id=f"ref/{p}") for p, n, r in REFERENCE_ROBOTS]
    return out


@pytest.mark.parametrize("path,n_floor,n_placeholder", _robot_params())
def test_simulated_mass_is_inertials_plus_floors_and_placeholders(path, n_floor, n_placeholder):
    if not path.is_file():
        assert REF in path.parents, f"{path}: a project robot must exist"
        pytest.skip("../shared/reference absent")
    spec = load_robot(path, Resolver(path.parent, data_paths=[path.parent]), Diagnostics())
    own = sum(lk.inertial.mass for lk in spec.links if lk.inertial is not None)
    pw = _world(spec)
    expect = own + n_floor * MASS_FLOOR_KG + n_placeholder * PLACEHOLDER_MASS_KG
    assert pw.total_mass("v") == pytest.approx(expect, rel=TOL_MASS_REL)
    masses = pw.link_masses("v")
    for lk in spec.links:
        if lk.inertial is not None:
            assert masses[lk.name] == lk.inertial.mass, lk.name
    filled = [n for n, m in masses.items() if spec.link(n).inertial is None and m > 0]
    assert len(filled) == n_floor + n_placeholder
    assert sum(masses[n] == MASS_FLOOR_KG for n in filled) == n_floor
    inertia = {n: pw.world.getSkeleton("v").getBodyNode(n).getInertia().getMoment() for n in filled}
    for n in filled:
        i = INERTIA_FLOOR_KGM2 if masses[n] == MASS_FLOOR_KG else PLACEHOLDER_INERTIA_KGM2
        assert np.array_equal(inertia[n], i * np.eye(3)), n


@pytest.mark.parametrize("name", ["r2d2.urdf", "ujione.urdf", "g500ARM5.urdf"])
def test_uwsim_visual_only_robots_run_passively(name):
    """No hydro tags: the robot falls freely, v_z = -g t exactly, arm and placeholder included."""
    path = REF / "uwsim" / "data" / "scenes" / name
    if not path.is_file():
        pytest.skip("../shared/reference absent")
    pw = _world(load_robot(path, Resolver(path.parent), Diagnostics()))
    pw.step(500)
    st = pw.entity_state("v")
    assert st.v_world[2] == pytest.approx(-G * 0.5, abs=TOL_FREE_FALL)
    assert np.all(np.isfinite(st.q)) and np.allclose(st.qd, 0.0, atol=1e-9)


def test_massless_skid_on_a_fixed_joint_carries_contacts(tmp_path):
    """A massless body (DART warns about such bodies; here welded to a 10 kg hull) rests on the
    seabed through its collision box: hull origin = skid offset + half its height above z = 0."""
    base = LinkSpec("base_link", inertial=box_inertial(10.0, (0.4, 0.4, 0.2)),
                    hydro=Hydro(compensation=0.5, linear=(20, 20, 20, 5, 5, 5)))
    skid = LinkSpec("skid", collisions=(Geometry("box", size=(0.6, 0.6, 0.05)),))
    spec = RobotSpec("r", (base, skid), (JointSpec("skid_j", "fixed", "base_link", "skid",
                                                   origin=Origin(xyz=(0.0, 0.0, -0.2))),),
                     root="base_link", base_link="base_link")
    scene = Scene(path=Path("/nonexistent/skid.xml"), ocean=OceanState(ocean_surface_height=10.0),
                  sim=SimParams(), vehicles=(Vehicle("v", "v.urdf", position=(0.0, 0.0, 1.0)),),
                  objects=(terrain(seabed_mesh(tmp_path / "seabed.ply")),))
    pw = PhysicsWorld(scene, {"v": spec}, diag=Diagnostics())
    pw.step(3000)
    st = pw.entity_state("v")
    assert pw.link_masses("v") == {"base_link": 10.0, "skid": 0.0}
    assert st.position[2] == pytest.approx(0.2 + 0.025, abs=TOL_REST_M)
    assert np.abs(st.v_world).max() < 1e-6 and pw.contact_counts()["v"]["skid"] > 0


# ----------------------------------------------------------------------------- the vectored AUV
def _terminal_rise_speed(spec: RobotSpec) -> float:
    """Steady vertical speed of the robot translating upright at its spawn pose (m/s, + up).

    Net lift: g * sum of m (compensation * density - 1) over links with an <inertial> (a link
    without one has no mass: no weight, no buoyancy). Drag of a vertical speed w on a link with
    rotation R: nu = R^T (0 0 w), so the world z force is -w sum_a R[2,a]^2 (D_l[a] + D_q[a]
    |R[2,a]| |w|); solve lin w + quad w^2 = lift.
    """
    T = link_transforms(spec)
    lift = lin = quad = 0.0
    for lk in spec.links:
        h = lk.hydro or Hydro()
        if lk.inertial is not None:
            lift += G * lk.inertial.mass * (h.compensation * h.density - 1.0)
        r = np.abs(T[lk.name][2, :3])
        lin += h.density * float(np.sum(r ** 2 * np.asarray(h.linear[:3])))
        quad += h.density * float(np.sum(r ** 3 * np.asarray(h.quadratic[:3])))
    assert lift > 0 and quad > 0
    return (-lin + math.sqrt(lin * lin + 4 * quad * lift)) / (2 * quad)


def _vectored_params():
    ref = REF / "freefloating" / "urdf" / "vectored.xacro"    # freefloating_gazebo_demo's file
    return [pytest.param(VECTORED, id="project"), pytest.param(ref, id="ref/vectored.xacro")]


@pytest.mark.parametrize("path", _vectored_params())
def test_vectored_auv_with_massless_thruster_frames_rises(path):
    """Issue 12's case: 1 kg and unit moments on each of thr2..thr4 made it sink at 0.5 m/s."""
    if not path.is_file():
        pytest.skip("../shared/reference has no vectored.xacro")
    spec = load_robot(path, Resolver(path.parent), Diagnostics())
    assert {n for n in ("thr2", "thr3", "thr4") if spec.link(n).inertial is None} == {"thr2", "thr3", "thr4"}
    expect = _terminal_rise_speed(spec)
    if path == VECTORED:                  # the hand number in the file's header
        assert expect == pytest.approx(math.sqrt(G * 20 * 0.01 / 100.0), rel=1e-12)
    pw = _world(spec)
    pw.step(8000)
    v = pw.entity_state("v").v_world
    assert v[2] > 0
    assert v[2] == pytest.approx(expect, rel=TOL_TERMINAL_REL)


# ----------------------------------------------------------------------------- sync
def _inertials(root) -> dict[str, tuple]:
    out = {}
    for lk in root.iter("link"):
        e = lk.find("inertial")
        if e is not None:
            out[lk.get("name")] = (e.find("mass").get("value"),
                                   tuple(sorted(e.find("inertia").attrib.items())))
    return out


def test_sync_writes_only_the_robots_own_inertials(tmp_path):
    scene = tmp_path / "scene.xml"
    scene.write_text(f"""<?xml version="1.0"?>
<UWSimScene>
  <oceanState><windx>0</windx><windy>0</windy><windSpeed>0</windSpeed><depth>100</depth>
    <reflectionDamping>0.35</reflectionDamping><waveScale>1e-7</waveScale>
    <isNotChoppy>0</isNotChoppy><choppyFactor>2.5</choppyFactor>
    <crestFoamHeight>2.2</crestFoamHeight><oceanSurfaceHeight>0</oceanSurfaceHeight>
    <fog><density>0.1</density><color><r>0</r><g>0.05</g><b>0.3</b></color></fog>
  </oceanState>
  <simParams><disableShaders>0</disableShaders><resw>800</resw><resh>600</resh></simParams>
  <vehicle><name>vec</name><file>{VECTORED}</file></vehicle>
  <vehicle><name>bare</name><file>{DATA / "two_link.urdf"}</file></vehicle>
</UWSimScene>
""")
    sync(scene, tmp_path / "out", Resolver(tmp_path), Diagnostics())
    for name, src in (("vec", VECTORED), ("bare", DATA / "two_link.urdf")):
        full = etree.parse(str(tmp_path / "out" / f"{name}.urdf")).getroot()
        assert _inertials(full) == _inertials(etree.parse(str(src)).getroot()), name
    written = etree.parse(str(tmp_path / "out" / "vec.urdf")).getroot()
    assert set(_inertials(written)) == {"base_link", "steer_left", "steer_right"}


def _quoted(pattern: str, text: str) -> set[tuple[float, float]]:
    return {(float(m), float(i)) for m, i in re.findall(pattern, text)}


def test_docs_state_the_floor_and_placeholder_values():
    """docs/hydro.md's mass-rule table and the README's differences table quote conventions.py."""
    values = {(MASS_FLOOR_KG, INERTIA_FLOOR_KGM2), (PLACEHOLDER_MASS_KG, PLACEHOLDER_INERTIA_KGM2)}
    hydro = (ROOT / "docs" / "hydro.md").read_text()
    readme = (ROOT / "README.md").read_text()
    num = r"(\d[\d.e+-]*)"
    assert _quoted(rf"\| {num} kg \| {num} kg m\^2 \|", hydro) == values
    assert _quoted(rf"{num} kg and {num} kg m\^2", readme) == values
