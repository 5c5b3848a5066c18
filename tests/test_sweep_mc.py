"""Sweeps over physical parameters (uwscene.overrides), Monte-Carlo draws, the scenario's
<success> criterion and its statistics, OUTDIR streamed in place with resume, and a two-node
Ray cluster on this machine whose second node cannot see the driver's files (inputs shipped
with the tasks). Runs are short (0.3 s; the Ray test 4 runs of 3 s); the Ray test shares the
xdist group "ray" with tests/test_sweep.py."""
from __future__ import annotations

import csv
import io
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from test_sweep import RAY, RAY_WAIT_S, _free_port, _stop_processes_of, _without_ray_env
from uwscene.cli import main
from uwscene.errors import Diagnostics, SceneError
from uwscene.overrides import apply_overrides, parse_key, valid_keys_text
from uwscene.plots import success_bins, wilson_interval
from uwscene.record import read_log
from uwscene.scenario import GainsCommand, SuccessCondition, evaluate_success, parse_scenario
from uwscene.simulation import load_run_inputs
from uwscene.sweep import Distribution, draw_samples, parse_sample, sweep

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenes" / "blackbox_recovery.scenario.xml"
SHORT_S = 0.3                      # simulated seconds of a local run: 10 log rows at 30 Hz
RAY_RUN_S = 3.0                    # the two-node test's runs (the 4 runs of 3 s)
COMP_KEY = "blackbox.blackbox_link.compensation"
DRAG_KEY = "blackbox.blackbox_link.damping.quadratic.x"
STAT_TOL = 0.05                    # Monte-Carlo moments of 2000 draws: several standard errors


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture(scope="module")
def model():
    return load_run_inputs(SCENARIO)


def _copy_project(dst: Path) -> Path:
    """scenes/ and robots/ copied under `dst` (their relative references kept); the scenario."""
    for d in ("scenes", "robots"):
        shutil.copytree(ROOT / d, dst / d)
    return dst / "scenes" / SCENARIO.name


# ------------------------------------------------------------------------------------ overrides
def test_overrides_replace_the_robot_values_and_gains_become_a_command_at_t0(model):
    scenario, _, robots, _ = model
    params = {COMP_KEY: 1.2, DRAG_KEY: 40.0, "g500.base_link.damping.linear.yaw": 7.0,
              "g500.base_link.added_mass.0.4": -3.5, "g500.thruster.thr2.effort": 45.0,
              "g500.Elbow.effort_limit": 9.0, "g500.Shoulder.position.p": 12.0}
    sc, rb = apply_overrides(scenario, robots, params)
    h = rb["blackbox"].link("blackbox_link").hydro
    assert h.compensation == 1.2 and h.quadratic == (40.0, 25.0, 30.0, 0.5, 0.5, 0.5)
    assert rb["blackbox"].link("handle").hydro.compensation == 0.695         # only the named link
    g = rb["g500"].link("base_link").hydro
    assert g.linear == (60.0, 100.0, 100.0, 20.0, 50.0, 7.0)
    g0 = robots["g500"].link("base_link").hydro.added_mass      # the g500's own (robots/STATICS.md)
    assert g.added_mass == tuple(-3.5 if i == 4 else g0[i] for i in range(36)) and g0[4] != -3.5
    assert [t.effort for t in rb["g500"].thrusters] == [30.0, 30.0, 45.0, 30.0, 30.0]
    assert rb["g500"].joint("Elbow").effort == 9.0 and rb["g500"].joint("Slew").effort == 3.0
    assert sc.timeline[0].time == 0.0 and sc.timeline[1:] == scenario.timeline
    assert sc.timeline[0].commands == (GainsCommand("g500", "Shoulder", "position", p=12.0),)
    assert robots["blackbox"].link("blackbox_link").hydro.compensation == 0.695   # immutable input


@pytest.mark.parametrize("key, value, expect", [
    (COMP_KEY, -0.1, "negative"), ("g500.thruster.thr0.effort", 0.0, "is not > 0"),
    ("g500.Slew.effort_limit", -1.0, "is not > 0"), (DRAG_KEY, math.inf, "not finite")])
def test_each_key_checks_its_values(model, key, value, expect):
    scenario, _, robots, _ = model
    with pytest.raises(ValueError, match=expect):
        apply_overrides(scenario, robots, {key: value})


def test_unknown_key_lists_the_valid_keys_of_the_scenario(model):
    _, _, robots, _ = model
    for bad in ("g500.base_link.compensaton", "g500.base_link.damping.linear.w", "g500.nolink.compensation",
                "g500.base_link.added_mass.6.0", "g500.thruster.thr9.effort", "g500.Hook.effort_limit"):
        with pytest.raises(SceneError) as e:
            parse_key(bad, robots)
        msg = str(e.value)
        assert "\n" not in msg and f"unknown key '{bad}'" in msg and valid_keys_text(robots) in msg
    text = valid_keys_text(robots)
    for k in ("g500.base_link.compensation", "g500.thruster.thr4.effort", "g500.Elbow.effort_limit",
              "blackbox.handle.damping.{linear,quadratic}.{x,y,z,roll,pitch,yaw}",
              "g500.base_link.added_mass.R.C (R, C 0-5)", "VEHICLE.AXIS.LOOP.GAIN"):
        assert k in text


def test_a_physical_key_equals_editing_the_robot_file(tmp_path):
    """--set on the box's compensation and drag gives the log of a copy of the project whose
    blackbox.xacro states those values: byte for byte. A buoyant box (1.5) rises off the seabed."""
    sc = _copy_project(tmp_path / "edited")
    xacro = tmp_path / "edited" / "robots" / "blackbox" / "blackbox.xacro"
    text = xacro.read_text()
    old_c = "<compensation>${bb_compensation}</compensation>\n        <limit"
    old_d = '<drag xyz="25 25 30" rpy="0.5 0.5 0.5" type="quadratic"/>'
    assert text.count(old_c) == 1 and text.count(old_d) == 1, "blackbox.xacro changed: update this test"
    xacro.write_text(text.replace(old_c, "<compensation>1.5</compensation>\n        <limit")
                     .replace(old_d, '<drag xyz="40 25 30" rpy="0.5 0.5 0.5" type="quadratic"/>'))
    out = tmp_path / "sw"
    assert main(["sweep", str(SCENARIO), "-o", str(out), "--duration", str(SHORT_S), "--backend", "local",
                 "--set", f"{COMP_KEY}=1.5", "--set", f"{DRAG_KEY}=40"]) == 0
    assert main(["run", str(sc), "-o", str(tmp_path / "ref"), "--duration", str(SHORT_S)]) == 0
    got = (out / "run_000" / "log.csv").read_bytes()
    assert got == (tmp_path / "ref" / "log.csv").read_bytes()
    log = read_log(out / "run_000" / "log.csv")
    assert log["blackbox.z"][-1] > log["blackbox.z"][0]


# -------------------------------------------------------------------------------------- samples
def test_draws_depend_on_the_seed_and_the_sample_index_only():
    samples = {"a": Distribution("normal", 1.0, 0.1), "b": Distribution("uniform", -2.0, 3.0)}
    four = draw_samples(samples, 4, seed=7)
    assert draw_samples(samples, 2, seed=7) == four[:2]            # N never changes sample j
    assert draw_samples(samples, 4, seed=7) == four and draw_samples(samples, 4, seed=8) != four
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([7, 3])))
    assert four[3] == {"a": rng.normal(1.0, 0.1), "b": rng.uniform(-2.0, 3.0)}   # the documented stream
    many = draw_samples(samples, 2000, seed=1)
    a, b = np.array([d["a"] for d in many]), np.array([d["b"] for d in many])
    assert abs(a.mean() - 1.0) < STAT_TOL * 0.1 and abs(a.std() - 0.1) < STAT_TOL * 0.1
    assert abs(b.mean() - 0.5) < STAT_TOL * 5 and b.min() >= -2.0 and b.max() <= 3.0


def test_positive_quantities_are_drawn_truncated_at_zero():
    many = draw_samples({"c": Distribution("normal", 0.0, 1.0), "u": Distribution("uniform", -1.0, 1.0)},
                        2000, seed=0, truncated=("c", "u"))
    c, u = np.array([d["c"] for d in many]), np.array([d["u"] for d in many])
    assert c.min() >= 0.0 and u.min() >= 0.0
    # a standard normal truncated at 0 is half-normal: mean sqrt(2/pi); uniform on [0, 1]: 0.5
    assert abs(c.mean() - math.sqrt(2 / math.pi)) < STAT_TOL and abs(u.mean() - 0.5) < STAT_TOL


def test_parse_sample():
    assert parse_sample("g500.base_link.compensation=normal:1.01:0.01") == \
        ("g500.base_link.compensation", Distribution("normal", 1.01, 0.01))
    assert parse_sample("k=uniform:-1:2") == ("k", Distribution("uniform", -1.0, 2.0))
    for bad in ("k", "k=normal:1", "k=gauss:0:1", "k=normal:0:-1", "k=uniform:2:1", "k=normal:0:nan", "=normal:0:1"):
        with pytest.raises(ValueError):
            parse_sample(bad)


def test_monte_carlo_runs_are_the_grid_times_the_samples(tmp_path, capsys):
    out = tmp_path / "mc"
    code = main(["sweep", str(SCENARIO), "-o", str(out), "--duration", str(SHORT_S), "--backend", "local",
                 "--set", "g500.Shoulder.position.p=60,10", "--sample", f"{COMP_KEY}=normal:0.2:0.2",
                 "--samples", "2", "--sample-seed", "5"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert f"warning: --sample {COMP_KEY}=normal:0.2:0.2 reaches below zero: drawn truncated at zero" in err
    data = json.loads((out / "sweep.json").read_text())
    draws = draw_samples({COMP_KEY: Distribution("normal", 0.2, 0.2)}, 2, 5, truncated=[COMP_KEY])
    assert [r["params"] for r in data["runs"]] == [{"g500.Shoulder.position.p": p, **d}
                                                    for p in (60.0, 10.0) for d in draws]
    assert data["samples"] == {COMP_KEY: "normal:0.2:0.2"} and data["n_samples"] == 2
    # the same command into a new folder: the same sweep.csv, timing columns aside
    assert main(["sweep", str(SCENARIO), "-o", str(tmp_path / "again"), "--duration", str(SHORT_S),
                 "--backend", "local", "--set", "g500.Shoulder.position.p=60,10",
                 "--sample", f"{COMP_KEY}=normal:0.2:0.2", "--samples", "2", "--sample-seed", "5"]) == 0
    assert _without_timings(out / "sweep.csv") == _without_timings(tmp_path / "again" / "sweep.csv")


def _without_timings(path: Path) -> list[list[str]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0][-2:] == ["wall_time", "real_time_factor"]
    return sorted(r[:-2] for r in rows)


# -------------------------------------------------------------------------------------- success
def _log(**cols) -> dict:
    n = len(next(iter(cols.values())))
    return {"iteration": np.arange(n, dtype=float), **{k: np.asarray(v, float) for k, v in cols.items()}}


def test_success_conditions_reduce_the_log_as_documented():
    log = _log(z=[-13.0, -13.0, -12.5, -11.75, -11.875])    # rises 1.25 m, ends 1.125 m up (exact)
    C = SuccessCondition
    assert C("z", ">", 1.0, 3, "min", "initial").holds(log)
    assert not C("z", ">", 1.125, 3, "min", "initial").holds(log)
    assert C("z", ">=", 1.25, 0, "max", "initial").holds(log) and not C("z", ">", 1.25, 0, "max", "initial").holds(log)
    assert C("z", "<", -11.85, 0, "final", "absolute").holds(log)
    assert C("z", "<=", -11.75, 0, "all").holds(log) and not C("z", "<", -11.75, 0, "all").holds(log)
    assert not C("z", ">", -20.0, 5, "min").holds(log)        # no row at or after iteration 5
    assert not C("z", "<", 0.0, 0, "final").holds(_log(z=[0.0, math.nan]))


def test_the_scenarios_success_element(tmp_path):
    sc = parse_scenario(SCENARIO)
    assert sc.success == (SuccessCondition("blackbox.z", ">", 1.0, 1050, "min", "initial", sc.success[0].line),)
    text = SCENARIO.read_text()
    cases = {'op="&gt;"': ('op="=="', "op='==' is not valid"),
             'reduce="min"': ('reduce="mean"', "reduce='mean' is not valid"),
             'value="1.0"/>': ('value="1.0" units="m"/>', "no attribute 'units'")}
    (tmp_path / "robots").symlink_to(ROOT / "robots", target_is_directory=True)   # ../robots/ gains
    (tmp_path / "scenes").mkdir()
    for old, (new, expect) in cases.items():
        bad = tmp_path / "scenes" / "bad.scenario.xml"
        bad.write_text(text.replace(old, new))
        with pytest.raises(SceneError, match=expect) as e:
            parse_scenario(bad)
        assert e.value.line == text[:text.index("<condition")].count("\n") + 1
    log = tmp_path / "log.csv"
    log.write_text("t,iteration,blackbox.z\n0.0,0,-13.0\n")
    diag = Diagnostics()
    assert evaluate_success(replace(sc, success=(SuccessCondition("blackbox.q", ">", 0.0),)), log, diag) is None
    assert "no such log column" in diag.warnings[0]
    assert evaluate_success(sc, log, Diagnostics()) is False


def test_wilson_interval_and_bins():
    # reference values: Wilson's score interval, z = 1.959964 (e.g. Brown, Cai & DasGupta 2001)
    assert wilson_interval(5, 10) == pytest.approx((0.236593, 0.763407), abs=1e-6)
    z2 = 1.959963984540054 ** 2          # k = 0 and k = n have closed forms: z^2/(n+z^2), n/(n+z^2)
    assert wilson_interval(0, 10) == pytest.approx((0.0, z2 / (10 + z2)), abs=1e-12)
    assert wilson_interval(10, 10) == pytest.approx((10 / (10 + z2), 1.0), abs=1e-12)
    b = success_bins([1.0, 2.0, 1.0, 2.0, 2.0], [True, False, True, True, False])
    assert [(x["label"], x["n"], x["successes"]) for x in b] == [("1", 2, 2), ("2", 3, 1)]
    assert (b[1]["ci_lo"], b[1]["ci_hi"]) == wilson_interval(1, 3)
    x = np.arange(100.0)                                     # continuous: deciles of 10 runs each
    d = success_bins(x, x < 35)
    assert [v["n"] for v in d] == [10] * 10 and [v["successes"] for v in d] == [10, 10, 10, 5] + [0] * 6


def test_success_reaches_run_json_sweep_csv_and_the_plots(tmp_path):
    """A copy of the scenario whose criterion a 0.3 s run can meet (or not, by gain)."""
    text = SCENARIO.read_text().replace('scene="blackbox_recovery.xml"', f'scene="{SCENARIO.parent / "blackbox_recovery.xml"}"')
    text = text.replace("../robots/", f"{ROOT / 'robots'}/")
    old = '<condition column="blackbox.z" after_iteration="1050" reduce="min" relative="initial" op="&gt;" value="1.0"/>'
    assert text.count(old) == 1, "scenario changed: update this test"
    # the Shoulder at the end (setpoint 1.15 rad): 0.98 rad with its own gain 60, 0.73 with 10
    sc = tmp_path / "s.scenario.xml"
    sc.write_text(text.replace(old, '<condition column="g500.joint.Shoulder.pos" reduce="final" op="&gt;" value="0.85"/>'))
    out = tmp_path / "sw"
    assert main(["sweep", str(sc), "-o", str(out), "--duration", str(SHORT_S), "--backend", "local",
                 "--set", "g500.Shoulder.position.p=60,10"]) == 0
    runs = json.loads((out / "sweep.json").read_text())["runs"]
    final = [read_log(out / r["dir"] / "log.csv")["g500.joint.Shoulder.pos"][-1] for r in runs]
    expect = [bool(f > 0.85) for f in final]
    assert expect == [True, False], final                   # the criterion does separate them
    assert [json.loads((out / r["dir"] / "run.json").read_text())["success"] for r in runs] == expect
    with open(out / "sweep.csv", newline="") as f:
        assert [row["success"] for row in csv.DictReader(f)] == [str(e) for e in expect]
    assert json.loads((out / "sweep.json").read_text())["runs_success"] == 1
    assert sorted(p.name for p in (out / "plots").iterdir()) == ["success_vs_g500.Shoulder.position.p.png"]


# --------------------------------------------------------------------------- streaming and resume
class _RowCounter(_Tty):
    """A terminal that counts sweep.csv's rows whenever a progress line is written."""

    def __init__(self, csv_path: Path):
        super().__init__()
        self.csv_path, self.counts = csv_path, []

    def write(self, text: str) -> int:
        with open(self.csv_path, newline="") as f:
            self.counts.append(len(list(csv.reader(f))) - 1)
        return super().write(text)


def test_rows_stream_and_a_rerun_skips_the_finished_runs(tmp_path):
    src = tmp_path / "src"
    sc = _copy_project(src)
    out = tmp_path / "sw"
    grid = {"g500.Shoulder.position.p": [60.0, 10.0, 30.0]}
    tty = _RowCounter(out / "sweep.csv")
    first = sweep(sc, grid, out, backend="local", duration=SHORT_S, progress_stream=tty)
    assert tty.counts == [1, 2, 3]                          # each row was in sweep.csv as its run ended
    assert "ETA" in tty.getvalue().splitlines()[0]
    assert all(r.status == "ok" and not r.resumed for r in first)
    mtimes = {r.name: (r.outdir / "log.csv").stat().st_mtime_ns for r in first}
    # the same sweep again: nothing runs; one more value: only that run; the same rows
    again = sweep(sc, grid, out, backend="local", duration=SHORT_S)
    assert all(r.resumed for r in again) and [r.metrics for r in again] == [r.metrics for r in first]
    assert {r.name: (r.outdir / "log.csv").stat().st_mtime_ns for r in again} == mtimes
    grown = sweep(sc, {"g500.Shoulder.position.p": [60.0, 10.0, 30.0, 20.0]}, out, backend="local",
                  duration=SHORT_S)
    assert [r.resumed for r in grown] == [True, True, True, False]
    assert json.loads((out / "sweep.json").read_text())["runs_resumed"] == 3
    # an input file that changes (the arm's gains YAML): every run again
    yaml = src / "robots" / "arm" / "joints.yaml"
    yaml.write_text(yaml.read_text() + "\n# edited\n")
    changed = sweep(sc, grid, out, backend="local", duration=SHORT_S)
    assert not any(r.resumed for r in changed)
    assert (out / "run_000" / "log.csv").stat().st_mtime_ns != mtimes["run_000"]
    assert [r.metrics for r in changed] == [r.metrics for r in first]    # a comment changes no gain
    with open(out / "sweep.csv", newline="") as f:
        assert [row["run"] for row in csv.DictReader(f)] == ["run_000", "run_001", "run_002"]


def test_the_inputs_are_the_files_a_run_reads(tmp_path):
    from uwscene.resolve import Resolver
    from uwscene.sweep import collect_inputs
    files = collect_inputs(SCENARIO, Resolver(SCENARIO.parent), None, False)
    rel = sorted(os.path.relpath(f, ROOT) for f in files)
    for need in ("scenes/blackbox_recovery.scenario.xml", "scenes/blackbox_recovery.xml",
                 "robots/g500/g500_arm.xacro", "robots/g500/g500.macro.xacro", "robots/arm/arm.xacro",
                 "robots/blackbox/blackbox.xacro", "robots/g500/body.yaml", "robots/arm/joints.yaml",
                 "scenes/seabed/seabed_collision.obj"):
        assert need in rel, rel
    assert not any(f.endswith((".py", ".pyc")) or "site-packages" in f for f in files)
    assert all(files[f] == Path(f).read_bytes() for f in files)


# -------------------------------------------------------------------------------------- two nodes
# `ray start` with RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 keeps a node on 127.0.0.1 (Ray 2.61; see
# sweep._ray_node_on_loopback) but refuses to start a second node ("multi-node clusters are not
# supported"): this runs `ray start` with that one check seeing the flag on, everything else
# (the address resolution, the processes it starts) seeing it off.
_JOIN_ON_LOOPBACK = (
    "import sys, types; import ray._private.ray_constants as c; import ray.scripts.scripts as s; "
    "s.ray_constants = types.SimpleNamespace(**dict(vars(c), ENABLE_RAY_CLUSTER=True)); "
    "sys.argv = ['ray', *sys.argv[1:]]; s.main()")


@RAY
def test_two_nodes_the_second_one_without_the_files(tmp_path, monkeypatch):
    """A head node (no CPU) and a second node with a custom resource, both on this machine; the
    runs are pinned to the second one, and the copied project is moved away once the driver has
    put the inputs in the object store: each task ran in a folder of its own, in another cwd,
    without the original path, and the 4 logs equal local runs byte for byte."""
    src = tmp_path / "src"
    sc = _copy_project(src)
    port = _free_port()
    temp_dirs = [tempfile.mkdtemp(prefix="uwray", dir="/tmp") for _ in range(2)]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = dict(_without_ray_env(), RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0")   # both nodes on loopback
    ray_cli = [sys.executable, "-c", _JOIN_ON_LOOPBACK, "start", "--node-ip-address", "127.0.0.1",
               "--disable-usage-stats"]
    grid = {"seed": [0, 1], "g500.Shoulder.position.p": [60.0, 10.0]}
    moved = tmp_path / "moved"
    try:
        for extra, temp_dir in ((["--head", "--port", str(port), "--num-cpus", "0", "--include-dashboard=false"],
                                 temp_dirs[0]),
                                (["--address", f"127.0.0.1:{port}", "--num-cpus", "2", "--resources", '{"far": 2}'],
                                 temp_dirs[1])):
            started = subprocess.run([*ray_cli, *extra, "--temp-dir", temp_dir], cwd=elsewhere, env=env,
                                     capture_output=True, text=True, timeout=RAY_WAIT_S)
            assert started.returncode == 0, started.stderr
        monkeypatch.setenv("RAY_ADDRESS", f"127.0.0.1:{port}")
        results = sweep(sc, grid, tmp_path / "sw", backend="ray", workers=2, duration=RAY_RUN_S,
                        resources={"far": 1}, on_packed=lambda: os.rename(src, moved))
    finally:
        for temp_dir in temp_dirs:
            _stop_processes_of(temp_dir)
            shutil.rmtree(temp_dir, ignore_errors=True)
    assert [r.status for r in results] == ["ok"] * 4, [r.error for r in results]
    assert not src.exists()
    for r in results:
        assert r.node["source_visible"] is False and r.node["cwd"] != os.getcwd()   # the raylet's folder
        assert r.node["inputs"] and not r.node["inputs"].startswith(str(tmp_path))
    local = sweep(SCENARIO, grid, tmp_path / "local", backend="local", duration=RAY_RUN_S)
    for r, lo in zip(results, local):
        assert (r.outdir / "log.csv").read_bytes() == (lo.outdir / "log.csv").read_bytes()
    assert (results[0].outdir / "log.csv").read_bytes() != (results[1].outdir / "log.csv").read_bytes()


# ------------------------------------------------------------------------ the 10,000-run estimate
def test_report_extrapolates_a_10000_run_sweep_from_bench_sweeps_keys():
    import importlib.util
    spec = importlib.util.spec_from_file_location("bench_report_mc", ROOT / "benchmarks" / "report.py")
    report = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = report
    spec.loader.exec_module(report)
    v = {"ray_runs_per_hour_per_worker": 100.0, "ray_minus_local_ms": 90.0, "cli_duration_s": 40.0}
    text = report.sweep_extrapolation(v)
    # 10,000 / (100 x 64) = 1.5625 h; 10,000 core-hours / 100 = 100; 10,000 x 0.09 s = 0.25 h
    assert "= 1.56 h of wall time (100 core-hours)" in text and "at most 0.25 h" in text
    assert text.startswith("10,000 runs of the 40 s demo on 64 cores")
    assert report.sweep_extrapolation({"ray_s": 3.0}) is None


def test_the_readme_monte_carlo_claim_is_its_recorded_run():
    """README's sentence on examples/sweep_mc.py against docs/sweep_mc.txt (the example's summary)."""
    rows = [ln.split() for ln in (ROOT / "docs" / "sweep_mc.txt").read_text().splitlines()[1:]
            if ln.startswith("run_")]
    ok = sum(r[5] == "True" for r in rows)
    lo, hi = wilson_interval(ok, len(rows))
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert (len(rows), ok) == (16, 9)
    pct = [round(100 * x) for x in (ok / len(rows), lo, hi)]
    assert f"{ok} of {len(rows)} recoveries succeed ({pct[0]} %, Wilson 95 % interval {pct[1]} % to {pct[2]} %)" in readme
