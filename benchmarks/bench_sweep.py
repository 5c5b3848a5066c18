"""A sweep of RUNS runs of the demo scenario (scenes/blackbox_recovery.scenario.xml, SIM_SECONDS
simulated seconds each, records and plots written as `uwscene sweep` writes them) one after the
other in this process (`--backend local`, the baseline) against Ray tasks on WORKERS workers.

Each run loads the scene and robots, steps and writes its records, so a run's cost is the whole
`uwscene run` cost; ideal speedup = WORKERS on an otherwise idle machine with >= WORKERS cores.
The local Ray cluster is started once (ray_init_s, not in ray_s); the first Ray sweep is timed
separately (ray_cold_s: fresh worker processes import dartpy and load numba's cache) and
ray_s / sequential_s are medians over REPEATS sweeps, interleaved.

Then what a user of `uwscene sweep` waits for (`cli_speedup`): the whole CLI process, imports, Ray
start-up and cold workers included, for RUNS runs of the full demo (the scenario's 40 s; a shorter
`--cli-duration` is for checking the benchmark only), `--backend local` (`local_cli_s`) against
`--workers WORKERS` on a fresh local Ray cluster (`ray_cli_s`), medians of CLI_REPEATS
interleaved pairs. From those: runs per hour per worker of the full demo, whole process
(`runs_per_hour_per_worker`: --backend local, one worker; `ray_runs_per_hour_per_worker`: Ray,
over `workers`).

The task overhead (`local_overhead_ms`, `ray_overhead_ms`, `ray_minus_local_ms`): OVERHEAD_RUNS
runs of OVERHEAD_SIM_S simulated seconds (loading, records, plots: all but stepping) one at a
time, in this process and as Ray tasks on one worker (inputs shipped, unpacked, the run
folder's bytes returned and installed), ms per run, medians of `repeats`. benchmarks/report.py
extrapolates a 10,000-run sweep on a 64-core cluster from these keys. Prints, as its last line:
  bench_sweep: sequential_s=... ray_s=... speedup=... ray_cold_s=... ray_init_s=... runs=... workers=...
  duration_s=... local_cli_s=... ray_cli_s=... cli_speedup=... cli_runs=... cli_duration_s=...
  runs_per_hour_per_worker=... ray_runs_per_hour_per_worker=... local_overhead_ms=...
  ray_overhead_ms=... ray_minus_local_ms=...
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from common import timed_process, uwscene_command  # noqa: E402  (puts this checkout on the path)
from uwscene.sweep import start_ray, sweep  # noqa: E402

SCENARIO = ROOT / "scenes" / "blackbox_recovery.scenario.xml"
RUNS = 4
SIM_SECONDS = 5.0
WORKERS = 2
REPEATS = 3
CLI_REPEATS = 3
# four runs that differ: two currents x two seeds (the seed changes nothing with a constant
# current, which is fine: every run does the full work)
GRID = {"seed": [0, 1], "current": [(0.0, 0.1, 0.0), (0.1, 0.0, 0.0)]}
OVERHEAD_RUNS = 8
OVERHEAD_SIM_S = 0.01          # one control tick's worth of stepping: the rest is per-run overhead


def overhead_ms(backend: str) -> float:
    """ms per run of OVERHEAD_RUNS near-empty runs, one at a time (Ray: one task in flight)."""
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        results = sweep(SCENARIO, {"seed": list(range(OVERHEAD_RUNS))}, Path(d) / "sw", backend=backend,
                        workers=1, duration=OVERHEAD_SIM_S)
        wall = time.perf_counter() - t
    assert all(r.status == "ok" for r in results), [r.error for r in results]
    return 1000.0 * wall / OVERHEAD_RUNS


def timed_sweep(backend: str, workers: int, duration: float) -> float:
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        results = sweep(SCENARIO, GRID, Path(d) / "sw", backend=backend, workers=workers, duration=duration)
        wall = time.perf_counter() - t
    assert len(results) == RUNS and all(r.status == "ok" for r in results), [r.error for r in results]
    return wall


def timed_cli(backend: str, workers: int, duration: float | None) -> float:
    """Wall seconds of one whole `uwscene sweep` process over GRID (RUNS runs)."""
    seeds = ",".join(str(x) for x in GRID["seed"])
    currents = [",".join(repr(c) for c in cur) for cur in GRID["current"]]
    with tempfile.TemporaryDirectory() as d:
        cmd = uwscene_command() + ["sweep", str(SCENARIO), "-o", str(Path(d) / "sw"), "--seeds", seeds,
                                   "--current", *currents, "--backend", backend]
        if backend == "ray":
            cmd += ["--workers", str(workers)]
        if duration is not None:
            cmd += ["--duration", repr(duration)]
        wall = timed_process(cmd, "bench_sweep")
        n = len(list((Path(d) / "sw").glob("run_*")))
    assert n == RUNS, f"uwscene sweep wrote {n} runs, not {RUNS}"
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=REPEATS)
    ap.add_argument("--duration", type=float, default=SIM_SECONDS)
    ap.add_argument("--workers", type=int, default=WORKERS)
    ap.add_argument("--cli-repeats", type=int, default=CLI_REPEATS)
    ap.add_argument("--cli-duration", type=float, default=None,
                    help="simulated s of each CLI run (default: the scenario's, as the goal says)")
    a = ap.parse_args()
    os.environ.pop("RAY_ADDRESS", None)          # always a fresh local cluster of `workers` CPUs
    t = time.perf_counter()
    ray, _ = start_ray(a.workers)
    init_s = time.perf_counter() - t
    try:
        cold = timed_sweep("ray", a.workers, a.duration)
        timed_sweep("local", 1, a.duration)      # warm this process's imports like the workers'
        seq, par, oh_local, oh_ray = [], [], [], []
        for _ in range(a.repeats):
            seq.append(timed_sweep("local", 1, a.duration))
            par.append(timed_sweep("ray", a.workers, a.duration))
            oh_local.append(overhead_ms("local"))
            oh_ray.append(overhead_ms("ray"))
    finally:
        ray.shutdown()
    loc_cli, ray_cli = [], []
    for _ in range(a.cli_repeats):               # after the shutdown: each CLI sweep starts its own cluster
        loc_cli.append(timed_cli("local", 1, a.cli_duration))
        ray_cli.append(timed_cli("ray", a.workers, a.cli_duration))
    lc, rc = statistics.median(loc_cli), statistics.median(ray_cli)
    cli_dur = a.cli_duration if a.cli_duration is not None else _scenario_duration()
    s, p = statistics.median(seq), statistics.median(par)
    print(f"sequential : {s:.2f} s for {RUNS} runs of {a.duration:g} s (all: {', '.join(f'{x:.2f}' for x in seq)})")
    print(f"ray x{a.workers}     : {p:.2f} s (all: {', '.join(f'{x:.2f}' for x in par)}); "
          f"cold {cold:.2f} s; ray.init {init_s:.2f} s")
    print(f"uwscene sweep, {RUNS} runs of {cli_dur:g} s, whole process: --backend local {lc:.2f} s "
          f"(all: {', '.join(f'{x:.2f}' for x in loc_cli)}); --workers {a.workers} {rc:.2f} s "
          f"(all: {', '.join(f'{x:.2f}' for x in ray_cli)})")
    ol, orr = statistics.median(oh_local), statistics.median(oh_ray)
    rphw, ray_rphw = 3600.0 * RUNS / lc, 3600.0 * RUNS / (rc * a.workers)
    print(f"task overhead ({OVERHEAD_RUNS} runs of {OVERHEAD_SIM_S:g} s, one at a time): local {ol:.0f} ms/run, "
          f"Ray {orr:.0f} ms/run")
    print(f"load average: {', '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} CPUs")
    print(f"bench_sweep: sequential_s={s:.2f} ray_s={p:.2f} speedup={s / p:.2f} ray_cold_s={cold:.2f} "
          f"ray_init_s={init_s:.2f} runs={RUNS} workers={a.workers} duration_s={a.duration:g} "
          f"local_cli_s={lc:.2f} ray_cli_s={rc:.2f} cli_speedup={lc / rc:.2f} cli_runs={RUNS} "
          f"cli_duration_s={cli_dur:g} runs_per_hour_per_worker={rphw:.1f} "
          f"ray_runs_per_hour_per_worker={ray_rphw:.1f} local_overhead_ms={ol:.0f} ray_overhead_ms={orr:.0f} "
          f"ray_minus_local_ms={orr - ol:.0f}")


def _scenario_duration() -> float:
    from uwscene.scenario import parse_scenario
    return parse_scenario(SCENARIO).duration


if __name__ == "__main__":
    main()
