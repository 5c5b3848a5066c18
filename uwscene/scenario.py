"""Scenario XML -> timeline: the scenario model, its parser and the water current.

A scenario (root `<scenario>`, docs/scene_format.md, section 6) names a scene, rates, the controlled
vehicles with their gains, a water current and an `<at iteration=|time=>` timeline of commands.
uwscene/simulation.py runs it (or a plain scene, passively) step by step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uwscene.conventions import (ALLOCATION_MODES, AXES, CONTROLLERS, EFFORT_KEYS, JOINT_MODES,
                                 LOOPS, SCENARIO_BODY_MODES, VELOCITY_KEYS, WRENCH_CLAMPS)
from uwscene.errors import Diagnostics, SceneError
from uwscene.sensors import MODELS as SENSOR_MODELS, SensorOptions
from uwscene.servo import DICTIONARY, MARKER_SIZE

DEFAULT_SCENE_DURATION = 10.0


# --------------------------------------------------------------------------------------------
# Scenario model (immutable, like the scene model)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CurrentSpec:
    """World-frame current: constant `mean` (3,) m/s, or Gauss-Markov around it when tau is set."""
    mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tau: float | None = None        # s, correlation time
    sigma: float | None = None      # m/s, stationary standard deviation per component
    line: int = 0


@dataclass(frozen=True)
class BodyCommand:
    """Body mode/setpoint: `values` maps axis names (x..yaw) to the value for that mode
    (position: scene frame m/rad; velocity: body frame m/s, rad/s; effort: body frame N, N m).
    `hold` lists axes switched to the mode without a value (position: hold the measured pose)."""
    vehicle: str
    mode: str
    values: dict
    hold: tuple[str, ...] = ()
    line: int = 0


@dataclass(frozen=True)
class JointsCommand:
    vehicle: str
    mode: str
    values: dict                    # joint name -> rad (m) | rad/s (m/s) | N m (N)
    line: int = 0


@dataclass(frozen=True)
class ThrustersCommand:
    vehicle: str
    values: dict                    # thruster name -> effort (N)
    line: int = 0


@dataclass(frozen=True)
class CurrentCommand:
    current: CurrentSpec
    line: int = 0


@dataclass(frozen=True)
class GainsCommand:
    vehicle: str
    target: str                     # body axis or joint name
    loop: str                       # position | velocity
    p: float | None = None
    i: float | None = None
    d: float | None = None
    line: int = 0


@dataclass(frozen=True)
class TimedCommands:
    """One `<at>`: its commands apply at the first control tick with t >= time."""
    time: float
    iteration: int | None
    commands: tuple
    line: int = 0


@dataclass(frozen=True)
class VehicleConfig:
    name: str
    gains: tuple[Path, ...] = ()
    controller: str = "parallel"
    allocation: str = "scale"
    line: int = 0
    wrench_clamp: str = "none"


@dataclass(frozen=True)
class ServoSpec:
    """`<servo>`: image-based visual servoing of `vehicle` on ArUco marker `marker` of
    `dictionary` (side `size` m) seen by its virtual camera `camera` (uwscene/servo.py).
    gain (1/s); goal_depth (m, camera to marker at the goal); vmax (m/s), wmax (rad/s): the
    twist's saturation; axes: the servoed body axes (() = all the vehicle's controllable ones)."""
    vehicle: str
    camera: str
    marker: int = 0
    dictionary: str = DICTIONARY
    size: float = MARKER_SIZE
    gain: float = 0.5
    goal_depth: float = 0.75
    vmax: float = 0.3
    wmax: float = 0.3
    axes: tuple[str, ...] = ()
    line: int = 0


@dataclass(frozen=True)
class Scenario:
    path: Path
    scene: Path
    duration: float = DEFAULT_SCENE_DURATION
    physics_rate: float = 1000.0
    control_rate: float = 100.0
    log_rate: float = 30.0
    seed: int = 0
    vehicles: tuple[VehicleConfig, ...] = ()
    current: CurrentSpec | None = None
    timeline: tuple[TimedCommands, ...] = ()
    sensors: SensorOptions = SensorOptions()
    servo: ServoSpec | None = None
    success: tuple["SuccessCondition", ...] = ()     # AND-ed; () = no criterion

    def vehicle(self, name: str) -> VehicleConfig | None:
        return next((v for v in self.vehicles if v.name == name), None)

    @property
    def key_iterations(self) -> tuple[int, ...]:
        """Timeline entries in log iterations (the paper's dotted lines), sorted, unique."""
        return tuple(sorted({round(e.time * self.log_rate) for e in self.timeline}))


# --------------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------------
def _xml():
    from uwscene import xmlutil  # written by the scene helper: safe lxml parsing + UWSim floats
    return xmlutil


def _check_attrs(elem, allowed: tuple[str, ...], file: Path) -> None:
    for name in elem.attrib:
        if name not in allowed:
            raise SceneError(file, elem.sourceline,
                             f"<{elem.tag}> has no attribute '{name}' (valid: {', '.join(allowed)})")


def _float(elem, name: str, file: Path, default: float | None = None) -> float | None:
    text = elem.get(name)
    if text is None:
        return default
    return float(_xml().parse_float(text, file, elem.sourceline))


def _positive(elem, name: str, file: Path, default: float) -> float:
    v = _float(elem, name, file, default)
    if not v > 0.0:
        raise SceneError(file, elem.sourceline, f"{name}={v:g} must be a positive number")
    return v


def _int(elem, name: str, file: Path, default: int | None = None, minimum: int = 0) -> int | None:
    text = elem.get(name)
    if text is None:
        return default
    try:
        v = int(text.strip())
    except ValueError:
        raise SceneError(file, elem.sourceline,
                         f"{name}='{text}' is not an integer (expected an integer >= {minimum})") from None
    if v < minimum:
        raise SceneError(file, elem.sourceline, f"{name}={v} must be >= {minimum}")
    return v


def _choice(elem, name: str, options: tuple[str, ...], file: Path, default: str | None = None) -> str:
    v = elem.get(name, default)
    if v is None:
        raise SceneError(file, elem.sourceline,
                         f"<{elem.tag}> needs {name}= (one of {', '.join(options)})")
    v = v.strip()
    if v not in options:
        raise SceneError(file, elem.sourceline,
                         f"{name}='{v}' is not valid (valid: {', '.join(options)})")
    return v


def _required(elem, name: str, file: Path) -> str:
    v = elem.get(name)
    if v is None or not v.strip():
        raise SceneError(file, elem.sourceline, f"<{elem.tag}> needs the attribute {name}=")
    return v.strip()


def _parse_current(elem, file: Path) -> CurrentSpec:
    _check_attrs(elem, ("x", "y", "z", "tau", "sigma"), file)
    mean = tuple(_float(elem, k, file, 0.0) for k in "xyz")
    tau, sigma = _float(elem, "tau", file), _float(elem, "sigma", file)
    if (tau is None) != (sigma is None):
        raise SceneError(file, elem.sourceline,
                         "a Gauss-Markov current needs both tau= and sigma= (or neither for a constant one)")
    if tau is not None and not tau > 0.0:
        raise SceneError(file, elem.sourceline, f"tau={tau:g} must be a positive time in s")
    if sigma is not None and sigma < 0.0:
        raise SceneError(file, elem.sourceline, f"sigma={sigma:g} must be >= 0 m/s")
    return CurrentSpec(mean, tau, sigma, elem.sourceline or 0)


def _parse_sensors(elem, file: Path) -> SensorOptions:
    """`<sensors model="uwsim|realistic" noise="on|off" selfHits="off|on" gl="on|off"/>`: the
    sensor model of the run (docs/sensors.md); noise="off" zeroes every noise and bias (analytic
    checks); selfHits="on" lets a range sensor or multibeam hit its own vehicle (UWSim's
    behaviour); gl="off" turns every GL-rendered sensor (range images) off."""
    _check_attrs(elem, ("model", "noise", "selfHits", "gl"), file)
    if len(elem):
        raise SceneError(file, elem.sourceline, "<sensors> takes no children (attributes: model, noise, "
                         "selfHits, gl)")
    model = _choice(elem, "model", SENSOR_MODELS, file, "uwsim")
    on = ("on", "off")
    return SensorOptions(model=model, noise=_choice(elem, "noise", on, file, "on") == "on",
                         self_hits=_choice(elem, "selfHits", on, file, "off") == "on",
                         gl=_choice(elem, "gl", on, file, "on") == "on")


def _parse_body(elem, file: Path) -> BodyCommand:
    vehicle = _required(elem, "vehicle", file)
    mode = _choice(elem, "mode", SCENARIO_BODY_MODES, file)
    keys = {"position": AXES, "depth": ("z", "depth"), "velocity": VELOCITY_KEYS,
            "effort": EFFORT_KEYS}[mode]
    _check_attrs(elem, ("vehicle", "mode", "axes") + keys, file)
    values = {}
    for key in keys:
        v = _float(elem, key, file)
        if v is not None:
            axis = "z" if mode == "depth" else AXES[keys.index(key)]
            if axis in values:
                raise SceneError(file, elem.sourceline, "give the depth either as z= or as depth=, not both")
            values[axis] = v
    hold: tuple[str, ...] = ()
    if elem.get("axes") is not None:
        listed = elem.get("axes").split()
        for a in listed:
            if a not in AXES:
                raise SceneError(file, elem.sourceline, f"axes= names '{a}' (valid: {', '.join(AXES)})")
        extra = [a for a in values if a not in listed]
        if extra:
            raise SceneError(file, elem.sourceline,
                             f"values given for {', '.join(extra)} which axes='{elem.get('axes')}' does not list")
        hold = tuple(a for a in listed if a not in values)
    if mode == "depth" and "z" not in values:
        raise SceneError(file, elem.sourceline, "mode='depth' needs z= (or depth=), m in the scene frame")
    if not values and not hold:
        raise SceneError(file, elem.sourceline,
                         f"<body mode='{mode}'> gives no axis (attributes: {', '.join(keys)}, or axes=)")
    return BodyCommand(vehicle, mode, values, hold, elem.sourceline or 0)


def _parse_named_children(elem, child_tag: str, file: Path) -> dict:
    values = {}
    for c in elem:
        if not isinstance(c.tag, str):
            continue
        if c.tag != child_tag:
            raise SceneError(file, c.sourceline,
                             f"unknown element <{c.tag}> in <{elem.tag}> (expected <{child_tag}>)")
        _check_attrs(c, ("name", "value"), file)
        name = _required(c, "name", file)
        if name in values:
            raise SceneError(file, c.sourceline, f"<{child_tag} name='{name}'> given twice")
        if c.get("value") is None:
            raise SceneError(file, c.sourceline, f"<{child_tag} name='{name}'> needs value=")
        values[name] = _float(c, "value", file)
    if not values:
        raise SceneError(file, elem.sourceline, f"<{elem.tag}> needs at least one <{child_tag} name= value=/>")
    return values


def _parse_gains(elem, file: Path) -> GainsCommand:
    _check_attrs(elem, ("vehicle", "axis", "joint", "loop", "p", "i", "d"), file)
    vehicle = _required(elem, "vehicle", file)
    axis, joint = elem.get("axis"), elem.get("joint")
    if (axis is None) == (joint is None):
        raise SceneError(file, elem.sourceline, "<gains> needs exactly one of axis= or joint=")
    if axis is not None and axis.strip() not in AXES:
        raise SceneError(file, elem.sourceline, f"axis='{axis}' is not valid (valid: {', '.join(AXES)})")
    loop = _choice(elem, "loop", LOOPS, file, "position")
    gains = {k: _float(elem, k, file) for k in "pid"}
    for k, v in gains.items():
        if v is not None and v < 0.0:
            raise SceneError(file, elem.sourceline, f"{k}={v:g}: gains must be >= 0")
    if all(v is None for v in gains.values()):
        raise SceneError(file, elem.sourceline, "<gains> changes nothing (give p=, i= and/or d=)")
    return GainsCommand(vehicle, (axis or joint).strip(), loop, gains["p"], gains["i"], gains["d"],
                        elem.sourceline or 0)


def _parse_servo(elem, file: Path) -> ServoSpec:
    """`<servo vehicle= camera= [marker= dictionary= size= gain= goal_depth= vmax= wmax= axes=]>`."""
    _check_attrs(elem, ("vehicle", "camera", "marker", "dictionary", "size", "gain", "goal_depth",
                        "vmax", "wmax", "axes"), file)
    d = ServoSpec("", "")
    dictionary = (elem.get("dictionary") or d.dictionary).strip()
    if not dictionary.startswith("DICT_"):
        raise SceneError(file, elem.sourceline, f"dictionary='{dictionary}' is not an ArUco "
                         "predefined dictionary (e.g. DICT_4X4_50, DICT_5X5_100)")
    axes = tuple((elem.get("axes") or "").split())
    for a in axes:
        if a not in AXES:
            raise SceneError(file, elem.sourceline, f"axes= names '{a}' (valid: {', '.join(AXES)})")
    return ServoSpec(_required(elem, "vehicle", file), _required(elem, "camera", file),
                     _int(elem, "marker", file, d.marker), dictionary,
                     *(_positive(elem, k, file, getattr(d, k)) for k in ("size", "gain", "goal_depth", "vmax", "wmax")),
                     axes, elem.sourceline or 0)


def _parse_at(elem, file: Path, log_rate: float) -> TimedCommands:
    _check_attrs(elem, ("iteration", "time"), file)
    has_it, has_t = elem.get("iteration") is not None, elem.get("time") is not None
    if has_it == has_t:
        raise SceneError(file, elem.sourceline, "<at> needs exactly one of iteration= or time=")
    if has_it:
        iteration = _int(elem, "iteration", file)
        t = iteration / log_rate
    else:
        iteration = None
        t = _float(elem, "time", file)
        if t < 0.0:
            raise SceneError(file, elem.sourceline, f"time={t:g} must be >= 0 s")
    commands = []
    for c in elem:
        if not isinstance(c.tag, str):
            continue
        if c.tag == "body":
            commands.append(_parse_body(c, file))
        elif c.tag == "joints":
            _check_attrs(c, ("vehicle", "mode"), file)
            commands.append(JointsCommand(_required(c, "vehicle", file), _choice(c, "mode", JOINT_MODES, file),
                                          _parse_named_children(c, "joint", file), c.sourceline or 0))
        elif c.tag == "thrusters":
            _check_attrs(c, ("vehicle",), file)
            commands.append(ThrustersCommand(_required(c, "vehicle", file),
                                             _parse_named_children(c, "thruster", file), c.sourceline or 0))
        elif c.tag == "current":
            commands.append(CurrentCommand(_parse_current(c, file), c.sourceline or 0))
        elif c.tag == "gains":
            commands.append(_parse_gains(c, file))
        else:
            raise SceneError(file, c.sourceline, f"unknown element <{c.tag}> in <at> "
                             "(valid: body, joints, thrusters, current, gains)")
    return TimedCommands(t, iteration, tuple(commands), elem.sourceline or 0)


def parse_scenario(path: str | Path, diag: Diagnostics | None = None) -> Scenario:
    """Read a scenario file (syntax and ranges only; `uwscene.simulation.check_scenario` validates
    names against the scene's robots). Raises SceneError with the file and line."""
    path = Path(path)
    diag = diag or Diagnostics()
    root = _xml().parse_xml_file(path)
    if root.tag != "scenario":
        raise SceneError(path, root.sourceline, f"root element is <{root.tag}> (expected <scenario>)")
    _check_attrs(root, ("scene", "duration", "physicsRate", "controlRate", "logRate", "seed"), path)
    scene = path.parent / _required(root, "scene", path)
    duration = _positive(root, "duration", path, DEFAULT_SCENE_DURATION)
    physics_rate = _positive(root, "physicsRate", path, 1000.0)
    control_rate = _positive(root, "controlRate", path, 100.0)
    log_rate = _positive(root, "logRate", path, 30.0)
    for name, rate in (("controlRate", control_rate), ("logRate", log_rate)):
        if rate > physics_rate:
            raise SceneError(path, root.sourceline,
                             f"{name}={rate:g} exceeds physicsRate={physics_rate:g} (expected <= physicsRate)")
    seed = _int(root, "seed", path, 0)
    vehicles, current, timeline, servo, success = [], None, [], None, ()
    sensors = None
    for c in root:
        if not isinstance(c.tag, str):
            continue
        if c.tag == "vehicle":
            _check_attrs(c, ("name", "gains", "controller", "allocation", "wrench_clamp"), path)
            name = _required(c, "name", path)
            if any(v.name == name for v in vehicles):
                raise SceneError(path, c.sourceline, f"<vehicle name='{name}'> given twice")
            gains = tuple(path.parent / g for g in (c.get("gains") or "").split())
            for g in gains:
                if not g.is_file():
                    raise SceneError(path, c.sourceline, f"gains file '{g}' does not exist")
            vehicles.append(VehicleConfig(name, gains, _choice(c, "controller", CONTROLLERS, path, "parallel"),
                                          _choice(c, "allocation", ALLOCATION_MODES, path, "scale"), c.sourceline or 0,
                                          _choice(c, "wrench_clamp", WRENCH_CLAMPS, path, "none")))
        elif c.tag == "current":
            if current is not None:
                raise SceneError(path, c.sourceline, "a second top-level <current> (change it in an <at>)")
            current = _parse_current(c, path)
        elif c.tag == "sensors":
            if sensors is not None:
                raise SceneError(path, c.sourceline, "a second <sensors> (one per scenario)")
            sensors = _parse_sensors(c, path)
        elif c.tag == "servo":
            if servo is not None:
                raise SceneError(path, c.sourceline, "a second <servo> (one per scenario)")
            servo = _parse_servo(c, path)
        elif c.tag == "success":
            if success:
                raise SceneError(path, c.sourceline, "a second <success> (put every <condition> in one)")
            success = _parse_success(c, path)
        elif c.tag == "at":
            at = _parse_at(c, path, log_rate)
            if at.time > duration:
                diag.warn(path, at.line, f"<at> at t={at.time:g} s is after the end of the run "
                          f"(duration {duration:g} s): never applied")
            timeline.append(at)
        else:
            raise SceneError(path, c.sourceline, f"unknown element <{c.tag}> in <scenario> "
                             "(valid: vehicle, current, sensors, servo, at, success)")
    timeline.sort(key=lambda a: a.time)  # stable: same-time entries keep file order
    return Scenario(path, scene, duration, physics_rate, control_rate, log_rate, seed,
                    tuple(vehicles), current, tuple(timeline), sensors or SensorOptions(), servo, success)


def passive_scenario(scene_path: str | Path, duration: float | None = None) -> Scenario:
    """A scene run without controllers (`uwscene run SCENE.xml`)."""
    p = Path(scene_path)
    return Scenario(p, p, duration or DEFAULT_SCENE_DURATION)


# --------------------------------------------------------------------------------------------
# Success criterion: AND-ed conditions on the log
# --------------------------------------------------------------------------------------------
SUCCESS_REDUCE = ("min", "max", "final", "all")
SUCCESS_RELATIVE = ("absolute", "initial")
SUCCESS_OPS = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal}


@dataclass(frozen=True)
class SuccessCondition:
    """`<condition column= after_iteration= reduce= relative= op= value=/>`: the log column
    (log.csv's name), over the rows with iteration >= after_iteration, reduced by min, max,
    final (the last row) or all (every row must pass), minus its row-0 value when relative is
    "initial", compared with `value` by op (<, <=, >, >=)."""
    column: str
    op: str
    value: float
    after_iteration: int = 0
    reduce: str = "final"
    relative: str = "absolute"
    line: int = 0

    def holds(self, log: dict) -> bool:
        """True when the condition holds on `log` ({column: (rows,) array}, read_log's); False
        when no row is at or after after_iteration (a run that ended earlier) or on NaN."""
        col = np.asarray(log[self.column], dtype=float)
        if col.size == 0:           # closed before its first row
            return False
        if self.relative == "initial":
            col = col - col[0]
        col = col[np.asarray(log["iteration"]) >= self.after_iteration]
        if col.size == 0:
            return False
        test = SUCCESS_OPS[self.op]
        if self.reduce == "all":
            return bool(np.all(test(col, self.value)))
        reduced = {"min": np.min, "max": np.max, "final": lambda c: c[-1]}[self.reduce](col)
        return bool(test(reduced, self.value))


def _parse_success(elem, file: Path) -> tuple[SuccessCondition, ...]:
    _check_attrs(elem, (), file)
    out = []
    for c in elem:
        if not isinstance(c.tag, str):
            continue
        if c.tag != "condition":
            raise SceneError(file, c.sourceline, f"unknown element <{c.tag}> in <success> (expected <condition>)")
        _check_attrs(c, ("column", "after_iteration", "reduce", "relative", "op", "value"), file)
        op = _choice(c, "op", tuple(SUCCESS_OPS), file)
        if c.get("value") is None:
            raise SceneError(file, c.sourceline, "<condition> needs value= (a number)")
        out.append(SuccessCondition(_required(c, "column", file).strip(), op, _float(c, "value", file),
                                    _int(c, "after_iteration", file, 0),
                                    _choice(c, "reduce", SUCCESS_REDUCE, file, "final"),
                                    _choice(c, "relative", SUCCESS_RELATIVE, file, "absolute"),
                                    c.sourceline or 0))
    if not out:
        raise SceneError(file, elem.sourceline, "<success> needs at least one <condition column= op= value=/>")
    return tuple(out)


def evaluate_success(scenario: Scenario, log_csv: str | Path, diag: Diagnostics) -> bool | None:
    """The scenario's success on a run's log.csv: every condition holds (None without a
    criterion; None with a warning when a condition names a column the log lacks)."""
    if not scenario.success:
        return None
    from uwscene.record import read_log
    log = read_log(log_csv)
    for c in scenario.success:
        if c.column not in log:
            diag.warn(scenario.path, c.line, f"<condition column='{c.column}'>: no such log column "
                      "(success not evaluated; see log.csv's header)")
            return None
    return all(c.holds(log) for c in scenario.success)


# --------------------------------------------------------------------------------------------
# Water current
# --------------------------------------------------------------------------------------------
class CurrentModel:
    """World-frame water current: constant, or a first-order Gauss-Markov process per component.

    Exact discretisation of dx = -(x - mu)/tau dt + sigma sqrt(2/tau) dW over a step dt:
        x_{k+1} = mu + a (x_k - mu) + sigma sqrt(1 - a^2) n_k,   a = exp(-dt/tau), n_k ~ N(0, 1)
    so the process is stationary with mean mu and standard deviation sigma for any dt (unlike
    uuv_simulator's, which uses the mean only as the start value and decays to 0). Seeded.
    """

    def __init__(self, spec: CurrentSpec | None = None, seed: int = 0):
        self.rng = np.random.Generator(np.random.PCG64(seed))
        self.set(spec or CurrentSpec())

    def set(self, spec: CurrentSpec) -> None:
        """Switch to a new mean/model; the value jumps to the new mean."""
        self.spec = spec
        self.mean = np.asarray(spec.mean, dtype=float)
        self.value = self.mean.copy()
        self._dt = None

    def advance(self, dt: float) -> np.ndarray:
        """Advance by dt (s); returns the current (3,) m/s, world frame."""
        if self.spec.tau is not None and self.spec.sigma:
            if dt != self._dt:
                self._dt = dt
                self._a = math.exp(-dt / self.spec.tau)
                self._b = self.spec.sigma * math.sqrt(1.0 - self._a * self._a)
            self.value = self.mean + self._a * (self.value - self.mean) + self._b * self.rng.standard_normal(3)
        return self.value


# --------------------------------------------------------------------------------------------
# Writing (uwscene.live's commands.scenario.xml: a run with live commands, replayable)
# --------------------------------------------------------------------------------------------
def _command_xml(cmd):
    """One timeline command as its element (the parser's grammar; floats as repr, exact)."""
    from lxml import etree
    if isinstance(cmd, CurrentCommand):
        return _current_xml("current", cmd.current)
    if isinstance(cmd, BodyCommand):
        e = etree.Element("body", vehicle=cmd.vehicle, mode=cmd.mode)
        keys = {"velocity": VELOCITY_KEYS, "effort": EFFORT_KEYS}.get(cmd.mode, AXES)
        for axis, v in cmd.values.items():
            e.set(keys[AXES.index(axis)], repr(float(v)))
        if cmd.hold:
            e.set("axes", " ".join((*cmd.values, *cmd.hold)))
        return e
    if isinstance(cmd, GainsCommand):
        e = etree.Element("gains", vehicle=cmd.vehicle, loop=cmd.loop)
        e.set("axis" if cmd.target in AXES else "joint", cmd.target)
        for k in "pid":
            if getattr(cmd, k) is not None:
                e.set(k, repr(float(getattr(cmd, k))))
        return e
    tag, child = ("joints", "joint") if isinstance(cmd, JointsCommand) else ("thrusters", "thruster")
    e = etree.Element(tag, vehicle=cmd.vehicle)
    if isinstance(cmd, JointsCommand):
        e.set("mode", cmd.mode)
    for name, v in cmd.values.items():
        etree.SubElement(e, child, name=name, value=repr(float(v)))
    return e


def _current_xml(tag: str, spec: CurrentSpec):
    from lxml import etree
    e = etree.Element(tag, x=repr(float(spec.mean[0])), y=repr(float(spec.mean[1])), z=repr(float(spec.mean[2])))
    if spec.tau is not None:
        e.set("tau", repr(float(spec.tau)))
        e.set("sigma", repr(float(spec.sigma)))
    return e


def write_scenario(scenario: Scenario, path: str | Path) -> None:
    """Write `scenario` as a scenario file that parses back to the same run: absolute scene and
    gains paths, every `<at>` as time= (repr floats: each lands on the same physics step).
    Raises OSError when the file cannot be written."""
    from lxml import etree
    root = etree.Element("scenario", scene=str(Path(scenario.scene).resolve()), duration=repr(scenario.duration),
                         physicsRate=repr(scenario.physics_rate), controlRate=repr(scenario.control_rate),
                         logRate=repr(scenario.log_rate), seed=str(scenario.seed))
    for v in scenario.vehicles:
        e = etree.SubElement(root, "vehicle", name=v.name, controller=v.controller, allocation=v.allocation,
                             wrench_clamp=v.wrench_clamp)
        if v.gains:
            e.set("gains", " ".join(str(Path(g).resolve()) for g in v.gains))
    if scenario.current is not None:
        root.append(_current_xml("current", scenario.current))
    so = scenario.sensors
    if so != SensorOptions():
        onoff = ("off", "on")
        etree.SubElement(root, "sensors", model=so.model, noise=onoff[so.noise], selfHits=onoff[so.self_hits],
                         gl=onoff[so.gl])
    sv = scenario.servo
    if sv is not None:
        e = etree.SubElement(root, "servo", vehicle=sv.vehicle, camera=sv.camera, marker=str(sv.marker),
                             dictionary=sv.dictionary, **{k: repr(float(getattr(sv, k))) for k in
                                                          ("size", "gain", "goal_depth", "vmax", "wmax")})
        if sv.axes:
            e.set("axes", " ".join(sv.axes))
    if scenario.success:
        e = etree.SubElement(root, "success")
        for c in scenario.success:
            etree.SubElement(e, "condition", column=c.column, op=c.op, value=repr(float(c.value)),
                             after_iteration=str(c.after_iteration), reduce=c.reduce, relative=c.relative)
    for at in scenario.timeline:
        e = etree.SubElement(root, "at", time=repr(float(at.time)))
        for cmd in at.commands:
            e.append(_command_xml(cmd))
    Path(path).write_bytes(etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="utf-8"))
