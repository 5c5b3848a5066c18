"""Helpers the benchmarks share: this checkout on the path, the wall time of a whole process, the
black-box physics world and its interleaved step timing, and the g500 controller in the loop."""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REPO = ROOT
for _p in (ROOT, ROOT / "tests"):     # the checkout, and tests/reference (benchmarks may import tests)
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))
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


# ------------------------------------------------------------ the black-box world, timed
STEPS = 2000
REPS = 7


def build_world(collision: str = "fcl", added_mass: bool = True):
    from uwscene.errors import Diagnostics
    from uwscene.physics_dart import PhysicsWorld
    from uwscene.resolve import Resolver
    from uwscene.robot import load_robot
    from uwscene.scene import parse_scene

    scene_path = REPO / "scenes" / "blackbox_recovery.xml"
    diag = Diagnostics()
    resolver = Resolver(scene_path.parent)
    scene = parse_scene(scene_path, resolver, diag)
    robots = {v.name: load_robot(v.source or v.path, resolver, diag) for v in scene.vehicles}
    pw = PhysicsWorld(scene, robots, physics_rate=1000.0, diag=diag, resolver=resolver,
                      collision=collision, added_mass=added_mass)
    pw.set_current((0.0, 0.1, 0.0))
    nj = len(pw.entity_state("g500").joint_names)
    pw.apply_control("g500", (10.0, 0.0, 9.0, 0.0, 0.0, 0.5), [0.5] * nj)   # thrust is part of the step
    pw.step(500)
    return pw


def time_steps(fn, n: int) -> tuple[float, float]:
    """(wall, process CPU) seconds per step; CPU time is the steadier figure on a shared machine."""
    t, c = time.perf_counter(), time.process_time()
    fn(n)
    return (time.perf_counter() - t) / n, (time.process_time() - c) / n


def measure_all(pw, callbacks: dict, steps: int = STEPS, reps: int = REPS) -> dict:
    """Median seconds per step of the full step for each `callbacks` entry (name -> per-step
    callback or None) and of the bare DART step ("bare"), all from the same snapshot, interleaved
    within each repeat so that load changes hit every variant alike. Keys NAME and NAME_cpu."""
    snap = pw.snapshot()
    times: dict[str, list] = {name: [] for name in (*callbacks, "bare")}
    for _ in range(reps):
        for name, cb in callbacks.items():
            pw.restore(snap)
            times[name].append(time_steps(lambda n: pw.step(n, cb), steps))
        pw.restore(snap)
        times["bare"].append(time_steps(pw.step_bare, steps))
    pw.restore(snap)
    out = {}
    for name, ts in times.items():
        out[name] = statistics.median(t[0] for t in ts)
        out[name + "_cpu"] = statistics.median(t[1] for t in ts)
    return out



# ------------------------------------------------------------ the g500 controller in the loop
def loop_controller(pw, entity: str = "g500"):
    """The g500_arm controller with the project's gains, every axis and joint holding the pose it
    measures at its first tick (position mode), its joint order checked against the world's."""
    from reference.naive_controller import load_vehicle
    from uwscene.errors import Diagnostics
    from uwscene.gains import load_gains
    from uwscene.pid import VehicleController
    robot = load_vehicle()
    assert robot.name == "g500_arm"
    gains = load_gains([REPO / "robots" / "g500" / "body.yaml", REPO / "robots" / "arm" / "joints.yaml"],
                       robot, Diagnostics())
    ctrl = VehicleController(robot, gains, diag=Diagnostics())
    ctrl.set_body_mode("position")
    ctrl.set_joint_mode("position")
    assert pw.entity_state(entity).joint_names == ctrl.joint_names   # update reads read_state's joints
    return ctrl


def control_callback(pw, entity: str = "g500", every: int = 10, parts=None):
    """Per-physics-step callback running the controller every `every` steps (100 Hz in 1 kHz):
    `read_state` -> `update` -> `apply_control`. With `parts` (dict of lists) each tick's three
    parts are timed (wall, perf_counter).
    """
    ctrl = loop_controller(pw, entity)
    dt = every * pw.dt
    clock = time.perf_counter

    def read(world):
        return world.read_state(entity)

    def run(st):
        return ctrl.update(dt, st)

    def apply(world, out):
        world.apply_control(entity, out.body_wrench, out.joint_efforts)
    if parts is None:
        def callback(world):
            if world.steps % every == 0:
                apply(world, run(read(world)))
        return callback

    def timed(world):
        if world.steps % every:
            return
        t0 = clock()
        st = read(world)
        t1 = clock()
        out = run(st)
        t2 = clock()
        apply(world, out)
        t3 = clock()
        parts.setdefault("state", []).append(t1 - t0)
        parts.setdefault("update", []).append(t2 - t1)
        parts.setdefault("apply", []).append(t3 - t2)
    return timed
