"""Dotted parameter keys of a sweep, applied to a run's immutable model (dataclasses.replace).

Keys (VEHICLE is a scene vehicle; LINK, JOINT and thruster names are the robot's own, and may
contain dots: a key is matched against the keys the robots actually have):

    VEHICLE.LINK.compensation               buoyancy / weight, >= 0
    VEHICLE.LINK.damping.linear.AXIS        N/(m/s) or N m/(rad/s), >= 0   AXIS: x y z roll pitch yaw
    VEHICLE.LINK.damping.quadratic.AXIS     N/(m/s)^2 or N m/(rad/s)^2, >= 0
    VEHICLE.LINK.added_mass.R.C             kg or kg m^2 (any sign off the diagonal), R, C in 0..5
    VEHICLE.thruster.T.effort               max |thrust| of thruster T, N, > 0
    VEHICLE.JOINT.effort_limit              URDF effort limit of a movable joint, N or N m, > 0
    VEHICLE.AXIS.LOOP.GAIN                  a PID gain from t = 0 (>= 0; as `<gains>` at t = 0)

The hydro keys exist for links with hydro tags (`<buoyancy>`/`<fluid>`). The robot's
`urdf_xml` (the MCAP robot_description) keeps the file's values: the override acts on the model
the physics and the controllers are built from. Standard library only (the CLI parser).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from uwscene.conventions import AXES, LOOPS
from uwscene.errors import SceneError

GAINS = ("p", "i", "d")
DAMPING_KINDS = ("linear", "quadratic")


@dataclass(frozen=True)
class ParamKey:
    """One physical key: kind compensation | damping | added_mass | thruster_effort |
    effort_limit; target the link, thruster or joint; field 'linear'/'quadratic' (damping);
    index into the damping (6,) or added-mass (36,) tuple."""
    vehicle: str
    kind: str
    target: str
    field: str = ""
    index: int = 0

    @property
    def positive(self) -> bool:
        """Physically >= 0 (drawn truncated at zero): all but added mass."""
        return self.kind != "added_mass"

    @property
    def strict(self) -> bool:
        """Must be > 0 (an effort of 0 disables the actuator and divides by zero in the loads)."""
        return self.kind in ("thruster_effort", "effort_limit")


@dataclass(frozen=True)
class GainKey:
    """`VEHICLE.AXIS.LOOP.GAIN`, e.g. `g500.z.position.p`; AXIS is a body axis (x..yaw) or a
    joint name (which may itself contain dots: the vehicle is the first field, loop and gain the
    last two)."""
    vehicle: str
    target: str
    loop: str
    gain: str

    positive = True
    strict = False

    def __str__(self) -> str:
        return f"{self.vehicle}.{self.target}.{self.loop}.{self.gain}"


def parse_gain_key(key: str) -> GainKey:
    """'g500.z.position.p' -> GainKey; ValueError naming the expected form otherwise."""
    parts = key.strip().split(".")
    if len(parts) < 4 or not all(parts):
        raise ValueError(f"'{key}' is not VEHICLE.AXIS.LOOP.GAIN (e.g. g500.z.position.p)")
    vehicle, target, loop, gain = parts[0], ".".join(parts[1:-2]), parts[-2], parts[-1]
    if loop not in LOOPS:
        raise ValueError(f"'{key}': loop '{loop}' is not valid (valid: {', '.join(LOOPS)})")
    if gain not in GAINS:
        raise ValueError(f"'{key}': gain '{gain}' is not valid (valid: {', '.join(GAINS)})")
    return GainKey(vehicle, target, loop, gain)


def physical_keys(robots: dict) -> dict[str, ParamKey]:
    """Every physical key of `robots` ({vehicle: RobotSpec}), in a stable order."""
    out: dict[str, ParamKey] = {}
    for v, robot in robots.items():
        for lk in robot.links:
            if lk.hydro is None:
                continue
            out[f"{v}.{lk.name}.compensation"] = ParamKey(v, "compensation", lk.name)
            for kind in DAMPING_KINDS:
                for i, a in enumerate(AXES):
                    out[f"{v}.{lk.name}.damping.{kind}.{a}"] = ParamKey(v, "damping", lk.name, kind, i)
            for i in range(36):
                out[f"{v}.{lk.name}.added_mass.{i // 6}.{i % 6}"] = ParamKey(v, "added_mass", lk.name, "", i)
        for t in robot.thrusters:
            out[f"{v}.thruster.{t.name}.effort"] = ParamKey(v, "thruster_effort", t.name)
        for j in robot.joints:
            if j.movable:
                out[f"{v}.{j.name}.effort_limit"] = ParamKey(v, "effort_limit", j.name)
    return out


def valid_keys_text(robots: dict) -> str:
    """The valid keys for these robots, compactly (damping axes and added-mass indices folded)."""
    shown: list[str] = []
    for key, pk in physical_keys(robots).items():
        if pk.kind == "damping":
            key = f"{pk.vehicle}.{pk.target}.damping.{{linear,quadratic}}.{{{','.join(AXES)}}}"
        elif pk.kind == "added_mass":
            key = f"{pk.vehicle}.{pk.target}.added_mass.R.C (R, C 0-5)"
        if key not in shown:
            shown.append(key)
    return ", ".join(shown + ["VEHICLE.AXIS.LOOP.GAIN (p, i, d of a body axis or joint)"])


def parse_key(key: str, robots: dict, extra: tuple[str, ...] = ()) -> ParamKey | GainKey:
    """A sweep key -> ParamKey or GainKey; SceneError (one line) listing the valid keys for these
    robots otherwise (`extra`: other keys the caller accepts, e.g. seed and current)."""
    key = key.strip()
    pk = physical_keys(robots).get(key)
    if pk is not None:
        return pk
    parts = key.split(".")
    try:
        return parse_gain_key(key)
    except ValueError as e:
        # a key shaped like a gain (LOOP in its place) gets the gain's own reason first
        why = f"{e}; " if len(parts) >= 4 and parts[-2] in LOOPS else ""
    listed = ", ".join([*extra, valid_keys_text(robots)])
    raise SceneError(None, 0, f"sweep: unknown key '{key}' ({why}valid keys: {listed})")


def check_value(key, value: float) -> float:
    """`value` as a float valid for `key` (ParamKey or GainKey); ValueError naming the range."""
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"'{key}': {v!r} is not finite")
    if key.strict and not v > 0.0:
        raise ValueError(f"'{key}': {v:g} is not > 0")
    if key.positive and v < 0.0:
        raise ValueError(f"'{key}': {v:g} is negative (expected >= 0)")
    return v


def _replace_link(robot, name: str, **hydro_changes):
    links = tuple(replace(lk, hydro=replace(lk.hydro, **hydro_changes)) if lk.name == name else lk
                  for lk in robot.links)
    return replace(robot, links=links)


def _apply_one(robot, pk: ParamKey, v: float):
    if pk.kind == "compensation":
        return _replace_link(robot, pk.target, compensation=v)
    if pk.kind in ("damping", "added_mass"):
        h = robot.link(pk.target).hydro
        name = pk.field if pk.kind == "damping" else "added_mass"
        values = list(getattr(h, name) or (0.0,) * 36)
        values[pk.index] = v
        return _replace_link(robot, pk.target, **{name: tuple(values)})
    if pk.kind == "thruster_effort":
        return replace(robot, thrusters=tuple(replace(t, effort=v) if t.name == pk.target else t
                                              for t in robot.thrusters))
    if pk.kind == "effort_limit":
        return replace(robot, joints=tuple(replace(j, effort=v) if j.name == pk.target else j
                                           for j in robot.joints))
    raise AssertionError(pk.kind)


def apply_overrides(scenario, robots: dict, params: dict) -> tuple:
    """(scenario, robots) with `params` {key: value} applied: physical keys replace the RobotSpecs'
    values; gain keys become one `<gains>` command at t = 0, ahead of the scenario's own. Keys
    that are not parameters of this module (seed, current) must not be in `params`. Raises
    SceneError for an unknown key, ValueError for a bad value."""
    from uwscene.scenario import GainsCommand, TimedCommands

    robots = dict(robots)
    gains = []
    for key, value in params.items():
        k = parse_key(key, robots)
        v = check_value(k, value)
        if isinstance(k, GainKey):
            gains.append(GainsCommand(k.vehicle, k.target, k.loop, line=0, **{k.gain: v}))
        else:
            robots[k.vehicle] = _apply_one(robots[k.vehicle], k, v)
    if gains:
        scenario = replace(scenario, timeline=(TimedCommands(0.0, 0, tuple(gains)), *scenario.timeline))
    return scenario, robots
