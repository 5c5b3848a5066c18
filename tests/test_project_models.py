"""The project's own robots, meshes and scenes (robots/, scenes/): the numbers they promise.

Hand-computed expectations (masses, buoyancy, thruster columns, joint layout), the statics of
robots/STATICS.md (robots/statics.py), the generated meshes (reproducible, small) and the two
scenes (parse, check against their robots, DTD-valid where ../shared/reference exists).
No DART here: the recovery itself is exercised by the scenario tests.
"""
from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from uwscene.allocation import Allocator
from uwscene.errors import Diagnostics
from uwscene.robot import link_transforms, load_robot, thruster_matrix
from uwscene.check import check_scene
from uwscene.placement import mesh_file_rotation

REPO = Path(__file__).resolve().parents[1]
ROBOTS = REPO / "robots"
SCENES = REPO / "scenes"
REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference"

G = 9.81
TOL_EXACT = 1e-9          # values written literally in the files
TOL_FORCE_N = 1e-6
TOL_POS_M = 1e-6
TOL_SEABED_M = 5e-4       # the OBJ keeps 4 decimals
TOL_INERTIA_COG_M = 1e-3  # the xacro rounds the hull model's CoG and inertia
TOL_INERTIA_REL = 0.01
MAX_TRIANGLES = 20_000
MAX_MESH_BYTES = 2_000_000
MAX_COLLISIONS_BASE = 4   # contact speed: a few primitives on the hull
MAX_COLLISION_TRIANGLE_SHARE = 0.1   # the seabed's collision mesh: at most this share of the visual's
MAX_COLLISION_DEVIATION_M = 0.5      # ... and this far (vertically) from it away from the site
BOX_FOOTPRINT_M = 0.25               # half the black box's diagonal footprint, rounded up


def _load_module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def g500():
    return load_robot(ROBOTS / "g500" / "g500.xacro")


@pytest.fixture(scope="module")
def g500_arm():
    return load_robot(ROBOTS / "g500" / "g500_arm.xacro")


@pytest.fixture(scope="module")
def blackbox():
    return load_robot(ROBOTS / "blackbox" / "blackbox.xacro")


@pytest.fixture(scope="module")
def statics_module():
    return _load_module(ROBOTS / "statics.py", "uwscene_robot_statics")


@pytest.fixture(scope="module")
def statics(statics_module):
    return statics_module.compute()


# ---------------------------------------------------------------------------- g500 vehicle

def test_g500_mass_buoyancy_and_keel(g500):
    assert g500.name == "g500" and g500.root == "base_link" and g500.base_link == "base_link"
    base = g500.link("base_link")
    assert base.inertial.mass == pytest.approx(100.0, abs=TOL_EXACT)
    h = base.hydro
    assert h.source == "fluid" and h.compensation == pytest.approx(1.01, abs=TOL_EXACT)
    # 100 kg * 9.81 * (1.01 - 1) = 9.81 N up
    net_up = base.inertial.mass * G * (h.compensation * h.density - 1.0)
    assert net_up == pytest.approx(9.81, abs=TOL_FORCE_N)
    bg = h.cob[2] - base.inertial.origin.xyz[2]
    assert 0.15 <= bg <= 0.25          # keel: CoB above CoG, roll passively stable
    assert h.cob[:2] == pytest.approx(base.inertial.origin.xyz[:2], abs=TOL_EXACT)  # no trim moment
    assert h.linear == pytest.approx((60, 100, 100, 20, 50, 50), abs=TOL_EXACT)
    assert h.quadratic == pytest.approx((0,) * 6, abs=TOL_EXACT)


def test_g500_inertia_matches_the_hull_model(g500):
    st = _load_module(ROBOTS / "statics.py", "uwscene_robot_statics_inertia")
    zg, inertia = st.component_inertia()
    base = g500.link("base_link").inertial
    assert base.origin.xyz[2] == pytest.approx(zg, abs=TOL_INERTIA_COG_M)
    assert (base.ixx, base.iyy, base.izz) == pytest.approx(tuple(inertia), rel=TOL_INERTIA_REL)


def test_g500_thruster_columns_are_the_intended_ones(g500):
    # thr0/thr1 surge at y = +-0.35, thr2 sway at the origin, thr3/thr4 heave at x = +-0.6
    expected = np.array([
        [1, 1, 0, 0, 0],
        [0, 0, 1, 0, 0],
        [0, 0, 0, 1, 1],
        [0, 0, 0, 0, 0],
        [0, 0, 0, -0.6, 0.6],
        [-0.35, 0.35, 0, 0, 0]], dtype=float)
    assert [t.name for t in g500.thrusters] == ["thr0", "thr1", "thr2", "thr3", "thr4"]
    assert all(t.kind == "fixed" and t.effort == pytest.approx(30.0, abs=TOL_EXACT) for t in g500.thrusters)
    T = thruster_matrix(g500)
    np.testing.assert_allclose(T, expected, atol=TOL_EXACT)
    nonzero = np.abs(T[T != 0])
    assert np.all(nonzero >= 0.07)     # freefloating zeroes entries below 0.07: none is lost
    assert not np.any(T[3])            # roll is not actuated
    alloc = Allocator(g500)
    assert alloc.axes == ("x", "y", "z", "pitch", "yaw")
    # two 30 N heave thrusters; pitch authority +-0.6 m * 30 N each
    assert alloc.max_wrench[2] == pytest.approx(60.0, abs=TOL_EXACT)
    assert alloc.max_wrench[4] == pytest.approx(36.0, abs=TOL_EXACT)


def test_g500_collision_model_is_lean_primitives(g500):
    base = g500.link("base_link")
    assert 1 <= len(base.collisions) <= MAX_COLLISIONS_BASE
    assert all(c.kind in ("box", "cylinder", "sphere") for c in base.collisions)
    # visuals: three hulls (body + caps), frame and five ducts, all with materials
    assert len(base.visuals) >= 3 * 3 + 5
    assert all(v.material is not None and v.material.rgba is not None for v in base.visuals)


# ---------------------------------------------------------------------------- arm

def test_arm_joints_limits_and_dynamics(g500_arm):
    assert g500_arm.name == "g500_arm"
    joints = g500_arm.movable_joints
    assert [j.name for j in joints] == ["Slew", "Shoulder", "Elbow"]
    axes = {"Slew": (0, 0, 1), "Shoulder": (0, 1, 0), "Elbow": (0, 1, 0)}
    for j in joints:
        assert j.type == "revolute"
        assert j.axis == pytest.approx(axes[j.name], abs=TOL_EXACT)
        assert j.lower is not None and j.upper is not None and j.lower < j.upper
        assert j.effort is not None and j.effort > 0
        assert j.velocity is not None and j.velocity > 0
        assert j.damping > 0 and j.friction > 0
        assert j.friction < j.effort    # the joint can move itself
    assert g500_arm.link("hook").name == "hook"
    assert len(g500_arm.thrusters) == 5        # composing keeps the vehicle's plugin block


def test_arm_links_are_neutral_and_light(g500_arm):
    arm_links = ["arm_base", "slew_link", "upper_arm", "forearm", "hook"]
    for name in arm_links:
        lk = g500_arm.link(name)
        assert lk.hydro is not None and lk.hydro.source == "buoyancy"   # the legacy tag form
        assert lk.hydro.compensation == pytest.approx(1.0, abs=TOL_EXACT)
        assert lk.hydro.cob == pytest.approx(lk.inertial.origin.xyz, abs=TOL_EXACT)  # no torque
        assert 0 < lk.inertial.mass <= 2.0
    hook = g500_arm.link("hook")
    assert 2 <= len(hook.collisions) <= 3 and all(c.kind == "box" for c in hook.collisions)


def test_hook_cup_stays_level_for_any_pitch_joints(g500_arm):
    """The cup opens along the forearm's y axis, which Shoulder and Elbow never tilt."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = {j.name: rng.uniform(j.lower, j.upper) for j in g500_arm.movable_joints}
        H = link_transforms(g500_arm, q)["hook"]
        cup_axis = H[:3, 0]
        assert abs(cup_axis[2]) < TOL_EXACT


def test_arm_hangs_under_the_bow(g500_arm):
    T = link_transforms(g500_arm, {})
    mount = T["arm_base"][:3, 3]
    lower_hull = min(g.origin.xyz[2] - g.radius for g in g500_arm.link("base_link").collisions)
    assert mount[0] > 0 and mount[2] == pytest.approx(lower_hull, abs=TOL_POS_M)


# ---------------------------------------------------------------------------- black box

def test_blackbox_wet_weight_and_handle(blackbox):
    assert blackbox.name == "blackbox" and blackbox.thrusters == ()
    assert [j.name for j in blackbox.movable_joints] == []
    links = {lk.name: lk for lk in blackbox.links}
    assert set(links) == {"blackbox_link", "handle"}
    mass = sum(lk.inertial.mass for lk in links.values())
    buoyancy = sum(lk.inertial.mass * G * lk.hydro.compensation for lk in links.values())
    wet = mass * G - buoyancy
    assert mass == pytest.approx(10.0, abs=TOL_EXACT)
    assert wet == pytest.approx(10.0 * G * (1 - 0.695), abs=TOL_FORCE_N)
    assert 25.0 <= wet <= 35.0
    assert all(c.kind in ("box", "cylinder") for lk in links.values() for c in lk.collisions)
    bar = next(c for c in links["handle"].collisions if c.kind == "cylinder")
    posts = [c for c in links["handle"].collisions if c.kind == "box"]
    assert len(posts) == 2
    # the gap under the bar (above the lid, between the posts) fits the hook's 0.10 m cup
    assert bar.origin.xyz[2] - bar.radius >= 0.30
    assert min(abs(p.origin.xyz[0]) - p.size[0] / 2 for p in posts) >= 0.10


# ---------------------------------------------------------------------------- statics

def test_statics_of_the_recovery(statics):
    s = statics
    assert s["vehicle_net_up"] == pytest.approx(9.81, abs=TOL_FORCE_N)   # the arm is neutral
    assert s["roll_row"] == pytest.approx((0,) * 5, abs=TOL_EXACT)
    assert "roll" not in s["controllable_axes"]
    # keel: k = 100 * 9.81 * 1.01 * BG; lightly damped roll of about 1.3 s
    assert s["keel_stiffness"] == pytest.approx(100 * G * 1.01 * s["bg"], rel=TOL_EXACT)
    assert 1.0 < s["roll_period"] < 2.0 and 0.1 < s["roll_damping_ratio"] < 0.5
    # the two vertical thrusters plus the net buoyancy can lift the box...
    assert s["vertical_capacity"] + s["vehicle_net_up"] > s["box_wet_weight"]
    # ...and even without any pitch help from the thrusters the keel holds pitch under 5 deg
    assert s["pitch_no_thruster_deg"] < 5.0
    # the pitch joints cannot hold the box, at the recovery pose nor at their upper limits
    for j in ("Shoulder", "Elbow"):
        assert s["torque_recovery"][j] > s["effort_limits"][j]
        assert s["torque_catch"][j] > s["effort_limits"][j]
        assert s["torque_min_on_the_way"][j] > s["effort_limits"][j]
    assert s["torque_catch"]["Slew"] == pytest.approx(0.0, abs=TOL_EXACT)
    # geometry of the scenario's poses: the idle hook sinks into the seabed at the approach
    # (the arm cannot follow), lands beside the box, comes up over the lid and under the bar with
    # the bar across its cup; the hull stays above the handle
    assert 0.05 < s["idle_hook_into_seabed"] < 0.4
    assert s["idle_hook_clear_of_box"] > 0.0
    assert 0.0 < s["recovery_hook_above_lid"] < 0.2
    assert s["recovery_tip_below_bar"] > 0.05
    assert 0.2 < s["recovery_bar_across_cup"] < 0.8
    assert s["hull_above_handle"] > 0.0
    assert s["catch_hook_level"] == pytest.approx(0.0, abs=TOL_EXACT)


def test_statics_md_section_7_is_what_statics_py_prints_now(statics_module, statics):
    text = (ROBOTS / "STATICS.md").read_text()
    printed = statics_module.report(statics)
    assert statics_module.with_report(text, printed) == text, \
        "robots/STATICS.md is stale: run `python robots/statics.py --write` and update the quotes"
    assert len(printed.splitlines()) == len(statics)


# Figures quoted in prose, as (template over compute()'s keys plus DERIVED, file); each must be
# found in its file (whitespace collapsed, U+2212 minus read as '-') with the figure rounded as
# quoted, so a robot change that moves a figure names the sentence to update.
STATICS_QUOTES = [
    "| BG | **{bg:.2f} m** |",
    "the whole g500_arm ({vehicle_mass:.1f} kg) has the same",
    "| restoring stiffness k = B·BG | 990.8 N · {bg:.2f} m = **{keel_stiffness:.1f} N m/rad** |",
    "| roll: I_xx, period, damping ratio | {component_inertia[0]:.1f} kg m², 2π√(I/k) = **{roll_period:.2f} s**, "
    "ζ = 20/(2√(kI)) = **{roll_damping_ratio:.2f}** |",
    "| pitch: I_yy, period, damping ratio | {component_inertia[1]:.1f} kg m², {pitch_period:.2f} s, "
    "{pitch_damping_ratio:.2f} |",
    "I = ({component_inertia[0]:.1f}, {component_inertia[1]:.1f}, {component_inertia[2]:.1f}) kg m²",
    "the vertical thrusters push down by the net buoyancy: {hover_vertical_thrust:.2f} N",
    "= 10 · 9.81 · 0.305 = **{box_wet_weight:.1f} N**",
    "hung at the bar it is a pendulum of period {box_pendulum_period:.1f} s",
    "60 N + net buoyancy 9.81 N = {lift_capacity:.1f} N > {box_wet_weight:.1f} N: margin {lift_margin:.1f} N",
    "Holding the box still needs f3 + f4 = {box_wet_weight:.1f} − 9.81 = {hold_thrust:.1f} N",
    "the box hangs at about x = {hang_point[0]:.2f} m ahead of the base origin",
    "f3 = {carry_thrust[0]:.1f} N ({carry_load_pct[0]:.0f} %), f4 = {carry_thrust[1]:.1f} N ({carry_load_pct[1]:.0f} %)",
    "{box_wet_weight:.1f} N × {hang_point[0]:.3f} m = {pitch_moment:.1f} N m at {pitch_moment:.1f} / "
    "{keel_stiffness:.1f} rad = **{pitch_no_thruster_deg:.1f}°**",
    "| Shoulder | **{effort_limits[Shoulder]:.0f} N m** | {torque_recovery[Shoulder]:.1f} N m | "
    "{torque_catch[Shoulder]:.1f} N m |",
    "| Elbow | **{effort_limits[Elbow]:.0f} N m** | {torque_recovery[Elbow]:.1f} N m | {torque_catch[Elbow]:.1f} N m |",
    "at least {torque_min_on_the_way[Shoulder]:.1f} and {torque_min_on_the_way[Elbow]:.1f} N m are needed",
    "hook bottom {hook_below_base:.3f} m below the base origin",
    "| approach setpoint (iteration 70) | ({approach[0]:.2f}, {approach[1]:.2f}, {approach[2]:.2f}) |",
    "| idle hook at the approach | {idle_hook_into_seabed:.3f} m into the seabed",
    "| idle hook beside the box | {idle_hook_clear_of_box:.2f} m clear of its side",
    "| hook above the lid / tip under the bar | {recovery_hook_above_lid:.3f} m / {recovery_tip_below_bar:.3f} m",
    "| bar across the cup | at {recovery_bar_across_cup:.2f} of its width from the shank |",
    "| hull bottom above the handle top | {hull_above_handle:.3f} m at the approach depth |",
]
README_QUOTES = [
    "compensation 1.01, so {vehicle_net_up:.2f} N net up",
    "centre of buoyancy {bg:.2f} m above the centre of gravity",
    "passively stable with a {roll_period:.2f} s period and damping ratio {roll_damping_ratio:.2f}",
    "a wet weight of {box_wet_weight:.1f} N",
    "the net buoyancy give {lift_capacity:.1f} N: enough to carry it ({hold_thrust:.1f} N needed)",
    "Hung {hang_point[0]:.2f} m ahead of the base, its moment would pitch the vehicle {pitch_no_thruster_deg:.1f}° "
    "on the keel alone",
    "effort limits {effort_limits[Slew]:.0f} / {effort_limits[Shoulder]:.0f} / {effort_limits[Elbow]:.0f} N m",
    "needs at least {torque_min_on_the_way[Shoulder]:.1f} N m at the shoulder and "
    "{torque_min_on_the_way[Elbow]:.1f} N m at the elbow",
    "the hook hangs {hook_below_base:.2f} m below the base; at the approach depth it would be "
    "{idle_hook_into_seabed:.2f} m into the seabed",
]


def _prose(path: Path) -> str:
    return " ".join(path.read_text().replace("\u2212", "-").split())


@pytest.mark.parametrize("path, quotes", [(ROBOTS / "STATICS.md", STATICS_QUOTES), (REPO / "README.md", README_QUOTES)],
                         ids=["STATICS.md", "README.md"])
def test_quoted_statics_figures_are_statics_py_figures(statics, path, quotes):
    s = statics
    derived = {"lift_capacity": s["vertical_capacity"] + s["vehicle_net_up"],
               "hold_thrust": s["box_wet_weight"] - s["vehicle_net_up"],
               "pitch_moment": s["box_wet_weight"] * s["hang_point"][0],
               "hook_below_base": -s["idle_hook_low"]}
    text = _prose(path)
    missing = [q for q in (" ".join(t.format_map({**s, **derived}).replace("\u2212", "-").split()) for t in quotes)
               if q not in text]
    assert not missing, f"{path.name} does not quote statics.py's figures as: {missing}"


def test_sweep_example_claim_is_its_recorded_run():
    """The README's sentence on examples/sweep_current.py against docs/sweep_current.txt."""
    rows = [ln.split() for ln in (REPO / "docs" / "sweep_current.txt").read_text().splitlines()[1:]
            if ln.split() and ln.split()[0][0].isdigit()]
    lifted = {float(r[0]): (r[1], r[-1]) for r in rows}
    assert lifted == {0.0: ("ok", "yes"), 0.1: ("ok", "yes"), 0.2: ("ok", "yes"), 0.3: ("ok", "no")}
    assert "(`docs/sweep_current.txt`) the box is lifted up to 0.2 m/s and lost at 0.3 m/s" in _prose(REPO / "README.md")


# ---------------------------------------------------------------------------- meshes

def _as_placed(path: Path):
    """A committed scene-object mesh with its vertices as UWSim and uwscene place them (an .obj
    file is y up: placement.mesh_file_rotation turns it z up, as OSG's OBJ reader does)."""
    import trimesh
    mesh = trimesh.load(path, process=False)
    T = np.eye(4)
    T[:3, :3] = mesh_file_rotation(path)
    return mesh.apply_transform(T)


def test_seabed_mesh_size_relief_and_flat_site():
    gen = _load_module(SCENES / "seabed" / "make_seabed.py", "uwscene_make_seabed")
    path = SCENES / "seabed" / "seabed.obj"
    assert path.stat().st_size < MAX_MESH_BYTES
    mesh = _as_placed(path)
    assert len(mesh.faces) <= MAX_TRIANGLES
    z = mesh.vertices[:, 2]
    assert z.max() - z.min() > 1.0                       # relief
    assert np.all(mesh.face_normals[:, 2] > 0)           # faces point up into the water
    r = np.hypot(mesh.vertices[:, 0] - gen.SITE_XY[0], mesh.vertices[:, 1] - gen.SITE_XY[1])
    site = r <= gen.FLAT_RADIUS
    assert site.sum() > 100
    np.testing.assert_allclose(z[site], gen.FLOOR_Z, atol=TOL_SEABED_M)


def test_seabed_collision_mesh_is_the_visual_one_on_the_site_and_close_elsewhere():
    gen = _load_module(SCENES / "seabed" / "make_seabed.py", "uwscene_make_seabed_coll")
    visual = _as_placed(SCENES / "seabed" / "seabed.obj")
    coarse = _as_placed(SCENES / "seabed" / gen.COLLISION_NAME)
    assert len(coarse.faces) <= len(visual.faces) * MAX_COLLISION_TRIANGLE_SHARE
    assert np.all(coarse.face_normals[:, 2] > 0)
    # every collision vertex is a visual vertex (same 4-decimal coordinates)
    vis = {tuple(v) for v in np.round(visual.vertices, 4)}
    assert all(tuple(v) in vis for v in np.round(coarse.vertices, 4))
    # the square patch lies inside the level disc, and there the triangles are the visual ones
    half, (sx, sy) = gen.PATCH_HALF, gen.SITE_XY
    assert math.hypot(half, half) < gen.FLAT_RADIUS

    def patch_faces(mesh):
        tri = np.round(mesh.triangles, 4)
        inside = np.all((np.abs(tri[:, :, 0] - sx) <= half) & (np.abs(tri[:, :, 1] - sy) <= half), axis=1)
        return {tuple(map(tuple, t)) for t in tri[inside]}
    on_site = patch_faces(coarse)
    assert len(on_site) > 100 and on_site == patch_faces(visual)
    # the box and the hook touch the seabed inside the patch (its footprint, the hook's reach)
    box = check_scene(SCENES / "blackbox_recovery.xml", diag=Diagnostics())[0].vehicle("blackbox")
    assert abs(box.position[0] - sx) + BOX_FOOTPRINT_M < half and abs(box.position[1] - sy) + BOX_FOOTPRINT_M < half
    # elsewhere the coarse surface follows the relief
    assert gen.max_deviation(visual, coarse) < MAX_COLLISION_DEVIATION_M


@pytest.mark.parametrize("script, outputs", [
    ("seabed/make_seabed.py", ["seabed/seabed.obj", "seabed/seabed_collision.obj"]),
    ("objects/make_objects.py", ["objects/rock.obj", "objects/pipe.obj"]),
])
def test_committed_meshes_are_the_generators_output(tmp_path, monkeypatch, script, outputs):
    gen = _load_module(SCENES / script, "uwscene_gen_" + Path(script).stem)
    # redirect the output folder, run, compare bytes
    if hasattr(gen, "OUT"):
        monkeypatch.setattr(gen, "OUT", tmp_path / Path(outputs[0]).name)
    if hasattr(gen, "HERE"):
        monkeypatch.setattr(gen, "HERE", tmp_path)
    gen.main()
    for out in outputs:
        assert (tmp_path / Path(out).name).read_bytes() == (SCENES / out).read_bytes(), out


# ---------------------------------------------------------------------------- scenes

def test_recovery_scene_parses_and_checks():
    diag = Diagnostics(strict=True)
    scene, robots = check_scene(SCENES / "blackbox_recovery.xml", diag=diag)
    assert diag.warnings == []
    assert scene.sim.offsetr == (0.0, 0.0, 0.0) and scene.sim.offsetp == (0.0, 0.0, 0.0)
    assert scene.ocean.ocean_surface_height == 0.0
    assert [v.name for v in scene.vehicles] == ["g500", "blackbox"]
    g500, box = scene.vehicles
    assert g500.path is None and g500.source.name == "g500_arm.xacro"   # the _uwsim convention
    assert box.source.name == "blackbox.xacro"
    assert robots["g500"].name == "g500_arm" and robots["blackbox"].name == "blackbox"
    assert g500.position == pytest.approx((3.0, 6.5, -10.0)) and g500.orientation == (0.0, 0.0, 0.0)
    assert len(g500.joint_values) == 3
    cams = {c.name: c for c in g500.virtual_cameras}
    assert cams["eye_in_hand"].relative_to == "base_link"
    assert [r.name for r in g500.range_images] == ["eye_range"]
    assert [o.name for o in scene.objects] == ["terrain"]
    assert scene.objects[0].path == SCENES / "seabed" / "seabed.obj"
    # the box rests on the level floor: its centre is half its height above it
    gen = _load_module(SCENES / "seabed" / "make_seabed.py", "uwscene_make_seabed_scene")
    half_h = robots["blackbox"].link("blackbox_link").collisions[0].size[2] / 2
    assert box.position[2] - half_h == pytest.approx(gen.FLOOR_Z, abs=TOL_POS_M)
    assert math.hypot(box.position[0] - gen.SITE_XY[0], box.position[1] - gen.SITE_XY[1]) < gen.FLAT_RADIUS


def test_sync_bench_scene_has_ten_entities():
    diag = Diagnostics(strict=True)
    scene, robots = check_scene(SCENES / "sync_bench_10.xml", diag=diag)
    assert diag.warnings == []
    assert len(scene.vehicles) + len(scene.objects) == 10
    assert all(o.path is not None and o.path.is_file() for o in scene.objects)
    assert sum(o.physics is not None for o in scene.objects) >= 4
    assert {r.name for r in robots.values()} == {"g500_arm", "blackbox"}


@pytest.mark.parametrize("name", ["blackbox_recovery.xml", "sync_bench_10.xml"])
def test_scenes_are_valid_against_uwsims_dtd(name):
    dtd_path = REFERENCE / "uwsim" / "data" / "scenes" / "UWSimScene.dtd"
    if not dtd_path.is_file():
        pytest.skip("../shared/reference is absent")
    from lxml import etree
    dtd = etree.DTD(str(dtd_path))
    doc = etree.parse(str(SCENES / name), etree.XMLParser(load_dtd=False, no_network=True,
                                                          resolve_entities=False))
    assert dtd.validate(doc), dtd.error_log.filter_from_errors()
