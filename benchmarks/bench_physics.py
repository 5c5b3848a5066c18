"""Physics step cost on the black-box world: our full step vs DART's bare step, side by side.

World: scenes/blackbox_recovery.xml (g500 + 3-DOF hook arm, black box resting on the seabed mesh,
contacts on). After 0.5 s of settling the state is snapshotted; each timed run restores it, then
(a) full: `PhysicsWorld.step` = hydro of every link + held thrust wrench + joint efforts + state
    read-back + divergence check + `world.step(False)`;
(b) bare: `PhysicsWorld.step_bare`, DART's own `world.step(False)` of the same world with the
    same generalized forces held (the documented baseline).
(c) control: (a) with the 100 Hz controller of the g500 and its arm in the loop (issue 5), the
    callback of benchmarks/bench_control.py: every 10th step read the state, run the PIDs and
    the allocation, hand the wrench and efforts back (the run loop's fast path).
Runs interleave a/c/b; medians of REPS runs of STEPS steps. `measure_all(pw, callbacks)` is the
hook for other layers. The robots' added mass (robots/STATICS.md, section 6) is on, as in a run;
(a) and (b) are measured again on the same world built without it (`added_mass=False`), so the
added mass's cost is the difference of the two full/bare figures of one run.

Prints as its last line: bench_physics: full_over_bare=... control_over_bare=...
control_minus_full=... rtf=... control_rtf=... bare_us=... full_us=... control_us=...
full_over_bare_no_am=... full_us_no_am=... and the same ratios from process CPU time (cpu_*;
steadier while other jobs share the two cores).
"""
from __future__ import annotations

import statistics
import sys
import time

from common import REPO, REPS, STEPS, build_world, control_callback, loop_controller, measure_all  # noqa: F401


def measure(pw, callback=None, steps: int = STEPS, reps: int = REPS) -> dict:
    """Median seconds per step of the full step (with `callback` per step when given) and of the
    bare DART step, alternating runs from the same snapshot: keys full, bare, full_cpu, bare_cpu."""
    return measure_all(pw, {"full": callback}, steps, reps)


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
    """Per-call cost of the parts the full step adds to DART's, and of the 100 Hz control tick's
    parts (process CPU time, median of 5; warm caches, unlike inside the loop)."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    pw = build_world("fcl")
    ctrl = loop_controller(pw)
    st = pw.read_state("g500")
    out = ctrl.update(0.01, st)
    step_parts = pw.profile_parts()
    parts = {
        "read q, dq (2 calls per skeleton)": step_parts["read"],
        "compiled step (FK, hydro, inputs, added mass)": step_parts["compute"],
        "setForces (1 call per skeleton)": step_parts["set_forces"],
        "added mass alone (its part of the compiled call)": step_parts["added_mass"],
        "control: read_state": lambda: pw.read_state("g500"),
        "control: update (PIDs + allocation)": lambda: ctrl.update(0.01, st),
        "control: apply_control (inputs + J^T)": lambda: pw.apply_control("g500", out.body_wrench,
                                                                           out.joint_efforts),
        "entity_state (read_state with names)": lambda: pw.entity_state("g500"),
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
    sys.path.insert(0, str(REPO / "benchmarks"))
    out = {}
    for det in ("fcl", "bullet", "ode"):
        pw = build_world(det)
        if det == "fcl":            # the detector PhysicsWorld uses by default: control too
            m = measure_all(pw, {"full": None, "control": control_callback(pw)})
        else:
            m = measure(pw)
        out[det] = m
        print(f"{det:7s} wall: full {m['full'] * 1e6:6.1f} us bare {m['bare'] * 1e6:6.1f} us "
              f"ratio {m['full'] / m['bare']:.2f} | cpu: full {m['full_cpu'] * 1e6:6.1f} us bare "
              f"{m['bare_cpu'] * 1e6:6.1f} us ratio {m['full_cpu'] / m['bare_cpu']:.2f}")
    no_am = measure(build_world("fcl", added_mass=False))
    print(f"fcl without added mass: wall: full {no_am['full'] * 1e6:6.1f} us bare {no_am['bare'] * 1e6:6.1f} us "
          f"ratio {no_am['full'] / no_am['bare']:.2f} | cpu ratio {no_am['full_cpu'] / no_am['bare_cpu']:.2f}")
    m = out["fcl"]
    print(f"fcl with 100 Hz control: wall {m['control'] * 1e6:6.1f} us ratio "
          f"{m['control'] / m['bare']:.2f} | cpu {m['control_cpu'] * 1e6:6.1f} us ratio "
          f"{m['control_cpu'] / m['bare_cpu']:.2f}")
    fields = []
    for pre, suf in (("", ""), ("cpu_", "_cpu")):
        full, ctl, bare = m["full" + suf], m["control" + suf], m["bare" + suf]
        fields += [f"{pre}full_over_bare={full / bare:.2f}", f"{pre}control_over_bare={ctl / bare:.2f}",
                   f"{pre}control_minus_full={(ctl - full) / bare:.2f}", f"{pre}rtf={1e-3 / full:.1f}",
                   f"{pre}control_rtf={1e-3 / ctl:.1f}"]
        if not pre:
            fields += [f"bare_us={bare * 1e6:.1f}", f"full_us={full * 1e6:.1f}", f"control_us={ctl * 1e6:.1f}"]
        fields += [f"{pre}full_over_bare_no_am={no_am['full' + suf] / no_am['bare' + suf]:.2f}"]
        if not pre:
            fields += [f"full_us_no_am={no_am['full'] * 1e6:.1f}"]
    print("bench_physics: " + " ".join(fields))


if __name__ == "__main__":
    main()
