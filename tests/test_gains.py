"""Gains YAML (uwscene.gains): merging in order, FILE:LINE errors, warnings for names the robot lacks."""
from __future__ import annotations

from dataclasses import FrozenInstanceError
from pathlib import Path

import pytest

from test_allocation import stand_in_g500
from test_pid import ARM_JOINTS, BODY_YAML, REFERENCE, SIMPLE, gains_for, stand_in_uvms, write
from uwscene.errors import Diagnostics, SceneError
from uwscene.gains import LoopGains, load_gains
from uwscene.pid import VehicleController

def test_project_gains_load():
    diag = Diagnostics()
    g = load_gains([BODY_YAML], stand_in_g500(), diag)
    assert set(g.body) == {"x", "y", "z", "pitch", "yaw"}
    assert g.body["z"].position.p > 0 and g.body_cascaded is False
    assert diag.warnings == []


def test_reference_gains_files_load_with_warnings_for_missing_names():
    if not REFERENCE.is_dir():
        pytest.skip("../shared/reference is absent")
    diag = Diagnostics()
    g = load_gains([REFERENCE / "g500_control.yaml", REFERENCE / "arm5e_control.yaml"], stand_in_uvms(), diag)
    assert g.body["yaw"].position.d == 100 and g.joints["Slew"].position.p == 10
    assert set(g.joints) == set(ARM_JOINTS)
    assert g.joints_cascaded is False
    assert len(diag.warnings) == 1 and "JawOpening2" in diag.warnings[0]
    assert "arm5e_control.yaml:" in diag.warnings[0]
    with pytest.raises(SceneError, match="JawOpening2"):       # strict: the warning is an error
        load_gains([REFERENCE / "arm5e_control.yaml"], stand_in_uvms(), Diagnostics(strict=True))


def test_later_file_overrides_earlier(tmp_path):
    g = gains_for(stand_in_g500(), SIMPLE, "controllers:\n  z:\n    position: {p: 7}\n", tmp_path=tmp_path)
    assert (g.body["z"].position.p, g.body["z"].position.i) == (7, 0)
    assert g.body["z"].velocity.p == 150
    assert (Path(g.body["z"].file).name, g.body["z"].line) == ("g1.yaml", 3)   # the later block's place
    assert Path(g.body["x"].file).name == "g0.yaml" and g.files[1].endswith("g1.yaml")


def test_gains_are_frozen_and_a_retune_leaves_them_alone(tmp_path):
    robot = stand_in_g500()
    g = gains_for(robot, SIMPLE, tmp_path=tmp_path)
    with pytest.raises(FrozenInstanceError):
        g.body["z"].position.p = 1.0
    with pytest.raises(FrozenInstanceError):
        g.body_cascaded = True
    ctrl = VehicleController(robot, g)
    ctrl.set_gains("z", "position", p=400.0, i=1.0)            # the controller's own table changes
    assert ctrl.pid_state("z").position_gains == LoopGains(400.0, 1.0, 100.0)
    assert g.body["z"].position == LoopGains(100.0, 5.0, 100.0)
    assert VehicleController(robot, g).pid_state("z").position_gains == LoopGains(100.0, 5.0, 100.0)


@pytest.mark.parametrize("text,line,what", [
    ("controllers:\n  x:\n    position: {p: 1, i: 2\n", 4, "malformed YAML"),
    ("controllers:\n  x:\n    position:\n      i: 1\n", 4, "missing p"),
    ("controllers:\n  x:\n    velocity: {p: 1}\n    position: {p: 3, i: -1}\n", 4, "negative"),
    ("controllers:\n  z:\n    position: {p: fast}\n", 3, "must be a number"),
    ("controllers:\n  z:\n    postion: {p: 1}\n", 3, "unknown key 'postion'"),
    ("controllers:\n  config:\n    body: {dynamic_reconfigure: maybe}\n", 3, "True or False"),
    ("gains:\n  z: {}\n", 1, "controllers"),
    ("controllers:\n  z:\n\tposition: {p: 1}\n", 3, "malformed YAML"),
])
def test_gains_errors_have_file_and_line(tmp_path, text, line, what):
    path = write(tmp_path, text)
    with pytest.raises(SceneError) as exc:
        load_gains([path], stand_in_g500(), Diagnostics())
    assert exc.value.file == str(path) and exc.value.line == line, str(exc.value)
    assert what in str(exc.value)


def test_missing_gains_file_is_an_error(tmp_path):
    with pytest.raises(SceneError, match="cannot read"):
        load_gains([tmp_path / "nope.yaml"], stand_in_g500(), Diagnostics())


def test_gains_for_an_uncontrollable_axis_warn(tmp_path):
    diag = Diagnostics()
    load_gains([write(tmp_path, "controllers:\n  roll:\n    position: {p: 1}\n")], stand_in_g500(), diag)
    assert len(diag.warnings) == 1 and ":2: warning: axis 'roll' is not controllable" in diag.warnings[0]
