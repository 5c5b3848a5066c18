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
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from uwscene.errors import Diagnostics  # noqa: E402
from uwscene.gains import LoopGains, load_gains  # noqa: E402
from uwscene.layouts import StateLayout  # noqa: E402
from uwscene.pid import VehicleController  # noqa: E402

TICKS = 2000
REPEATS = 7


def load_vehicle():
    from uwscene.resolve import Resolver
    from uwscene.robot import load_robot
    for name in ("g500_arm.xacro", "g500.xacro"):
        path = REPO / "robots" / "g500" / name
        if path.exists():
            return load_robot(path, Resolver(path.parent), Diagnostics())
    raise SystemExit("robots/g500 is missing")


class NaiveController:
    """Baseline: same law, scipy Rotation + vectorised numpy PID (parallel position mode, scale
    allocation, the controller's wrench_clamp). Also the numpy reference tests/test_pid.py checks the compiled tick against."""

    def __init__(self, ctrl: VehicleController):
        al = ctrl.allocator
        self.rows = al.rows
        self.pinv = np.zeros((al.n, 6))
        self.pinv[:, al.rows] = al.pinv
        self.T = al.T_raw
        self.umax_thr = al.umax
        chans = [ctrl.pid_state(n) for n in ctrl.body_axes + ctrl.joint_names]
        zero = LoopGains(0.0)
        self.kp = np.array([(c.position_gains or zero).p for c in chans])
        self.ki = np.array([(c.position_gains or zero).i for c in chans])
        self.kd = np.array([(c.position_gains or zero).d for c in chans])
        self.umax = np.array([c.max_effort for c in chans])
        # the output clamp: a body axis is clamped only with wrench_clamp="axis", a joint always
        self.ymax = self.umax.copy()
        if ctrl.wrench_clamp == "none":
            self.ymax[:len(ctrl.body_axes)] = np.inf
        self.integral = np.zeros(len(chans))
        self.sp_pose = np.array([1.0, 2.0, -3.0, 0.0, 0.1, 0.5])
        self.sp_q = np.array([ctrl.pid_state(j).setpoint for j in ctrl.joint_names])   # as clamped
        self.nb = len(ctrl.body_axes)

    def update(self, dt, position, quat, v_body, w_body, q, qd):
        R = Rotation.from_quat(quat)
        roll = R.as_euler("ZYX")[2]
        Rd = Rotation.from_euler("ZYX", [self.sp_pose[5], self.sp_pose[4], roll])
        e_lin = R.inv().apply(self.sp_pose[:3] - position)
        e_ang = (R.inv() * Rd).as_rotvec()
        e6 = np.concatenate([e_lin, e_ang])
        v6 = np.concatenate([v_body, w_body])
        e = np.concatenate([e6[self.rows], self.sp_q - q])
        v = np.concatenate([v6[self.rows], qd])
        y = self.kp * e + self.integral - self.kd * v
        free = ~(((y > self.umax) & (e > 0)) | ((y < -self.umax) & (e < 0)))
        self.integral = np.where(free, np.clip(self.integral + self.ki * e * dt, -self.umax, self.umax),
                                 self.integral)
        out = np.clip(self.kp * e + self.integral - self.kd * v, -self.ymax, self.ymax)
        w = np.zeros(6)
        w[self.rows] = out[:self.nb]
        u = self.pinv @ w
        ratio = np.max(np.abs(u) / self.umax_thr)
        if ratio > 1:
            u = u / ratio
        return self.T @ u, out[self.nb:], 100 * u / self.umax_thr


def time_ticks(fn, args) -> float:
    """CPU microseconds per call (process time: fairer than wall time on a shared machine)."""
    t0 = time.process_time()
    for _ in range(TICKS):
        fn(*args)
    return (time.process_time() - t0) / TICKS * 1e6


def loop_controller(pw, entity: str = "g500") -> VehicleController:
    """The g500_arm controller with the project's gains, every axis and joint holding the pose it
    measures at its first tick (position mode), its joint order checked against the world's."""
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


def control_in_the_loop() -> dict:
    """bench_physics' world: full step without control, with control every 10th step, and DART's
    bare step, interleaved (bench_physics.measure_all).

    Then one timed run: the callback's parts with perf_counter, inside the loop, where they run
    with caches cold from DART's step.
    """
    sys.path.insert(0, str(REPO / "benchmarks"))
    import bench_physics

    pw = bench_physics.build_world()
    m = bench_physics.measure_all(pw, {"full": None, "control": control_callback(pw)})
    out = {k: m[k] / m["bare"] for k in ("full", "control")}
    out.update({k + "_cpu": m[k + "_cpu"] / m["bare_cpu"] for k in ("full", "control")})
    out["bare_us"] = m["bare"] * 1e6
    snap = pw.snapshot()
    parts: dict = {}
    pw.step(bench_physics.STEPS, control_callback(pw, parts=parts))
    out.update({f"fast_{k}_us": statistics.median(v) * 1e6 for k, v in parts.items()})
    pw.restore(snap)
    return out


def tick_setup():
    """(ctrl, naive, args): the g500 (with its arm) in position mode towards a fixed pose, the
    baseline with the same gains and setpoints, and one update's arguments."""
    robot = load_vehicle()
    gain_files = [REPO / "robots" / "g500" / "body.yaml"]
    if (REPO / "robots" / "arm" / "joints.yaml").exists() and robot.movable_joints:
        gain_files.append(REPO / "robots" / "arm" / "joints.yaml")
    gains = load_gains(gain_files, robot, Diagnostics())
    ctrl = VehicleController(robot, gains, diag=Diagnostics())
    ctrl.set_body_setpoint("position", {"x": 1.0, "y": 2.0, "z": -3.0, "pitch": 0.1, "yaw": 0.5})
    joints = [j for j in ctrl.joint_names if ctrl.pid_state(j).position_gains]
    if joints:
        ctrl.set_joint_setpoint("position", {j: 0.2 for j in joints})
    naive = NaiveController(ctrl)
    nj = len(ctrl.joint_names)
    args = (0.01, np.array([0.9, 2.1, -2.9]), np.array(Rotation.from_euler("ZYX", [0.45, 0.05, 0.1]).as_quat()),
            np.array([0.1, 0.0, -0.05]), np.array([0.0, 0.01, 0.02]), np.full(nj, 0.1), np.zeros(nj))
    return ctrl, naive, args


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
