"""The paper's low-level PID controller (section 3): per-axis / per-joint PIDs, parallel or cascaded,
anti-windup, modes, bumpless switching, gains from freefloating-style YAML.

Frames and units (every array is float64):
- Body position setpoints: scene frame, `x y z` (m) and `roll pitch yaw` (rad, URDF order
  R = Rz(yaw) Ry(pitch) Rx(roll)). The position error is in the body frame, e_p = R^T (p_d - p);
  the orientation error is the rotation vector of R^T R_d (body frame, rad), R_d being built with
  the MEASURED angle on every orientation axis not in position mode (so an uncontrollable roll is
  replaced by the measured roll and its drift does not leak into pitch and yaw).
- Body velocity setpoints: body frame `u v w` (m/s), `p q r` (rad/s).
- Body effort setpoints: body frame `fx fy fz` (N), `tx ty tz` (N m), about the base-link origin.
- Thruster mode: direct efforts (N) per thruster name (steering thrusters are only driven so).
- Joints: position (rad or m), velocity, effort, in the robot's movable-joint order.

Semantics (docs/control.md, sections 3 and 4): parallel = only the active mode's PID acts; cascaded
position = PID_v(clamp(PID_p(e_p), +-vmax) - v). D acts on the measured velocity (position loop) or
the measured acceleration (velocity loop): no derivative kick. Integral stored as ki * sum(e dt)
(bumpless retune), frozen while the output saturates in the error's direction, clamped at the
loop's output limit. On a mode switch the newly active PID's integral is set so that the output
is continuous (the closest-to-zero integral that does so; when that lies beyond the clamp, e.g.
a large D term on a moving vehicle, it relaxes back to the clamp over RELAX_S from the next tick);
the inactive PID is reset. The first command on an uncontrolled axis/joint starts from a zero
integral.

Pure numpy + numba: no DART import. The tick (`VehicleController.update`) is one compiled call
(`_tick`, numba) over a channel table (one row per axis/joint) and the allocation: scalar code,
because for 5-10 channels numpy's per-call overhead would dominate, and compiled because the
tick runs inside the 1 kHz physics loop (benchmarks/bench_control.py). The `_Channel` objects
the commands use are views of that table, so the compiled functions are the only implementation
of the control law.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

import numpy as np

from .allocation import Allocator, allocate_into, direct_into
from .conventions import (AXES, CONTROLLER_BODY_MODES, CONTROLLERS, JOINT_MODES, LOOPS, SETPOINT_KEYS,
                          WRENCH_CLAMPS)
from .errors import Diagnostics, input_error
from .gains import ChannelGains, Gains, LoopGains
from .kernels import njit, orientation_error, quat_to_rpy, rotate_inverse, rpy_to_quat
from .layouts import (BODY_WRENCH, CONTROL_JOINTS, JOINTS, POSITION, POSITION_ERROR, POSITION_SETPOINT,
                      QUATERNION_XYZW, V_BODY, VELOCITY_SETPOINT, WRENCH_DEMAND, ControlLayout, StateLayout)
from .robot import RobotSpec

_OFF, _POS, _VEL, _EFF, _THR = 0, 1, 2, 3, 4
_MODE_CODE = {"off": _OFF, "position": _POS, "velocity": _VEL, "effort": _EFF, "thruster": _THR}
_MODE_NAME = {v: k for k, v in _MODE_CODE.items()}
_INF = math.inf
RELAX_S = 1.0   # s, time constant of an integral initialised beyond its clamp relaxing back to it


# ------------------------------------------------------------------------------------ one channel
# A channel (one body axis or joint) is one row of the controller's channel table (float64), so
# that the whole tick runs in one compiled call. Columns:
(_C_MODE, _C_SWF, _C_IP, _C_IV, _C_VPREV, _C_HAS_VPREV, _C_SP, _C_HAS_SP, _C_VSP, _C_FSP, _C_OUT,
 _C_VREF, _C_POS, _C_HAS_POS, _C_VEL, _C_HAS_VEL, _C_UMAX, _C_VMAX, _C_CASC, _C_YMAX, _C_VSPMAX,
 _C_LO, _C_HI) = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 15, 16, 19, 20, 21, 22, 23, 24, 25, 26)
NCOL = 27           # _C_POS and _C_VEL hold p, i, d (3 columns each); _C_SWF is -1 for "none"
# _C_UMAX bounds the integral and triggers the anti-windup; _C_YMAX clamps the output (umax, or inf
# on body axes with wrench_clamp="none"); _C_VSPMAX clamps a velocity setpoint (a joint's vmax,
# inf on body axes); _C_LO/_C_HI: a joint's position limits (+-inf when none).


@njit
def _closest_to_zero(target: float, pd: float, lim: float) -> float:
    """The integral I nearest 0 with clamp(pd + I, +-lim) == target (may exceed +-lim: see _pid)."""
    lo = hi = target - pd
    if target >= lim:
        hi = _INF
    elif target <= -lim:
        lo = -_INF
    return 0.0 if lo <= 0.0 <= hi else (lo if lo > 0.0 else hi)


@njit
def _pid(c, g: int, e: float, deriv: float, integral: float, lim: float, ylim: float, dt: float,
         relax: bool):
    """-> (output clamped to +-ylim, new integral) of the loop whose gains start at column g of
    row c: conditional integration (the output beyond +-lim) + integral clamp (+-lim).

    An integral beyond +-lim only exists after a bumpless initialisation that needed it (a
    large D term at the switch); from the tick after the switch (`relax`) it relaxes to the
    clamp with time constant RELAX_S, and integration cannot push it further out.
    """
    decay = max(0.0, 1.0 - dt / RELAX_S) if relax else 1.0
    pd = c[g] * e - c[g + 2] * deriv
    y = pd + integral
    i_new = integral
    if not ((y > lim and e > 0.0) or (y < -lim and e < 0.0)):
        i_new += c[g + 1] * e * dt
    if i_new > lim:
        i_new = lim if integral <= lim else min(i_new, lim + (integral - lim) * decay)
    elif i_new < -lim:
        i_new = -lim if integral >= -lim else max(i_new, -lim + (integral + lim) * decay)
    y = pd + i_new
    return max(-ylim, min(ylim, y)), i_new


@njit
def _velocity_error(c, vref: float, q: float, v: float) -> float:
    """vref - v, or 0 while the channel sits at a position limit and vref pushes beyond it
    (freefloating's joint rule; body rows have infinite limits)."""
    if (q >= c[_C_HI] and vref > 0.0) or (q <= c[_C_LO] and vref < 0.0):
        return 0.0
    return vref - v


@njit
def _velocity_setpoint(c) -> float:
    """The velocity mode's reference: the setpoint clamped to +-_C_VSPMAX."""
    return max(-c[_C_VSPMAX], min(c[_C_VSPMAX], c[_C_VSP]))


@njit
def _bumpless(c, old: int, e: float, q: float, v: float, acc: float) -> None:
    """Integrals of row c after a switch from mode `old`: the output continues (see module doc)."""
    new = int(c[_C_MODE])
    cascaded = c[_C_CASC] != 0.0
    ymax = c[_C_YMAX]
    keep_iv = cascaded and ((old == _POS and new == _VEL) or (old == _VEL and new == _POS))
    c[_C_IP] = 0.0
    if not keep_iv:
        c[_C_IV] = 0.0
    if old == _OFF or new == _OFF or new == _EFF or new == _THR:
        return
    y0 = c[_C_OUT]
    P, V = _C_POS, _C_VEL
    if new == _VEL:
        if not keep_iv:
            ev = _velocity_error(c, _velocity_setpoint(c), q, v)
            c[_C_IV] = _closest_to_zero(y0, c[V] * ev - c[V + 2] * acc, ymax)
    elif not cascaded:
        c[_C_IP] = _closest_to_zero(y0, c[P] * e - c[P + 2] * v, ymax)
    else:
        # the outer loop continues the previous velocity reference (or the measured velocity)
        target = c[_C_VREF] if old == _VEL else v
        c[_C_IP] = _closest_to_zero(target, c[P] * e - c[P + 2] * v, c[_C_VMAX])
        if not keep_iv:
            c[_C_IV] = _closest_to_zero(y0, c[V] * _velocity_error(c, target, q, v) - c[V + 2] * acc, ymax)


@njit
def _channel_update(c, e: float, q: float, v: float, dt: float) -> float:
    """Effort (N, N m) of row c for position error `e`, measured position `q` (joints; read only
    against the row's limits) and measured velocity `v` along it."""
    mode = int(c[_C_MODE])
    acc = (v - c[_C_VPREV]) / dt if c[_C_HAS_VPREV] != 0.0 else 0.0
    c[_C_VPREV] = v
    c[_C_HAS_VPREV] = 1.0
    relax = c[_C_SWF] < 0.0
    if not relax:
        _bumpless(c, int(c[_C_SWF]), e, q, v, acc)
        c[_C_SWF] = -1.0
    umax, ymax, vmax = c[_C_UMAX], c[_C_YMAX], c[_C_VMAX]
    if mode == _OFF:
        out = 0.0
    elif mode == _EFF:
        out = max(-ymax, min(ymax, c[_C_FSP]))
    elif mode == _VEL:
        vref = _velocity_setpoint(c)
        c[_C_VREF] = vref
        out, c[_C_IV] = _pid(c, _C_VEL, _velocity_error(c, vref, q, v), acc, c[_C_IV], umax, ymax, dt, relax)
    elif c[_C_CASC] != 0.0:
        vref, c[_C_IP] = _pid(c, _C_POS, e, v, c[_C_IP], vmax, vmax, dt, relax)
        c[_C_VREF] = vref
        out, c[_C_IV] = _pid(c, _C_VEL, _velocity_error(c, vref, q, v), acc, c[_C_IV], umax, ymax, dt, relax)
    else:
        out, c[_C_IP] = _pid(c, _C_POS, e, v, c[_C_IP], umax, ymax, dt, relax)
    c[_C_OUT] = out
    return out


def _column(col: int, kind=float):
    """Attribute of _Channel stored in column `col` of its row."""
    return property(lambda self: kind(self.row[col]),
                    lambda self, val: self.row.__setitem__(col, float(val)))


def _optional(col: int, flag: int, kind=float):
    """Attribute that may be None (flag column 0)."""
    def get(self):
        return kind(self.row[col]) if self.row[flag] != 0.0 else None

    def set_(self, val):
        self.row[flag] = 0.0 if val is None else 1.0
        if val is not None:
            self.row[col] = float(val)
    return property(get, set_)


def _gains(col: int, flag: int):
    """[p, i, d] of one loop, or None when the loop has no gains."""
    def get(self):
        return self.row[col:col + 3].tolist() if self.row[flag] != 0.0 else None

    def set_(self, val):
        self.row[flag] = 0.0 if val is None else 1.0
        self.row[col:col + 3] = (0.0, 0.0, 0.0) if val is None else val
    return property(get, set_)


class _Channel:
    """One body axis or joint: its two PIDs, mode, setpoints and state, stored in `row` (a view
    of the controller's channel table, columns _C_*) for the compiled tick."""

    __slots__ = ("name", "row")
    mode = _column(_C_MODE, int)
    switched_from = property(   # old mode code, handled at the next update; None: no switch pending
        lambda self: int(self.row[_C_SWF]) if self.row[_C_SWF] >= 0.0 else None,
        lambda self, val: self.row.__setitem__(_C_SWF, -1.0 if val is None else float(val)))
    ip = _column(_C_IP)
    iv = _column(_C_IV)
    v_prev = _optional(_C_VPREV, _C_HAS_VPREV)
    sp = _optional(_C_SP, _C_HAS_SP)   # position setpoint; None = latch the measured value next update
    vsp = _column(_C_VSP)
    fsp = _column(_C_FSP)
    out = _column(_C_OUT)               # last effort demand
    vref = _column(_C_VREF)             # last velocity reference of the velocity loop
    pos = _gains(_C_POS, _C_HAS_POS)
    vel = _gains(_C_VEL, _C_HAS_VEL)
    umax = _column(_C_UMAX)
    vmax = _column(_C_VMAX)
    cascaded = _column(_C_CASC, bool)
    ymax = _column(_C_YMAX)
    vspmax = _column(_C_VSPMAX)
    lower = _column(_C_LO)
    upper = _column(_C_HI)

    def __init__(self, name: str, row: np.ndarray, gains: ChannelGains | None, umax: float, vmax: float,
                 cascaded: bool, ymax: float, vspmax: float = _INF, lower: float = -_INF,
                 upper: float = _INF):
        self.name = name
        self.row = row
        self.ymax, self.vspmax, self.lower, self.upper = ymax, vspmax, lower, upper
        self.pos = [gains.position.p, gains.position.i, gains.position.d] if gains and gains.position else None
        self.vel = [gains.velocity.p, gains.velocity.i, gains.velocity.d] if gains and gains.velocity else None
        self.umax, self.vmax, self.cascaded = umax, vmax, cascaded
        self.mode = _OFF
        self.switched_from = None
        self.ip = self.iv = 0.0
        self.v_prev = None
        self.sp = None
        self.vsp = 0.0
        self.fsp = 0.0
        self.out = 0.0
        self.vref = 0.0

    def needs(self, mode: int) -> str | None:
        """Name of the missing gains loop for `mode`, or None when it can run."""
        if mode == _POS and (self.pos is None or (self.cascaded and self.vel is None)):
            return "position" if self.pos is None else "velocity"
        if mode == _VEL and self.vel is None:
            return "velocity"
        return None

    def set_mode(self, mode: int) -> None:
        if mode != self.mode:
            if self.switched_from is None:
                self.switched_from = self.mode
            self.mode = mode

    def command(self, mode: int, value: float) -> None:
        """Switch to `mode` with its setpoint `value` (position, velocity or effort)."""
        setattr(self, {_POS: "sp", _VEL: "vsp", _EFF: "fsp"}[mode], value)
        self.set_mode(mode)

    def set_loop(self, loop: str, p: float, i: float, d: float) -> None:
        setattr(self, "pos" if loop == "position" else "vel", [p, i, d])


# ------------------------------------------------------------------------------ the compiled tick
_IHEAD = 5   # ibuf: nb (body channels), nj, n (fixed thrusters), scale (eq. 5), thruster mode; body axes
# fbuf: the channel table, the allocation's arrays, then the measurement (the first
# StateLayout(nj).control_size entries of an entity's state) and the result (ControlLayout(nj, n))


def _buffer_size(nb: int, nj: int, n: int) -> int:
    return (nb + nj) * NCOL + 14 * n + StateLayout(nj).control_size + ControlLayout(nj, n).size


@njit
def _layout(fbuf, ibuf):
    """Views into the packed buffers: (channel table (nb+nj, NCOL), pinv6 (n,6), T_raw (6,n),
    umax (n,), direct efforts (n,), measurement (JOINTS+2nj,), result (ControlLayout))."""
    nb, nj, n = ibuf[0], ibuf[1], ibuf[2]
    o = (nb + nj) * NCOL
    table = fbuf[:o].reshape((nb + nj, NCOL))
    pinv6 = fbuf[o:o + 6 * n].reshape((n, 6))
    o += 6 * n
    T_raw = fbuf[o:o + 6 * n].reshape((6, n))
    o += 6 * n
    umax = fbuf[o:o + n]
    direct = fbuf[o + n:o + 2 * n]
    o += 2 * n
    meas = fbuf[o:o + JOINTS + 2 * nj]
    o += JOINTS + 2 * nj
    res = fbuf[o:o + CONTROL_JOINTS + 2 * nj + 2 * n]
    return table, pinv6, T_raw, umax, direct, meas, res


@njit
def _tick(fbuf, ibuf, dt):
    """One control tick of every channel and the allocation, from the measurement into the result."""
    table, pinv6, T_raw, umax, direct, meas, res = _layout(fbuf, ibuf)
    nb, nj, n = ibuf[0], ibuf[1], ibuf[2]
    body_index = ibuf[_IHEAD:_IHEAD + nb]
    res[:BODY_WRENCH] = math.nan           # demand and the three setpoint/error blocks
    res[WRENCH_DEMAND:WRENCH_DEMAND + 6] = 0.0
    wrench = res[BODY_WRENCH:BODY_WRENCH + 6]
    u0 = CONTROL_JOINTS + 2 * nj
    u = res[u0:u0 + n]
    load = res[u0 + n:u0 + 2 * n]
    if ibuf[4] != 0:                       # thruster mode
        direct_into(T_raw, umax, direct, u, wrench, load)
        for k in range(nb):
            a = body_index[k]
            c = table[k]
            c[_C_OUT] = wrench[a]          # what a later switch to a PID continues from
            c[_C_VPREV] = meas[V_BODY + a]  # the body twist: v_body then w_body
            c[_C_HAS_VPREV] = 1.0
            c[_C_SWF] = -1.0               # a later switch starts from thruster mode
    else:
        err = np.zeros(6)
        any_pos = False
        for k in range(nb):
            any_pos = any_pos or table[k, _C_MODE] == _POS
        if any_pos:
            # body-frame pose error of the position-mode axes; the others keep the measured pose
            px, py, pz = meas[POSITION], meas[POSITION + 1], meas[POSITION + 2]
            qx, qy, qz, qw = (meas[QUATERNION_XYZW], meas[QUATERNION_XYZW + 1],
                              meas[QUATERNION_XYZW + 2], meas[QUATERNION_XYZW + 3])
            r, p, y = quat_to_rpy(qx, qy, qz, qw)
            des = np.array((px, py, pz, r, p, y))
            for k in range(nb):
                c = table[k]
                if c[_C_MODE] == _POS:
                    a = body_index[k]
                    if c[_C_HAS_SP] == 0.0:
                        c[_C_SP] = (px, py, pz, r, p, y)[a]
                        c[_C_HAS_SP] = 1.0
                    des[a] = c[_C_SP]
                    res[POSITION_SETPOINT + a] = c[_C_SP]
            err[0], err[1], err[2] = rotate_inverse(qx, qy, qz, qw, des[0] - px, des[1] - py, des[2] - pz)
            dx, dy, dz, dw = rpy_to_quat(des[3], des[4], des[5])
            err[3], err[4], err[5] = orientation_error(qx, qy, qz, qw, dx, dy, dz, dw)
        for k in range(nb):
            a = body_index[k]
            c = table[k]
            res[WRENCH_DEMAND + a] = _channel_update(c, err[a], 0.0, meas[V_BODY + a], dt)
            if c[_C_MODE] == _POS:
                res[POSITION_ERROR + a] = err[a]
            elif c[_C_MODE] == _VEL:
                res[VELOCITY_SETPOINT + a] = c[_C_VSP]
        allocate_into(pinv6, T_raw, umax, ibuf[3] != 0, res[WRENCH_DEMAND:WRENCH_DEMAND + 6], u, wrench, load)
    for k in range(nj):
        c = table[nb + k]
        q, qd = meas[JOINTS + k], meas[JOINTS + nj + k]
        res[CONTROL_JOINTS + nj + k] = math.nan
        if c[_C_MODE] == _POS:
            if c[_C_HAS_SP] == 0.0:
                c[_C_SP] = q
                c[_C_HAS_SP] = 1.0
            res[CONTROL_JOINTS + nj + k] = c[_C_SP]
            res[CONTROL_JOINTS + k] = _channel_update(c, c[_C_SP] - q, q, qd, dt)
        else:
            res[CONTROL_JOINTS + k] = _channel_update(c, 0.0, q, qd, dt)


# -------------------------------------------------------------------------------- the controller
@dataclass(frozen=True)
class PidState:
    """Snapshot of one body axis or joint (for logging and tests).

    setpoint: position setpoint (None until latched); integrals hold ki * sum(e dt) (effort units,
    or velocity units for the cascaded outer loop); velocity_reference: the velocity loop's last
    reference; max_effort / max_velocity: the clamps (inf when none).
    """
    name: str
    mode: str
    setpoint: float | None
    velocity_setpoint: float
    effort_setpoint: float
    integral_position: float
    integral_velocity: float
    velocity_reference: float
    max_effort: float
    max_velocity: float
    cascaded: bool
    position_gains: LoopGains | None
    velocity_gains: LoopGains | None


@dataclass
class ControlOutput:
    """One control tick's result (all float64 arrays, new each tick).

    body_wrench (6,): [f; tau] base-link frame, about the base-link origin: T u of the fixed thrusters
      (with joint_efforts, what PhysicsWorld.apply_control takes).
    wrench_demand (6,): the PIDs' desired wrench (0 on uncontrollable / uncontrolled axes).
    thruster_efforts (n,), thruster_load (n,) signed % of max effort: every thruster in robot order.
    link_forces: steering thruster link -> (3,) force in that link's frame (0, 0, -u).
    joint_efforts (nj,): movable joints in `joint_names` order (N m or N), clamped to URDF limits.
    position_setpoint (6,): scene frame x y z roll pitch yaw; NaN on axes not in position mode.
    position_error (6,): body frame, orientation as rotation-vector components (rad); NaN likewise.
    velocity_setpoint (6,): body frame u v w p q r; NaN on axes not in velocity mode.
    joint_setpoint (nj,): position setpoints; NaN for joints not in position mode.
    """
    body_wrench: np.ndarray
    wrench_demand: np.ndarray
    thruster_efforts: np.ndarray
    thruster_load: np.ndarray
    link_forces: dict
    joint_efforts: np.ndarray
    joint_names: tuple
    position_setpoint: np.ndarray
    position_error: np.ndarray
    velocity_setpoint: np.ndarray
    joint_setpoint: np.ndarray


def terminal_velocity(wrench: float, linear: float, quadratic: float) -> float:
    """Speed where damping l v + q v^2 balances `wrench` (inf without damping)."""
    if quadratic > 0.0:
        return (-linear + math.sqrt(linear * linear + 4.0 * quadratic * wrench)) / (2.0 * quadratic)
    if linear > 0.0:
        return wrench / linear
    return _INF


def _joint_limits(js) -> tuple[float, float]:
    """(lower, upper) position limits of a joint spec; +-inf where the URDF gives none."""
    lo = js.lower if js.lower is not None and js.type != "continuous" else -_INF
    hi = js.upper if js.upper is not None and js.type != "continuous" else _INF
    return float(lo), float(hi)


class VehicleController:
    """The low-level controller of one vehicle (body axes + arm joints + thrusters), stepped by `update`.

    allocation: "scale" (eq. 5) or "saturate" (eq. 4); controller: "parallel" or "cascaded" (None:
    the gains' YAML `cascaded_position` per group, default parallel); wrench_clamp: "none"
    (freefloating: the raw PID wrench goes into T+) or "axis" (each body axis's demand clamped to
    its maximum wrench first). Commands take an optional (file, line) for the warnings they may
    raise (e.g. a command on an uncontrollable axis).
    """

    def __init__(self, robot: RobotSpec, gains: Gains | None = None, allocation: str = "scale",
                 controller: str | None = None, diag: Diagnostics | None = None, wrench_clamp: str = "none"):
        if controller is not None and controller not in CONTROLLERS:
            raise ValueError(f"controller '{controller}' unknown (expected {', '.join(CONTROLLERS)})")
        if wrench_clamp not in WRENCH_CLAMPS:
            raise ValueError(f"wrench_clamp '{wrench_clamp}' unknown (expected {', '.join(WRENCH_CLAMPS)})")
        self.wrench_clamp = wrench_clamp
        gains = gains if gains is not None else Gains()
        self.robot = robot
        self.diag = diag if diag is not None else Diagnostics()
        self.allocator = Allocator(robot, allocation)
        al = self.allocator
        body_casc = controller == "cascaded" if controller else bool(gains.body_cascaded)
        joint_casc = controller == "cascaded" if controller else bool(gains.joints_cascaded)
        hydro = None
        try:
            hydro = robot.link(robot.base_link).hydro
        except KeyError:
            pass
        self.body_axes: tuple[str, ...] = al.axes
        self._body_index = tuple(int(a) for a in al.rows)
        joints = robot.movable_joints
        self._pack(len(self._body_index), len(joints))
        self._body: list[_Channel] = []
        for a in self._body_index:
            g = gains.body.get(AXES[a])
            vmax = g.max_velocity if g and g.max_velocity else terminal_velocity(
                al.max_wrench[a], hydro.linear[a] * hydro.density if hydro else 0.0,
                hydro.quadratic[a] * hydro.density if hydro else 0.0)
            wmax = float(al.max_wrench[a])
            self._body.append(_Channel(AXES[a], self._table[len(self._body)], g, wmax, vmax, body_casc,
                                       wmax if wrench_clamp == "axis" else _INF))
        self._body_by_name = {c.name: c for c in self._body}
        self.joint_names: tuple[str, ...] = tuple(j.name for j in joints)
        self._joint_specs = {j.name: j for j in joints}
        self._joints: list[_Channel] = []
        for j in joints:
            umax = j.effort if j.effort and j.effort > 0 else _INF
            vmax = j.velocity if j.velocity and j.velocity > 0 else _INF
            # freefloating clamps a joint's velocity setpoint to +-vmax and zeroes the velocity
            # error at a limit the setpoint pushes beyond
            self._joints.append(_Channel(j.name, self._table[len(self._body) + len(self._joints)],
                                         gains.joints.get(j.name), umax, vmax, joint_casc, umax, vmax,
                                         *_joint_limits(j)))
        self._joint_by_name = {c.name: c for c in self._joints}
        # thrusters: fixed ones are allocated; steering ones only take direct efforts
        self.thruster_names: tuple[str, ...] = tuple(t.name for t in robot.thrusters)
        self._thr = {t.name: t for t in robot.thrusters}
        self._fixed_idx = np.array([i for i, t in enumerate(robot.thrusters) if t.kind == "fixed"], dtype=int)
        self._steer = [(i, t.name, t.link, float(t.effort)) for i, t in enumerate(robot.thrusters)
                       if t.kind != "fixed"]
        self._steer_u = {name: 0.0 for _, name, _, _ in self._steer}
        missing = [c.name for c in self._body + self._joints if c.pos is None and c.vel is None]
        if missing and (gains.body or gains.joints):
            self.diag.warn(gains.files[0] if gains.files else robot.source, 0,
                           f"no gains for {', '.join(missing)} of '{robot.name}': only effort mode "
                           "is available there")

    def _pack(self, nb: int, nj: int) -> None:
        """The packed buffers of the compiled tick (`_tick`) and the views the API uses."""
        al = self.allocator
        n = al.n
        self._fbuf = np.zeros(_buffer_size(nb, nj, n))
        self._ibuf = np.zeros(_IHEAD + nb, np.int64)
        self._ibuf[:_IHEAD] = nb, nj, n, al.mode == "scale", 0
        self._ibuf[_IHEAD:] = self._body_index
        self._table, pinv6, T_raw, umax, self._direct, self._meas, self._res = _layout(self._fbuf, self._ibuf)
        pinv6[:], T_raw[:], umax[:] = al.pinv6, al.T_raw, al.umax
        self._nmeas = StateLayout(nj).control_size
        cl = ControlLayout(nj, n)
        assert self._res.size == cl.size
        self._res_slices = tuple(cl.slices.values())     # in ControlLayout.FIELDS order

    @property
    def thruster_mode(self) -> bool:
        """True while the fixed thrusters take direct efforts (body mode "thruster")."""
        return bool(self._ibuf[4])

    @thruster_mode.setter
    def thruster_mode(self, on: bool) -> None:
        self._ibuf[4] = bool(on)

    # ---------------------------------------------------------------------------- commands
    def _body_channels(self, axes, mode: str, file, line) -> list[_Channel]:
        names = self.body_axes if axes is None else tuple(axes)
        out = []
        for name in names:
            if name not in AXES:
                raise input_error(file, line, f"unknown axis '{name}' (expected one of {', '.join(AXES)})", KeyError)
            ch = self._body_by_name.get(name)
            if ch is None:
                self.diag.warn(file, line, f"axis '{name}' of '{self.robot.name}' is not controllable "
                               f"(controllable: {', '.join(self.body_axes) or 'none'}): command ignored")
                continue
            if self._usable(ch, mode, "axis", file, line):
                out.append(ch)
        return out

    def _usable(self, ch: _Channel, mode: str, kind: str, file, line) -> bool:
        """False (with a warning) when `ch` lacks the gains `mode` needs."""
        missing = ch.needs(_MODE_CODE[mode])
        if missing:
            self.diag.warn(file, line, f"no {missing} gains for {kind} '{ch.name}': {mode} command ignored")
        return not missing

    def _leave_thruster_mode(self) -> None:
        """Axes not named by the command that leaves thruster mode become uncontrolled."""
        if self.thruster_mode:
            self.thruster_mode = False
            self._direct[:] = 0.0
            for ch in self._body:
                ch.set_mode(_OFF)

    def set_body_mode(self, mode: str, axes: Iterable[str] | None = None, file=None, line=None) -> None:
        """Switch body axes (default: all controllable) to `mode` (conventions.CONTROLLER_BODY_MODES),
        keeping setpoints.

        A position axis without a setpoint holds the pose measured at the next update. "thruster"
        is vehicle-wide: the PIDs stop and the fixed thrusters take `set_thruster_efforts` values
        (0 until given); leaving it, axes not named are uncontrolled.
        """
        if mode not in CONTROLLER_BODY_MODES:
            raise input_error(file, line, f"unknown body mode '{mode}' (expected one of "
                              f"{', '.join(CONTROLLER_BODY_MODES)})")
        if mode == "thruster":
            self.thruster_mode = True
            for ch in self._body:
                ch.set_mode(_THR)
            return
        chans = self._body_channels(axes, mode, file, line)
        self._leave_thruster_mode()
        for ch in chans:
            ch.set_mode(_MODE_CODE[mode])

    def set_body_setpoint(self, mode: str, values: dict[str, float], file=None, line=None) -> None:
        """Command `mode` on the axes named by `values` and set their setpoints.

        Keys: position x y z roll pitch yaw (scene frame, m/rad); velocity u v w p q r (body frame);
        effort fx fy fz tx ty tz (body frame, N / N m).
        """
        keys = SETPOINT_KEYS.get(mode)
        if keys is None:
            raise input_error(file, line, f"unknown setpoint mode '{mode}' (expected one of {', '.join(SETPOINT_KEYS)})")
        axes = []
        for key in values:
            if key not in keys:
                raise input_error(file, line, f"unknown {mode} setpoint '{key}' (expected {', '.join(keys)})", KeyError)
            axes.append(AXES[keys.index(key)])
        chans = self._body_channels(axes, mode, file, line)
        self._leave_thruster_mode()
        code = _MODE_CODE[mode]
        for ch in chans:
            ch.command(code, float(values[keys[AXES.index(ch.name)]]))

    def set_depth(self, z: float, file=None, line=None) -> None:
        """freefloating's `depth` alias: position on z (at `z`, scene frame), roll and pitch (at 0),
        velocity 0 on x, y and yaw. Uncontrollable axes are skipped silently: the alias names
        them all, the user did not."""
        pos = {"z": z, "roll": 0.0, "pitch": 0.0}
        self.set_body_setpoint("position", {a: v for a, v in pos.items() if a in self.body_axes}, file, line)
        vel = {SETPOINT_KEYS["velocity"][AXES.index(a)]: 0.0 for a in ("x", "y", "yaw") if a in self.body_axes}
        if vel:
            self.set_body_setpoint("velocity", vel, file, line)

    def set_thruster_efforts(self, efforts: dict[str, float], file=None, line=None) -> None:
        """Direct efforts (N) per thruster name (clamped to +-effort). Naming a fixed thruster
        puts the body in thruster mode; steering thrusters are always driven this way."""
        for name, val in efforts.items():
            t = self._thr.get(name)
            if t is None:
                raise input_error(file, line, f"unknown thruster '{name}' (expected one of "
                                  f"{', '.join(self.thruster_names) or 'none'})", KeyError)
            if t.kind == "fixed":
                if not self.thruster_mode:
                    self.set_body_mode("thruster")
                self._direct[self.allocator.names.index(name)] = float(val)
            else:
                self._steer_u[name] = float(val)

    def _joint_channels(self, names, mode: str, file, line) -> list[_Channel]:
        names = self.joint_names if names is None else tuple(names)
        out = []
        for name in names:
            ch = self._joint_by_name.get(name)
            if ch is None:
                raise input_error(file, line, f"'{self.robot.name}' has no movable joint '{name}' "
                                  f"(expected one of {', '.join(self.joint_names) or 'none'})", KeyError)
            if self._usable(ch, mode, "joint", file, line):
                out.append(ch)
        return out

    def set_joint_mode(self, mode: str, joints: Iterable[str] | None = None, file=None, line=None) -> None:
        """Switch joints (default all movable) to position / velocity / effort, keeping setpoints."""
        if mode not in JOINT_MODES:
            raise input_error(file, line, f"unknown joint mode '{mode}' (expected one of {', '.join(JOINT_MODES)})")
        for ch in self._joint_channels(joints, mode, file, line):
            ch.set_mode(_MODE_CODE[mode])

    def set_joint_setpoint(self, mode: str, values: dict[str, float], file=None, line=None) -> None:
        """Command `mode` on the named joints with setpoints (position clamped to the URDF limits)."""
        if mode not in JOINT_MODES:
            raise input_error(file, line, f"unknown joint mode '{mode}' (expected one of {', '.join(JOINT_MODES)})")
        code = _MODE_CODE[mode]
        for ch in self._joint_channels(list(values), mode, file, line):
            val = float(values[ch.name])
            if code == _POS:
                lo, hi = _joint_limits(self._joint_specs[ch.name])
                if not lo <= val <= hi:
                    self.diag.warn(file, line, f"joint '{ch.name}' setpoint {val:g} outside its limits "
                                   f"[{lo:g}, {hi:g}]: clamped")
                    val = max(lo, min(hi, val))
            ch.command(code, val)

    def set_gains(self, name: str, loop: str, p: float | None = None, i: float | None = None,
                  d: float | None = None, file=None, line=None) -> None:
        """Retune one loop of an axis or joint at run time (unspecified gains keep their value).

        Bumpless for i (the integral holds ki * sum(e dt)); a change of p or d changes the output
        at once, as in the paper's dynamic reconfigure.
        """
        if loop not in LOOPS:
            raise input_error(file, line, f"unknown gains loop '{loop}' (expected {', '.join(LOOPS)})")
        ch = self._body_by_name.get(name) or self._joint_by_name.get(name)
        if ch is None:
            if name in AXES:
                self.diag.warn(file, line, f"axis '{name}' is not controllable: gains ignored")
                return
            raise input_error(file, line, f"no axis or joint '{name}' (axes: {', '.join(self.body_axes)}; "
                              f"joints: {', '.join(self.joint_names) or 'none'})", KeyError)
        old = ch.pos if loop == "position" else ch.vel
        new = list(old) if old else [None, 0.0, 0.0]
        for k, val in enumerate((p, i, d)):
            if val is not None:
                if not (math.isfinite(val) and val >= 0):
                    raise input_error(file, line, f"gain {'pid'[k]}={val} invalid (expected a finite value >= 0)")
                new[k] = float(val)
        if new[0] is None:
            raise input_error(file, line, f"'{name}' has no {loop} gains yet: p is required")
        ch.set_loop(loop, *new)

    # ------------------------------------------------------------------------------ state views
    def body_mode(self, axis: str) -> str:
        """'off' | 'position' | 'velocity' | 'effort' | 'thruster' for a controllable axis."""
        return "thruster" if self.thruster_mode else _MODE_NAME[self._body_by_name[axis].mode]

    def joint_mode(self, joint: str) -> str:
        return _MODE_NAME[self._joint_by_name[joint].mode]

    def pid_state(self, name: str) -> PidState:
        """State of a controllable axis or movable joint (KeyError for other names)."""
        ch = self._body_by_name.get(name) or self._joint_by_name[name]
        mode = "thruster" if ch.mode == _THR else _MODE_NAME[ch.mode]
        return PidState(ch.name, mode, ch.sp, ch.vsp, ch.fsp, ch.ip, ch.iv, ch.vref, ch.umax, ch.vmax,
                        ch.cascaded, LoopGains(*ch.pos) if ch.pos else None,
                        LoopGains(*ch.vel) if ch.vel else None)

    def axis_max_wrench(self, axis: str) -> float:
        return float(self.allocator.max_wrench[AXES.index(axis)])

    # ------------------------------------------------------------------------------------ tick
    def update(self, dt: float, state: np.ndarray) -> ControlOutput:
        """One control tick (one compiled call) from an entity's state array, laid out by
        layouts.StateLayout(nj) (`PhysicsWorld.read_state` returns it): position, quaternion_xyzw
        (scene frame), v_body, w_body (base-link frame), q, qd in `joint_names` order; the entries
        after qd are not read. `StateLayout(nj).pack(...)` builds one from its fields."""
        self._meas[:] = state[:self._nmeas]
        _tick(self._fbuf, self._ibuf, dt)
        flat = self._res.copy()        # one copy, then views: the output's arrays are new each tick
        demand, psp, perr, vsp, wrench, jeff, jsp, u, load = [flat[s] for s in self._res_slices]
        n_all = len(self.thruster_names)
        if n_all == len(u):
            efforts, loads = u, load
        else:
            efforts = np.zeros(n_all)
            efforts[self._fixed_idx] = u
            loads = np.zeros(n_all)
            loads[self._fixed_idx] = load
        link_forces = {}
        for i, name, link, umax in self._steer:
            us = max(-umax, min(umax, self._steer_u[name]))
            efforts[i] = us
            loads[i] = 100.0 * us / umax
            link_forces[link] = np.array((0.0, 0.0, -us))
        return ControlOutput(wrench, demand, efforts, loads, link_forces, jeff, self.joint_names, psp,
                             perr, vsp, jsp)
