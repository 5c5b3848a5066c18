"""The package's public API (uwscene/__init__.py) and its errors across process boundaries."""
from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

import uwscene
from uwscene import errors, render_osmesa, robot, scenario, scene, simulation, sweep, sync

REPO = Path(__file__).resolve().parents[1]
HEAVY = ("dartpy", "OpenGL", "trimesh", "yourdfpy", "scipy")

EXPECTED = {
    "Simulation": simulation.Simulation,
    "run": simulation.run,
    "RunOptions": simulation.RunOptions,
    "RunSummary": simulation.RunSummary,
    "parse_scenario": scenario.parse_scenario,
    "parse_scene": scene.parse_scene,
    "write_scene": scene.write_scene,
    "load_robot": robot.load_robot,
    "sync_scene": sync.sync,
    "run_sweep": sweep.sweep,
    "Renderer": render_osmesa.Renderer,
    "render_image": render_osmesa.render_image,
    "SceneError": errors.SceneError,
    "SimulationError": errors.SimulationError,
    "Diagnostics": errors.Diagnostics,
}


def test_every_public_name_resolves_to_its_object():
    assert sorted(uwscene.__all__) == sorted(EXPECTED)
    for name, obj in EXPECTED.items():
        assert getattr(uwscene, name) is obj, name
    assert uwscene.__version__ == "0.1.0"


def test_dir_lists_the_public_names():
    assert set(EXPECTED) <= set(dir(uwscene))


def test_submodule_import_does_not_rebind_the_functions():
    import uwscene.sweep
    import uwscene.sync
    assert uwscene.sync is sync and uwscene.sweep is sweep      # modules stay modules
    assert uwscene.sync_scene is sync.sync and uwscene.run_sweep is sweep.sweep


def test_unknown_attribute_names_the_valid_ones():
    with pytest.raises(AttributeError) as e:
        uwscene.Simulator
    msg = str(e.value)
    assert "'Simulator'" in msg and all(name in msg for name in EXPECTED)


def test_import_is_lazy():
    """`import uwscene, uwscene.scene` and a look-up of parse_scene load no heavy library."""
    code = ("import json, sys; import uwscene, uwscene.scene; f = uwscene.parse_scene; "
            f"print(json.dumps([m for m in sys.modules if m.split('.')[0] in {HEAVY!r}]))")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True, cwd=REPO)
    assert json.loads(out.stdout) == []


def test_scene_error_survives_pickling():
    e = errors.SceneError("/a/scene.xml", 12, "unknown element <foo> (expected one of a, b)")
    r = pickle.loads(pickle.dumps(e))
    assert type(r) is errors.SceneError
    assert (r.file, r.line, r.message, str(r), r.args) == (e.file, e.line, e.message, str(e), e.args)
    assert str(r) == "/a/scene.xml:12: error: unknown element <foo> (expected one of a, b)"
    r0 = pickle.loads(pickle.dumps(errors.SceneError(None, None, "x")))
    assert (r0.file, r0.line, str(r0)) == (None, 0, "<input>:0: error: x")


def test_simulation_error_survives_pickling():
    e = errors.SimulationError("non-finite state", entity="g500", link="base_link", time=1.25)
    r = pickle.loads(pickle.dumps(e))
    assert type(r) is errors.SimulationError
    assert (r.message, r.entity, r.link, r.time, str(r)) == (e.message, "g500", "base_link", 1.25, str(e))
    assert str(r) == "simulation error: non-finite state (entity 'g500', link 'base_link', t=1.25 s)"


def test_subclass_with_its_own_signature_survives_pickling():
    """Pickling does not re-call __init__, so a subclass may take any arguments."""
    class _PathError(errors.SceneError):
        def __init__(self, path, reason):
            super().__init__(path, 0, f"cannot write {path}: {reason}")
            self.reason = reason

    globals()["_PathError"] = _PathError        # pickle finds classes by module-level name
    _PathError.__qualname__ = "_PathError"
    try:
        r = pickle.loads(pickle.dumps(_PathError("/ro/out", "read-only file system")))
        assert type(r) is _PathError and r.reason == "read-only file system"
        assert str(r) == "/ro/out:0: error: cannot write /ro/out: read-only file system"
    finally:
        del globals()["_PathError"]
