"""Parameter sweeps (`uwscene sweep`): one scenario run per combination of seeds, currents, gains
and physical parameters (grid values and Monte-Carlo draws), on Ray tasks or one after the other
in this process.

The runs are the grid (`expand_grid`: seeds, currents, `--set` values) times N Monte-Carlo
samples (`draw_samples`: `--sample` distributions, drawn up front for each sample index from the
sweep seed, so neither the backend nor the number of workers changes a draw). Run k is one
`simulation.run` into `OUTDIR/run_k/`, exactly as `uwscene run` writes its OUTDIR (log.csv,
log.mcap, run.json, plots), so a run's log.csv is byte-identical to `uwscene run` with the same
scenario, seed, current and parameters (uwscene.overrides applies the dotted keys).

OUTDIR is written in place (the one exception to "OUTDIR replaced as a whole"): each finished run
folder is installed atomically, with `sweep_run.json` (its parameters, the inputs' fingerprint and
its result), and its row appended to `sweep.csv` as it ends; at the end (also after Ctrl-C)
sweep.csv is rewritten sorted by run, sweep.json written, and `plots/` gets the success rate
against each swept parameter. Timings (wall_time, real_time_factor) are sweep.csv's last two
columns: without them, the same command gives the same sweep.csv. Re-running the same command
into the same OUTDIR skips the runs whose sweep_run.json matches (parameters, a hash of every
input file the driver collected, the uwscene version, duration, strict).

On Ray each run is one task (1 CPU). The driver collects the files a run reads (`collect_inputs`:
scenario, scene, robot xacros, gains, meshes), puts their bytes in the object store once, and
each task unpacks them into its own folder and runs there, writing into a temp dir on its node
and returning the run's files, so a node needs uwscene (and its apt packages) but not the
driver's files, and OUTDIR lives on the driver's machine. At most `workers` tasks are in flight;
the local cluster that `start_ray` starts listens on 127.0.0.1 only. This module imports only
the standard library at import time (the CLI parser uses its argument parsers); numpy, dartpy
and ray are imported when a sweep runs.
"""
from __future__ import annotations

import contextlib
import csv
import hashlib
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

from uwscene.conventions import ExitCode
from uwscene.errors import Diagnostics, OutputError, SceneError, SimulationError, writing
from uwscene.outdir import install, make_parent, make_staging
from uwscene.overrides import GainKey, check_value, parse_gain_key, parse_key  # noqa: F401 (API)

BACKENDS = ("ray", "local")
SEED_KEY, CURRENT_KEY = "seed", "current"
STATUSES = ("ok", "failed", "interrupted", "cancelled")
DISTRIBUTIONS = ("normal", "uniform")
RUN_FILE = "sweep_run.json"          # in each finished run folder: what resume compares
_TRUNCATION_TRIES = 10_000


# --------------------------------------------------------------------------------------------
# Grid and samples: keys, values, expansion, draws
# --------------------------------------------------------------------------------------------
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
    """'KEY=v1,v2' -> (key, [v1, v2]) with finite values; the key and each value's range are
    checked against the scenario's robots by `sweep` (uwscene.overrides)."""
    key, sep, values = text.partition("=")
    if not sep or not key.strip():
        raise ValueError(f"'{text}' is not KEY=V1,V2,... (e.g. g500.z.position.p=80,120 or "
                         "g500.base_link.compensation=1.0,1.02)")
    try:
        vals = [float(v) for v in values.split(",")]
    except ValueError:
        raise ValueError(f"'{text}': '{values}' is not a list of numbers") from None
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f"'{text}': values must be finite")
    return key.strip(), vals


@dataclass(frozen=True)
class Distribution:
    """normal (a = mean, b = standard deviation >= 0) or uniform on [a, b] (a <= b)."""
    kind: str
    a: float
    b: float

    def __str__(self) -> str:
        return f"{self.kind}:{self.a!r}:{self.b!r}"

    def reaches_below_zero(self) -> bool:
        """A draw < 0 is possible with a noticeable probability (normal: mean - 3 std < 0)."""
        return (self.a - 3.0 * self.b if self.kind == "normal" else self.a) < 0.0

    def draw(self, rng, truncate: bool) -> float:
        """One value from `rng` (numpy Generator); truncated at zero (a draw < 0 is drawn again)
        when `truncate`."""
        if self.kind == "uniform":
            return float(rng.uniform(max(self.a, 0.0) if truncate else self.a, self.b))
        for _ in range(_TRUNCATION_TRIES):
            v = float(rng.normal(self.a, self.b))
            if not truncate or v >= 0.0:
                return v
        raise ValueError(f"{self}: no draw >= 0 in {_TRUNCATION_TRIES} tries")


def parse_sample(text: str) -> tuple[str, Distribution]:
    """'KEY=normal:MEAN:STD' or 'KEY=uniform:A:B' -> (key, Distribution)."""
    key, sep, spec = text.partition("=")
    form = "KEY=normal:MEAN:STD or KEY=uniform:A:B (e.g. g500.base_link.compensation=normal:1.01:0.01)"
    parts = spec.split(":")
    if not sep or not key.strip() or len(parts) != 3 or parts[0] not in DISTRIBUTIONS:
        raise ValueError(f"'{text}' is not {form}")
    try:
        a, b = float(parts[1]), float(parts[2])
    except ValueError:
        raise ValueError(f"'{text}': '{parts[1]}:{parts[2]}' are not two numbers ({form})") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"'{text}': parameters must be finite")
    if parts[0] == "normal" and b < 0:
        raise ValueError(f"'{text}': the standard deviation {b:g} is negative")
    if parts[0] == "uniform" and b < a:
        raise ValueError(f"'{text}': uniform:A:B needs A <= B")
    return key.strip(), Distribution(parts[0], a, b)


def draw_samples(samples: dict, n: int, seed: int, truncated: Iterable[str] = ()) -> list[dict]:
    """N dicts {key: value}: sample j is drawn from its own generator, numpy's PCG64 seeded with
    SeedSequence([seed, j]), key after key in the order of `samples` ({key: Distribution}), so
    sample j never depends on how many samples or workers there are. Keys in `truncated` are
    drawn truncated at zero."""
    import numpy as np
    truncated = set(truncated)
    out = []
    for j in range(n):
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, j])))
        out.append({k: d.draw(rng, k in truncated) for k, d in samples.items()})
    return out


def _bad(message: str) -> SceneError:
    return SceneError(None, 0, f"sweep: {message}")


def normalize_grid(grid: dict) -> dict:
    """Check a grid {`seed`: [int], `current`: [(x, y, z)], KEY: [float]} and return it with
    typed values (key order kept: the first key varies slowest). SceneError on an empty list, a
    bad value or a value given twice; KEY itself is checked against the robots by `sweep`."""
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
                typed = [float(v) for v in values]
                for v in typed:
                    if not math.isfinite(v):
                        raise ValueError(f"{v!r} is not finite")
        except (ValueError, TypeError) as e:
            raise _bad(f"grid['{key}']: {e}") from None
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
# Inputs: the files a run reads, their fingerprint, shipping them to a node
# --------------------------------------------------------------------------------------------
_recording: list[set] = []          # the open() audit hook adds paths to these while a collect runs


def _audit(event: str, args) -> None:
    if _recording and event == "open":
        path, mode, flags = args
        reading = (not any(c in mode for c in "wax+")) if isinstance(mode, str) else (flags or 0) & 3 == 0
        if reading and isinstance(path, (str, bytes, os.PathLike)):
            for r in _recording:
                r.add(os.path.normpath(os.path.abspath(os.fsdecode(path))))


_hook_installed = False


@contextlib.contextmanager
def _recording_opens():
    """The files opened for reading while active (an audit hook: it sees xacro's includes and
    every other read, wherever the resolver or a library found the file)."""
    global _hook_installed
    if not _hook_installed:
        sys.addaudithook(_audit)      # permanent by design; a no-op while nothing records
        _hook_installed = True
    seen: set = set()
    _recording.append(seen)
    try:
        yield seen
    finally:
        _recording.remove(seen)


def _not_inputs() -> tuple[str, ...]:
    """Folders whose files are the installation's, not a scenario's inputs."""
    import site
    import uwscene
    dirs = {sys.prefix, sys.base_prefix, sys.exec_prefix, os.path.dirname(uwscene.__file__),
            "/proc", "/sys", "/dev", "/etc", "/usr"}
    with contextlib.suppress(AttributeError):
        dirs |= set(site.getsitepackages()) | {site.getusersitepackages()}
    return tuple(os.path.normpath(d) + os.sep for d in dirs if d)


def _mesh_companions(path) -> set[str]:
    """A mesh file and the files beside it with its stem (twins, .mtl), which loading may read."""
    p = Path(os.path.normpath(os.path.abspath(path)))
    if not p.parent.is_dir():
        return set()
    return {str(q) for q in p.parent.iterdir() if q.is_file() and q.stem == p.stem}


def _paths_in(obj, out: set, depth: int = 0) -> None:
    """Every pathlib.Path value in a (nested) dataclass of the scene model."""
    import dataclasses
    if depth > 6:
        return
    if isinstance(obj, Path):
        out.add(obj)
    elif isinstance(obj, (tuple, list)):
        for x in obj:
            _paths_in(x, out, depth + 1)
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            _paths_in(getattr(obj, f.name), out, depth + 1)


def collect_inputs(path: Path, resolver, duration: float | None, strict: bool) -> dict[str, bytes]:
    """{absolute normalized path: bytes} of what a run of `path` reads: every file opened while
    the scenario, scene and robots load (scenario, scene, xacros and their includes, gains YAML,
    package manifests) plus the meshes the robots and the scene name (with their same-stem
    twins and material files). Installation files (Python, site-packages, uwscene) excluded."""
    from uwscene.simulation import check_scenario, load_run_inputs

    quiet = Diagnostics(strict=strict)
    with _recording_opens() as opened:
        scenario, scene, robots, _ = load_run_inputs(path, resolver, quiet, duration)
        check_scenario(scenario, robots, quiet)
    files = set(opened)
    for robot in robots.values():
        for lk in robot.links:
            for g in (*lk.visuals, *lk.collisions):
                if g.kind == "mesh" and g.filename and os.path.isfile(g.filename):
                    files |= _mesh_companions(g.filename)
                if g.material is not None and g.material.texture and os.path.isfile(g.material.texture):
                    files.add(os.path.normpath(g.material.texture))
    named: set = set()
    _paths_in(scene, named)
    for p in named:
        if p.is_file():
            files |= _mesh_companions(p)
    skip = _not_inputs()
    keep = sorted(f for f in files if os.path.isfile(f) and not f.startswith(skip)
                  and not f.endswith((".py", ".pyc", ".so")))
    out = {}
    for f in keep:
        with writing(f):     # an input that vanished meanwhile: one line, not a traceback
            out[f] = Path(f).read_bytes()
    return out


def fingerprint(files: dict[str, bytes]) -> str:
    """sha256 over each input's path and content, and the uwscene version."""
    from uwscene import __version__
    h = hashlib.sha256(f"uwscene {__version__}\n".encode())
    for name in sorted(files):
        h.update(f"{name}\n{hashlib.sha256(files[name]).hexdigest()}\n".encode())
    return h.hexdigest()


def _relocate(p, base: str, new_base: Path) -> Path:
    """`p` moved from under `base` to under `new_base` (unchanged when it is not under base)."""
    q = os.path.normpath(os.path.abspath(p))
    if base == os.sep or q == base or q.startswith(base + os.sep):
        return new_base / os.path.relpath(q, base)
    return Path(p)


# --------------------------------------------------------------------------------------------
# One run
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunSpec:
    """Run `index`: grid combination index // samples, Monte-Carlo sample index % samples;
    `params` maps every swept key to this run's value."""
    index: int
    name: str                       # run_000, run_001, ...
    params: dict
    sample: int | None = None


@dataclass(frozen=True)
class SweepJob:
    """What every run shares: the scenario file, the duration override, how to resolve files,
    and `base`, the folder the shipped inputs are relative to (None: not shipped)."""
    scenario: Path
    duration: float | None = None
    resolver: object = None          # uwscene.resolve.Resolver (picklable: paths and the env)
    strict: bool = False
    base: str | None = None

    def relocated(self, folder: Path) -> "SweepJob":
        """This job with its inputs unpacked under `folder` (the scenario and the resolver's
        folders moved from under `base`)."""
        res = self.resolver
        if res is not None:
            res = res.with_scene_dir(_relocate(res.scene_dir, self.base, folder)) if res.scene_dir \
                else res.with_scene_dir(folder)
            res.data_paths = tuple(_relocate(p, self.base, folder) for p in res.data_paths)
            res.package_paths = tuple(_relocate(p, self.base, folder) for p in res.package_paths)
            res._pkg_cache = {}
        return replace(self, scenario=_relocate(self.scenario, self.base, folder), resolver=res, base=None)


@dataclass
class RunResult:
    """One run of a sweep. status: ok | failed (exit_code 2 bad input, 3 simulation error, None a
    crashed worker) | interrupted (partial records kept) | cancelled (not run or not finished).
    success: the scenario's <success> criterion on the log (None without one); wall_time: the
    whole run (loading, stepping, writing records), s; real_time_factor: run.json's (simulated
    time over stepping time); metrics: `summary_metrics` of its log.csv; node: where a Ray task
    ran (host, cwd, its inputs' folder, whether the driver's scenario path existed there)."""
    index: int
    name: str
    params: dict
    status: str = "cancelled"
    exit_code: int | None = None
    error: str | None = None
    wall_time: float | None = None
    sim_time: float | None = None
    real_time_factor: float | None = None
    success: bool | None = None
    metrics: dict = field(default_factory=dict)
    outdir: Path | None = None
    node: dict | None = None
    resumed: bool = False

    def to_json(self) -> dict:
        return {"run": self.name, "index": self.index, "dir": self.name if self.outdir is not None else None,
                "params": {k: list(v) if isinstance(v, tuple) else v for k, v in self.params.items()},
                "status": self.status, "exit_code": self.exit_code, "error": self.error,
                "success": self.success, "wall_time": self.wall_time, "sim_time": self.sim_time,
                "real_time_factor": self.real_time_factor, "metrics": self.metrics, "node": self.node}

    @classmethod
    def from_json(cls, d: dict, outdir: Path) -> "RunResult":
        params = {k: tuple(v) if isinstance(v, list) else v for k, v in d["params"].items()}
        return cls(d["index"], d["run"], params, d["status"], d["exit_code"], d["error"], d["wall_time"],
                   d["sim_time"], d["real_time_factor"], d["success"], d["metrics"],
                   outdir / d["run"] if d["dir"] else None, d.get("node"), resumed=True)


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


def _model_params(params: dict) -> dict:
    return {k: v for k, v in params.items() if k not in (SEED_KEY, CURRENT_KEY)}


def execute_run(job: SweepJob, spec: RunSpec, run_dir: Path) -> RunResult:
    """Run one combination into `run_dir` (replaced as a whole) through `simulation.run`, the
    `uwscene run` code path, with the run's keys applied by uwscene.overrides. Never raises for
    a failing run: SceneError or ValueError -> status failed, exit 2; SimulationError -> failed,
    exit 3 (records up to the failing step kept, run.json "error", when there were any); Ctrl-C
    while stepping -> interrupted, records kept. OutputError (disk full mid-run) is raised."""
    from uwscene import simulation
    from uwscene.overrides import apply_overrides

    t0 = _time.perf_counter()
    res = RunResult(spec.index, spec.name, dict(spec.params))
    model = _model_params(spec.params)
    prepare = (lambda sc, robots: apply_overrides(sc, robots, model)) if model else None
    options = simulation.RunOptions(duration=job.duration, current=spec.params.get(CURRENT_KEY),
                                    seed=spec.params.get(SEED_KEY), progress=False)
    diag = Diagnostics(strict=job.strict)     # warnings go to run.json; the driver echoed them once
    try:
        s = simulation.run(job.scenario, run_dir, options, job.resolver, diag, prepare=prepare)
    except (SceneError, ValueError) as e:
        res.status, res.exit_code, res.error = "failed", int(ExitCode.BAD_INPUT), str(e)
    except SimulationError as e:
        res.status, res.exit_code, res.error = "failed", int(ExitCode.SIMULATION), str(e)
    else:
        if s.exit_code == ExitCode.BAD_INPUT:           # an output failed mid-run: not the run's fault
            shutil.rmtree(s.kept, ignore_errors=True)
            raise OutputError(run_dir, s.error)
        res.exit_code, res.error, res.sim_time = int(s.exit_code), s.error, s.sim_time
        res.status = {ExitCode.OK: "ok", ExitCode.INTERRUPTED: "interrupted"}.get(s.exit_code, "failed")
        info = json.loads((run_dir / "run.json").read_text())
        res.real_time_factor, res.success = info["real_time_factor"], info.get("success")
        res.metrics = summary_metrics(run_dir / "log.csv")
        res.outdir = run_dir
    res.wall_time = _time.perf_counter() - t0
    return res


def _files_of(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def execute_run_packed(job: SweepJob, spec: RunSpec, inputs: dict[str, bytes] | None = None
                       ) -> tuple[RunResult, dict[str, bytes]]:
    """The Ray task: unpack `inputs` ({path under job.base: bytes}, when given) into a folder of
    its own, `execute_run` into a temp dir there, and return the result and the run's files
    {relative path: bytes} (OUTDIR need not be reachable from the worker)."""
    tmp = Path(tempfile.mkdtemp(prefix="uwscene-task-"))
    original = job.scenario
    try:
        if inputs is not None:
            folder = tmp / "inputs"
            for name, data in inputs.items():
                p = _relocate(name, job.base, folder)
                p.parent.mkdir(parents=True, exist_ok=True)
                p.write_bytes(data)
            job = job.relocated(folder)
        run_dir = tmp / "out" / spec.name
        res = execute_run(job, spec, run_dir)
        res.node = {"host": socket.gethostname(), "cwd": os.getcwd(), "inputs": str(tmp / "inputs")
                    if inputs is not None else None, "source_visible": original.exists()}
        if res.outdir is None:
            return res, {}
        return res, _files_of(run_dir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# --------------------------------------------------------------------------------------------
# Backends: each calls done(result) as a run ends (False stops the sweep)
# --------------------------------------------------------------------------------------------
def _run_local(job: SweepJob, specs: list[RunSpec], outdir: Path, done: Callable[[RunResult], bool]) -> int:
    """Runs one after the other in this process, each installed into OUTDIR/run_k by
    simulation.run itself; returns the number of workers (1)."""
    for spec in specs:
        if not done(execute_run(job, spec, outdir / spec.name)):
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


def _run_ray(ray, job: SweepJob, specs: list[RunSpec], outdir: Path, done: Callable[[RunResult], bool],
             workers: int | None, inputs: dict[str, bytes], resources: dict | None,
             on_packed: Callable[[], None] | None) -> int:
    """Runs as Ray tasks, at most `workers` in flight, the inputs' bytes put in the object store
    once (then `on_packed()`); `resources` (e.g. {"far": 1}) pins the tasks to nodes that have
    them. Each returned run is installed atomically as OUTDIR/run_k. Returns `workers`
    (default: the cluster's CPUs)."""
    if workers is None:
        workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
    task = ray.remote(num_cpus=1, max_retries=0)(execute_run_packed)
    if resources:
        task = task.options(resources=dict(resources))
    inputs_ref = ray.put(inputs)
    if on_packed is not None:
        on_packed()
    queue, pending = list(specs), {}

    def submit() -> None:
        if queue:
            spec = queue.pop(0)
            pending[task.remote(job, spec, inputs_ref)] = spec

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
            res.outdir = None
            if files:
                final = outdir / spec.name
                tmp = make_staging(final, "tmp")
                try:
                    for rel, data in files.items():
                        p = tmp / rel
                        with writing(final / rel):
                            p.parent.mkdir(parents=True, exist_ok=True)
                            p.write_bytes(data)
                except BaseException:
                    shutil.rmtree(tmp, ignore_errors=True)
                    raise
                install(tmp, final)
                res.outdir = final
            if not done(res):
                break
            submit()
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
    return workers


# --------------------------------------------------------------------------------------------
# The sweep: streaming records, resume, summaries
# --------------------------------------------------------------------------------------------
def _describe(params: dict) -> str:
    return " ".join(f"{k}={','.join(f'{x:g}' for x in v) if isinstance(v, tuple) else f'{v:g}'}"
                    for k, v in params.items())


class _Progress:
    """On a terminal, one line per finished run: `[k/N] run_k PARAMS: status ... | ETA S s`
    (remaining runs at the mean pace of the runs this invocation ran); silent otherwise."""

    def __init__(self, total: int, stream=None, done: int = 0):
        self.stream = stream if stream is not None else sys.stdout
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.total, self.count, self.start_count = total, done, done
        self.t0 = _time.perf_counter()

    def eta(self) -> float:
        ran = self.count - self.start_count
        return (_time.perf_counter() - self.t0) / ran * (self.total - self.count) if ran else math.inf

    def run_done(self, r: RunResult) -> None:
        self.count += 1
        if not self.enabled:
            return
        what = r.status if r.error is None else f"{r.status} (exit {r.exit_code}): {r.error}"
        speed = f", {r.sim_time:.2f} s simulated in {r.wall_time:.1f} s" if r.sim_time and r.wall_time else ""
        params = f" {_describe(r.params)}" if r.params else ""
        bar = "#" * int(20 * self.count / max(self.total, 1))
        self.stream.write(f"[{self.count}/{self.total}] {r.name}{params}: {what}{speed} "
                          f"| [{bar:<20}] ETA {self.eta():.0f} s\n")
        self.stream.flush()


TIMING_COLUMNS = ("wall_time", "real_time_factor")


class _SweepCsv:
    """sweep.csv, streamed: a row appended as each run ends (the header grows, and the file is
    rewritten, only when a run brings metric columns not seen before); `finish` rewrites it
    sorted by run. Timing columns last, so that cut off they leave a reproducible table."""

    def __init__(self, path: Path, param_keys: list[str]):
        self.path, self.param_keys = path, param_keys
        self.metrics: list[str] = []
        self.rows: list[RunResult] = []

    def _header(self) -> list[str]:
        pcols: list[str] = []
        for k in self.param_keys:
            pcols += [f"{k}.{a}" for a in "xyz"] if k == CURRENT_KEY else [k]
        return ["run", "status", "exit_code", "success", *pcols, "sim_time", *self.metrics, "error",
                *TIMING_COLUMNS]

    def _cells(self, r: RunResult) -> list:
        pvals = []
        for k in self.param_keys:
            v = r.params.get(k)
            pvals += list(v) if k == CURRENT_KEY else [v]
        cells = [r.name, r.status, r.exit_code, r.success, *pvals, r.sim_time,
                 *(r.metrics.get(c) for c in self.metrics), r.error, r.wall_time, r.real_time_factor]
        return ["" if c is None else repr(c) if isinstance(c, float) else c for c in cells]

    def _rewrite(self, rows: list[RunResult]) -> None:
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        with writing(self.path):
            with open(tmp, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(self._header())
                w.writerows(self._cells(r) for r in rows)
            os.replace(tmp, self.path)

    def add(self, r: RunResult) -> None:
        self.rows.append(r)
        new = [k for k in r.metrics if k not in self.metrics]
        if new or not self.path.exists():
            self.metrics += new
            self._rewrite(self.rows)
            return
        with writing(self.path):
            with open(self.path, "a", newline="") as f:
                csv.writer(f).writerow(self._cells(r))

    def finish(self, ordered: list[RunResult]) -> None:
        """Rewrite the table as `ordered` (later rows are appended to these)."""
        for r in ordered:
            self.metrics += [k for k in r.metrics if k not in self.metrics]
        self.rows = list(ordered)
        self._rewrite(self.rows)


def _run_key(spec: RunSpec, inputs_key: str, duration: float | None, strict: bool) -> str:
    params = {k: list(v) if isinstance(v, tuple) else v for k, v in spec.params.items()}
    return json.dumps({"params": params, "inputs": inputs_key, "duration": duration, "strict": strict},
                      sort_keys=True)


def _resumable(outdir: Path, spec: RunSpec, key: str) -> RunResult | None:
    """The recorded result of run `spec` in OUTDIR when its sweep_run.json has this key and it
    finished (ok or failed), else None."""
    try:
        d = json.loads((outdir / spec.name / RUN_FILE).read_text())
        if d["key"] == key and d["result"]["status"] in ("ok", "failed"):
            return RunResult.from_json(d["result"], outdir)
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return None


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with writing(path):
        tmp.write_text(json.dumps(data, indent=2) + "\n")
        os.replace(tmp, path)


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


def _check_keys(scenario, robots, diag, grid: dict, samples: dict) -> set[str]:
    """Every swept key checked against the robots (uwscene.overrides), with each grid value (a
    gain also applied to throw-away controllers) and, for a sampled key, its distribution's
    centre (normal) or upper bound (uniform); returns the sampled keys drawn truncated at zero."""
    from uwscene.scenario import GainsCommand, TimedCommands
    from uwscene.simulation import check_scenario

    extra = (SEED_KEY, f"{CURRENT_KEY} (--seeds, --current)")
    truncated = set()
    for key in [*grid, *samples]:
        if key in (SEED_KEY, CURRENT_KEY):
            if key in samples:
                raise _bad(f"'{key}' cannot be sampled (sweep it with --seeds / --current)")
            continue
        k = parse_key(key, robots, extra)
        values = grid.get(key, [])
        if key in samples:
            d = samples[key]
            probe = d.a if d.kind == "normal" else d.b
            if k.positive and probe <= 0:
                raise _bad(f"--sample {key}={d}: {key} is >= 0 and this distribution's "
                           f"{'upper bound' if d.kind == 'uniform' else 'mean'} is not > 0")
            if k.positive:
                truncated.add(key)
            values = [probe]
        for v in values:
            try:
                check_value(k, v)
            except ValueError as e:
                raise _bad(str(e)) from None
            if isinstance(k, GainKey):
                cmd = GainsCommand(k.vehicle, k.target, k.loop, line=0, **{k.gain: v})
                try:
                    check_scenario(replace(scenario, timeline=(TimedCommands(0.0, None, (cmd,)),)), robots, diag)
                except SceneError as e:
                    raise _bad(f"'{key}={v:g}': {e.message}") from None
    return truncated


def sweep(scenario_path: str | Path, grid: dict, outdir: str | Path, *, samples: dict | None = None,
          n_samples: int | None = None, sample_seed: int = 0, workers: int | None = None,
          backend: str = "ray", duration: float | None = None, data_paths: Sequence = (),
          package_paths: Sequence = (), strict: bool = False, resolver=None,
          diag: Diagnostics | None = None, progress_stream=None, resources: dict | None = None,
          on_packed: Callable[[], None] | None = None) -> list[RunResult]:
    """Run the scenario (or scene) once per run of `grid` x `n_samples` and write OUTDIR in
    place: run_000/ ..., sweep.csv, sweep.json, plots/.

    grid: see `normalize_grid`, e.g. {"seed": [0, 1], "current": [(0, 0.1, 0)],
    "g500.z.position.p": [80, 120], "g500.base_link.compensation": [1.0, 1.02]}; samples:
    {key: Distribution} drawn `n_samples` times (default 1 when samples are given) from
    `sample_seed` (`draw_samples`; keys of positive quantities truncated at zero, with a
    warning when that matters). `seed` and `current` act as `uwscene run --seed/--current`; the
    other keys are uwscene.overrides' (a gain from t = 0, replacing the gains YAML's value; a
    physical parameter replacing the robot file's). Files are found through `resolver`
    (uwscene.resolve.Resolver; by default the scenario's folder, `data_paths` and
    `package_paths`), which every run uses too.

    backend 'ray' (falls back to 'local' with a warning when ray is not importable) or 'local'
    (in this process, one after the other); workers: Ray tasks in flight (default: the CPUs of
    the local cluster, or of the RAY_ADDRESS cluster); resources: Ray custom resources every
    task needs (pins the runs to nodes that have them); on_packed(): called once the inputs'
    bytes are in Ray's object store (the driver's files are no longer needed). Bad input
    raises SceneError before anything is written. A failing run is recorded (status 'failed')
    and the sweep goes on. Finished runs already in OUTDIR with the same parameters and inputs
    are kept, not run again (RunResult.resumed). Ctrl-C (or SIGTERM) stops the sweep: the
    finished runs stay, the others have status 'cancelled' (or 'interrupted' for a local run
    stopped mid-way, records kept). An output that cannot be written stops the sweep with
    OutputError; the runs installed before it stay.
    """
    from uwscene.resolve import Resolver
    from uwscene.simulation import check_scenario, load_run_inputs

    diag = diag if diag is not None else Diagnostics(strict=strict)
    path, outdir = Path(scenario_path), Path(outdir)
    samples = dict(samples or {})
    if backend not in BACKENDS:
        raise _bad(f"backend '{backend}' is not valid (valid: {', '.join(BACKENDS)})")
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers or workers < 1):
        raise _bad(f"workers={workers!r} must be an integer >= 1")
    if duration is not None and not (isinstance(duration, (int, float)) and 0 < duration < math.inf):
        raise _bad(f"duration={duration!r} must be a positive number of seconds")
    if n_samples is None:
        n_samples = 1
    if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 1:
        raise _bad(f"samples={n_samples!r} must be an integer >= 1")
    if n_samples > 1 and not samples:
        raise _bad(f"--samples {n_samples} without --sample KEY=...: nothing to draw")
    if isinstance(sample_seed, bool) or int(sample_seed) != sample_seed or sample_seed < 0:
        raise _bad(f"sample_seed={sample_seed!r} must be an integer >= 0")
    for key, d in samples.items():
        if not isinstance(d, Distribution):
            raise _bad(f"samples['{key}'] must be a Distribution (parse_sample)")
        if key in grid:
            raise _bad(f"'{key}' is both a grid key and a sampled key (give it once)")
    grid = normalize_grid(grid)
    if resolver is None:
        resolver = Resolver(path.parent, data_paths, package_paths)
    # validate everything once, here, so bad input fails before any run or file exists
    scenario, _scene, robots, _res = load_run_inputs(path, resolver, diag, duration)
    check_scenario(scenario, robots, diag)
    truncated = _check_keys(scenario, robots, diag, grid, samples)
    for key in truncated:
        if samples[key].reaches_below_zero():
            print(f"uwscene sweep: warning: --sample {key}={samples[key]} reaches below zero: drawn "
                  "truncated at zero (it is >= 0)", file=sys.stderr)
    ray, ray_started = None, False
    if backend == "ray":
        try:
            import ray
        except ImportError:
            print("uwscene sweep: warning: ray is not installed (pip install 'uwscene[sweep]'): "
                  "running the runs one after the other (--backend local)", file=sys.stderr)
            backend = "local"

    try:
        draws = draw_samples(samples, n_samples, int(sample_seed), truncated) if samples else [{}]
    except ValueError as e:          # a truncated normal almost wholly below zero
        raise _bad(f"--sample: {e}") from None
    combos = [dict(c, **d) for c in expand_grid(grid) for d in draws]
    width = max(3, len(str(len(combos) - 1)))
    specs = [RunSpec(i, f"run_{i:0{width}d}", p, i % n_samples if samples else None)
             for i, p in enumerate(combos)]
    # workers run in their raylet's folder, not this one: the job names files by absolute paths
    # (the resolver's folders are absolute once it is built)
    abspath = Path(os.path.normpath(os.path.abspath(path)))
    inputs = collect_inputs(abspath, resolver, duration, strict)
    inputs_key = fingerprint(inputs)
    base = os.path.commonpath([*inputs, str(abspath)]) if inputs else str(abspath.parent)
    job = SweepJob(abspath, duration, resolver, strict, base if backend == "ray" else None)
    keys = {s.index: _run_key(s, inputs_key, duration, strict) for s in specs}

    # OUTDIR in place: keep the finished runs that match, clear any other run folder of ours
    blocker = outdir if os.path.lexists(outdir) and not outdir.is_dir() else None
    if blocker is not None:
        raise OutputError(outdir, "it exists and is not a folder (expected a folder or a new name)")
    make_parent(outdir)              # a regular file on the way is named
    with writing(outdir):
        outdir.mkdir(exist_ok=True)
    results = {s.index: RunResult(s.index, s.name, dict(s.params)) for s in specs}
    todo = []
    for s in specs:
        old = _resumable(outdir, s, keys[s.index])
        if old is not None:
            results[s.index] = old
        else:
            todo.append(s)
            if os.path.lexists(outdir / s.name):
                with writing(outdir / s.name):
                    shutil.rmtree(outdir / s.name)
    table = _SweepCsv(outdir / "sweep.csv", list(grid) + list(samples))
    table.finish([results[s.index] for s in specs if s.index not in {t.index for t in todo}])
    progress = _Progress(len(specs), progress_stream, done=len(specs) - len(todo))
    t0 = _time.perf_counter()
    interrupted = False

    def done(r: RunResult) -> bool:
        results[r.index] = r
        if r.outdir is not None:
            _write_json(r.outdir / RUN_FILE, {"key": keys[r.index], "result": r.to_json()})
        table.add(r)
        progress.run_done(r)
        return r.status != "interrupted"

    with _TermAsInterrupt():
        try:
            if todo and backend == "local":
                workers = _run_local(job, todo, outdir, done)
            elif todo:
                ray, ray_started = start_ray(workers)   # a SceneError here leaves the runs as they were
                workers = _run_ray(ray, job, todo, outdir, done, workers, inputs, resources, on_packed)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            if ray_started:
                ray.shutdown()
    interrupted = interrupted or any(r.status == "interrupted" for r in results.values())
    ordered = [results[s.index] for s in specs]
    table.finish(ordered)
    header = {"scenario": str(path), "backend": backend, "workers": workers,
              "duration": duration if duration is not None else scenario.duration,
              "grid": {k: [list(v) if isinstance(v, tuple) else v for v in vals] for k, vals in grid.items()},
              "samples": {k: str(d) for k, d in samples.items()}, "n_samples": n_samples if samples else None,
              "sample_seed": int(sample_seed) if samples else None, "inputs": sorted(inputs),
              "inputs_sha256": inputs_key, "runs_total": len(specs),
              "runs_ok": sum(r.status == "ok" for r in ordered),
              "runs_resumed": sum(r.resumed for r in ordered),
              "runs_success": sum(r.success is True for r in ordered) if scenario.success else None,
              "wall_time": _time.perf_counter() - t0, "interrupted": interrupted}
    _write_json(outdir / "sweep.json", dict(header, runs=[r.to_json() for r in ordered]))
    if scenario.success:
        _success_plots(outdir / "plots", ordered, list(grid) + list(samples))
    return ordered


def _success_plots(plots_dir: Path, results: list[RunResult], keys: list[str]) -> None:
    from uwscene.plots import write_success_plots
    rows = [(r.params, r.success) for r in results if r.success is not None]
    if rows:
        write_success_plots(rows, keys, plots_dir)
