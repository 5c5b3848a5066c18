"""yourdfpy as an independent reader: every project and reference robot as robot.py reads it
(links, joints, origins, axes, limits, dynamics, mimic, inertials), and every URDF sync writes
(same joints, same total mass). xacro files are expanded here with the xacro package itself, not
through uwscene.resolve, and poses are rebuilt with scipy, not uwscene.frames."""
from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
import xacro
import yourdfpy
from scipy.spatial.transform import Rotation

from uwscene.errors import Diagnostics
from uwscene.resolve import Resolver
from uwscene.robot import Mimic, RobotSpec, load_robot
from uwscene.check import check_scene
from uwscene.sync import sync

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT.parent / "shared" / "reference"
TOL = 1e-12          # both read the same decimal text: only float rounding of the rotation
MASS_TOL_KG = 1e-9   # sum of a few dozen masses written with repr precision

# The project's robots (robots/*/X.xacro that are not macro libraries) and the test data's own
# robots, which add mimic joints and legacy tags.
PROJECT_ROBOTS = ["robots/g500/g500.xacro", "robots/g500/g500_arm.xacro", "robots/blackbox/blackbox.xacro",
                  "tests/data/robots/auv.urdf", "tests/data/robots/auv.xacro", "tests/data/robots/two_link.urdf",
                  "tests/data/robots/legacy.urdf", "tests/data/scenes/robots/rov.urdf",
                  "tests/data/scenes/robots/buoy.xacro"]
MACRO_LIBRARIES = ["robots/arm/arm.xacro", "robots/g500/g500.macro.xacro"]
REFERENCE_ROBOTS = ["freefloating/urdf/bbox_uwsim.urdf", "freefloating/urdf/g500arm5e_uwsim.urdf",
                    "freefloating/urdf/bbox.xacro", "freefloating/urdf/g500.xacro",
                    "freefloating/urdf/g500arm5e.xacro", "freefloating/legacy/g500_buoyancy_tag_2017.xacro",
                    "uwsim/data/scenes/g500ARM5.urdf", "uwsim/data/scenes/g500ARM5.urdf.xacro",
                    "uwsim/data/scenes/r2d2.urdf", "uwsim/data/scenes/ujione.urdf"]
SYNCED_SCENES = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "scenes").glob("*.xml")
                       if "<UWSimScene" in p.read_text()) + ["tests/data/robots/scenes/sync_test.xml"]


def _yourdfpy(source) -> yourdfpy.Robot:
    """yourdfpy's model of a URDF file or text, without meshes (only the kinematic tree)."""
    opts = dict(build_scene_graph=False, load_meshes=False, build_collision_scene_graph=False,
                load_collision_meshes=False)
    if isinstance(source, Path):
        return yourdfpy.URDF.load(str(source), **opts).robot
    return yourdfpy.URDF.load(io.BytesIO(source.encode()), **opts).robot


def _independent(path: Path) -> yourdfpy.Robot:
    if path.suffix == ".xacro":
        return _yourdfpy(xacro.process_file(str(path)).toxml())
    return _yourdfpy(path)


def _matrix(origin) -> np.ndarray:
    """URDF origin -> 4x4: rpy are fixed-axis x, y, z rotations (R = Rz Ry Rx)."""
    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("xyz", origin.rpy).as_matrix()
    m[:3, 3] = origin.xyz
    return m


def _pose(m) -> np.ndarray:
    return np.eye(4) if m is None else m                 # yourdfpy: None for an absent <origin>


def _or(value, default):
    return default if value is None else float(value)   # yourdfpy keeps <dynamics> values as text


def assert_same_model(spec: RobotSpec, ref: yourdfpy.Robot) -> None:
    """robot.py's RobotSpec and yourdfpy's Robot describe the same tree, limits and inertials."""
    assert [lk.name for lk in spec.links] == [lk.name for lk in ref.links]
    for ours, theirs in zip(spec.links, ref.links):
        assert (ours.inertial is None) == (theirs.inertial is None), ours.name
        if ours.inertial is None:
            continue
        i = ours.inertial
        assert i.mass == theirs.inertial.mass, ours.name
        np.testing.assert_allclose(_matrix(i.origin), _pose(theirs.inertial.origin), atol=TOL, err_msg=ours.name)
        inertia = [[i.ixx, i.ixy, i.ixz], [i.ixy, i.iyy, i.iyz], [i.ixz, i.iyz, i.izz]]
        np.testing.assert_array_equal(inertia, theirs.inertial.inertia, err_msg=ours.name)
    assert [j.name for j in spec.joints] == [j.name for j in ref.joints]
    for ours, theirs in zip(spec.joints, ref.joints):
        what = f"joint {ours.name}"
        assert (ours.type, ours.parent, ours.child) == (theirs.type, theirs.parent, theirs.child), what
        np.testing.assert_allclose(_matrix(ours.origin), _pose(theirs.origin), atol=TOL, err_msg=what)
        if ours.movable:     # as written: both keep "0 2 0" (robot.joint_motion normalises it)
            np.testing.assert_array_equal(ours.axis, theirs.axis, err_msg=what)
        lim = theirs.limit or yourdfpy.Limit()
        assert (ours.lower, ours.upper, ours.effort, ours.velocity) == \
            (lim.lower, lim.upper, lim.effort, lim.velocity), what
        dyn = theirs.dynamics or yourdfpy.Dynamics()
        assert (ours.damping, ours.friction) == (_or(dyn.damping, 0.0), _or(dyn.friction, 0.0)), what
        m = theirs.mimic
        assert ours.mimic == (None if m is None else Mimic(m.joint, _or(m.multiplier, 1.0), _or(m.offset, 0.0))), what


def _total_mass(model) -> float:
    return sum(lk.inertial.mass for lk in model.links if lk.inertial is not None)


@pytest.mark.parametrize("rel", PROJECT_ROBOTS)
def test_project_robot_matches_yourdfpy(rel):
    path = ROOT / rel
    spec = load_robot(path, Resolver(path.parent), Diagnostics())
    assert_same_model(spec, _independent(path))


def test_every_other_project_xacro_is_a_macro_library():
    """A new robot under robots/ must be added to PROJECT_ROBOTS: the rest define no link."""
    others = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "robots").rglob("*.xacro")
                    if p.relative_to(ROOT).as_posix() not in PROJECT_ROBOTS)
    assert others == sorted(MACRO_LIBRARIES)
    for rel in others:
        assert _independent(ROOT / rel).links == [], rel


@pytest.mark.parametrize("rel", REFERENCE_ROBOTS)
def test_reference_robot_matches_yourdfpy(rel):
    path = REF / rel
    if not path.is_file():
        pytest.skip(f"../shared/reference/{rel} absent")
    spec = load_robot(path, Resolver(path.parent, package_paths=[REF]), Diagnostics())
    assert_same_model(spec, _independent(path))


@pytest.mark.parametrize("rel", SYNCED_SCENES)
def test_synced_urdfs_load_in_yourdfpy(rel, tmp_path):
    """Per vehicle, the full URDF has the source robot's tree, limits and total mass; the lean one
    (links, joints, visuals) the same joints."""
    scene = ROOT / rel
    res = Resolver(scene.parent, data_paths=[ROOT], package_paths=[ROOT / "tests" / "data"])
    out = tmp_path / "o"
    sync(scene, out, res, Diagnostics())
    _, robots = check_scene(scene, res, Diagnostics())
    names = [e["name"] for e in json.loads((out / "spawn.json").read_text())["entities"] if e["kind"] == "vehicle"]
    assert sorted(names) == sorted(robots)
    for name in names:
        spec = robots[name]
        full, lean = _yourdfpy(out / f"{name}.urdf"), _yourdfpy(out / f"{name}_uwsim.urdf")
        assert_same_model(spec, full)
        assert abs(_total_mass(full) - _total_mass(spec)) <= MASS_TOL_KG, name
        assert [(j.name, j.type, j.parent, j.child) for j in lean.joints] == \
            [(j.name, j.type, j.parent, j.child) for j in spec.joints], name
        assert [(j.name, j.limit) for j in lean.joints] == [(j.name, j.limit) for j in full.joints], name
