"""Statics of the project's recovery robots (robots/STATICS.md is this script's output, explained).

    .venv/bin/python robots/statics.py          # prints the numbers STATICS.md quotes

Everything is computed from the xacros through uwscene.robot (RobotSpec, link_transforms) and
uwscene.allocation, so the numbers follow the files. Frames: the g500 base link (x forward, y left,
z up, origin at the centre of the frame); the scene is z up. The recovery poses come from
scenes/blackbox_recovery.scenario.xml and the box from scenes/blackbox_recovery.xml.
Pure numpy: no DART.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:        # run as a script from a checkout
    sys.path.insert(0, str(HERE.parent))

from uwscene.allocation import Allocator            # noqa: E402
from uwscene.robot import RobotSpec, link_transforms, load_robot  # noqa: E402

G = 9.81
G500_ARM = HERE / "g500" / "g500_arm.xacro"
BLACKBOX = HERE / "blackbox" / "blackbox.xacro"

SCENES = HERE.parent / "scenes"
SCENARIO = SCENES / "blackbox_recovery.scenario.xml"   # the poses checked here are the ones it plays

HOOK_CUP = ((0.015, -0.19), (0.13, -0.19))   # shank and tip inner faces at the cup floor, hook frame
HOOK_TIP_TOP = (0.145, -0.12)


def _catch_pose(spec: RobotSpec, slew: float) -> dict[str, float]:
    """Where a hanging load drags the arm: Shoulder and Elbow at their upper limits."""
    return {"Slew": slew, "Shoulder": spec.joint("Shoulder").upper, "Elbow": spec.joint("Elbow").upper}


def recovery_plan(path: Path = SCENARIO) -> dict:
    """The recovery scenario's key poses: `idle` (joint setpoints at t = 0), `approach` (the body
    position setpoint in force just before the last one, scene frame), `recovery` (the joint
    setpoints in force then), `lift_iteration` (the last body position command: the lift), and
    the scene file."""
    from uwscene.scenario import BodyCommand, JointsCommand, parse_scenario

    sc = parse_scenario(path)
    body_cmds = [(at, c) for at in sc.timeline for c in at.commands
                 if isinstance(c, BodyCommand) and c.mode == "position"]
    lift_at = body_cmds[-1][0]
    joints: dict[str, float] = {}
    body: dict[str, float] = {}
    idle = None
    for at in sc.timeline:
        if at.time >= lift_at.time:
            break
        for cmd in at.commands:
            if isinstance(cmd, JointsCommand) and cmd.mode == "position":
                joints.update(cmd.values)
            elif isinstance(cmd, BodyCommand) and cmd.mode == "position":
                body.update(cmd.values)
        if at.time == 0.0:
            idle = dict(joints)
    return {"idle": idle, "approach": body, "recovery": joints, "lift_iteration": lift_at.iteration,
            "scene": sc.scene}


def _seabed_floor_z() -> float:
    """The level floor of the recovery site, from the seabed generator."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("make_seabed", SCENES / "seabed" / "make_seabed.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return float(mod.FLOOR_Z)


def _point(T: np.ndarray, xyz) -> np.ndarray:
    return (T @ np.r_[np.asarray(xyz, float), 1.0])[:3]


def mass_and_buoyancy(spec: RobotSpec, q: dict[str, float] | None = None) -> dict:
    """Total mass (kg), weight and buoyancy (N), centre of gravity and of buoyancy (3,) in the
    root frame for joint positions q."""
    T = link_transforms(spec, q)
    m = w_b = 0.0
    cg = np.zeros(3)
    cb = np.zeros(3)
    for lk in spec.links:
        if lk.inertial is None:
            continue
        mi = lk.inertial.mass
        m += mi
        cg += mi * _point(T[lk.name], lk.inertial.origin.xyz)
        if lk.hydro is not None:
            bi = mi * G * lk.hydro.compensation * lk.hydro.density
            w_b += bi
            cb += bi * _point(T[lk.name], lk.hydro.cob)
    return {"mass": m, "weight": m * G, "buoyancy": w_b, "net_up": w_b - m * G,
            "cog": cg / m, "cob": cb / w_b if w_b else cg / m}


def hook_points(spec: RobotSpec, q: dict[str, float]) -> dict[str, np.ndarray]:
    """Hook geometry in the base frame: every collision-box corner (N, 3), the cup floor at the
    shank and at the tip, and the tip's top."""
    T = link_transforms(spec, q)["hook"]
    corners = []
    for g in spec.link("hook").collisions:
        c, h = np.asarray(g.origin.xyz), np.asarray(g.size) / 2
        for s in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).T.reshape(-1, 3):
            corners.append(_point(T, c + s * h))
    (sx, sz), (tx, tz) = HOOK_CUP
    return {"corners": np.array(corners), "shank": _point(T, (sx, 0, sz)),
            "tip": _point(T, (tx, 0, tz)), "tip_top": _point(T, (HOOK_TIP_TOP[0], 0, HOOK_TIP_TOP[1]))}


def holding_torques(spec: RobotSpec, q: dict[str, float], load_n: float, at) -> dict[str, float]:
    """Static torque (N m) each movable joint must give to hold a vertical load `load_n` (N,
    pointing down) hung at point `at` (3,) of the base frame, vehicle level."""
    T = link_transforms(spec, q)
    f = np.array([0.0, 0.0, -load_n])
    out = {}
    for j in spec.movable_joints:
        Tj = T[j.child]                       # the child frame sits on the joint axis
        axis = Tj[:3, :3] @ np.asarray(j.axis)
        out[j.name] = float(np.cross(np.asarray(at) - Tj[:3, 3], f) @ axis)
    return out


# g500 hull model behind the base-link inertia of g500.macro.xacro: (mass kg, centre (y, z) m,
# kind) with hulls as solid cylinders along x (radius 0.15 m, length 1.5 m) and the frame,
# thrusters and electronics as a 1.2 x 0.6 x 0.6 m box of uniform density.
HULL_PARTS = ((15.0, (0.30, 0.30), "hull"), (15.0, (-0.30, 0.30), "hull"),
              (55.0, (0.0, -0.30), "hull"), (15.0, (0.0, -1.0 / 6.0), "frame"))


def component_inertia() -> tuple[float, np.ndarray]:
    """(centre-of-gravity z (m), diagonal inertia (3,) kg m^2 about it) of HULL_PARTS."""
    m = sum(p[0] for p in HULL_PARTS)
    zg = sum(p[0] * p[1][1] for p in HULL_PARTS) / m
    inertia = np.zeros(3)
    for mi, (y, z), kind in HULL_PARTS:
        if kind == "hull":
            r, length = 0.15, 1.5
            own = mi * np.array([r * r / 2, (3 * r * r + length ** 2) / 12, (3 * r * r + length ** 2) / 12])
        else:
            a, b, c = 1.2, 0.6, 0.6
            own = mi * np.array([b * b + c * c, a * a + c * c, a * a + b * b]) / 12
        dz = z - zg
        inertia += own + mi * np.array([y * y + dz * dz, dz * dz, y * y])
    return zg, inertia


def compute() -> dict:
    """All the numbers of STATICS.md, as a flat dict (SI units, angles in rad unless *_deg)."""
    veh = load_robot(G500_ARM)
    box = load_robot(BLACKBOX)
    r: dict = {}
    base = veh.link("base_link")
    zg, inertia = component_inertia()
    r.update(component_cog_z=zg, component_inertia=inertia)
    hb = mass_and_buoyancy(veh)         # the arm is neutral: its pose does not matter
    r.update(vehicle_mass=hb["mass"], vehicle_net_up=hb["net_up"],
             base_mass=base.inertial.mass, base_compensation=base.hydro.compensation)
    bg = base.hydro.cob[2] - base.inertial.origin.xyz[2]
    b_base = base.inertial.mass * G * base.hydro.compensation
    k = b_base * bg                           # N m/rad: restoring moment of the keel, roll and pitch
    ixx, iyy = base.inertial.ixx, base.inertial.iyy
    d_roll, d_pitch = base.hydro.linear[3], base.hydro.linear[4]
    r.update(bg=bg, keel_stiffness=k,
             roll_period=2 * math.pi * math.sqrt(ixx / k), roll_damping_ratio=d_roll / (2 * math.sqrt(k * ixx)),
             pitch_period=2 * math.pi * math.sqrt(iyy / k), pitch_damping_ratio=d_pitch / (2 * math.sqrt(k * iyy)))

    alloc = Allocator(veh)
    heave = np.abs(alloc.T[2]) > 0
    r.update(controllable_axes=alloc.axes, roll_row=alloc.T_raw[3].copy(),
             vertical_capacity=float(alloc.umax[heave].sum()),
             hover_vertical_thrust=-hb["net_up"])
    bb = mass_and_buoyancy(box)
    wet = bb["weight"] - bb["buoyancy"]
    r.update(box_mass=bb["mass"], box_wet_weight=wet,
             lift_margin=r["vertical_capacity"] + hb["net_up"] - wet)

    from uwscene.scene import parse_scene

    plan = recovery_plan()
    idle, rec, ap = plan["idle"], plan["recovery"], plan["approach"]
    scene = parse_scene(plan["scene"])
    box_xyz = np.array(scene.vehicle("blackbox").position)
    seabed_z = _seabed_floor_z()
    catch = _catch_pose(veh, rec["Slew"])
    hp_catch = hook_points(veh, catch)
    hang = (hp_catch["shank"] + hp_catch["tip"]) / 2        # the bar settles on the cup floor
    # carrying: thrusters hold heave and pitch about the base origin with the keel at zero pitch
    z_pitch = alloc.T[[2, 4]][:, heave]
    need = np.array([wet - hb["net_up"], -wet * hang[0]])
    f_heave = np.linalg.solve(z_pitch, need)
    load = 100 * f_heave / alloc.umax[heave]
    r.update(hang_point=hang, carry_thrust=f_heave, carry_load_pct=load,
             pitch_no_thruster_deg=math.degrees(wet * hang[0] / k))
    # the busier thruster capped at its maximum, the other one holding the heave: the keel takes
    # the pitch moment left over
    busy = int(np.argmax(np.abs(load)))
    f_cap = f_heave.copy()
    if abs(f_cap[busy]) > alloc.umax[heave][busy]:
        f_cap[busy] = math.copysign(alloc.umax[heave][busy], f_cap[busy])
        f_cap[1 - busy] = need[0] - f_cap[busy]
    residual = need[1] - z_pitch[1] @ f_cap
    r["pitch_fore_saturated_deg"] = math.degrees(abs(residual) / k)

    hp_rec = hook_points(veh, rec)
    approach = np.array([ap["x"], ap["y"], ap["z"]])
    box_rel = box_xyz - approach          # the box in the base frame at the approach (level, yaw 0)
    bar_rel = hp_rec["shank"].copy()
    bar_rel[1] = box_rel[1]               # the load hangs where the bar crosses the cup
    tau_rec = holding_torques(veh, rec, wet, bar_rel)
    tau_catch = holding_torques(veh, catch, wet, hang)
    # on the way down (the joint-space segment recovery -> limits) the load never gets weaker
    # than the motors: the arm cannot stop before the limits
    lo = {j: math.inf for j in ("Shoulder", "Elbow")}
    for t in np.linspace(0.0, 1.0, 21):
        q = {j: rec[j] + t * (catch[j] - rec[j]) for j in catch}
        hp = hook_points(veh, q)
        tau = holding_torques(veh, q, wet, (hp["shank"] + hp["tip"]) / 2)
        lo = {j: min(lo[j], tau[j]) for j in lo}
    r.update(torque_recovery=tau_rec, torque_catch=tau_catch, torque_min_on_the_way=lo,
             effort_limits={j.name: j.effort for j in veh.movable_joints},
             velocity_limits={j.name: j.velocity for j in veh.movable_joints})

    hp_idle = hook_points(veh, idle)
    idle_low = hp_idle["corners"][:, 2].min()
    case = box.link(box.root).collisions[0]
    lid_rel = box_rel[2] + case.size[2] / 2
    bar_geom = next(g for g in box.link("handle").collisions if g.kind == "cylinder")
    posts = [g for g in box.link("handle").collisions if g.kind == "box"]
    bar_z = lid_rel + bar_geom.origin.xyz[2]
    hull_bottom = min(g.origin.xyz[2] - g.radius for g in base.collisions if g.kind == "cylinder")
    rec_pts = hp_rec["corners"]
    r.update(idle=idle, recovery=rec, approach=approach, lift_iteration=plan["lift_iteration"],
             idle_hook_low=idle_low,
             idle_hook_into_seabed=(seabed_z - approach[2]) - idle_low,
             idle_hook_clear_of_box=(box_rel[1] - case.size[1] / 2) - hp_idle["corners"][:, 1].max(),
             recovery_hook_above_lid=rec_pts[:, 2].min() - lid_rel,
             recovery_tip_below_bar=(bar_z - bar_geom.radius) - hp_rec["tip_top"][2],
             recovery_bar_across_cup=(box_rel[1] - hp_rec["shank"][1]) / (hp_rec["tip"][1] - hp_rec["shank"][1]),
             # the hook's x extent (3 boxes, lean included) against the posts' inner faces
             recovery_hook_x_span=(rec_pts[:, 0].min() - box_rel[0], rec_pts[:, 0].max() - box_rel[0]),
             post_inner_x=min(abs(p.origin.xyz[0]) - p.size[0] / 2 for p in posts),
             hull_above_handle=hull_bottom - (bar_z + bar_geom.radius),
             catch_hook_level=abs(hp_catch["shank"][2] - hp_catch["tip"][2]))
    # the carried box as a pendulum hung at the bar: period from its wet weight and inertia
    arm_len = bar_z - box_rel[2] - box.link(box.root).inertial.origin.xyz[2]   # bar to the box's CoM
    i_pivot = box.link(box.root).inertial.iyy + bb["mass"] * arm_len ** 2
    r["box_pendulum_period"] = 2 * math.pi * math.sqrt(i_pivot / (wet * arm_len))
    return r


def _fmt(v) -> str:
    if isinstance(v, dict):
        return ", ".join(f"{k} {_fmt(x)}" for k, x in v.items())
    if isinstance(v, (tuple, list, np.ndarray)):
        return "(" + ", ".join(_fmt(x) for x in v) + ")"
    if isinstance(v, float):
        return f"{v:.3f}"
    return str(v)


def main() -> None:
    for key, value in compute().items():
        print(f"{key:28s} {_fmt(value)}")


if __name__ == "__main__":
    main()
