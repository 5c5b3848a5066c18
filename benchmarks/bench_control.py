"""Cost of control: one tick of the g500 with its arm, and control at 100 Hz inside the 1 kHz physics.

1. tick: ours = `VehicleController.update` (one numba call: rotations, every channel's PID and
   the allocation); baseline = the same control law written the obvious numpy/scipy way (scipy
   Rotation for the pose error, vectorised numpy PID over all channels). Goal: <= 30 us a tick.
2. in the loop (issue 5): bench_physics' black-box world and `measure_all`, full step with a
   per-step callback (`control_callback`, also used by bench_physics) that every 10th step reads
   the state, runs the controller and hands wrench + joint efforts back, against DART's bare step:
   `control_over_bare`, goal at most 0.15 above `full_over_bare` (printed side by side), through
   the one path there is: read_state / update / apply_control.
Medians of several repeats; last line `bench_control: ...`. `--tick` runs part 1 only.
"""
from __future__ import annotations

import statistics
import sys
import time

from common import STEPS, build_world, control_callback, measure_all  # noqa: E402  (checkout + tests on the path)
from reference.naive_controller import tick_setup  # noqa: E402
from uwscene.layouts import StateLayout  # noqa: E402

TICKS = 2000
REPEATS = 7


def time_ticks(fn, args) -> float:
    """CPU microseconds per call (process time: fairer than wall time on a shared machine)."""
    t0 = time.process_time()
    for _ in range(TICKS):
        fn(*args)
    return (time.process_time() - t0) / TICKS * 1e6


def control_in_the_loop() -> dict:
    """bench_physics' world: full step without control, with control every 10th step, and DART's
    bare step, interleaved (common.measure_all).

    Then one timed run: the callback's parts with perf_counter, inside the loop, where they run
    with caches cold from DART's step.
    """
    pw = build_world()
    m = measure_all(pw, {"full": None, "control": control_callback(pw)})
    out = {k: m[k] / m["bare"] for k in ("full", "control")}
    out.update({k + "_cpu": m[k + "_cpu"] / m["bare_cpu"] for k in ("full", "control")})
    out["bare_us"] = m["bare"] * 1e6
    snap = pw.snapshot()
    parts: dict = {}
    pw.step(STEPS, control_callback(pw, parts=parts))
    out.update({f"fast_{k}_us": statistics.median(v) * 1e6 for k, v in parts.items()})
    pw.restore(snap)
    return out


def main() -> None:
    ctrl, naive, args = tick_setup()
    robot, nj = ctrl.robot, len(ctrl.joint_names)
    dt, pos, quat, v, w, q, qd = args
    state = StateLayout(nj).pack(position=pos, quaternion_xyzw=quat, v_body=v, w_body=w, q=q, qd=qd)
    ours, base = [], []
    for _ in range(REPEATS):
        ours.append(time_ticks(ctrl.update, (dt, state)))
        base.append(time_ticks(naive.update, args))
    us, ub = statistics.median(ours), statistics.median(base)
    per_phys = us / 10.0     # 100 Hz control over a 1 kHz physics step
    print(f"robot {robot.name}: {len(ctrl.body_axes)} body axes, {nj} joints, {ctrl.allocator.n} thrusters")
    print(f"ours     {us:8.1f} us/tick CPU (median of {REPEATS} x {TICKS})")
    print(f"baseline {ub:8.1f} us/tick CPU (scipy Rotation + numpy vector PID)")
    tail = ""
    if "--tick" not in sys.argv:
        m = control_in_the_loop()
        print(f"in the loop: full_over_bare {m['full']:.2f} control_over_bare {m['control']:.2f} "
              f"(cpu {m['full_cpu']:.2f} {m['control_cpu']:.2f}; bare step {m['bare_us']:.1f} us); per "
              f"control tick (wall, median): state {m['fast_state_us']:.1f} us, update "
              f"{m['fast_update_us']:.1f} us, apply {m['fast_apply_us']:.1f} us")
        tail = (f" full_over_bare={m['full']:.2f} control_over_bare={m['control']:.2f}"
                f" control_minus_full={m['control'] - m['full']:.2f}"
                f" cpu_control_minus_full={m['control_cpu'] - m['full_cpu']:.2f}"
                f" loop_state_us={m['fast_state_us']:.1f} loop_update_us={m['fast_update_us']:.1f}"
                f" loop_apply_us={m['fast_apply_us']:.1f}")
    print(f"bench_control: tick_us={us:.1f} baseline_us={ub:.1f} speedup={ub / us:.2f} "
          f"per_physics_step_us={per_phys:.2f}" + tail)


if __name__ == "__main__":
    main()
