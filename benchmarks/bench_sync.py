"""bench_sync: wall time of `uwscene sync` on the 10-entity scene vs the xacro command line tool.

Ours: one `uwscene sync scenes/sync_bench_10.xml -o TMP` process (start-up included), median
of RUNS. Baseline: what freefloating's uwsim_scene_to_gazebo_spawner.py spends in xacro alone,
one `.venv/bin/xacro FILE` process per vehicle's robot file (it shells out once per vehicle),
summed per run, median of RUNS. Goal: sync_s < 1 s. Last line:
`bench_sync: sync_s=... xacro_cli_s=... ratio=...` (ratio = sync_s / xacro_cli_s).
"""
from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENE = Path(sys.argv[1]).resolve() if len(sys.argv) > 1 else ROOT / "scenes" / "sync_bench_10.xml"
VENV_BIN = Path(sys.executable).parent
RUNS = 5
GOAL_S = 1.0


def _timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"bench_sync: {' '.join(cmd)} failed ({r.returncode}): {r.stderr.strip()}")
    return dt


def _vehicle_robot_files() -> list[Path]:
    sys.path.insert(0, str(ROOT))
    from uwscene.errors import Diagnostics
    from uwscene.resolve import Resolver
    from uwscene.scene import parse_scene
    r = Resolver(SCENE.parent, data_paths=[ROOT])
    scene = parse_scene(SCENE, r, Diagnostics())
    return [Path(v.source) for v in scene.vehicles]


def main() -> None:
    if not SCENE.is_file():
        raise SystemExit(f"bench_sync: {SCENE} missing")
    exe = VENV_BIN / "uwscene"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "uwscene.cli"]
    xacro = VENV_BIN / "xacro"
    robots = _vehicle_robot_files()
    n_ent = None
    sync_t, xacro_t = [], []
    with tempfile.TemporaryDirectory() as td:
        for i in range(RUNS):
            sync_t.append(_timed(cmd + ["sync", str(SCENE), "-o", str(Path(td) / "out"),
                                        "--data-path", str(ROOT)]))
            xacro_t.append(sum(_timed([str(xacro), str(f)]) for f in robots))
        import json
        n_ent = len(json.loads((Path(td) / "out" / "spawn.json").read_text())["entities"])
    s, x = statistics.median(sync_t), statistics.median(xacro_t)
    print(f"entities: {n_ent}, vehicles (xacro processes per run): {len(robots)}, runs: {RUNS}")
    print(f"uwscene sync runs (s): {' '.join(f'{t:.3f}' for t in sync_t)}")
    print(f"xacro CLI runs (s):    {' '.join(f'{t:.3f}' for t in xacro_t)}")
    print(f"goal sync_s < {GOAL_S} s: {'met' if s < GOAL_S else 'NOT met'}")
    print(f"bench_sync: sync_s={s:.3f} xacro_cli_s={x:.3f} ratio={s / x:.2f}")


if __name__ == "__main__":
    main()
