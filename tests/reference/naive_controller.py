"""The naive reference controller: the paper's control law written the obvious numpy/scipy way.

bench_control times it as the baseline of the compiled tick; tests/test_pid.py checks the compiled
tick against it. Benchmarks may import it; tests never import benchmarks.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from uwscene.errors import Diagnostics
from uwscene.gains import LoopGains, load_gains
from uwscene.pid import VehicleController

REPO = Path(__file__).resolve().parents[2]


def load_vehicle():
    from uwscene.resolve import Resolver
    from uwscene.robot import load_robot
    for name in ("g500_arm.xacro", "g500.xacro"):
        path = REPO / "robots" / "g500" / name
        if path.exists():
            return load_robot(path, Resolver(path.parent), Diagnostics())
    raise FileNotFoundError(REPO / "robots" / "g500")


class NaiveController:
    """Baseline: same law, scipy Rotation + vectorised numpy PID (parallel position mode, scale
    allocation, the controller's wrench_clamp). Also the numpy reference tests/test_pid.py checks the
    compiled tick against."""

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
