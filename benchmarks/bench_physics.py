"""Physics step cost on the black-box world: our full step vs DART's bare step, side by side.

World: scenes/blackbox_recovery.xml (g500 + 3-DOF hook arm, black box resting on the seabed mesh,
contacts on). After 0.5 s of settling the state is snapshotted; each timed run restores it, then
(a) full: `PhysicsWorld.step` = hydro of every link + held thrust wrench + joint efforts + state
    read-back + divergence check + `world.step(False)`;
(b) bare: `world.step(False)` of the same DART world (the forces already set stay applied).
Runs alternate a/b; medians of REPS runs of STEPS steps. `measure(pw, callback)` is the hook for
other layers (the control helper times `control_over_bare` with its own per-step callback).

Prints as its last line: bench_physics: full_over_bare=... rtf=... bare_us=... full_us=...
cpu_full_over_bare=... cpu_rtf=... (wall-clock medians first; process CPU time medians too,
steadier while other jobs share the two cores).
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

STEPS = 2000
REPS = 7


def build_world(collision: str = "fcl"):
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
                      collision=collision)
    pw.set_current((0.0, 0.1, 0.0))
    pw.set_body_wrench("g500", (10.0, 0.0, 9.0, 0.0, 0.0, 0.5))   # thrust is part of the step
    names = pw.entity_state("g500").joint_names
    pw.set_joint_efforts("g500", {n: 0.5 for n in names})
    pw.step(500)
    return pw


def _time(fn, n: int) -> tuple[float, float]:
    """(wall, process CPU) seconds per step; CPU time is the steadier figure on a shared machine."""
    t, c = time.perf_counter(), time.process_time()
    fn(n)
    return (time.perf_counter() - t) / n, (time.process_time() - c) / n


def measure(pw, callback=None, steps: int = STEPS, reps: int = REPS) -> dict:
    """Median seconds per step of the full step (with `callback` per step when given) and of the
    bare DART step, alternating runs from the same snapshot."""
    snap = pw.snapshot()
    world = pw.world

    def full(n):
        pw.step(n, callback)

    def bare(n):
        for _ in range(n):
            world.step(False)
    full_t, bare_t = [], []
    for _ in range(reps):
        pw.restore(snap)
        full_t.append(_time(full, steps))
        pw.restore(snap)
        for s, g in pw._gen_views:       # the same held forces as the full step applies
            s.setForces(g)
        bare_t.append(_time(bare, steps))
    pw.restore(snap)
    med = lambda xs, i: statistics.median(x[i] for x in xs)  # noqa: E731
    return {"full": med(full_t, 0), "bare": med(bare_t, 0),
            "full_cpu": med(full_t, 1), "bare_cpu": med(bare_t, 1)}


def contact_choice() -> None:
    """The measurement behind PhysicsWorld's default detector: the scene's black box resting on
    the scene's seabed mesh for 10 s at 1 kHz (after 1 s of settling), per collision detector."""
    import numpy as np
    for det in ("fcl", "bullet", "ode", "dart"):
        pw = build_world(det)
        pw.step(500)
        z_floor = -13.45                       # the level patch under the box (scene header)
        p0 = pw.entity_state("blackbox").position.copy()
        t = time.perf_counter()
        pw.step(10_000)
        dt = (time.perf_counter() - t) / 10_000
        st = pw.entity_state("blackbox")
        print(f"{det:7s} box centre {p0[2] - z_floor:.4f} m above the floor (0.12 expected), drift "
              f"{np.linalg.norm(st.position - p0) * 1e3:.4f} mm / 10 s, speed "
              f"{np.linalg.norm(st.v_world):.2e} m/s, step {dt * 1e6:.1f} us, contacts "
              f"{pw.contact_counts()['blackbox']}")


def breakdown(n: int = 20_000) -> None:
    """Per-step cost of the parts the full step adds to DART's (process CPU time, median of 5)."""
    pw = build_world("fcl")
    parts = {
        "read q, dq (2 calls per skeleton)": pw._read,
        "compiled FK + hydro + projection + check": pw._compute,
        "setForces (1 call per skeleton)": lambda: [s.setForces(g) for s, g in pw._gen_views],
    }
    for name, fn in parts.items():
        ts = []
        for _ in range(5):
            c = time.process_time()
            for _ in range(n):
                fn()
            ts.append((time.process_time() - c) / n)
        print(f"{name:45s} {statistics.median(ts) * 1e6:6.2f} us")


def main() -> None:
    if "--contacts" in sys.argv:
        contact_choice()
    if "--breakdown" in sys.argv:
        breakdown()
    out = {}
    for det in ("fcl", "bullet", "ode"):
        pw = build_world(det)
        m = measure(pw)
        out[det] = m
        print(f"{det:7s} wall: full {m['full'] * 1e6:6.1f} us bare {m['bare'] * 1e6:6.1f} us "
              f"ratio {m['full'] / m['bare']:.2f} | cpu: full {m['full_cpu'] * 1e6:6.1f} us bare "
              f"{m['bare_cpu'] * 1e6:6.1f} us ratio {m['full_cpu'] / m['bare_cpu']:.2f}")
    m = out["fcl"]          # the detector PhysicsWorld uses by default
    print(f"bench_physics: full_over_bare={m['full'] / m['bare']:.2f} rtf={1e-3 / m['full']:.1f} "
          f"bare_us={m['bare'] * 1e6:.1f} full_us={m['full'] * 1e6:.1f} "
          f"cpu_full_over_bare={m['full_cpu'] / m['bare_cpu']:.2f} cpu_rtf={1e-3 / m['full_cpu']:.1f}")


if __name__ == "__main__":
    main()
