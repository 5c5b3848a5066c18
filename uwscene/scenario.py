"""Scenario XML -> timeline; the run loop tying physics, control, rendering and records.

A scenario (root `<scenario>`, docs/scene_format.md, section 6) names a scene, rates, the controlled
vehicles with their gains, a water current and an `<at iteration=|time=>` timeline of commands.
`Simulation` runs it (or a plain scene, passively) step by step; `run_command` is `uwscene run`.

Time bookkeeping is integral: physics step s has t = s / physicsRate; a control tick, a log row or
a timeline entry due at time T happens at the first physics step s with s >= T * physicsRate, so
floating-point drift never shifts an event by one step. Iteration k means t = k / logRate.
"""
from __future__ import annotations

import math
import shutil
import signal
import sys
import time as _time
from contextlib import suppress
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from uwscene.conventions import (ALLOCATION_MODES, AXES, CONTROLLERS, EFFORT_KEYS, JOINT_MODES,
                                 LOOPS, SCENARIO_BODY_MODES, SETPOINT_KEYS, VELOCITY_KEYS)
from uwscene.errors import Diagnostics, OutputError, SceneError, SimulationError
from uwscene.outdir import discard, install, make_staging

_EVENT_EPS = 1e-9          # relative slack when turning an event time into a physics step index
                           # (70 / 30 * 1000 must give step 2334, not 2335 from rounding up)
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
    """Read a scenario file (syntax and ranges only; `check_scenario` validates names against
    the scene's robots). Raises SceneError with the file and line."""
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
    vehicles, current, timeline = [], None, []
    for c in root:
        if not isinstance(c.tag, str):
            continue
        if c.tag == "vehicle":
            _check_attrs(c, ("name", "gains", "controller", "allocation"), path)
            name = _required(c, "name", path)
            if any(v.name == name for v in vehicles):
                raise SceneError(path, c.sourceline, f"<vehicle name='{name}'> given twice")
            gains = tuple(path.parent / g for g in (c.get("gains") or "").split())
            for g in gains:
                if not g.is_file():
                    raise SceneError(path, c.sourceline, f"gains file '{g}' does not exist")
            vehicles.append(VehicleConfig(name, gains, _choice(c, "controller", CONTROLLERS, path, "parallel"),
                                          _choice(c, "allocation", ALLOCATION_MODES, path, "scale"), c.sourceline or 0))
        elif c.tag == "current":
            if current is not None:
                raise SceneError(path, c.sourceline, "a second top-level <current> (change it in an <at>)")
            current = _parse_current(c, path)
        elif c.tag == "at":
            at = _parse_at(c, path, log_rate)
            if at.time > duration:
                diag.warn(path, at.line, f"<at> at t={at.time:g} s is after the end of the run "
                          f"(duration {duration:g} s): never applied")
            timeline.append(at)
        else:
            raise SceneError(path, c.sourceline, f"unknown element <{c.tag}> in <scenario> "
                             "(valid: vehicle, current, at)")
    timeline.sort(key=lambda a: a.time)  # stable: same-time entries keep file order
    return Scenario(path, scene, duration, physics_rate, control_rate, log_rate, seed,
                    tuple(vehicles), current, tuple(timeline))


def passive_scenario(scene_path: str | Path, duration: float | None = None) -> Scenario:
    """A scene run without controllers (`uwscene run SCENE.xml`)."""
    p = Path(scene_path)
    return Scenario(p, p, duration or DEFAULT_SCENE_DURATION)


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
# Progress bar
# --------------------------------------------------------------------------------------------
class Progress:
    """One-line progress with ETA (sim time, real-time factor) on a terminal; silent otherwise."""

    def __init__(self, total: float, stream=None, min_interval: float = 0.2):
        self.stream = stream if stream is not None else sys.stdout
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.total, self.min_interval = total, min_interval
        self.t0 = _time.perf_counter()
        self._last = -math.inf

    def update(self, sim_time: float, force: bool = False) -> None:
        if not self.enabled:
            return
        now = _time.perf_counter()
        if not force and now - self._last < self.min_interval:
            return
        self._last = now
        wall = max(now - self.t0, 1e-9)
        rtf = sim_time / wall
        frac = min(sim_time / self.total, 1.0) if self.total > 0 else 1.0
        eta = (self.total - sim_time) / rtf if rtf > 0 else math.inf
        bar = "#" * int(frac * 30)
        self.stream.write(f"\r[{bar:<30}] {sim_time:7.2f}/{self.total:.2f} s  {rtf:5.1f}x real time"
                          f"  ETA {eta:5.0f} s ")
        self.stream.flush()

    def close(self, sim_time: float) -> None:
        if self.enabled:
            self.update(sim_time, force=True)
            self.stream.write("\n")
            self.stream.flush()


# --------------------------------------------------------------------------------------------
# Loading a run's inputs
# --------------------------------------------------------------------------------------------
def _root_tag(path: Path) -> tuple[str, int]:
    if not path.is_file():
        raise SceneError(path, 0, "file not found (expected a scenario or a UWSim scene file)")
    if path.name.endswith(".xacro"):
        return "UWSimScene", 0
    root = _xml().parse_xml_file(path)
    return root.tag, root.sourceline or 0


def load_run_inputs(path: str | Path, resolver=None, diag: Diagnostics | None = None,
                    duration: float | None = None):
    """FILE (scenario or scene) -> (Scenario, Scene, {vehicle: RobotSpec}, Resolver of the scene's
    folder). `duration` (s) overrides the scenario's. Raises SceneError."""
    from uwscene.resolve import Resolver
    from uwscene.scene import check_scene

    path = Path(path)
    diag = diag if diag is not None else Diagnostics()
    tag, line = _root_tag(path)
    if tag == "scenario":
        scenario = parse_scenario(path, diag)
    elif tag == "UWSimScene":
        scenario = passive_scenario(path)
    else:
        raise SceneError(path, line, f"root element is <{tag}> (expected <scenario> or <UWSimScene>)")
    if duration is not None:
        if not duration > 0:
            raise SceneError(None, 0, f"--duration {duration:g} must be a positive number of seconds")
        scenario = replace(scenario, duration=float(duration))
    if not scenario.scene.is_file():
        raise SceneError(path, 1, f"scene '{scenario.scene}' does not exist")
    res = resolver.with_scene_dir(scenario.scene.parent) if resolver is not None else Resolver(scenario.scene.parent)
    scene, robots = check_scene(scenario.scene, res, diag)
    names = [v.name for v in scene.vehicles]
    for vc in scenario.vehicles:
        if vc.name not in robots:
            raise SceneError(scenario.path, vc.line, f"vehicle '{vc.name}' is not in scene '{scene.path.name}' "
                             f"(vehicles: {', '.join(names) or 'none'})")
    return scenario, scene, robots, res


def _step_of(t: float, rate: float) -> int:
    """Index of the first physics step with step / rate >= t (robust to float rounding)."""
    return max(0, math.ceil(t * rate - _EVENT_EPS * max(1.0, t * rate)))


def _build_controllers(scenario: Scenario, robots: dict, diag: Diagnostics) -> dict:
    from uwscene.pid import VehicleController, load_gains
    out = {}
    for vc in scenario.vehicles:
        robot = robots[vc.name]
        gains = load_gains(list(vc.gains), robot, diag) if vc.gains else None
        out[vc.name] = VehicleController(robot, gains, allocation=vc.allocation, controller=vc.controller, diag=diag)
    return out


def _apply_command(cmd, controllers: dict, current: "CurrentModel", file: Path) -> None:
    """Apply one timeline command (raises SceneError for names the robot lacks)."""
    if isinstance(cmd, CurrentCommand):
        current.set(cmd.current)
        return
    ctl = controllers.get(cmd.vehicle)
    if ctl is None:
        raise SceneError(file, cmd.line, f"vehicle '{cmd.vehicle}' is not controlled: add "
                         f"<vehicle name='{cmd.vehicle}' gains=...> (controlled: {', '.join(controllers) or 'none'})")
    line = cmd.line
    if isinstance(cmd, BodyCommand):
        if cmd.mode == "depth":
            ctl.set_depth(cmd.values["z"], file, line)
            return
        if cmd.values:
            keys = SETPOINT_KEYS[cmd.mode]
            ctl.set_body_setpoint(cmd.mode, {keys[AXES.index(a)]: v for a, v in cmd.values.items()}, file, line)
        if cmd.hold:
            ctl.set_body_mode(cmd.mode, cmd.hold, file, line)
    elif isinstance(cmd, JointsCommand):
        ctl.set_joint_setpoint(cmd.mode, cmd.values, file, line)
    elif isinstance(cmd, ThrustersCommand):
        ctl.set_thruster_efforts(cmd.values, file, line)
    elif isinstance(cmd, GainsCommand):
        ctl.set_gains(cmd.target, cmd.loop, cmd.p, cmd.i, cmd.d, file, line)


def check_scenario(scenario: Scenario, robots: dict, diag: Diagnostics) -> None:
    """Validate every timeline command against the robots by applying it, in order, to
    throw-away controllers: a bad name fails before anything runs or is written."""
    controllers = _build_controllers(scenario, robots, diag)
    current = CurrentModel(scenario.current, scenario.seed)
    for at in scenario.timeline:
        for cmd in at.commands:
            _apply_command(cmd, controllers, current, scenario.path)


# --------------------------------------------------------------------------------------------
# The simulation: physics + control + timeline + records
# --------------------------------------------------------------------------------------------
_DEFAULT_CAMERA_RATE = 10.0  # Hz, UWSim's VirtualCameraToROSImage default


class Simulation:
    """A running scenario (or a passive scene). Model vs state: the Scenario, Scene and RobotSpecs
    are immutable; this object owns the DART world, the controllers and the open records.

    `step()` advances one control tick (applying due timeline commands first, then the
    controllers' update, then physics up to the next tick, writing log rows on the way).
    Setpoints, modes and gains can also be set from Python between ticks, like the paper's
    `main_control` node. Poses are in the scene frame; body velocities in the base-link frame.
    """

    def __init__(self, scenario: Scenario, scene, robots: dict, *, outdir: str | Path | None = None,
                 current: tuple[float, float, float] | None = None, seed: int | None = None,
                 frames: bool = False, mcap: bool = True, plots: bool = True, resolver=None,
                 diag: Diagnostics | None = None, validated: bool = False):
        from uwscene.physics_dart import PhysicsWorld

        self.diag = diag if diag is not None else Diagnostics()
        if seed is not None:
            scenario = replace(scenario, seed=int(seed))
        if current is not None:
            scenario = replace(scenario, current=CurrentSpec(tuple(float(c) for c in current)))
        if not validated:
            check_scenario(scenario, robots, self.diag)
        self.scenario, self.scene, self.robots = scenario, scene, robots
        self.rate = scenario.physics_rate
        self.world = PhysicsWorld(scene, robots, physics_rate=self.rate, diag=self.diag, resolver=resolver)
        # live commands: warnings were reported by the validation pass, do not repeat them
        self._quiet = Diagnostics()
        self.controllers = _build_controllers(scenario, robots, self._quiet)
        self.current = CurrentModel(scenario.current, scenario.seed)
        self.world.set_current(self.current.value)
        self.total_steps = max(1, round(scenario.duration * self.rate))
        self._timeline = [(_step_of(a.time, self.rate), a) for a in scenario.timeline]
        self._next_cmd = 0
        self._ctl_index = 0
        self._last_ctl_step: int | None = None
        self._log_index = 0
        self._next_log_step = 0
        self.outputs: dict = {}
        self.stop_requested = False
        self.interrupted = False
        self.error: str | None = None
        self._closed = False
        self.output_error: OutputError | None = None   # a record that could not be written
        self._wall = 0.0
        self._render_wall = 0.0     # of _wall, spent rendering and writing frames
        w2s = np.linalg.inv(self.world.world_from_scene)
        self._scene_from_world = None if np.allclose(w2s, np.eye(4), atol=0.0) else w2s
        self.entities = tuple(self.world.entities)
        self.layouts = [self._layout(e) for e in self.entities]
        self.outdir = Path(outdir) if outdir is not None else None
        self.recorder = None
        self._plots = plots
        self._renderer = None
        self._frame_writers: dict = {}
        if self.outdir is not None:
            from uwscene.record import Recorder
            self.recorder = Recorder(self.outdir, self.layouts, mcap=mcap)
            if frames:
                self._open_frames(resolver)

    # ---------------------------------------------------------------- construction helpers
    @classmethod
    def from_file(cls, path: str | Path, outdir: str | Path | None = None, *, duration: float | None = None,
                  current=None, seed: int | None = None, frames: bool = False, data_paths=(),
                  package_paths=(), strict: bool = False, diag: Diagnostics | None = None,
                  resolver=None, **kw) -> "Simulation":
        """Load a scenario (or a scene, run passively) and set the simulation up.

        outdir: where log.csv / log.mcap / run.json / plots go (None: no records).
        current: (3,) m/s world frame, replaces the scenario's. Raises SceneError on bad input.
        """
        from uwscene.resolve import Resolver
        diag = diag if diag is not None else Diagnostics(strict=strict)
        path = Path(path)
        if resolver is None:
            resolver = Resolver(path.parent, data_paths, package_paths)
        scenario, scene, robots, res = load_run_inputs(path, resolver, diag, duration)
        return cls(scenario, scene, robots, outdir=outdir, current=current, seed=seed, frames=frames,
                   resolver=res, diag=diag, **kw)

    def _layout(self, entity: str):
        """Columns/topics of one dynamic entity: a vehicle (its RobotSpec) or an object with
        UWSim <physics> (one link named after it, no joints)."""
        from uwscene.record import EntityLayout
        robot = self.robots.get(entity)
        ctl = self.controllers.get(entity)
        st = self.world.entity_state(entity)
        if robot is None:
            links = tuple(self.world.link_poses().get(entity, {})) or (entity,)
            return EntityLayout(name=entity, root_link=links[0], joints=tuple(st.joint_names),
                                contact_links=tuple(self.world.contact_counts().get(entity, {})))
        return EntityLayout(
            name=entity, root_link=robot.root, controlled=ctl is not None,
            thrusters=tuple(ctl.thruster_names) if ctl is not None else (),
            joints=tuple(st.joint_names),
            contact_links=tuple(lk.name for lk in robot.links if lk.collisions),
            tf_edges=tuple((j.parent, j.child, j.type == "fixed") for j in robot.joints),
            robot_description=robot.urdf_xml)

    def _open_frames(self, resolver) -> None:
        from uwscene.record import FrameWriter
        from uwscene.render_osmesa import Renderer  # lazy: a run without --frames never imports GL
        self._renderer = Renderer(self.scene, self.robots, resolver=resolver, seed=self.scenario.seed,
                                  diag=self.diag)
        self._cams = []
        for v in self.scene.vehicles:
            for cam in v.virtual_cameras:
                rate, image_topic, info_topic = self._camera_interface(v.name, cam.name)
                self._frame_writers[cam.name] = FrameWriter(self.outdir / "frames", cam.name, rate)
                self._cams.append([cam.name, rate, image_topic, info_topic, 0])
        if not self._cams:
            self.diag.warn(self.scene.path, 0, "--frames: the scene has no virtualCamera: no frames written")

    def _camera_interface(self, vehicle: str, camera: str) -> tuple[float, str, str]:
        """(rate Hz, image topic, info topic) from the scene's VirtualCameraToROSImage for the
        camera, else UWSim's default 10 Hz and /VEHICLE/CAMERA/image_raw, camera_info."""
        for ri in getattr(self.scene, "ros_interfaces", ()):
            if getattr(ri, "kind", "") == "VirtualCameraToROSImage" and getattr(ri, "camera_name", None) == camera:
                return float(ri.rate or _DEFAULT_CAMERA_RATE), ri.image_topic, ri.info_topic
        return _DEFAULT_CAMERA_RATE, f"/{vehicle}/{camera}/image_raw", f"/{vehicle}/{camera}/camera_info"

    # ---------------------------------------------------------------------------- state
    @property
    def time(self) -> float:
        """Simulated time (s) of the current physics step."""
        return self.world.steps / self.rate

    @property
    def steps(self) -> int:
        return self.world.steps

    @property
    def done(self) -> bool:
        return self.world.steps >= self.total_steps

    def state(self, entity: str):
        """EntityState of `entity` (layouts): scene-frame pose, body/world velocities, joints."""
        return self.world.entity_state(entity)

    def controller(self, vehicle: str):
        try:
            return self.controllers[vehicle]
        except KeyError:
            raise KeyError(f"vehicle '{vehicle}' is not controlled "
                           f"(controlled: {', '.join(self.controllers) or 'none'})") from None

    # ------------------------------------------------------------------------- commands (API)
    def set_current(self, x: float, y: float, z: float, tau: float | None = None,
                    sigma: float | None = None) -> None:
        """Water current (m/s, world frame); with tau (s) and sigma (m/s) a Gauss-Markov process
        around it.

        New parameters restart the process at the new mean. A call with the parameters already
        running changes nothing, so calling this on every tick keeps the process going instead of
        pinning it to its mean (each restart would leave only one step's worth of noise).
        """
        if (tau is None) != (sigma is None) or (tau is not None and not (tau > 0 and sigma >= 0)):
            raise ValueError(f"tau={tau}, sigma={sigma}: a Gauss-Markov current needs both, tau > 0 s "
                             "and sigma >= 0 m/s (or neither for a constant current)")
        spec = CurrentSpec((float(x), float(y), float(z)), None if tau is None else float(tau),
                           None if sigma is None else float(sigma))
        old = self.current.spec
        if (tuple(old.mean), old.tau, old.sigma) == (spec.mean, spec.tau, spec.sigma):
            return
        self.current.set(spec)
        self.world.set_current(self.current.value)

    def set_body_setpoint(self, vehicle: str, mode: str, **values: float) -> None:
        """mode position (x y z roll pitch yaw, scene frame), velocity (u v w p q r, body frame),
        effort (fx fy fz tx ty tz, body frame) or depth (z)."""
        if mode == "depth":
            if "z" not in values and "depth" not in values:
                raise ValueError("depth mode needs z= (the depth setpoint, scene frame, m)")
            self.controller(vehicle).set_depth(values.get("z", values.get("depth")))
        elif mode not in SCENARIO_BODY_MODES:
            raise ValueError(f"unknown body mode '{mode}' (expected one of {', '.join(SCENARIO_BODY_MODES)})")
        else:
            self.controller(vehicle).set_body_setpoint(mode, values)

    def set_body_mode(self, vehicle: str, mode: str, axes=None) -> None:
        self.controller(vehicle).set_body_mode(mode, axes)

    def set_joint_setpoint(self, vehicle: str, mode: str, values: dict) -> None:
        self.controller(vehicle).set_joint_setpoint(mode, values)

    def set_joint_mode(self, vehicle: str, mode: str, joints=None) -> None:
        self.controller(vehicle).set_joint_mode(mode, joints)

    def set_thruster_efforts(self, vehicle: str, values: dict) -> None:
        self.controller(vehicle).set_thruster_efforts(values)

    def set_gains(self, vehicle: str, name: str, loop: str = "position", p=None, i=None, d=None) -> None:
        self.controller(vehicle).set_gains(name, loop, p, i, d)

    # ------------------------------------------------------------------------------ the loop
    def _control_tick(self) -> None:
        s = self.world.steps
        while self._next_cmd < len(self._timeline) and self._timeline[self._next_cmd][0] <= s:
            for cmd in self._timeline[self._next_cmd][1].commands:
                _apply_command(cmd, self.controllers, self.current, self.scenario.path)
                if isinstance(cmd, CurrentCommand):
                    self.world.set_current(self.current.value)
            self._next_cmd += 1
        dt = (s - self._last_ctl_step) / self.rate if self._last_ctl_step not in (None, s) \
            else 1.0 / self.scenario.control_rate
        self._last_ctl_step = s
        if self.current.spec.tau is not None:
            self.world.set_current(self.current.advance(dt))
        world = self.world
        # one compiled read, tick and write each; read_state's joints are the controller's (both
        # are the RobotSpec's movable_joints, in its order)
        for name, ctl in self.controllers.items():
            out = ctl.update(dt, world.read_state(name))
            world.apply_control(name, out.body_wrench, out.joint_efforts)
            self.outputs[name] = out
            for link, f in out.link_forces.items():
                world.set_link_force(name, link, f)
        if self._renderer is not None:
            t0 = _time.perf_counter()
            self._render_due(s)
            self._render_wall += _time.perf_counter() - t0

    def _render_due(self, s: int) -> None:
        poses = None
        for cam in self._cams:
            name, rate, image_topic, info_topic, k = cam
            if s < _step_of(k / rate, self.rate):
                continue
            if poses is None:
                poses = self.world.link_poses()
            t = s / self.rate
            img = self._renderer.render(name, poses, time=t, current=tuple(self.current.value))
            self._frame_writers[name].write(img)
            if self.recorder is not None:
                info = self._renderer.camera_info(name)
                self.recorder.write_camera(image_topic, info_topic, t, img, np.asarray(info.K).ravel(),
                                           np.asarray(info.P).ravel(), info.frame_id,
                                           np.asarray(info.D).ravel())
            cam[4] = k + 1

    def _sample(self):
        from uwscene.record import EntitySample, Sample
        world = self.world
        poses = world.link_poses()
        contacts = world.contact_counts()
        from_world = self._scene_from_world
        ents = []
        for lay in self.layouts:
            e = lay.name
            st = world.entity_state(e)
            lp = poses.get(e, {})
            if from_world is not None:
                lp = {k: from_world @ m for k, m in lp.items()}
            cc = contacts.get(e, {})
            es = EntitySample(st.position, st.quaternion_xyzw, st.rpy, st.v_world, st.w_world, st.v_body,
                              st.w_body, st.q, st.qd, st.effort, st.effort_limit,
                              [cc.get(lk, 0) for lk in lay.contact_links], lp)
            out = self.outputs.get(e)
            if out is not None:
                es.setpoint, es.error = out.position_setpoint, out.position_error
                es.velocity_setpoint, es.body_command = out.velocity_setpoint, out.body_wrench
                es.thruster_load = out.thruster_load
                es.joint_setpoint, es.joint_command = out.joint_setpoint, out.joint_efforts
            elif lay.controlled:
                es.setpoint = es.error = es.velocity_setpoint = np.full(6, np.nan)
                es.body_command = np.zeros(6)
                es.thruster_load = np.zeros(len(lay.thrusters))
            ents.append(es)
        return Sample(world.steps / self.rate, self._log_index, ents, np.array(self.current.value, dtype=float))

    def _log(self) -> None:
        if self.recorder is not None:
            self.recorder.write(self._sample())
        self._log_index += 1
        self._next_log_step = _step_of(self._log_index / self.scenario.log_rate, self.rate)

    def step(self) -> bool:
        """One control tick: due commands, controller update, physics to the next tick (log rows
        on the way). Returns False once the duration is reached (nothing more to do)."""
        if self.done:
            return False
        t0 = _time.perf_counter()
        world = self.world
        try:
            self._control_tick()
            if world.steps == self._next_log_step:
                self._log()
            self._ctl_index += 1
            target = min(_step_of(self._ctl_index / self.scenario.control_rate, self.rate), self.total_steps)
            while world.steps < target:
                world.step(min(target, self._next_log_step) - world.steps)
                if world.steps == self._next_log_step and world.steps < target:
                    self._log()
            if world.steps >= self.total_steps and world.steps == self._next_log_step:
                self._log()   # the last row, when the end falls on a log tick
        except SimulationError as e:
            self.error = str(e)
            raise
        finally:
            self._wall += _time.perf_counter() - t0
        return not self.done

    def run(self, progress: "Progress | None" = None) -> None:
        """Step until the duration is reached or `stop_requested` is set (then `interrupted`).
        A record that cannot be written (OutputError) stops the run: `output_error` is set and
        close() then keeps what was written without adding to it."""
        try:
            while not self.done:
                if self.stop_requested:
                    self.interrupted = True
                    break
                self.step()
                if progress is not None:
                    progress.update(self.time)
        except OutputError as e:
            self.output_error = e
            raise

    # ------------------------------------------------------------------------------ records
    @property
    def wall_time(self) -> float:
        """Wall-clock time spent in step() (s)."""
        return self._wall

    def close(self) -> dict | None:
        """Finish the records (CSV complete, MCAP finalized, frames encoded, run.json, plots);
        release the world and the renderer. Safe twice. Returns run.json's content (or None).
        After an `output_error` the files are only closed (no plots, no run.json) and None is
        returned: the disk may be full."""
        if self._closed:
            return None
        self._closed = True
        info = None
        try:
            if self.recorder is not None and self.output_error is not None:
                for w in (self.recorder, *self._frame_writers.values()):
                    with suppress(OutputError):
                        w.close()
            elif self.recorder is not None:
                from uwscene.record import write_plots, write_run_json
                self.recorder.close()
                for fw in self._frame_writers.values():
                    fw.close()
                if self._plots and self.recorder.rows:
                    write_plots(self.outdir / "log.csv", self.outdir / "plots", self.layouts,
                                self.scenario.key_iterations)
                extra = {"error": self.error} if self.error else {}
                if self._frame_writers:   # what the run costs without its frames, for comparison
                    extra["frames_wall_time"] = self._render_wall
                    rest = self._wall - self._render_wall
                    extra["real_time_factor_without_frames"] = self.time / rest if rest > 0 else None
                info = write_run_json(
                    self.outdir / "run.json", scene=str(self.scene.path),
                    scenario=str(self.scenario.path) if self.scenario.path != self.scenario.scene else None,
                    seed=self.scenario.seed, steps=self.world.steps, sim_time=self.time,
                    wall_time=self._wall, interrupted=self.interrupted, warnings=self.diag.warnings, extra=extra)
        finally:
            if self._renderer is not None:
                self._renderer.close()
                self._renderer = None
            close = getattr(self.world, "close", None)
            if close is not None:
                close()
        return info

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# --------------------------------------------------------------------------------------------
# uwscene run
# --------------------------------------------------------------------------------------------
def _parse_current_arg(value) -> tuple[float, float, float] | None:
    if value is None:
        return None
    if isinstance(value, str):
        parts = value.split(",")
        try:
            vals = tuple(float(p) for p in parts)
        except ValueError:
            vals = ()
        if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
            raise SceneError(None, 0, f"--current '{value}' is not X,Y,Z (three numbers, m/s, world frame)")
        return vals
    return tuple(float(v) for v in value)


class _StopOnSignal:
    """SIGINT/SIGTERM set `sim.stop_requested`: the loop stops at the current tick, logs close."""

    def __init__(self, sim: Simulation):
        self.sim, self.old, self.signum = sim, {}, None

    def _handler(self, signum, frame) -> None:
        self.signum = signum
        self.sim.stop_requested = True

    def __enter__(self):
        for s in (signal.SIGINT, signal.SIGTERM):
            self.old[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        for s, h in self.old.items():
            signal.signal(s, h)


def _output_failure(e: OutputError, sim: "Simulation | None", tmp: Path, outdir: Path) -> OutputError:
    """The error to report when a run's record could not be written. Rows already written (the
    disk filled up mid-run) stay in the staging folder, which the message names; otherwise the
    staging folder is removed and the message names the file's place in OUTDIR."""
    if sim is not None and sim.recorder is not None and sim.recorder.rows > 0:
        return OutputError(e.path, f"{e.reason}; the run stopped at t={sim.time:.3f} s, what it wrote "
                                   f"is kept in {tmp} ({outdir} is left as it was)")
    return discard(tmp, outdir, e)


def run_command(args, resolver=None, diag: Diagnostics | None = None) -> int:
    """`uwscene run FILE [-o OUTDIR] [--duration S] [--current X,Y,Z] [--frames] [--seed N]`.

    Exit 0 on success (OUTDIR replaced as a whole). Bad input raises SceneError before anything
    is written (exit 2). On a SimulationError the records up to the failing step are finalized
    and installed in OUTDIR with run.json "error", then the error propagates (exit 3). SIGINT or
    SIGTERM: records finalized with run.json "interrupted": true, installed, exit 130. An output
    that cannot be written raises OutputError (exit 2) and OUTDIR is left as it was; when the run
    had written rows (disk full mid-run), its staging folder is kept and the error names it.
    """
    diag = diag if diag is not None else Diagnostics(echo=True)
    path = Path(getattr(args, "file", None) or getattr(args, "scene"))
    outdir = Path(getattr(args, "output", None) or getattr(args, "outdir", None) or "out")
    current = _parse_current_arg(getattr(args, "current", None))
    seed = getattr(args, "seed", None)
    if seed is not None and int(seed) < 0:
        raise SceneError(None, 0, f"--seed {seed} must be >= 0")
    scenario, scene, robots, res = load_run_inputs(path, resolver, diag, getattr(args, "duration", None))
    tmp = make_staging(outdir, "tmp")
    sim = None
    try:
        sim = Simulation(scenario, scene, robots, outdir=tmp, current=current, seed=seed,
                         frames=bool(getattr(args, "frames", False)), resolver=res, diag=diag)
        progress = Progress(scenario.duration)
        try:
            with _StopOnSignal(sim):
                sim.run(progress)
        finally:
            progress.close(sim.time)
            sim.close()
    except SimulationError:
        if sim is not None and sim.recorder is not None and (tmp / "run.json").exists():
            install(tmp, outdir)   # keep the log up to the failing step
        else:
            shutil.rmtree(tmp, ignore_errors=True)
        raise
    except OutputError as e:
        raise _output_failure(e, sim, tmp, outdir) from e
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    install(tmp, outdir)
    if sim.interrupted:
        print(f"uwscene run: interrupted at t={sim.time:.3f} s; records in {outdir}", file=sys.stderr)
        return 130
    return 0
