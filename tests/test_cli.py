"""The `uwscene` command line: parsing, exit codes, one-line errors, light imports (uwscene.cli)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from uwscene import cli
from uwscene.errors import OutputError, SceneError, SimulationError

ROOT = Path(__file__).parents[1]
DATA = ROOT / "tests" / "data" / "scenes"
FULL = DATA / "full.xml"
REF = Path(__file__).parents[2] / "shared" / "reference"
PY = sys.executable
HEAVY = ("dartpy", "OpenGL", "yourdfpy", "trimesh")


def _run(*args, cwd=ROOT, env=None):
    e = dict(os.environ, HOME=str(DATA / "no_home"))
    e.update(env or {})
    return subprocess.run([PY, "-m", "uwscene", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=e, timeout=120)


def test_check_ok_via_python_m():
    r = _run("check", FULL)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == (f"{FULL}: ok (2 vehicles, 2 objects, 22 ROS interfaces, "
                                "0 warnings)")
    assert r.stderr == ""


def test_console_script_exits_with_code(tmp_path):
    exe = Path(PY).parent / "uwscene"     # make setup installs the console script beside python
    r = subprocess.run([str(exe), "check", tmp_path / "missing.xml"], capture_output=True,
                       text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "cannot read file" in r.stderr


@pytest.mark.parametrize("argv,words", [
    ([], "the following arguments are required: COMMAND"),
    (["chek", "x"], "invalid choice: 'chek'"),
    (["check"], "required: SCENE"),
    (["sync", "s.xml"], "-o/--output"),
    (["run", "s.xml", "--current", "1,2"], "not X,Y,Z"),
    (["run", "s.xml", "--current", "1,nan,2"], "not X,Y,Z"),
    (["run", "s.xml", "--duration", "-3"], "not a positive float"),
    (["run", "s.xml", "--duration", "inf"], "not a positive float"),
    (["run", "s.xml", "--seed", "-1"], "'-1' is not an integer >= 0"),
    (["run", "s.xml", "--seed", "1.5"], "'1.5' is not an integer >= 0"),
    (["render", "s.xml", "-o", "a.png"], "--camera"),
    (["render", "s.xml", "--camera", "main", "-o", "a.png", "--width", "0"], "positive int"),
    (["check", "s.xml", "--bogus"], "unrecognized arguments: --bogus"),
])
def test_usage_errors_one_line_exit_2(argv, words, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "uwscene" in err and "Traceback" not in err


def test_every_flag_parses():
    p = cli.build_parser()
    a = p.parse_args(["run", "sc.xml", "-o", "o", "--duration", "2.5", "--current", "0.1,0,-0.2",
                      "--frames", "--seed", "7", "--data-path", "a", "--data-path", "b",
                      "--package-path", "c", "--strict"])
    assert (a.command, a.file, a.output, a.duration, a.current, a.frames, a.seed) == (
        "run", Path("sc.xml"), Path("o"), 2.5, (0.1, 0.0, -0.2), True, 7)
    assert a.data_path == [Path("a"), Path("b")] and a.package_path == [Path("c")] and a.strict
    a = p.parse_args(["run", "sc.xml"])
    assert (a.output, a.duration, a.current, a.frames, a.seed) == (Path("out"), None, None, False, None)
    a = p.parse_args(["render", "s.xml", "--camera", "front", "-o", "i.png", "--depth", "d.npy",
                      "--width", "64", "--height", "48"])
    assert (a.camera, a.output, a.depth, a.width, a.height) == ("front", Path("i.png"), Path("d.npy"), 64, 48)
    a = p.parse_args(["sync", "s.launch", "-o", "out"])
    assert (a.scene, a.output, a.strict) == (Path("s.launch"), Path("out"), False)


def test_resolver_from_flags(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ros"))
    a = cli.build_parser().parse_args(["check", str(FULL), "--data-path", str(tmp_path),
                                       "--package-path", str(DATA)])
    r = cli.make_resolver(a)
    assert r.scene_dir == DATA and r.data_paths == (tmp_path,)
    assert r.package_paths == (DATA, tmp_path / "ros")      # flags before ROS_PACKAGE_PATH


@pytest.mark.parametrize("text,line,words", [
    ("<UWSimScene>\n<oceanState>\n", 3, "malformed XML"),
    ("<UWSimScene>\n<oceanState><windx>nan</windx></oceanState></UWSimScene>", 2, "not finite"),
    ('<?xml version="1.0"?>\n<!DOCTYPE UWSimScene [<!ENTITY a "b">]>\n<UWSimScene/>', 2, "entity"),
    ("<scenario/>", 1, "expected <UWSimScene>"),
    ("<UWSimScene>\n<vehicle><name>v</name>\n<file>nothere.urdf</file></vehicle></UWSimScene>", 3,
     "robot file 'nothere.urdf' not found"),
])
def test_bad_scene_one_line_exit_2(tmp_path, text, line, words):
    f = tmp_path / "bad.xml"
    f.write_text(text)
    r = _run("check", f)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert r.stderr.startswith(f"{f}:{line}: error: ") and words in r.stderr


def test_strict_turns_warnings_into_errors(tmp_path):
    f = tmp_path / "w.xml"
    f.write_text(FULL.read_text().replace("<lightRate>", "<bogus/><lightRate>"))
    r = _run("check", f)             # the robots are beside FULL, not here
    assert r.returncode == 2 and "robot file 'robots/rov.urdf' not found" in r.stderr
    r = _run("check", f, "--data-path", DATA)
    assert r.returncode == 0 and "warning: unknown element <bogus> in <simParams>" in r.stderr
    r = _run("check", f, "--data-path", DATA, "--strict")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--strict" in r.stderr


def _raise_simulation(args, resolver, diag):
    raise SimulationError("state is NaN", entity="rov", time=1.5)


def _raise_interrupt(args, resolver, diag):
    raise KeyboardInterrupt


def _raise_scene(args, resolver, diag):
    raise SceneError("sc.xml", 4, "bad thing (expected good)")


def _raise_output(args, resolver, diag):
    raise OutputError("/ro/out", "Read-only file system")


@pytest.mark.parametrize("func,code,words", [
    ("_raise_simulation", 3, "simulation error: state is NaN (entity 'rov', t=1.5 s)"),
    ("_raise_output", 2, "uwscene run: error: cannot write /ro/out: Read-only file system"),
    ("_raise_interrupt", 130, "interrupted"),
    ("_raise_scene", 2, "sc.xml:4: error: bad thing (expected good)"),
])
def test_exit_code_mapping(monkeypatch, capsys, func, code, words):
    monkeypatch.setitem(cli.DISPATCH, "run", (__name__, func))
    assert cli.main(["run", "anything.xml"]) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err


@pytest.mark.parametrize("command", ["check", "sync"])
def test_check_sync_and_scene_import_no_heavy_modules(command, tmp_path):
    argv = [command, str(FULL)] + (["-o", str(tmp_path / "o")] if command == "sync" else [])
    code = (
        "import sys, json, contextlib, io\n"
        "import uwscene.scene\n"
        "first = [m for m in %r if m in sys.modules]\n"
        "from uwscene import cli\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    rc = cli.main(%r)\n"
        "print(json.dumps({'rc': rc, 'after_import': first,\n"
        "                  'after_check': [m for m in %r if m in sys.modules],\n"
        "                  'robot_loaded': 'uwscene.robot' in sys.modules}))\n"
    ) % (HEAVY, argv, HEAVY)
    r = subprocess.run([PY, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out == {"rc": 0, "after_import": [], "after_check": [], "robot_loaded": True}


def test_reference_scenes_check_via_cli():
    scenes = sorted((REF / "uwsim" / "data" / "scenes").glob("*.xml"))
    if not scenes:
        pytest.skip("../shared/reference absent")
    for s in scenes:
        r = _run("check", s, "--data-path", REF / "uwsim")
        assert r.returncode == 0, r.stderr
    ff = REF / "freefloating" / "scenes" / "g500arm5e_bbox.xml"
    r = _run("check", ff, "--data-path", REF / "freefloating")
    assert r.returncode == 0, r.stderr
    # without the data path the freefloating robots are not found: an error naming the fix
    r = _run("check", ff)
    assert r.returncode == 2 and "--data-path" in r.stderr and r.stderr.count("\n") == 1
