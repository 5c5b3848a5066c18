#!/usr/bin/env python3
"""How strong a cross current does the paper's black-box recovery take? A sweep over the water
current (world frame, across the approach: +y) of scenes/blackbox_recovery.scenario.xml, with
uwscene's Python API, on Ray when it is installed.

For each current it prints the run's status, the largest body position error while in position
mode, the largest thruster load and where the box ended: lifted off the seabed (z above
LIFTED_Z) means the hook carried it. The same table goes to OUTDIR/summary.txt (docs/sweep_current.txt
is that file from a full run, the one the README quotes).

    .venv/bin/python examples/sweep_current.py [OUTDIR] [--backend ray|local] [--duration S]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:        # run as a script from a checkout
    sys.path.insert(0, str(ROOT))

from uwscene.scenario import parse_scenario  # noqa: E402
from uwscene.sweep import sweep  # noqa: E402

SCENARIO = ROOT / "scenes" / "blackbox_recovery.scenario.xml"
CURRENTS_Y = (0.0, 0.1, 0.2, 0.3)      # m/s
BOX_ON_SEABED_Z = -13.33               # the box's resting height in the scene (m)
LIFTED_Z = BOX_ON_SEABED_Z + 0.5


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("outdir", nargs="?", default="out/sweep_current")
    ap.add_argument("--backend", choices=("ray", "local"), default="ray")
    ap.add_argument("--duration", type=float, default=None, help="s (default: the scenario's 40 s)")
    a = ap.parse_args()
    results = sweep(SCENARIO, {"current": [(0.0, vy, 0.0) for vy in CURRENTS_Y]}, a.outdir,
                    backend=a.backend, duration=a.duration)
    lines = [f"{'current y':>9}  {'status':<9} {'max |err| xyz (m)':>18} {'max load %':>10} {'box z (m)':>9}  lifted"]
    lifted = 0
    for r in results:
        m = r.metrics
        err = max((m.get(f"g500.max_abs_err.{ax}") or 0.0) for ax in "xyz")
        box_z = m.get("blackbox.final.z")
        up = box_z is not None and box_z > LIFTED_Z
        lifted += up
        lines.append(f"{r.params['current'][1]:9.2f}  {r.status:<9} {err:18.3f} "
                     f"{m.get('g500.max_abs_thruster_load') or 0.0:10.1f} "
                     f"{box_z if box_z is not None else float('nan'):9.2f}  {'yes' if up else 'no'}")
    duration = a.duration if a.duration is not None else parse_scenario(SCENARIO).duration
    lines.append(f"lifted: box z > {LIFTED_Z:.2f} m at the end of {duration:g} s; {SCENARIO.name}, "
                 f"backend {a.backend}")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    (Path(a.outdir) / "summary.txt").write_text(text)
    print(f"records in {a.outdir}/run_*/ and {a.outdir}/sweep.csv; this table in {a.outdir}/summary.txt")
    return lifted


if __name__ == "__main__":
    main()
