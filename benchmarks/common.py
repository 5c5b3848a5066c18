"""Helpers the benchmarks share: this checkout on the path, and the wall time of a whole process."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
# bench_render's baseline lives here, outside the environment (it pins an old PyOpenGL)
PYRENDER_DIR = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "uwscene-bench" / "pyrender-0.1.45"


def uwscene_command() -> list[str]:
    """How a user starts `uwscene`: the console script beside this Python, else `python -m uwscene`."""
    exe = Path(sys.executable).parent / "uwscene"
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "uwscene"]


def timed_process(cmd: list[str], what: str) -> float:
    """Wall seconds of one child process, start-up to exit, running this checkout's uwscene
    (PYTHONPATH first). Exits the benchmark with the child's last stderr line if it fails."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    t0 = time.perf_counter()
    r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise SystemExit(f"{what}: {' '.join(cmd)} failed ({r.returncode}): {last}")
    return dt
