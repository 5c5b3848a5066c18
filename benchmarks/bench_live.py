"""The live view's cost (issue 15): the project's scenario (scenes/blackbox_recovery.scenario.xml,
`--duration` s of it, CSV + MCAP with the eye-in-hand images at 10 Hz in the MCAP) stepped
unpaced (`--realtime 0`) in this process, four variants interleaved in every repeat so that a
change of load on this shared machine hits them alike:

- `plain`: no live view (the baseline);
- `live`: `--live`, no client connected (`live_cost` = 1 - rtf_cpu(live) / rtf_cpu(plain));
- `client`: a viewer process subscribed to every topic, reading all (`client_rtf`, wall and CPU);
- `stalled`: a viewer process that subscribes to every topic, then stops reading
  (`stalled_slowdown` = 1 - rtf_cpu(stalled) / rtf_cpu(live); `stalled_rss_mb` = the peak RSS
  growth of this process during that run: the SDK's bounded backlog, BACKLOG messages a client).

Rates are simulated s per CPU s of this process (the SDK's I/O threads included): the steadier
measure on a shared machine. Goals: live_cost <= 0.05, client_rtf >= 8, stalled_slowdown <= 0.05.
Prints, as its last line:
  bench_live: plain_rtf=... live_rtf=... live_cost=... client_rtf=... client_rtf_cpu=...
  stalled_rtf=... stalled_slowdown=... stalled_rss_mb=... live_rss_mb=... client_msgs=...
The viewer runs as `bench_live.py --viewer URL read|stall` (a websockets foxglove.sdk.v1 client).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import common  # noqa: E402,F401  (puts this checkout on the path)

SCENARIO = ROOT / "scenes" / "blackbox_recovery.scenario.xml"
REPEATS = 7
DURATION_S = 8.0
RSS_SAMPLE_S = 0.02


# ------------------------------------------------------------------ the viewer (a child process)
def viewer(url: str, mode: str) -> None:
    """Subscribe to every channel as it is advertised; `read`: read until the server closes,
    `stall`: stop reading after the first data message. Prints the data messages it read."""
    import struct
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect
    n, subs = 0, 0
    with connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None, open_timeout=60) as ws:
        print("connected", flush=True)
        try:
            while True:
                m = ws.recv(timeout=120)
                if isinstance(m, str):
                    op = json.loads(m)
                    if op["op"] == "advertise":
                        new = [{"id": subs + k + 1, "channelId": c["id"]} for k, c in enumerate(op["channels"])]
                        subs += len(new)
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                elif m[0] == 1:
                    struct.unpack_from("<IQ", m, 1)
                    n += 1
                    if mode == "stall":
                        print(n, flush=True)
                        time.sleep(3600)     # never reads again; killed by the benchmark
        except (ConnectionClosed, TimeoutError):
            pass
    print(n, flush=True)


def _start_viewer(url: str, mode: str) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, __file__, "--viewer", url, mode], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "connected"
    return p


# ------------------------------------------------------------------ one run
def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def one_run(variant: str, duration: float) -> dict:
    """Step the scenario once as `variant`: sim s, wall s, CPU s, peak RSS growth (MB), the
    viewer's message count."""
    from uwscene.live import LiveView
    from uwscene.simulation import Simulation
    with tempfile.TemporaryDirectory() as d:
        sim = Simulation.from_file(SCENARIO, Path(d) / "o", duration=duration, plots=False, mcap_images=True)
        view = proc = None
        try:
            if variant != "plain":
                view = LiveView("127.0.0.1", 0)
                view.attach(sim)
                if variant in ("client", "stalled"):
                    proc = _start_viewer(view.url, "read" if variant == "client" else "stall")
                    view.wait_subscribed(60.0)
            base, peak, stop = _rss_mb(), [0.0], threading.Event()

            def sample():
                while not stop.wait(RSS_SAMPLE_S):
                    peak[0] = max(peak[0], _rss_mb() - base)
            th = threading.Thread(target=sample, daemon=True)
            th.start()
            t0, c0 = time.perf_counter(), time.process_time()
            sim.run()
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            stop.set()
            th.join()
            msgs = None
            if view is not None:
                view.stop()
                view = None
            if proc is not None:
                if variant == "stalled":
                    proc.kill()
                else:
                    msgs = float(proc.communicate(timeout=120)[0].split()[-1])
                proc.wait()
            return {"sim": sim.time, "wall": wall, "cpu": cpu, "rss": peak[0], "msgs": msgs}
        finally:
            if view is not None:
                view.stop()
            if proc is not None and proc.poll() is None:
                proc.kill()
            sim.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=REPEATS)
    ap.add_argument("--duration", type=float, default=DURATION_S, help="simulated s per run")
    ap.add_argument("--viewer", nargs=2, metavar=("URL", "MODE"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.viewer:
        viewer(*a.viewer)
        return
    variants = ("plain", "live", "client", "stalled")
    one_run("plain", 0.2)     # warm: numba cache, renderer, mesh cache
    runs: dict[str, list] = {v: [] for v in variants}
    for r in range(a.repeats):
        order = variants if r % 2 == 0 else variants[::-1]    # ABCD DCBA: no variant always first
        for v in order:
            runs[v].append(one_run(v, a.duration))
        print(f"repeat {r + 1}/{a.repeats}: " + " ".join(
            f"{v}={runs[v][-1]['sim'] / runs[v][-1]['cpu']:.2f}" for v in variants), flush=True)

    def rtf(v, key="cpu"):
        return statistics.median(x["sim"] / x[key] for x in runs[v])
    out = {
        "plain_rtf": rtf("plain"), "live_rtf": rtf("live"),
        "live_cost": 1 - rtf("live") / rtf("plain"),
        "client_rtf": rtf("client", "wall"), "client_rtf_cpu": rtf("client"),
        "stalled_rtf": rtf("stalled"), "stalled_slowdown": 1 - rtf("stalled") / rtf("live"),
        "stalled_rss_mb": max(x["rss"] for x in runs["stalled"]),
        "live_rss_mb": max(x["rss"] for x in runs["live"]),
        "client_msgs": statistics.median(x["msgs"] for x in runs["client"]),
        "repeats": float(a.repeats), "duration_s": a.duration,
    }
    print("bench_live: " + " ".join(f"{k}={v:.4g}" for k, v in out.items()))


if __name__ == "__main__":
    main()
