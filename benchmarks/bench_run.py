"""The whole demo run (scenes/blackbox_recovery.scenario.xml: 40 s at 1 kHz physics, 100 Hz
control, 30 Hz logs to CSV + MCAP, no frames) against its baselines, in one process:

- DART's bare step (`PhysicsWorld.step_bare`, the documented baseline) of the same world from the
  same start for as many steps, the start's generalized forces held, so `loop_over_dart` is what
  hydro, control, timeline and records add to DART's own step;
- the same run without records (`record_ms_per_row` is the difference per log row);
- the same run with the terrain's visual mesh (19,602 triangles) as its collision mesh instead of
  scenes/seabed/seabed_collision.obj (`rtf_visual_mesh`);
- the same run with `--frames` (`make demo`: the 320x240 eye-in-hand camera at 10 Hz to PNG, H.264
  and the MCAP): `frames_rtf` = simulated s / (stepping wall s + the wait at close for the
  encoder's queue to drain), run.json's `real_time_factor`; `frames_rtf_inline` the same with the
  encoding done inline, on the simulation thread (the encoder's worker off);
- what a user waits for (`process_rtf`): the whole `uwscene run SCENARIO -o OUT` process, imports,
  scene and world build, numba's cache load, the loop, close and plots included: simulated
  seconds / process wall seconds (`process_s`);
- the loop with every sensor on (`sensors_rtf`, issue 14's goal >= 10x: the ray-cast altimeter
  and multibeam and the depth-only range image at 10 Hz) and the cost of one ray (`ray_us`).

- the visual-servoing scenario (scenes/visual_servoing.scenario.xml: render, ArUco detection and
  IBVS at every 10 Hz tick of its 320x240 camera, records on; `servo_rtf`, goal >= 5x, issue 13).

Goal (issue 6): the whole run, control and logging included, at >= 12x real time.
Medians over REPEATS runs; within each repeat the variants run one after the other, so a change
of load on this shared machine hits all of them alike. CPU time (process_time) is the steadier
measure when other jobs share the cores. Prints, as its last line:
  bench_run: rtf=... rtf_cpu=... rtf_no_records=... rtf_visual_mesh=... dart_rtf=...
  loop_over_dart=... record_ms_per_row=... process_rtf=... process_s=... frames_rtf=...
  frames_rtf_inline=... sensors_rtf=... ray_us=... servo_rtf=...
Goal (issue 13): `frames_rtf` >= 8x real time.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from common import timed_process, uwscene_command  # noqa: E402  (puts this checkout on the path)
from uwscene.simulation import Simulation, load_run_inputs  # noqa: E402

SCENARIO = ROOT / "scenes" / "blackbox_recovery.scenario.xml"
SERVO_SCENARIO = ROOT / "scenes" / "visual_servoing.scenario.xml"
REPEATS = 5


def _visual_collision(scene):
    """The scene with every object's <collisionShape> dropped (the visual mesh collides)."""
    objs = tuple(replace(o, physics=replace(o.physics, collision_shape=None, collision_shape_path=None))
                 if o.physics is not None else o for o in scene.objects)
    return replace(scene, objects=objs)


def run(records: bool, visual_mesh: bool = False, duration: float | None = None) -> dict:
    """One run: wall and CPU seconds of the loop, rows, sim s; then seconds of `step_bare` from the
    run's start for the run's steps (after the run, so it does not slow the run down)."""
    scenario, scene, robots, res = load_run_inputs(SCENARIO, duration=duration)
    if visual_mesh:
        scene = _visual_collision(scene)
    with tempfile.TemporaryDirectory() as d:
        sim = Simulation(scenario, scene, robots, outdir=Path(d) / "out" if records else None,
                         plots=False, resolver=res)
        start = sim.world.snapshot()
        t0, c0 = time.perf_counter(), time.process_time()
        sim.run()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        out = {"wall": wall, "cpu": cpu, "sim": sim.time,
               "rows": sim.recorder.rows if sim.recorder is not None else 0,
               "run_json_rtf": None}
        info = sim.close()
        steps = sim.world.steps
        sim.world.restore(start)
        t0 = time.perf_counter()
        sim.world.step_bare(steps)
        out["dart"] = time.perf_counter() - t0
        if info is not None:
            out["run_json_rtf"] = info["real_time_factor"]
    return out


def sensors_run(duration: float | None = None) -> float:
    """sensors_rtf: the demo's loop with every sensor of its scene on (IMU, pressure, GPS, DVL, the
    altimeter and the forward multibeam by ray casts, the eye_range range image rendered as a
    depth-only pass at 10 Hz into the MCAP), CSV + MCAP records, no frames: sim s / wall s."""
    scenario, scene, robots, res = load_run_inputs(SCENARIO, duration=duration)
    scenario = replace(scenario, sensors=replace(scenario.sensors, gl=True))
    with tempfile.TemporaryDirectory() as d:
        sim = Simulation(scenario, scene, robots, outdir=Path(d) / "out", plots=False, resolver=res)
        kinds = {x.kind for x in sim.sensors}
        ranged = [c for c in sim.cameras if c[1] in {r.name for v in scene.vehicles for r in v.range_images}]
        if not {"range", "multibeam"} <= kinds or not ranged:
            raise SystemExit(f"bench_run: the demo lacks its ray sensors or range image ({sorted(kinds)}, {ranged})")
        t0 = time.perf_counter()
        sim.run()
        wall = time.perf_counter() - t0
        sim.close()
    return sim.time / wall


def ray_cost_us(repeats: int = 300) -> float:
    """ray_us: microseconds per ray of the demo's forward multibeam (UWSim's 121 beams) cast
    against the scene's visual triangles at the start state (Embree BVHs, the vehicle itself
    excluded), median over `repeats` casts, divided by the beams."""
    from uwscene.check import check_scene
    from uwscene.placement import initial_link_poses
    from uwscene.ray_sensors import MultibeamGeometry
    from uwscene.raycast import RayScene
    scene, robots = check_scene(ROOT / "scenes" / "blackbox_recovery.xml")
    rays, poses = RayScene(scene, robots), initial_link_poses(scene, robots)
    g500 = scene.vehicles[0]
    mb = g500.multibeam_sensors[0]
    geo = MultibeamGeometry.of(mb)

    def cast(o, d, far, near=0.0, exclude=None):
        return rays.cast(o, d, far, poses, near=near, exclude=exclude)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        geo.from_rays(mb, poses[g500.name], cast, exclude=g500.name)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) / len(geo.angles) * 1e6


def run_frames(duration: float | None, encode_thread: bool = True) -> dict:
    """One run with frames (PNG + MP4 + MCAP images): its run.json (real_time_factor counts the
    encoder's drain at close)."""
    scenario, scene, robots, res = load_run_inputs(SCENARIO, duration=duration)
    with tempfile.TemporaryDirectory() as d:
        sim = Simulation(scenario, scene, robots, outdir=Path(d) / "out", frames=True, plots=False,
                         resolver=res, encode_thread=encode_thread)
        sim.run()
        return sim.close()


def run_process(duration: float | None) -> float:
    """Wall seconds of one whole `uwscene run` process of the demo, no frames."""
    with tempfile.TemporaryDirectory() as d:
        cmd = uwscene_command() + ["run", str(SCENARIO), "-o", str(Path(d) / "out")]
        if duration is not None:
            cmd += ["--duration", repr(duration)]
        return timed_process(cmd, "bench_run")


def servo_run(duration: float | None) -> dict:
    """One run of the servoing scenario with records: wall and CPU seconds of the stepping loop
    (the renderer is made with the Simulation, before it), sim s, and the servo's frame counts."""
    scenario, scene, robots, res = load_run_inputs(SERVO_SCENARIO, duration=duration)
    with tempfile.TemporaryDirectory() as d:
        sim = Simulation(scenario, scene, robots, outdir=Path(d) / "out", plots=False, resolver=res)
        t0, c0 = time.perf_counter(), time.process_time()
        sim.run()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        sim.close()
        return {"wall": wall, "cpu": cpu, "sim": sim.time, **sim.servo.summary()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=REPEATS)
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    args = ap.parse_args()
    runs: dict[str, list[dict]] = {"full": [], "norec": [], "visual": [], "frames": [], "inline": [],
                                   "servo": []}
    process: list[float] = []
    sensors: list[float] = []
    for _ in range(args.repeats):
        process.append(run_process(args.duration))
        sensors.append(sensors_run(args.duration))
        runs["full"].append(run(True, duration=args.duration))
        runs["norec"].append(run(False, duration=args.duration))
        runs["visual"].append(run(True, visual_mesh=True, duration=args.duration))
        runs["frames"].append(run_frames(args.duration))
        runs["inline"].append(run_frames(args.duration, encode_thread=False))
        runs["servo"].append(servo_run(args.duration))

    def med(kind: str, key: str) -> float:
        return statistics.median(r[key] for r in runs[kind])
    sim_s = runs["full"][0]["sim"]
    rows = runs["full"][0]["rows"]
    w_full, w_norec, w_vis = med("full", "wall"), med("norec", "wall"), med("visual", "wall")
    w_dart = med("full", "dart")
    print(f"full run    : {w_full:.3f} s wall ({med('full', 'cpu'):.3f} s CPU) for {sim_s:g} s simulated, "
          f"{rows} rows; DART's bare step (step_bare) {w_dart:.3f} s for as many steps")
    print(f"no records  : {w_norec:.3f} s wall")
    print(f"visual mesh : {w_vis:.3f} s wall (step_bare {med('visual', 'dart'):.3f} s)")
    w_proc = statistics.median(process)
    print(f"uwscene run : {w_proc:.3f} s wall, the whole process (all: {', '.join(f'{x:.2f}' for x in process)})")
    print(f"run.json real_time_factor (full runs): {[round(r['run_json_rtf'], 2) for r in runs['full']]}")
    fr = runs["frames"][0]
    print(f"with frames : {fr['sim_time']:g} s simulated; stepping {med('frames', 'wall_time') - med('frames', 'encoder_drain_time'):.3f} s "
          f"+ encoder drain {med('frames', 'encoder_drain_time'):.3f} s (rendering and handing over "
          f"{med('frames', 'frames_wall_time') - med('frames', 'encoder_drain_time'):.3f} s of it); "
          f"inline encoding: {med('inline', 'wall_time'):.3f} s")
    sv = runs["servo"][0]
    print(f"servoing    : {med('servo', 'wall'):.3f} s wall ({med('servo', 'cpu'):.3f} s CPU, llvmpipe's "
          f"threads included) for {sv['sim']:g} s simulated, "
          f"{sv['servo_frames']} frames rendered + detected ({sv['servo_lost']} lost)")
    print(f"bench_run: rtf={sim_s / w_full:.2f} rtf_cpu={sim_s / med('full', 'cpu'):.2f} "
          f"rtf_no_records={sim_s / w_norec:.2f} rtf_visual_mesh={sim_s / w_vis:.2f} "
          f"dart_rtf={sim_s / w_dart:.2f} loop_over_dart={w_full / w_dart:.2f} "
          f"record_ms_per_row={(w_full - w_norec) / max(rows, 1) * 1e3:.3f} "
          f"process_rtf={sim_s / w_proc:.2f} process_s={w_proc:.2f} "
          f"frames_rtf={med('frames', 'real_time_factor'):.2f} "
          f"frames_rtf_inline={med('inline', 'real_time_factor'):.2f} "
          f"sensors_rtf={statistics.median(sensors):.2f} ray_us={ray_cost_us():.3f} "

          f"servo_rtf={runs['servo'][0]['sim'] / med('servo', 'wall'):.2f}")


if __name__ == "__main__":
    main()
