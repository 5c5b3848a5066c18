"""The demo run (scenes/blackbox_recovery.scenario.xml, 1 kHz physics, 100 Hz control, 30 Hz logs,
no frames) against its baseline: the same world stepped bare for the same number of steps.

Goal (issue 6): the whole run, control and logging included, at >= 12x real time.
Prints, as its last line:
  bench_run: rtf=... rtf_no_records=... bare_rtf=... loop_over_bare=... record_ms_per_row=...
Medians over REPEATS runs of SIM_SECONDS simulated seconds (the first 20 s of the scenario: the
approach with contacts and the hook on the seabed).
"""
from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from uwscene.scenario import Simulation  # noqa: E402

SCENARIO = ROOT / "scenes" / "blackbox_recovery.scenario.xml"
SIM_SECONDS = 20.0
REPEATS = 3


def run(records: bool) -> tuple[float, float]:
    """(wall seconds of the loop, rows written)."""
    with tempfile.TemporaryDirectory() as d:
        sim = Simulation.from_file(SCENARIO, Path(d) / "out" if records else None, duration=SIM_SECONDS,
                                   plots=False)
        t0 = time.perf_counter()
        sim.run()
        wall = time.perf_counter() - t0
        rows = sim.recorder.rows if sim.recorder is not None else 0
        sim.close()
    return wall, rows


def bare() -> float:
    """The same world, no control, no logging: step() in the chunks the loop uses (10 steps)."""
    sim = Simulation.from_file(SCENARIO, None, duration=SIM_SECONDS)
    n = round(SIM_SECONDS * sim.rate)
    t0 = time.perf_counter()
    for _ in range(n // 10):
        sim.world.step(10)
    wall = time.perf_counter() - t0
    sim.close()
    return wall


def main() -> None:
    full = [run(True) for _ in range(REPEATS)]
    norec = [run(False)[0] for _ in range(REPEATS)]
    bares = [bare() for _ in range(REPEATS)]
    w_full = statistics.median(w for w, _ in full)
    w_norec = statistics.median(norec)
    w_bare = statistics.median(bares)
    rows = full[0][1]
    print(f"full run   : {w_full:.3f} s for {SIM_SECONDS:g} s simulated ({rows} rows)")
    print(f"no records : {w_norec:.3f} s")
    print(f"bare DART  : {w_bare:.3f} s")
    print(f"bench_run: rtf={SIM_SECONDS / w_full:.2f} rtf_no_records={SIM_SECONDS / w_norec:.2f} "
          f"bare_rtf={SIM_SECONDS / w_bare:.2f} loop_over_bare={w_full / w_bare:.2f} "
          f"record_ms_per_row={(w_full - w_norec) / max(rows, 1) * 1e3:.3f}")


if __name__ == "__main__":
    main()
