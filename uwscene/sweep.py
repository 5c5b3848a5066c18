"""Parameter sweeps (`uwscene sweep`): one scenario run per combination of seeds, currents and
gains, on Ray tasks or one after the other in this process.

A sweep is the cartesian product of its grid (`expand_grid`); combination k is one
`Simulation` run written to `OUTDIR/run_k/` exactly as `uwscene run` writes its OUTDIR (log.csv,
log.mcap, run.json, plots), so a run's log.csv is byte-identical to `uwscene run` with the same
scenario, seed and current. `OUTDIR/sweep.json` and `OUTDIR/sweep.csv` list each run's
parameters, status, times and summary metrics read back from its log. The whole OUTDIR is built
in a temp dir beside it and swapped in at the end (also after Ctrl-C, with the finished runs).

On Ray each run is one task (1 CPU); it writes into a temp dir on its node and returns the files'
bytes, so OUTDIR lives on the driver's machine even on a multi-node cluster. The task names its
inputs by absolute paths (workers do not run in the driver's folder), so the nodes need uwscene
installed and the scenario's files at the driver's paths. At most `workers` tasks are in
flight; the local cluster that `start_ray` starts listens on 127.0.0.1 only. This module
imports only the standard library at import time (the CLI parser uses its argument parsers);
numpy, dartpy and ray are imported when a sweep runs.
"""
from __future__ import annotations

import contextlib
import csv
import itertools
import json
import math
import os
import shutil
import signal
import socket
import sys
import tempfile
import time as _time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Iterable, Sequence

from uwscene.conventions import LOOPS, ExitCode
from uwscene.errors import Diagnostics, OutputError, SceneError, SimulationError, writing
from uwscene.outdir import discard, install, make_staging

BACKENDS = ("ray", "local")
GAINS = ("p", "i", "d")
SEED_KEY, CURRENT_KEY = "seed", "current"
STATUSES = ("ok", "failed", "interrupted", "cancelled")


# --------------------------------------------------------------------------------------------
# Grid: keys, values, expansion
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GainKey:
    """`VEHICLE.AXIS.LOOP.GAIN`, e.g. `g500.z.position.p`; AXIS is a body axis (x..yaw) or a
    joint name (which may itself contain dots: the vehicle is the first field, loop and gain the
    last two)."""
    vehicle: str
    target: str
    loop: str
    gain: str

    def __str__(self) -> str:
        return f"{self.vehicle}.{self.target}.{self.loop}.{self.gain}"


def parse_gain_key(key: str) -> GainKey:
    """'g500.z.position.p' -> GainKey; ValueError naming the expected form otherwise."""
    parts = key.strip().split(".")
    if len(parts) < 4 or not all(parts):
        raise ValueError(f"'{key}' is not VEHICLE.AXIS.LOOP.GAIN (e.g. g500.z.position.p)")
    vehicle, target, loop, gain = parts[0], ".".join(parts[1:-2]), parts[-2], parts[-1]
    if loop not in LOOPS:
        raise ValueError(f"'{key}': loop '{loop}' is not valid (valid: {', '.join(LOOPS)})")
    if gain not in GAINS:
        raise ValueError(f"'{key}': gain '{gain}' is not valid (valid: {', '.join(GAINS)})")
    return GainKey(vehicle, target, loop, gain)


def parse_seeds(text: str) -> list[int]:
    """'0,1,2' or 'A:B' (A <= seed < B, as Python's range) -> seeds (ints >= 0)."""
    text = text.strip()
    try:
        if ":" in text:
            a, b = (int(x) for x in text.split(":"))
            seeds = list(range(a, b))
        else:
            seeds = [int(x) for x in text.split(",")]
    except ValueError:
        raise ValueError(f"'{text}' is not a seed list (expected e.g. 0,1,2 or 0:8)") from None
    if not seeds:
        raise ValueError(f"'{text}' gives no seed (A:B needs A < B)")
    if min(seeds) < 0:
        raise ValueError(f"'{text}': seeds must be >= 0")
    return seeds


def parse_setting(text: str) -> tuple[str, list[float]]:
    """'VEHICLE.AXIS.LOOP.GAIN=v1,v2' -> (key, [v1, v2]); values finite and >= 0."""
    key, sep, values = text.partition("=")
    if not sep:
        raise ValueError(f"'{text}' is not VEHICLE.AXIS.LOOP.GAIN=V1,V2,... (e.g. g500.z.position.p=80,120)")
    parse_gain_key(key)
    try:
        vals = [float(v) for v in values.split(",")]
    except ValueError:
        raise ValueError(f"'{text}': '{values}' is not a list of numbers") from None
    for v in vals:
        if not (math.isfinite(v) and v >= 0):
            raise ValueError(f"'{text}': gain {v:g} invalid (expected finite values >= 0)")
    return key.strip(), vals


def _bad(message: str) -> SceneError:
    return SceneError(None, 0, f"sweep: {message}")


def normalize_grid(grid: dict) -> dict:
    """Check a grid {`seed`: [int], `current`: [(x, y, z)], 'V.AXIS.LOOP.GAIN': [float]} and
    return it with typed values (key order kept: the first key varies slowest). SceneError on a
    bad key, an empty list, a bad value or a value given twice."""
    out: dict = {}
    for key, values in grid.items():
        if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
            raise _bad(f"grid['{key}'] must be a list of values")
        values = list(values)
        if not values:
            raise _bad(f"grid['{key}'] is empty (expected at least one value)")
        try:
            if key == SEED_KEY:
                typed = []
                for s in values:
                    if isinstance(s, bool) or int(s) != s or s < 0:
                        raise ValueError(f"seed {s!r} is not an integer >= 0")
                    typed.append(int(s))
            elif key == CURRENT_KEY:
                typed = [tuple(float(x) for x in (c.split(",") if isinstance(c, str) else c)) for c in values]
                for c in typed:
                    if len(c) != 3 or not all(math.isfinite(x) for x in c):
                        raise ValueError(f"current {c} is not (x, y, z): three finite numbers, m/s")
            else:
                parse_gain_key(key)
                typed = [float(v) for v in values]
                for v in typed:
                    if not (math.isfinite(v) and v >= 0):
                        raise ValueError(f"gain {v:g} invalid (expected finite values >= 0)")
        except (ValueError, TypeError) as e:
            raise _bad(f"grid['{key}']: {e} (keys: {SEED_KEY}, {CURRENT_KEY}, "
                       "VEHICLE.AXIS.LOOP.GAIN)") from None
        seen = set()
        for v in typed:
            if v in seen:
                raise _bad(f"grid['{key}'] gives {v!r} twice")
            seen.add(v)
        out[str(key)] = typed
    return out


def expand_grid(grid: dict) -> list[dict]:
    """Cartesian product of a (normalized) grid, the last key varying fastest; {} -> [{}]."""
    keys = list(grid)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]


# --------------------------------------------------------------------------------------------
# One run
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunSpec:
    """Combination `index` of the grid: `params` maps grid keys to this run's values."""
    index: int
    name: str                       # run_000, run_001, ...
    params: dict


@dataclass(frozen=True)
class SweepJob:
    """What every run shares: the scenario file, the duration override and how to resolve files."""
    scenario: Path
    duration: float | None = None
    resolver: object = None          # uwscene.resolve.Resolver (picklable: paths and the env)
    strict: bool = False


@dataclass
class RunResult:
    """One run of a sweep. status: ok | failed (exit_code 2 bad input, 3 simulation error, None a
    crashed worker) | interrupted (partial records kept) | cancelled (not run or not finished).
    wall_time: the whole run (loading, stepping, writing records), s; real_time_factor: run.json's
    (simulated time over stepping time); metrics: `summary_metrics` of its log.csv."""
    index: int
    name: str
    params: dict
    status: str = "cancelled"
    exit_code: int | None = None
    error: str | None = None
    wall_time: float | None = None
    sim_time: float | None = None
    real_time_factor: float | None = None
    metrics: dict = field(default_factory=dict)
    outdir: Path | None = None

    def to_json(self) -> dict:
        return {"run": self.name, "index": self.index, "dir": self.name if self.outdir is not None else None,
                "params": {k: list(v) if isinstance(v, tuple) else v for k, v in self.params.items()},
                "status": self.status, "exit_code": self.exit_code, "error": self.error,
                "wall_time": self.wall_time, "sim_time": self.sim_time,
                "real_time_factor": self.real_time_factor, "metrics": self.metrics}


def _finite_or_none(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def summary_metrics(log_csv: str | Path) -> dict:
    """Per entity E of a log.csv: `E.final.x|y|z` (last row, scene frame, m); for controlled
    vehicles `E.max_abs_err.AXIS` (max |position-mode error| over the run, m or rad; None when
    the axis was never in position mode) and `E.max_abs_thruster_load` (%, over all thrusters)."""
    import numpy as np
    from uwscene.record import read_log

    log = read_log(log_csv)
    out: dict = {}
    if not log or len(log["t"]) == 0:
        return out
    entities = [c[:-3] for c in log if c.endswith(".qw") and ".sensor." not in c]   # not an IMU's qw
    for e in entities:
        for axis in ("x", "y", "z"):
            out[f"{e}.final.{axis}"] = _finite_or_none(log[f"{e}.{axis}"][-1])
        for c in log:
            if c.startswith(f"{e}.err."):
                col = np.abs(log[c])
                out[f"{e}.max_abs_err.{c[len(e) + 5:]}"] = \
                    float(np.nanmax(col)) if np.isfinite(col).any() else None
        loads = [np.abs(log[c]) for c in log if c.startswith(f"{e}.thruster.") and c.endswith(".load")]
        if loads:
            m = np.nanmax(np.concatenate(loads)) if any(np.isfinite(x).any() for x in loads) else math.nan
            out[f"{e}.max_abs_thruster_load"] = _finite_or_none(m)
    return out


def execute_run(job: SweepJob, spec: RunSpec, run_dir: Path) -> RunResult:
    """Run one combination into `run_dir` through `Simulation` (the `uwscene run` code path:
    same loading, seed and current handling, same records). Never raises for a failing run:
    SceneError -> status failed, exit 2; SimulationError -> failed, exit 3, records up to the
    failing step kept (run.json "error"); Ctrl-C while stepping -> interrupted, records kept."""
    from uwscene.simulation import Simulation

    t0 = _time.perf_counter()
    res = RunResult(spec.index, spec.name, dict(spec.params), status="ok", exit_code=int(ExitCode.OK))
    diag = Diagnostics(strict=job.strict)     # warnings go to run.json; the driver echoed them once
    sim = None
    try:
        sim = Simulation.from_file(job.scenario, run_dir, duration=job.duration,
                                   current=spec.params.get(CURRENT_KEY), seed=spec.params.get(SEED_KEY),
                                   resolver=job.resolver, diag=diag)
        for key, value in spec.params.items():
            if key not in (SEED_KEY, CURRENT_KEY):
                g = parse_gain_key(key)
                sim.set_gains(g.vehicle, g.target, g.loop, **{g.gain: value})
        try:
            sim.run()
        except KeyboardInterrupt:
            sim.interrupted = True
            res.status, res.exit_code = "interrupted", int(ExitCode.INTERRUPTED)
    except SceneError as e:
        res.status, res.exit_code, res.error = "failed", int(ExitCode.BAD_INPUT), str(e)
    except SimulationError as e:
        res.status, res.exit_code, res.error = "failed", int(ExitCode.SIMULATION), str(e)
    finally:
        info = sim.close() if sim is not None else None
    if info is not None:
        res.sim_time, res.real_time_factor = info["sim_time"], info["real_time_factor"]
    if (run_dir / "log.csv").is_file():
        res.metrics = summary_metrics(run_dir / "log.csv")
    res.outdir = run_dir if run_dir.is_dir() and any(run_dir.iterdir()) else None
    res.wall_time = _time.perf_counter() - t0
    return res


def execute_run_packed(job: SweepJob, spec: RunSpec) -> tuple[RunResult, dict[str, bytes]]:
    """`execute_run` into a temp dir on this node; returns the result and the run's files
    {relative path: bytes} (the Ray task: OUTDIR need not be reachable from the worker)."""
    tmp = Path(tempfile.mkdtemp(prefix="uwscene-sweep-"))
    try:
        run_dir = tmp / spec.name
        res = execute_run(job, spec, run_dir)
        if res.status == "failed" and not job.scenario.is_file():
            res.error = (f"{res.error} (on node {socket.gethostname()}: a Ray node needs the "
                         "scenario's files at the driver's paths)")
        if res.outdir is None:
            return res, {}
        return res, {str(p.relative_to(run_dir)): p.read_bytes() for p in sorted(run_dir.rglob("*")) if p.is_file()}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# --------------------------------------------------------------------------------------------
# Backends
# --------------------------------------------------------------------------------------------
def _run_local(job: SweepJob, specs: list[RunSpec], tmp: Path, done: Callable[[RunResult], bool]) -> int:
    """Runs one after the other in this process; returns the number of workers (1)."""
    for spec in specs:
        if not done(execute_run(job, spec, tmp / spec.name)):
            break
    return 1


LOOPBACK = "127.0.0.1"
_RAY_CLUSTER_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"


def _joins_on_loopback(address: str) -> bool:
    """True when RAY_ADDRESS is HOST:PORT with HOST loopback (localhost, 127.x, ::1) and PORT
    not reachable on this machine's network address, i.e. a cluster listening on loopback only.

    Ray dials the machine's network address instead of a loopback HOST; a cluster listening on
    every interface must be joined that way (its nodes carry that address), one listening on
    loopback only must be joined as 127.0.0.1, else ray.init retries forever."""
    import ipaddress

    import ray
    host, _, port = address.rpartition(":")
    host = host.strip("[]")
    try:
        if not (host == "localhost" or ipaddress.ip_address(host).is_loopback):
            return False
        port_number = int(port)
    except ValueError:      # a host name, 'auto', a ray:// client address: Ray's own handling
        return False
    machine = ray.util.get_node_ip_address()     # not initialized: the address Ray would take
    try:
        socket.create_connection((machine, port_number), timeout=1.0).close()
    except OSError:
        return True
    return ipaddress.ip_address(machine).is_loopback


@contextlib.contextmanager
def _ray_node_on_loopback():
    """While it is active, ray.init takes 127.0.0.1 as this node's address, so the processes it
    starts listen on loopback only.

    Relies on Ray 2.61 (measured with `ss -ltnp`): Ray turns an `_node_ip_address` of 127.0.0.1
    into the machine's network address (services.resolve_ip_for_localhost -> get_node_ip_address)
    unless ray_constants.ENABLE_RAY_CLUSTER is false, and gcs_server, the raylets, the workers and
    the runtime-env agent listen on loopback only when the node address is 127.0.0.1 (on every
    interface otherwise). ENABLE_RAY_CLUSTER is read from RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER when
    ray is first imported, so setting the variable after `import ray` changes nothing in this
    process: both are set (the variable for the processes Ray starts) and both are restored."""
    from ray._private import ray_constants

    old_env = os.environ.get(_RAY_CLUSTER_ENV)
    had_const = hasattr(ray_constants, "ENABLE_RAY_CLUSTER")
    old_const = getattr(ray_constants, "ENABLE_RAY_CLUSTER", None)
    os.environ[_RAY_CLUSTER_ENV] = "0"
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        if old_env is None:
            os.environ.pop(_RAY_CLUSTER_ENV, None)
        else:
            os.environ[_RAY_CLUSTER_ENV] = old_env
        if had_const:
            ray_constants.ENABLE_RAY_CLUSTER = old_const
        else:
            del ray_constants.ENABLE_RAY_CLUSTER


def start_ray(workers: int | None):
    """ray.init for a local cluster of `workers` CPUs, or join RAY_ADDRESS; nothing when Ray is
    already initialized. Returns (ray, started). SceneError (one line) when Ray cannot start or
    the cluster cannot be joined.

    The local cluster listens on 127.0.0.1 only, with no dashboard (Ray has no authentication
    unless token authentication is on, and whoever reaches its ports runs code on it). A cluster
    joined through RAY_ADDRESS binds what its owner chose; this driver joins a loopback-only
    one as 127.0.0.1 (`_joins_on_loopback`)."""
    import logging

    import ray
    if ray.is_initialized():
        return ray, False
    kw = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.ERROR,
              configure_logging=True)
    address = os.environ.get("RAY_ADDRESS")
    loopback = not address or _joins_on_loopback(address)
    if loopback:
        kw["_node_ip_address"] = LOOPBACK
    try:
        with _ray_node_on_loopback() if loopback else contextlib.nullcontext():
            if address:
                ray.init(address=address, **kw)
            else:
                ray.init(address="local", num_cpus=workers or os.cpu_count() or 1, **kw)   # never a stale cluster
    except (ConnectionError, RuntimeError, ValueError, OSError) as e:
        where = f"join the Ray cluster RAY_ADDRESS={address}" if address else "start a local Ray cluster"
        raise _bad(f"cannot {where}: {str(e).splitlines()[0] if str(e) else type(e).__name__} "
                   "(or use --backend local)") from None
    node_ip = ray.util.get_node_ip_address()
    if not address and node_ip != LOOPBACK:    # a Ray release that resolves loopback otherwise
        ray.shutdown()
        raise _bad(f"the local Ray cluster would listen on {node_ip}, not on {LOOPBACK} only "
                   f"(Ray {ray.__version__}): stopped it (use --backend local, or RAY_ADDRESS)")
    return ray, True


def _run_ray(ray, job: SweepJob, specs: list[RunSpec], tmp: Path, done: Callable[[RunResult], bool],
             workers: int | None) -> int:
    """Runs as Ray tasks, at most `workers` in flight; returns `workers` (default: cluster CPUs)."""
    if workers is None:
        workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
    task = ray.remote(num_cpus=1, max_retries=0)(execute_run_packed)
    queue, pending = list(specs), {}

    def submit() -> None:
        if queue:
            spec = queue.pop(0)
            pending[task.remote(job, spec)] = spec

    for _ in range(workers):
        submit()
    try:
        while pending:
            (ref,), _ = ray.wait(list(pending), num_returns=1)
            spec = pending.pop(ref)
            try:
                res, files = ray.get(ref)
            except ray.exceptions.RayError as e:   # the worker died (not a run's own error)
                res, files = RunResult(spec.index, spec.name, dict(spec.params), status="failed",
                                       error=" ".join(f"ray: {type(e).__name__}: {e}".split())[:500]), {}
            for rel, data in files.items():
                p = tmp / spec.name / rel
                with writing(p):
                    p.parent.mkdir(parents=True, exist_ok=True)
                    p.write_bytes(data)
            res.outdir = tmp / spec.name if files else None
            if not done(res):
                break
            submit()
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
    return workers


# --------------------------------------------------------------------------------------------
# The sweep
# --------------------------------------------------------------------------------------------
def _describe(params: dict) -> str:
    return " ".join(f"{k}={','.join(f'{x:g}' for x in v) if isinstance(v, tuple) else f'{v:g}'}"
                    for k, v in params.items())


class _Progress:
    """One line per finished run on a terminal; silent otherwise."""

    def __init__(self, total: int, stream=None):
        self.stream = stream if stream is not None else sys.stdout
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.total, self.count = total, 0

    def run_done(self, r: RunResult) -> None:
        self.count += 1
        if not self.enabled:
            return
        what = r.status if r.error is None else f"{r.status} (exit {r.exit_code}): {r.error}"
        speed = f", {r.sim_time:.2f} s simulated in {r.wall_time:.1f} s" if r.sim_time and r.wall_time else ""
        params = f" {_describe(r.params)}" if r.params else ""
        self.stream.write(f"[{self.count}/{self.total}] {r.name}{params}: {what}{speed}\n")
        self.stream.flush()


def _write_summaries(tmp: Path, results: list[RunResult], header: dict) -> None:
    data = dict(header, runs=[r.to_json() for r in results])
    with writing(tmp / "sweep.json"):
        (tmp / "sweep.json").write_text(json.dumps(data, indent=2) + "\n")
    with writing(tmp / "sweep.csv"):
        _write_sweep_csv(tmp / "sweep.csv", results, header)


def _write_sweep_csv(path: Path, results: list[RunResult], header: dict) -> None:
    param_cols = list(header["grid"])
    metric_cols: list[str] = []
    for r in results:
        metric_cols += [k for k in r.metrics if k not in metric_cols]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        pcols: list[str] = []
        for k in param_cols:
            pcols += [f"{k}.{a}" for a in "xyz"] if k == CURRENT_KEY else [k]
        w.writerow(["run", "status", "exit_code", *pcols, "sim_time", "wall_time", "real_time_factor",
                    *metric_cols, "error"])
        for r in results:
            pvals = []
            for k in param_cols:
                v = r.params.get(k)
                pvals += list(v) if k == CURRENT_KEY else [v]
            cells = [r.name, r.status, r.exit_code, *pvals, r.sim_time, r.wall_time, r.real_time_factor,
                     *(r.metrics.get(c) for c in metric_cols), r.error]
            w.writerow(["" if c is None else repr(c) if isinstance(c, float) else c for c in cells])


class _TermAsInterrupt:
    """SIGTERM raises KeyboardInterrupt in the driver, so it ends the sweep like Ctrl-C."""

    def __enter__(self):
        def handler(signum, frame):
            raise KeyboardInterrupt
        try:
            self.old = signal.signal(signal.SIGTERM, handler)
        except ValueError:         # not the main thread: leave signals alone
            self.old = None
        return self

    def __exit__(self, *exc) -> None:
        if self.old is not None:
            signal.signal(signal.SIGTERM, self.old)


def sweep(scenario_path: str | Path, grid: dict, outdir: str | Path, *, workers: int | None = None,
          backend: str = "ray", duration: float | None = None, data_paths: Sequence = (),
          package_paths: Sequence = (), strict: bool = False, resolver=None,
          diag: Diagnostics | None = None, progress_stream=None) -> list[RunResult]:
    """Run the scenario (or scene) once per combination of `grid` (see `normalize_grid`; e.g.
    {"seed": [0, 1], "current": [(0, 0.1, 0)], "g500.z.position.p": [80, 120]}) and replace
    `outdir` with run_000/ ... plus sweep.json and sweep.csv. `seed` and `current` act as
    `uwscene run --seed/--current` (the current is constant, world frame, m/s); a gain key sets
    that gain before the first tick (`Simulation.set_gains`, replacing the gains YAML's value);
    the scenario's own `<gains>` commands still apply at their times. Files are found through
    `resolver` (uwscene.resolve.Resolver; by default the scenario's folder, `data_paths` and
    `package_paths`), which every run uses too.

    backend 'ray' (falls back to 'local' with a warning when ray is not importable) or 'local'
    (in this process, one after the other); workers: Ray tasks in flight (default: the CPUs of
    the local cluster, or of the RAY_ADDRESS cluster). Bad input raises SceneError before
    anything is written. A failing run is recorded (status 'failed') and the sweep goes on.
    Ctrl-C (or SIGTERM) stops it: the finished runs are installed and returned, the others have
    status 'cancelled' (or 'interrupted' for a local run stopped mid-way, records kept). An output
    that cannot be written (OUTDIR, a run's records, the summaries) stops the sweep with
    OutputError naming its place in OUTDIR; OUTDIR is left as it was, no staging folder remains.
    """
    from uwscene.resolve import Resolver
    from uwscene.scenario import GainsCommand, TimedCommands
    from uwscene.simulation import check_scenario, load_run_inputs

    diag = diag if diag is not None else Diagnostics(strict=strict)
    path, outdir = Path(scenario_path), Path(outdir)
    if backend not in BACKENDS:
        raise _bad(f"backend '{backend}' is not valid (valid: {', '.join(BACKENDS)})")
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers or workers < 1):
        raise _bad(f"workers={workers!r} must be an integer >= 1")
    if duration is not None and not (isinstance(duration, (int, float)) and 0 < duration < math.inf):
        raise _bad(f"duration={duration!r} must be a positive number of seconds")
    grid = normalize_grid(grid)
    if resolver is None:
        resolver = Resolver(path.parent, data_paths, package_paths)
    # validate everything once, here, so bad input fails before any run or file exists
    scenario, _scene, robots, _res = load_run_inputs(path, resolver, diag, duration)
    check_scenario(scenario, robots, diag)
    for key, values in grid.items():
        if key in (SEED_KEY, CURRENT_KEY):
            continue
        g = parse_gain_key(key)
        for v in values:
            cmd = GainsCommand(g.vehicle, g.target, g.loop, line=0, **{g.gain: v})
            try:
                check_scenario(replace(scenario, timeline=(TimedCommands(0.0, None, (cmd,)),)), robots, diag)
            except SceneError as e:
                raise _bad(f"'{key}={v:g}': {e.message}") from None
    ray, ray_started = None, False
    if backend == "ray":
        try:
            import ray
        except ImportError:
            print("uwscene sweep: warning: ray is not installed (pip install 'uwscene[sweep]'): "
                  "running the runs one after the other (--backend local)", file=sys.stderr)
            backend = "local"

    combos = expand_grid(grid)
    width = max(3, len(str(len(combos) - 1)))
    specs = [RunSpec(i, f"run_{i:0{width}d}", p) for i, p in enumerate(combos)]
    # workers run in their raylet's folder, not this one: the job names files by absolute paths
    # (the resolver's folders are absolute once it is built)
    job = SweepJob(Path(os.path.abspath(path)), duration, resolver, strict)
    results = {s.index: RunResult(s.index, s.name, dict(s.params)) for s in specs}
    progress = _Progress(len(specs), progress_stream)
    tmp = make_staging(outdir, "tmp")
    t0 = _time.perf_counter()
    interrupted = False

    def done(r: RunResult) -> bool:
        results[r.index] = r
        progress.run_done(r)
        return r.status != "interrupted"

    try:
        with _TermAsInterrupt():
            try:
                if backend == "local":
                    workers = _run_local(job, specs, tmp, done)
                else:
                    ray, ray_started = start_ray(workers)   # a SceneError here leaves nothing behind
                    workers = _run_ray(ray, job, specs, tmp, done, workers)
            except KeyboardInterrupt:
                interrupted = True
            finally:
                if ray_started:
                    ray.shutdown()
        interrupted = interrupted or any(r.status == "interrupted" for r in results.values())
        ordered = [results[s.index] for s in specs]
        for r in ordered:   # a cancelled or failed run's partial dir is not kept unless it holds records
            d = tmp / r.name
            if d.is_dir() and (r.status == "cancelled" or r.outdir is None):
                shutil.rmtree(d, ignore_errors=True)
                r.outdir = None
        header = {"scenario": str(path), "backend": backend, "workers": workers,
                  "duration": duration if duration is not None else scenario.duration,
                  "grid": {k: [list(v) if isinstance(v, tuple) else v for v in vals]
                           for k, vals in grid.items()},
                  "runs_total": len(specs), "runs_ok": sum(r.status == "ok" for r in ordered),
                  "wall_time": _time.perf_counter() - t0, "interrupted": interrupted}
        _write_summaries(tmp, ordered, header)
    except OutputError as e:
        raise discard(tmp, outdir, e) from e
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    install(tmp, outdir)
    for r in ordered:
        if r.outdir is not None:
            r.outdir = outdir / r.name
    return ordered
