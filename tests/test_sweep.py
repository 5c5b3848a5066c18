"""`uwscene sweep` on the project's black-box scenario (1 s runs): grid expansion and argument
errors, a 2x2 local sweep, Ray vs local vs `uwscene run` byte-identical logs, a diverging run
recorded but not fatal, Ctrl-C keeping the finished runs, the local Ray cluster listening on
loopback only, and a joined cluster (its own `ray start`) running a relative scenario path.
The Ray tests share one xdist group (`pytest -n 2 --dist loadgroup`), so two clusters never
compete for the two cores."""
from __future__ import annotations

import csv
import io
import ipaddress
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from uwscene.cli import main
from uwscene.errors import SceneError
from uwscene.record import read_log
from uwscene.sweep import (STATUSES, expand_grid, normalize_grid, parse_gain_key, parse_seeds,
                           parse_setting, summary_metrics, sweep)

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenes" / "blackbox_recovery.scenario.xml"
DURATION_S = 1.0                 # simulated seconds per run: 31 log rows at 30 Hz
ROWS = 31
GAIN_KEY = "g500.Shoulder.position.p"   # the arm is commanded from iteration 0, so its gain acts at once
GAINS = [60.0, 10.0]                     # 60: robots/arm/joints.yaml's own value
SIGNAL_WAIT_S = 120.0
UWSCENE = [sys.executable, "-c", "import sys; from uwscene.cli import main; sys.exit(main(sys.argv[1:]))"]
RAY = pytest.mark.xdist_group("ray")
RAY_WAIT_S = 120.0                       # a whole Ray sweep subprocess, or `ray start`
LISTEN_POLL_S = 0.5                      # `ss -ltnp` costs ~20 ms of CPU: not faster on 2 cores

class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


# ------------------------------------------------------------------------------ grid and arguments
def test_grid_is_the_cartesian_product_last_key_fastest():
    grid = normalize_grid({"seed": [0, 1], "current": ["0,0.1,0", (0.2, 0, 0)], GAIN_KEY: [20, 40, 60]})
    runs = expand_grid(grid)
    assert len(runs) == 2 * 2 * 3
    assert runs[0] == {"seed": 0, "current": (0.0, 0.1, 0.0), GAIN_KEY: 20.0}
    assert runs[1] == {"seed": 0, "current": (0.0, 0.1, 0.0), GAIN_KEY: 40.0}
    assert runs[3] == {"seed": 0, "current": (0.2, 0.0, 0.0), GAIN_KEY: 20.0}
    assert runs[-1] == {"seed": 1, "current": (0.2, 0.0, 0.0), GAIN_KEY: 60.0}
    assert len({tuple(r.values()) for r in runs}) == len(runs)
    assert expand_grid({}) == [{}]


def test_argument_parsers():
    assert parse_seeds("0:4") == [0, 1, 2, 3]
    assert parse_seeds(" 3,1,2 ") == [3, 1, 2]
    assert parse_setting("g500.z.position.p=80,120") == ("g500.z.position.p", [80.0, 120.0])
    k = parse_gain_key("arm.wrist.joint.1.velocity.d")     # a joint name with dots
    assert (k.vehicle, k.target, k.loop, k.gain) == ("arm", "wrist.joint.1", "velocity", "d")
    for bad in ("0:0", "4:2", "a:b", "-1,2", "", "1,,2"):
        with pytest.raises(ValueError):
            parse_seeds(bad)
    for bad in ("g500.z.position.p", "g500.z.position.k=1", "g500.z.speed.p=1", "z.p=1",
                "g500.z.position.p=-1", "g500.z.position.p=inf", "g500.z.position.p=1,a"):
        with pytest.raises(ValueError):
            parse_setting(bad)


@pytest.mark.parametrize("grid", [{"seed": []}, {"seed": [0, 0]}, {"seed": [1.5]}, {"seed": 3},
                                  {"colour": [1]}, {"current": [(0, 0)]}, {"current": ["0,nan,0"]},
                                  {"current": ["x,y,z"]}, {GAIN_KEY: [-2]}])
def test_bad_grid_raises_before_writing(tmp_path, grid):
    with pytest.raises(SceneError) as e:
        sweep(SCENARIO, grid, tmp_path / "o", backend="local", duration=DURATION_S)
    assert "\n" not in str(e.value)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, expect", [
    (["--seeds", "0:x"], "--seeds"),
    (["--current", "1,2"], "--current"),
    (["--current", "0,0,0", "inf,0,0"], "--current"),
    (["--set", "g500.z.position.q=1"], "gain 'q'"),
    (["--set", "g500.nope.position.p=1"], "no axis or joint 'nope'"),
    (["--set", "ghost.z.position.p=1"], "vehicle 'ghost' is not controlled"),
    (["--set", "g500.z.position.p=1", "--set", "g500.z.position.p=2"], "given twice"),
    (["--backend", "dask"], "--backend"),
    (["--workers", "0"], "--workers"),
])
def test_cli_bad_arguments_one_line_exit_2_nothing_written(tmp_path, capsys, argv, expect):
    out = tmp_path / "o"
    code = main(["sweep", str(SCENARIO), "-o", str(out), "--duration", "1", *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "error" in err and expect in err, err
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------------ local sweeps
@pytest.fixture(scope="module")
def local_2x2(tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "sw"
    tty = _Tty()
    results = sweep(SCENARIO, {"seed": [0, 1], GAIN_KEY: GAINS}, out, backend="local",
                    duration=DURATION_S, progress_stream=tty)
    return out, results, tty


def test_local_2x2_sweep_writes_runs_and_summaries(local_2x2):
    out, results, tty = local_2x2
    names = [f"run_00{i}" for i in range(4)]
    assert [r.name for r in results] == names and all(r.status == "ok" for r in results)
    assert sorted(p.name for p in out.iterdir()) == names + ["sweep.csv", "sweep.json"]
    assert not list(out.parent.glob(".sw.tmp-*"))
    for r in results:
        assert r.outdir == out / r.name
        assert {"log.csv", "log.mcap", "run.json", "plots"} <= {p.name for p in r.outdir.iterdir()}
        run = json.loads((r.outdir / "run.json").read_text())
        assert run["seed"] == r.params["seed"] and run["sim_time"] == DURATION_S
        assert r.real_time_factor == run["real_time_factor"] and r.wall_time > 0
        assert len(read_log(r.outdir / "log.csv")["t"]) == ROWS
    data = json.loads((out / "sweep.json").read_text())
    assert data["runs_total"] == data["runs_ok"] == 4 and data["backend"] == "local" and data["workers"] == 1
    assert data["grid"] == {"seed": [0, 1], GAIN_KEY: GAINS}
    assert [r["params"] for r in data["runs"]] == [{"seed": s, GAIN_KEY: g} for s in (0, 1) for g in GAINS]
    with open(out / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [row["run"] for row in rows] == names
    assert [float(row[GAIN_KEY]) for row in rows] == GAINS * 2
    assert float(rows[1]["g500.final.z"]) == results[1].metrics["g500.final.z"]   # repr: no rounding
    # one progress line per finished run on a terminal
    lines = tty.getvalue().splitlines()
    assert len(lines) == 4 and lines[0].startswith("[1/4] run_000 seed=0 g500.Shoulder.position.p=60: ok")


def test_metrics_are_those_of_the_log(local_2x2):
    _, results, _ = local_2x2
    for r in results:
        log = read_log(r.outdir / "log.csv")
        m = r.metrics
        for e in ("g500", "blackbox"):
            assert [m[f"{e}.final.{a}"] for a in "xyz"] == [log[f"{e}.{a}"][-1] for a in "xyz"]
        loads = np.abs(np.stack([log[f"g500.thruster.thr{k}.load"] for k in range(5)]))
        assert m["g500.max_abs_thruster_load"] == loads.max()
        # no body position command in the first second: the error columns are NaN throughout
        assert all(m[f"g500.max_abs_err.{a}"] is None for a in ("x", "y", "z", "roll", "pitch", "yaw"))
        assert summary_metrics(r.outdir / "log.csv") == m


def test_seed_alone_changes_nothing_and_the_gain_changes_the_arm(local_2x2):
    """The scenario has a constant current and no noise but the scene's sensors': seeds 0 and 1
    give the same log apart from the E.sensor.* columns (each sensor's noise is seeded from the
    scenario seed, docs/sensors.md); the Shoulder's position gain changes how fast the joint
    reaches its setpoint."""
    _, results, _ = local_2x2

    def split(path):      # (the log's text without the sensor columns, the sensor columns' text)
        rows = [line.split(",") for line in path.read_text().splitlines()]
        sensor = [i for i, c in enumerate(rows[0]) if ".sensor." in c]
        return ("\n".join(",".join(f for i, f in enumerate(r) if i not in sensor) for r in rows),
                "\n".join(",".join(r[i] for i in sensor) for r in rows))
    logs = [split(r.outdir / "log.csv") for r in results]
    assert logs[0][0] == logs[2][0] and logs[1][0] == logs[3][0]
    assert logs[0][1] != logs[2][1]           # the seed reaches the sensors' noise
    assert logs[0][0] != logs[1][0]
    low, high = (read_log(results[k].outdir / "log.csv") for k in (0, 1))
    err = [abs(lg["g500.joint.Shoulder.sp"][-1] - lg["g500.joint.Shoulder.pos"][-1]) for lg in (low, high)]
    assert err[0] < err[1]


def test_set_equals_a_gains_command_at_iteration_0(tmp_path, local_2x2):
    """`--set V.AXIS.LOOP.GAIN=v` is the gain from the start: the log equals that of the scenario
    with `<at iteration="0"><gains .../></at>` put first."""
    _, results, _ = local_2x2
    text = SCENARIO.read_text()
    text = text.replace('scene="blackbox_recovery.xml"', f'scene="{SCENARIO.parent / "blackbox_recovery.xml"}"')
    text = text.replace("../robots/", f"{ROOT / 'robots'}/")
    head, sep, tail = text.partition("  <!-- 1.")
    sc = tmp_path / "gain.scenario.xml"
    sc.write_text(head + '  <at iteration="0"><gains vehicle="g500" joint="Shoulder" loop="position" p="10"/></at>\n'
                  + sep + tail)
    assert main(["run", str(sc), "-o", str(tmp_path / "r"), "--duration", str(DURATION_S)]) == 0
    assert (tmp_path / "r" / "log.csv").read_bytes() == (results[1].outdir / "log.csv").read_bytes()


def test_failing_run_is_recorded_and_does_not_stop_the_sweep(tmp_path, capsys):
    out = tmp_path / "f"
    code = main(["sweep", str(SCENARIO), "-o", str(out), "--duration", "1", "--backend", "local",
                 "--current", "0,0.1,0", "100000,0,0", "0,0,0"])
    err = capsys.readouterr().err
    assert code == 3
    assert "1 of 3 runs failed, first run_001: simulation error" in err
    data = json.loads((out / "sweep.json").read_text())
    assert [r["status"] for r in data["runs"]] == ["ok", "failed", "ok"]
    bad = data["runs"][1]
    assert bad["exit_code"] == 3 and bad["error"].startswith("simulation error: state diverged")
    assert bad["dir"] == "run_001" and bad["sim_time"] < DURATION_S
    run = json.loads((out / "run_001" / "run.json").read_text())     # the records up to the failure
    assert run["error"] == bad["error"]
    assert data["runs_ok"] == 2 and len(read_log(out / "run_002" / "log.csv")["t"]) == ROWS
    # a run with --current is the same as `uwscene run --current`
    assert main(["run", str(SCENARIO), "-o", str(tmp_path / "r"), "--duration", "1", "--current", "0,0,0"]) == 0
    assert (tmp_path / "r" / "log.csv").read_bytes() == (out / "run_002" / "log.csv").read_bytes()


def _scene_needing_a_data_path(tmp_path: Path) -> Path:
    """The black-box scenario on a copy of its scene whose robots are named relative to robots/,
    so only a resolver with that --data-path finds them."""
    scene = (ROOT / "scenes" / "blackbox_recovery.xml").read_text()
    moved = scene.replace("<file>../robots/", "<file>")
    assert moved.count("<file>g500/") == 1 and moved.count("<file>blackbox/") == 1, "scene changed: update this test"
    (tmp_path / "scene.xml").write_text(moved)
    (tmp_path / "seabed").symlink_to(ROOT / "scenes" / "seabed", target_is_directory=True)
    sc = SCENARIO.read_text().replace('scene="blackbox_recovery.xml"', 'scene="scene.xml"')
    sc = sc.replace('gains="../robots/', f'gains="{ROOT}/robots/').replace(" ../robots/", f" {ROOT}/robots/")
    assert 'scene="scene.xml"' in sc and "../robots" not in sc, "scenario changed: update this test"
    (tmp_path / "sc.xml").write_text(sc)
    return tmp_path / "sc.xml"


def test_sweep_uses_the_resolver_it_is_given(tmp_path):
    from uwscene.resolve import Resolver
    (tmp_path / "in").mkdir()
    sc = _scene_needing_a_data_path(tmp_path / "in")
    with pytest.raises(SceneError, match="g500/g500_arm_uwsim.urdf"):
        sweep(sc, {}, tmp_path / "none", backend="local", duration=0.05)
    results = sweep(sc, {}, tmp_path / "api", backend="local", duration=0.05,
                    resolver=Resolver(sc.parent, data_paths=[ROOT / "robots"]))
    assert [r.status for r in results] == ["ok"]
    # the CLI hands its --data-path resolver over
    assert main(["sweep", str(sc), "-o", str(tmp_path / "cli"), "--duration", "0.05", "--backend", "local",
                 "--data-path", str(ROOT / "robots")]) == 0
    assert (tmp_path / "cli" / "run_000" / "log.csv").read_bytes() == \
        (tmp_path / "api" / "run_000" / "log.csv").read_bytes()
    assert not (tmp_path / "none").exists()


def test_without_ray_the_sweep_runs_locally_with_a_warning(tmp_path):
    out = tmp_path / "n"
    code = "import sys; sys.modules['ray'] = None; from uwscene.cli import main; sys.exit(main(sys.argv[1:]))"
    r = subprocess.run([sys.executable, "-c", code, "sweep", str(SCENARIO), "-o", str(out), "--duration", "0.2"],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stderr.splitlines() == ["uwscene sweep: warning: ray is not installed (pip install 'uwscene[sweep]'): "
                                     "running the runs one after the other (--backend local)"]
    assert r.stdout == ""                      # not a terminal: no progress lines
    data = json.loads((out / "sweep.json").read_text())
    assert data["backend"] == "local" and [x["status"] for x in data["runs"]] == ["ok"]


def test_sigint_keeps_finished_runs_and_exits_130(tmp_path):
    out = tmp_path / "i"
    p = subprocess.Popen([*UWSCENE, "sweep", str(SCENARIO), "-o", str(out), "--duration", "1",
                          "--backend", "local", "--seeds", "0:50"],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + SIGNAL_WAIT_S
    # run_002's folder appears once run_001 is wholly done (records written AND its result taken):
    # interrupting right after run_001's run.json would race with that bookkeeping
    while not list(tmp_path.glob(".i.tmp-*/run_002")) and time.monotonic() < deadline:
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=SIGNAL_WAIT_S)
    assert p.returncode == 130, err
    data = json.loads((out / "sweep.json").read_text())
    status = [r["status"] for r in data["runs"]]
    assert data["interrupted"] is True and len(status) == 50 and set(status) <= set(STATUSES)
    done = status.index("cancelled") if "cancelled" in status else len(status)
    assert done >= 2 and all(s in ("ok", "interrupted") for s in status[:done])
    assert set(status[done:]) <= {"cancelled"}
    for r in data["runs"]:
        assert (out / r["run"]).is_dir() == (r["status"] != "cancelled")
    assert not list(tmp_path.glob(".i.tmp-*"))


# ------------------------------------------------------------------------------------------- Ray
@RAY
def test_ray_two_workers_byte_identical_to_local_and_uwscene_run(tmp_path, local_2x2):
    _, local, _ = local_2x2
    out = tmp_path / "ray"
    results = sweep(SCENARIO, {"seed": [1], GAIN_KEY: GAINS}, out, backend="ray", workers=2, duration=DURATION_S)
    assert [r.status for r in results] == ["ok", "ok"]
    assert json.loads((out / "sweep.json").read_text())["workers"] == 2
    for r, lo in zip(results, local[2:]):          # local runs 2 and 3 have seed 1
        assert (r.outdir / "log.csv").read_bytes() == (lo.outdir / "log.csv").read_bytes()
        assert r.metrics == lo.metrics
        assert sorted(p.name for p in (r.outdir / "plots").iterdir()) == \
            sorted(p.name for p in (lo.outdir / "plots").iterdir())
    # `uwscene run` with the scenario's own gains: GAINS[0] is joints.yaml's value
    assert main(["run", str(SCENARIO), "-o", str(tmp_path / "run"), "--duration", str(DURATION_S),
                 "--seed", "1"]) == 0
    assert (tmp_path / "run" / "log.csv").read_bytes() == (results[0].outdir / "log.csv").read_bytes()


def _descendants(pids: set[int]) -> set[int]:
    """`pids` and every process below them (from /proc)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:                   # the process ended meanwhile
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, stack = set(), list(pids)
    while stack:
        pid = stack.pop()
        if pid not in out:
            out.add(pid)
            stack += children.get(pid, [])
    return out


def _tcp_listeners(pids: set[int]) -> set[tuple[str, str]]:
    """(process name, local address) of the TCP sockets listening in `pids`, read from `ss`."""
    out = set()
    for line in subprocess.run(["ss", "-ltnpH"], capture_output=True, text=True, check=True).stdout.splitlines():
        procs = re.findall(r'\("([^"]*)",pid=(\d+)', line)
        out |= {(name, line.split()[3]) for name, pid in procs if int(pid) in pids}
    return out


def _is_loopback(local: str) -> bool:
    """'127.0.0.1:80', '[::ffff:127.0.0.1]:80', '[::1]:80' -> True; '*:80', '0.0.0.0:80', '[::]:80',
    '192.0.2.2:80' -> False."""
    host = local.rpartition(":")[0].strip("[]").split("%")[0]
    if host == "*":
        return False
    ip = ipaddress.ip_address(host)
    return (getattr(ip, "ipv4_mapped", None) or ip).is_loopback


def test_is_loopback_reads_ss_addresses():
    assert [_is_loopback(a) for a in ("127.0.0.1:80", "[::ffff:127.0.0.1]:80", "[::1]:80", "127.0.0.1%lo:80")] == [True] * 4
    assert [_is_loopback(a) for a in ("*:80", "0.0.0.0:80", "[::]:80", "192.0.2.2:80", "[::ffff:192.0.2.2]:80")] == [False] * 5


def _without_ray_env() -> dict:
    """This environment for a subprocess: this worktree's uwscene first, no RAY_ADDRESS."""
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return env


@RAY
def test_local_cluster_listens_on_loopback_only(tmp_path):
    """During a real `uwscene sweep` on the cluster it starts itself, every TCP listener of the
    sweep's processes (the driver, gcs_server, the raylets, the workers, the runtime-env agent)
    is on a loopback address."""
    out = tmp_path / "sw"
    p = subprocess.Popen([*UWSCENE, "sweep", str(SCENARIO), "-o", str(out), "--duration", "0.5", "--seeds", "0:2",
                          "--backend", "ray", "--workers", "2"],
                         cwd=ROOT, env=_without_ray_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen: set[tuple[str, str]] = set()
    deadline = time.monotonic() + RAY_WAIT_S
    try:
        while p.poll() is None and time.monotonic() < deadline:
            seen |= _tcp_listeners(_descendants({p.pid}))
            time.sleep(LISTEN_POLL_S)
    finally:
        _, err = p.communicate(timeout=RAY_WAIT_S)
    assert p.returncode == 0, err
    assert [r["status"] for r in json.loads((out / "sweep.json").read_text())["runs"]] == ["ok", "ok"]
    names = {name for name, _ in seen}
    assert {"gcs_server", "raylet"} <= names, seen          # the poll did see the cluster
    assert [(n, a) for n, a in sorted(seen) if not _is_loopback(a)] == []


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop_processes_of(temp_dir: str) -> None:
    """End the processes of the Ray cluster whose --temp-dir is `temp_dir` (those naming it on
    their command line, and their children: the workers), SIGTERM then SIGKILL. Never `ray
    stop`, which would end every Ray cluster on the machine."""
    def alive(pid: int) -> bool:
        try:
            return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
        except OSError:
            return False

    mine = set()
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if temp_dir.encode() in cmdline.read_bytes():
                mine.add(int(cmdline.parent.name))
        except OSError:
            continue
    mine = _descendants(mine) - {os.getpid()}
    for sig, wait_s in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        for pid in mine:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait_s
        while any(alive(pid) for pid in mine) and time.monotonic() < deadline:
            time.sleep(0.1)
        mine = {pid for pid in mine if alive(pid)}
        if not mine:
            return


def test_only_a_loopback_only_cluster_is_joined_as_loopback():
    """A loopback RAY_ADDRESS whose port does not answer on the machine's network address is
    joined as 127.0.0.1; anything else is left to Ray."""
    from uwscene.sweep import _joins_on_loopback
    port = _free_port()                 # nobody listens there, on any address
    assert _joins_on_loopback(f"127.0.0.1:{port}") and _joins_on_loopback(f"localhost:{port}")
    assert _joins_on_loopback(f"[::1]:{port}")
    for address in ("auto", "ray://127.0.0.1:10001", f"192.0.2.77:{port}", "head.example:6379", "127.0.0.1:x"):
        assert not _joins_on_loopback(address), address


@RAY
def test_joined_cluster_runs_a_relative_scenario_path(tmp_path):
    """`ray start --head` from another folder, then, in the project folder, `RAY_ADDRESS=...
    uwscene sweep scenes/...` (a relative path): the workers run in the cluster's folder, yet
    every run succeeds and its log equals `uwscene run`'s byte for byte."""
    port = _free_port()
    temp_dir = tempfile.mkdtemp(prefix="uwray", dir="/tmp")     # short: Ray's socket paths live below it
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = _without_ray_env()
    try:
        started = subprocess.run(
            [sys.executable, "-m", "ray.scripts.scripts", "start", "--head", "--port", str(port),
             "--node-ip-address", "127.0.0.1", "--temp-dir", temp_dir, "--num-cpus", "2",
             "--include-dashboard=false", "--disable-usage-stats"],
            cwd=elsewhere, env=dict(env, RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0"),
            capture_output=True, text=True, timeout=RAY_WAIT_S)
        assert started.returncode == 0, started.stderr
        out = tmp_path / "sw"
        r = subprocess.run([*UWSCENE, "sweep", "scenes/blackbox_recovery.scenario.xml", "--seeds", "0:2",
                            "--duration", str(DURATION_S), "-o", str(out)],
                           cwd=ROOT, env=dict(env, RAY_ADDRESS=f"127.0.0.1:{port}"),
                           capture_output=True, text=True, timeout=RAY_WAIT_S)
    finally:
        _stop_processes_of(temp_dir)
        shutil.rmtree(temp_dir, ignore_errors=True)
    data = json.loads((out / "sweep.json").read_text())
    assert r.returncode == 0, [x["error"] for x in data["runs"]]
    assert data["workers"] == 2 and [x["status"] for x in data["runs"]] == ["ok", "ok"]
    for seed, run in enumerate(data["runs"]):
        ref = tmp_path / f"run{seed}"
        assert main(["run", str(SCENARIO), "-o", str(ref), "--duration", str(DURATION_S), "--seed", str(seed)]) == 0
        assert (out / run["dir"] / "log.csv").read_bytes() == (ref / "log.csv").read_bytes()
