#!/usr/bin/env python3
"""How often does the black-box recovery succeed when the g500's hydrodynamics are poorly known
(the paper's section 2.1)? A Monte-Carlo sweep of scenes/blackbox_recovery.scenario.xml over
the vehicle's buoyancy compensation and its linear damping, with uwscene's Python API, on Ray
when it is installed.

Success is the scenario's own <success> criterion (the box carried at least 1 m above where it
lay during the last 5 s). It prints each run's draws and outcome, then the success rate with its
Wilson 95 % interval; OUTDIR/plots/success_vs_KEY.png has the rate per decile of each
parameter. The same --sample-seed gives the same draws and the same sweep.csv (timing columns
aside); re-running into the same OUTDIR skips the runs already done.

    .venv/bin/python examples/sweep_mc.py [OUTDIR] [--samples 16] [--sample-seed 0] [--workers 2]
        [--backend ray|local] [--duration S]

The equivalent command line:

    uwscene sweep scenes/blackbox_recovery.scenario.xml -o out/sweep_mc --samples 16 \\
        --sample g500.base_link.compensation=normal:1.01:0.02 \\
        --sample g500.base_link.damping.linear.x=uniform:30:120 \\
        --sample g500.base_link.damping.linear.z=uniform:50:200 --workers 2
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:        # run as a script from a checkout
    sys.path.insert(0, str(ROOT))

from uwscene.plots import wilson_interval  # noqa: E402
from uwscene.sweep import Distribution, sweep  # noqa: E402

SCENARIO = ROOT / "scenes" / "blackbox_recovery.scenario.xml"
# the robot file's values: compensation 1.01, linear damping x 60, z 100 (robots/g500/g500.macro.xacro)
SAMPLES = {
    "g500.base_link.compensation": Distribution("normal", 1.01, 0.02),
    "g500.base_link.damping.linear.x": Distribution("uniform", 30.0, 120.0),
    "g500.base_link.damping.linear.z": Distribution("uniform", 50.0, 200.0),
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("outdir", nargs="?", default="out/sweep_mc")
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--sample-seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--backend", choices=("ray", "local"), default="ray")
    ap.add_argument("--duration", type=float, default=None, help="s (default: the scenario's 40 s)")
    a = ap.parse_args()
    results = sweep(SCENARIO, {}, a.outdir, samples=SAMPLES, n_samples=a.samples, sample_seed=a.sample_seed,
                    backend=a.backend, workers=a.workers, duration=a.duration)
    keys = list(SAMPLES)
    lines = ["run      " + "  ".join(f"{k.split('.', 1)[1]:>28}" for k in keys) + "  status  success  box z (m)"]
    for r in results:
        z = r.metrics.get("blackbox.final.z")
        lines.append(f"{r.name}  " + "  ".join(f"{r.params[k]:28.4f}" for k in keys)
                     + f"  {r.status:<6}  {str(r.success):<7}  {z if z is not None else float('nan'):9.3f}")
    judged = [r for r in results if r.success is not None]
    ok = sum(r.success for r in judged)
    lo, hi = wilson_interval(ok, len(judged))
    lines.append(f"success: {ok} of {len(judged)} runs ({ok / max(len(judged), 1):.0%}), Wilson 95 % interval "
                 f"{lo:.0%} to {hi:.0%}; sample seed {a.sample_seed}; plots in {a.outdir}/plots/")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    (Path(a.outdir) / "summary.txt").write_text(text)
    return 0 if all(r.status == "ok" for r in results) else 3


if __name__ == "__main__":
    sys.exit(main())
