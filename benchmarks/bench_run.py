"""The demo run (scenes/blackbox_recovery.scenario.xml, 1 kHz physics, 100 Hz control, 30 Hz logs,
no frames) against its baseline: the DART world's own step time inside the same run (the
world's step() timed around each call), so the ratio is what control, timeline and records add.

Goal (issue 6): the whole run, control and logging included, at >= 12x real time.
Prints, as its last line:
  bench_run: rtf=... rtf_no_records=... physics_rtf=... loop_over_physics=... record_ms_per_row=...
Medians over REPEATS runs of SIM_SECONDS simulated seconds from the start of the scenario (the
approach, the hook on the seabed with contacts, the swing).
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
REPEATS = 5


def run(records: bool) -> tuple[float, float, int, float]:
    """(wall seconds of the loop, seconds inside PhysicsWorld.step, rows written, CPU seconds of
    the loop: on this shared machine CPU time is the steadier measure)."""
    with tempfile.TemporaryDirectory() as d:
        sim = Simulation.from_file(SCENARIO, Path(d) / "out" if records else None, duration=SIM_SECONDS,
                                   plots=False)
        step = sim.world.step
        spent = [0.0]

        def timed(n: int = 1) -> None:
            t = time.perf_counter()
            step(n)
            spent[0] += time.perf_counter() - t

        sim.world.step = timed
        t0, c0 = time.perf_counter(), time.process_time()
        sim.run()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        rows = sim.recorder.rows if sim.recorder is not None else 0
        sim.close()
    return wall, spent[0], rows, cpu


def main() -> None:
    full = [run(True) for _ in range(REPEATS)]
    norec = [run(False) for _ in range(REPEATS)]
    w_full = statistics.median(r[0] for r in full)
    w_phys = statistics.median(r[1] for r in full)
    w_norec = statistics.median(r[0] for r in norec)
    c_full = statistics.median(r[3] for r in full)
    rows = full[0][2]
    print(f"full run   : {w_full:.3f} s for {SIM_SECONDS:g} s simulated ({rows} rows), "
          f"{w_phys:.3f} s of it in the DART world's step")
    print(f"no records : {w_norec:.3f} s")
    print(f"bench_run: rtf={SIM_SECONDS / w_full:.2f} rtf_cpu={SIM_SECONDS / c_full:.2f} "
          f"rtf_no_records={SIM_SECONDS / w_norec:.2f} "
          f"physics_rtf={SIM_SECONDS / w_phys:.2f} loop_over_physics={w_full / w_phys:.2f} "
          f"record_ms_per_row={(w_full - w_norec) / max(rows, 1) * 1e3:.3f}")


if __name__ == "__main__":
    main()
