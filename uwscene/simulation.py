"""The run loop: a scenario (or a passive scene) stepped through physics, control and records.

`Simulation` ties the DART world, the controllers, the timeline and the records together, step by
step; `run()` is what `uwscene run` does with it (staging folder, signals, the one-line outcomes).
The scenario model and parser live in uwscene/scenario.py (docs/scene_format.md, section 6).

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
from queue import Empty

import numpy as np

from uwscene.conventions import AXES, SCENARIO_BODY_MODES, SETPOINT_KEYS, ExitCode
from uwscene.errors import Diagnostics, OutputError, SceneError, SimulationError
from uwscene.outdir import discard, install, make_staging
from uwscene.scenario import (BodyCommand, CurrentCommand, CurrentModel, CurrentSpec, GainsCommand,
                              JointsCommand, Scenario, ThrustersCommand, evaluate_success,
                              parse_scenario, passive_scenario)
from uwscene.xmlutil import parse_xml_file

_EVENT_EPS = 1e-9          # relative slack when turning an event time into a physics step index
                           # (70 / 30 * 1000 must give step 2334, not 2335 from rounding up)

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
    root = parse_xml_file(path)
    return root.tag, root.sourceline or 0


def load_run_inputs(path: str | Path, resolver=None, diag: Diagnostics | None = None,
                    duration: float | None = None):
    """FILE (scenario or scene) -> (Scenario, Scene, {vehicle: RobotSpec}, Resolver of the scene's
    folder). `duration` (s) overrides the scenario's (ValueError unless positive). Raises
    SceneError for bad input files."""
    from uwscene.resolve import Resolver
    from uwscene.check import check_scene

    path = Path(path)
    diag = diag if diag is not None else Diagnostics()
    tag, line = _root_tag(path)
    if tag == "scenario":
        scenario = parse_scenario(path, diag)
    elif tag == "UWSimScene":
        scenario = passive_scenario(path)
    else:
        raise SceneError(path, line, f"root element is <{tag}> (expected <scenario> or <UWSimScene>)")
    scenario = RunOptions(duration=duration).apply(scenario)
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
    from uwscene.gains import load_gains
    from uwscene.pid import VehicleController
    out = {}
    for vc in scenario.vehicles:
        robot = robots[vc.name]
        gains = load_gains(list(vc.gains), robot, diag) if vc.gains else None
        out[vc.name] = VehicleController(robot, gains, allocation=vc.allocation, controller=vc.controller, diag=diag,
                                         wrench_clamp=vc.wrench_clamp)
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


def _render_frozen(renderer, camera: str, poses: dict, t: float, current: tuple) -> np.ndarray:
    """One camera image, read-only: it is shared by the writers, the callbacks and sim.image."""
    img = renderer.render(camera, poses, time=t, current=current)
    img.flags.writeable = False
    return img


def _range_image_frozen(renderer, camera: str, poses: dict, t: float, current: tuple) -> np.ndarray:
    """A virtualRangeImage's (h,w) float32 z-depth, read-only (uwscene.ray_sensors.range_image)."""
    from uwscene.ray_sensors import camera_near, range_image
    img = range_image(renderer.render_depth(camera, poses, time=t, current=current),
                      camera_near(renderer._camera(camera)))
    img.flags.writeable = False
    return img


class _Camera:
    """One virtual camera in the run loop: its spec (uwscene.camera.CameraSpec), rate (Hz) and
    topics, its consumers (a FrameWriter, MCAP images, on_image callbacks) and what its last tick
    kept: the link poses (world frame), time and current it renders from, and the image once
    rendered. `ticks` counts the ticks done; tick k is due at t = k / rate."""
    __slots__ = ("vehicle", "spec", "rate", "image_topic", "info_topic", "frames", "mcap", "callbacks",
                 "ticks", "tick_time", "poses", "current", "image")

    def __init__(self, vehicle: str, spec, rate: float, image_topic: str, info_topic: str):
        self.vehicle, self.spec, self.rate = vehicle, spec, rate
        self.image_topic, self.info_topic = image_topic, info_topic
        self.frames = None
        self.mcap = False
        self.callbacks: list = []
        self.ticks = 0
        self.tick_time = 0.0
        self.poses = self.current = self.image = None

    def keep(self, t: float, poses: dict, current: tuple) -> None:
        self.tick_time, self.poses, self.current, self.image = t, poses, current, None
        self.ticks += 1


class Simulation:
    """A running scenario (or a passive scene). Model vs state: the Scenario, Scene and RobotSpecs
    are immutable; this object owns the DART world, the controllers and the open records.

    `step()` advances one control tick (applying due timeline commands first, then the
    controllers' update, then physics up to the next tick, writing log rows on the way).
    Setpoints, modes and gains can also be set from Python between ticks, like the paper's
    `main_control` node. Poses are in the scene frame; body velocities in the base-link frame.

    Cameras in the loop: `image(vehicle, camera)`, `camera_info(...)`, `on_image(..., fn)`. A
    virtual camera renders only when consumed (frames, MCAP images, image(), on_image); each tick
    keeps its poses, so image() renders lazily what the camera saw at that tick.

    frames: PNG + MP4 of every virtual camera; mcap_images: their images in log.mcap (None: as
    frames). encode_thread: with either, rendering and the PNG, H.264 and MCAP writing run on a
    worker thread (uwscene.encoder; False: on this thread, the same bytes).
    """

    def __init__(self, scenario: Scenario, scene, robots: dict, *, outdir: str | Path | None = None,
                 current: tuple[float, float, float] | None = None, seed: int | None = None,
                 frames: bool = False, mcap: bool = True, plots: bool = True, resolver=None,
                 diag: Diagnostics | None = None, validated: bool = False,
                 mcap_images: bool | None = None, encode_thread: bool = True):
        from uwscene.physics_dart import PhysicsWorld

        self.diag = diag if diag is not None else Diagnostics()
        scenario = RunOptions(current=current, seed=seed).apply(scenario)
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
        # uwscene.live's hooks: a queue of (command, done) applied at the next control tick,
        # callables run by close() whose dicts go into run.json, the wall-clock pacing factor
        self.live_commands = None
        self.close_hooks: list = []
        self.realtime = 0.0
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
        self._resolver = resolver
        self._cameras = self._camera_registry()
        self._next_cam_step = 0
        self._init_sensors()
        self._encoder = None
        self._drain_wall = 0.0      # waiting, at close, for the encoder to finish
        self.servo = self._attach_servo()
        if self.outdir is not None:
            from uwscene.record import Recorder
            mcap_images = frames if mcap_images is None else mcap_images and mcap
            if (frames or mcap_images) and self._cameras and encode_thread:
                from uwscene.encoder import Encoder
                self._encoder = Encoder()
            self.recorder = Recorder(self.outdir, self.layouts, mcap=mcap, encoder=self._encoder,
                                     sensors=[(x.vehicle, x.name, x.fields) for x in self.sensors],
                                     extra_columns=self.servo.COLUMNS if self.servo else ())
            self.recorder.add_static_transforms([(f"{x.vehicle}/{x.link}", x.frame_id, x.mount)
                                                 for x in self.sensors if x.link])
            try:
                self._open_camera_outputs(frames, mcap_images)
                self._open_range_image_outputs(frames, mcap)
            except BaseException:
                if self._encoder is not None:
                    self._encoder.abort()
                raise

    # ---------------------------------------------------------------- construction helpers
    @classmethod
    def from_file(cls, path: str | Path, outdir: str | Path | None = None, *, duration: float | None = None,
                  current=None, seed: int | None = None, frames: bool = False, data_paths=(),
                  package_paths=(), strict: bool = False, diag: Diagnostics | None = None,
                  resolver=None, **kw) -> "Simulation":
        """Load a scenario (or a scene, run passively) and set the simulation up.

        outdir: where log.csv / log.mcap / run.json / plots go (None: no records).
        duration (s), current ((3,) m/s world frame) and seed replace the scenario's, as
        RunOptions does. Raises SceneError on bad input files, ValueError on a bad value.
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

    def _camera_registry(self) -> dict:
        """(vehicle, camera) -> _Camera for every virtual camera of the scene (numpy only: no GL)."""
        from uwscene.camera import scene_cameras
        specs = scene_cameras(self.scene, self.robots, diag=Diagnostics())  # the renderer warns
        cams = {}
        for v in self.scene.vehicles:
            for cam in v.virtual_cameras:
                spec = specs.get(cam.name)
                if spec is not None and spec.kind == "virtual":
                    cams[(v.name, cam.name)] = _Camera(v.name, spec, *self._camera_interface(v.name, cam.name))
        cams.update(self._range_image_registry(specs))
        return cams

    def _open_camera_outputs(self, frames: bool, mcap_images: bool) -> None:
        """Consumers named at construction (--frames: PNG + MP4; MCAP images): the renderer is made
        now, so a missing libOSMesa fails before the run starts."""
        rgb = [cam for cam in self._cameras.values() if cam.spec.kind == "virtual"]
        if not (frames or mcap_images):
            return
        if not rgb:
            flag = "--frames" if frames else "--mcap-images"
            self.diag.warn(self.scene.path, 0, f"{flag}: the scene has no virtualCamera: no frames written")
            return
        self._ensure_renderer()
        if frames:
            from uwscene.video import FrameWriter
            for cam in rgb:
                fw = FrameWriter(self.outdir / "frames", cam.spec.name, cam.rate)
                if self._encoder is not None:     # PNG + H.264 on the encoder's worker thread
                    fw = self._encoder.defer(fw, fw.dir)
                cam.frames = self._frame_writers[cam.spec.name] = fw
        for cam in rgb:
            cam.mcap = mcap_images

    def _ensure_renderer(self):
        """The renderer, made on first use; with the encoder's worker it is made (and used) on
        that thread, where its GL context is current."""
        if self._renderer is None:
            from uwscene.render_osmesa import Renderer  # lazy: a run with no camera consumer never imports GL
            args = (self.scene, self.robots)
            kw = dict(resolver=self._resolver, seed=self.scenario.seed, diag=self.diag)
            self._renderer = self._encoder.call(Renderer, *args, **kw) if self._threaded else Renderer(*args, **kw)
        return self._renderer

    @property
    def _threaded(self) -> bool:
        return self._encoder is not None and self._encoder.threaded

    def _image_interface(self, kind: str, camera: str):
        """The scene's rosInterface of `kind` (VirtualCameraToROSImage, RangeImageSensorToROSImage)
        that names `camera`, or None."""
        return next((ri for ri in getattr(self.scene, "ros_interfaces", ())
                     if getattr(ri, "kind", "") == kind and getattr(ri, "camera_name", None) == camera), None)

    def _camera_interface(self, vehicle: str, camera: str) -> tuple[float, str, str]:
        """(rate Hz, image topic, info topic) from the scene's VirtualCameraToROSImage for the
        camera, else UWSim's default 10 Hz and /VEHICLE/CAMERA/image_raw, camera_info."""
        ri = self._image_interface("VirtualCameraToROSImage", camera)
        if ri is not None:
            return float(ri.rate or _DEFAULT_CAMERA_RATE), ri.image_topic, ri.info_topic
        return _DEFAULT_CAMERA_RATE, f"/{vehicle}/{camera}/image_raw", f"/{vehicle}/{camera}/camera_info"

    # ----------------------------------------------- ray-cast sensors and range images (issue 14)
    def _ray_sensors(self, links: dict) -> list:
        """The scene's rangeSensor and multibeamSensor (uwscene/ray_sensors.py), and the BVH of the
        visual triangles they cast against (`self._rays`), built when there is one (a realistic
        DVL's bottom lock then uses it too; without one it assumes bottom lock)."""
        from uwscene.ray_sensors import build_ray_sensors
        opts = self.scenario.sensors
        out = build_ray_sensors(self.scene, opts, self.scenario.seed, links=links, diag=self.diag)
        self._rays, self._cast_poses = None, (-1, None)
        if out:
            from uwscene.raycast import RayScene
            self._rays = RayScene(self.scene, self.robots, diag=self.diag)
        return out

    def _ray_cast(self, origins, directions, far, near=0.0, exclude=None):
        """StateView.cast: (n,) distances (m, inf: no hit) against the visual triangles at this
        physics step's link poses (uwscene.raycast.RayScene.cast)."""
        if self._cast_poses[0] != self.world.steps:
            self._cast_poses = (self.world.steps, self.world.link_poses())
        return self._rays.cast(origins, directions, far, self._cast_poses[1], near=near, exclude=exclude)

    def _range_image_registry(self, specs: dict) -> dict:
        """(vehicle, range image) -> _Camera of each virtualRangeImage, at its
        RangeImageSensorToROSImage's rate and topics (UWSim's 10 Hz without one); none when the
        scenario turns the GL sensors off (`<sensors gl="off"/>`)."""
        cams = {}
        for v in self.scene.vehicles:
            for cam in v.range_images:
                spec = specs.get(cam.name)
                if spec is None:
                    continue
                ri = self._image_interface("RangeImageSensorToROSImage", cam.name)
                if not self.scenario.sensors.gl:
                    self.diag.warn(self.scene.path, cam.line, f"range image '{cam.name}' is off "
                                   "(<sensors gl=\"off\"/>): not rendered")
                    continue
                rate = float(ri.rate or _DEFAULT_CAMERA_RATE) if ri is not None else _DEFAULT_CAMERA_RATE
                c = _Camera(v.name, spec, rate, ri.image_topic if ri is not None else None,
                            ri.info_topic if ri is not None else None)
                cams[(v.name, cam.name)] = c
        return cams

    def _open_range_image_outputs(self, frames: bool, mcap: bool) -> None:
        """Range images are sensors: each with a RangeImageSensorToROSImage goes to the MCAP
        (32FC1) at its rate, its optical frame on /tf_static; with --frames every one writes
        frames/CAMERA/NNNNNN.npy."""
        from uwscene.frames import axis_rotation, homogeneous
        from uwscene.ray_sensors import DepthFrames
        cams = [c for c in self._cameras.values() if c.spec.kind == "range"]
        optical = homogeneous(axis_rotation(0, math.pi), np.zeros(3))     # the ROS optical frame
        for cam in cams:
            cam.mcap = mcap and cam.image_topic is not None
            if frames:
                fw = DepthFrames(self.outdir / "frames", cam.spec.name)
                if self._encoder is not None:     # the .npy writes on the encoder's worker thread
                    fw = self._encoder.defer(fw, fw.dir)
                cam.frames = self._frame_writers[cam.spec.name] = fw
        self.recorder.add_static_transforms([(f"{c.vehicle}/{c.spec.link}", c.spec.frame_id, c.spec.local @ optical)
                                             for c in cams if c.mcap])
        if any(c.mcap or c.frames is not None for c in cams):
            self._ensure_renderer()           # a missing libOSMesa fails before the run starts

    # -------------------------------------------------------------------------- sensors
    def _init_sensors(self) -> None:
        """The scene's non-ray sensors (uwscene/sensors.py) under the scenario's model, scheduled
        at their own rates; contact sensors only on dynamic entities (the physics counts their
        contacts)."""
        from uwscene.sensors import SensorSchedule, build_sensors
        links = {name: tuple(lk.name for lk in r.links) for name, r in self.robots.items()}
        sensors = []
        for x in build_sensors(self.scene, self.scenario.sensors, self.scenario.seed, links=links,
                               diag=self.diag):
            if x.kind == "contact" and x.vehicle not in self.entities:
                self.diag.warn(self.scene.path, x.line, f"contactSensorToROS '{x.vehicle}': not a dynamic "
                               f"entity (dynamic: {', '.join(self.entities) or 'none'}): no contact data")
                continue
            sensors.append(x)
        sensors.extend(self._ray_sensors(links))     # range, multibeam: uwscene/ray_sensors.py
        self.sensors = sensors
        self._sensor_schedule = SensorSchedule(sensors, self.rate)
        self._sensor_latest: dict = {}
        self._sensor_prev = None            # (step, StateView) read by sensors due one step later
        self._next_sensor_stop = 0 if sensors else math.inf
        self._sensor_cast = self._ray_cast if self._rays is not None else None

    def _sensor_view(self, s: int, previous=None):
        from uwscene.sensors import StateView
        world = self.world
        cache: dict = {}

        def wrench(entity: str, link: str):
            if entity not in cache:
                cache[entity] = world.contact_wrenches(entity)
            return cache[entity].get(link, np.zeros(6))

        def in_contact(entity: str) -> bool:
            return any(world.contact_counts().get(entity, {}).values())

        sfw = self._scene_from_world if self._scene_from_world is not None else np.eye(4)
        return StateView(t=s / self.rate, poses=world.link_poses(), twists=world.link_twists(),
                         scene_from_world=sfw, gravity=np.asarray(world.gravity, float),
                         current=np.asarray(self.current.value, float), surface_z=world.surface_z,
                         dt=1.0 / self.rate, contact_wrench=wrench, in_contact=in_contact,
                         cast=self._sensor_cast, previous=previous)

    def _sensors_at(self, s: int) -> None:
        """Sample the sensors due at physics step s from that step's state (their MCAP messages
        go out now); keep the state of s when a sensor due at s + 1 reads its previous step."""
        if s < self._next_sensor_stop:
            return
        sched = self._sensor_schedule
        due = sched.due(s)
        view = None
        if due:
            prev = self._sensor_prev[1] if self._sensor_prev is not None and self._sensor_prev[0] == s - 1 else None
            view = self._sensor_view(s, prev)
            t = view.t
            for x in due:
                sample = x.sample(view, t)
                self._sensor_latest[x.key] = sample
                if x.topic and self.recorder is not None:
                    msg = x.ros_message(sample)
                    if msg is not None:
                        self.recorder.write_sensor(x.topic, x.msg_type, t, x.frame_id, msg)
        if sched.wants_previous(s):
            self._sensor_prev = (s, self._sensor_view(s) if view is None else replace(view, previous=None))
        self._next_sensor_stop = sched.next_stop(s)

    def _sensor_values(self) -> list[float]:
        """The sensor columns of a log row: each sensor's latest sample, NaN before its first."""
        out: list[float] = []
        for x in self.sensors:
            sample = self._sensor_latest.get(x.key)
            out.extend(x.nan_values() if sample is None else x.values(sample))
        return out

    def _write_sensor_plots(self) -> None:
        if any(x.kind in ("pressure", "dvl") for x in self.sensors):
            from uwscene.plots import write_sensor_plots
            write_sensor_plots(self.outdir / "log.csv", self.outdir / "plots", self.sensors, self.layouts,
                               self.world.world_from_scene, self.world.surface_z,
                               float(np.linalg.norm(self.world.gravity)))

    def sensor(self, vehicle: str, name: str):
        """The latest sample of sensor `name` on `vehicle` (a frozen dataclass: stamp, frame_id and
        the sensor's fields, docs/sensors.md), None before its first tick. A contactSensorToROS is
        sensor 'contact' of the entity it names."""
        key = (vehicle, name)
        if not any(x.key == key for x in self.sensors):
            names = ", ".join(f"{v}/{n}" for v, n in (x.key for x in self.sensors)) or "none"
            raise KeyError(f"no sensor '{name}' on '{vehicle}' (sensors: {names})")
        return self._sensor_latest.get(key)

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
        if self.live_commands is not None:
            self._apply_live_commands(s)
        dt = (s - self._last_ctl_step) / self.rate if self._last_ctl_step not in (None, s) \
            else 1.0 / self.scenario.control_rate
        self._last_ctl_step = s
        if self.current.spec.tau is not None:
            self.world.set_current(self.current.advance(dt))
        world = self.world
        # controller and physics both order joints as RobotSpec.movable_joints: one packed
        # read, tick and write per vehicle
        for name, ctl in self.controllers.items():
            out = ctl.update(dt, world.read_state(name))
            world.apply_control(name, out.body_wrench, out.joint_efforts)
            self.outputs[name] = out
            for link, f in out.link_forces.items():
                world.set_link_force(name, link, f)
        if s >= self._next_cam_step and self._cameras:
            t0 = _time.perf_counter()
            self._camera_ticks(s)
            self._render_wall += _time.perf_counter() - t0

    def _apply_live_commands(self, s: int) -> None:
        """Apply the commands queued from another thread (uwscene.live), after this tick's
        timeline entries and exactly as they would be; each item's done(step, error) is called
        here, on this thread, with None or the SceneError/ValueError/KeyError that refused it."""
        while True:
            try:
                cmd, done = self.live_commands.get_nowait()
            except Empty:
                return
            try:
                _apply_command(cmd, self.controllers, self.current, None)
            except (SceneError, ValueError, KeyError) as e:
                done(s, e)
                continue
            if isinstance(cmd, CurrentCommand):
                self.world.set_current(self.current.value)
            done(s, None)

    def _pace(self, wall0: float, sim0: float) -> None:
        """Sleep until the wall clock since wall0 reaches (time - sim0) / realtime."""
        ahead = (self.time - sim0) / self.realtime - (_time.perf_counter() - wall0)
        if ahead > 0:
            _time.sleep(ahead)

    # ---------------------------------------------------------------------------- cameras
    def _camera_ticks(self, s: int) -> None:
        """Every camera due at step s keeps this step's poses (physics moves on); those with
        consumers render now: frames, MCAP images, then the on_image callbacks."""
        poses = None
        nxt = math.inf
        for cam in self._cameras.values():
            due = _step_of(cam.ticks / cam.rate, self.rate)
            if s >= due:
                if poses is None:
                    poses = self.world.link_poses()
                cam.keep(s / self.rate, poses, tuple(self.current.value))
                if cam.frames is not None or cam.mcap or cam.callbacks:
                    self._camera_output(cam)
                due = _step_of(cam.ticks / cam.rate, self.rate)
            nxt = min(nxt, due)
        self._next_cam_step = nxt

    def _camera_output(self, cam: "_Camera") -> None:
        img = self._camera_image(cam)      # with the worker: a Later, rendered there (see encoder)
        t = cam.tick_time
        if cam.frames is not None:
            cam.frames.write(img)
        if cam.mcap and self.recorder is not None:
            info = cam.spec.info()
            self.recorder.write_camera(cam.image_topic, cam.info_topic, t, img, info.K.ravel(),
                                       info.P.ravel(), info.frame_id, info.D.ravel())
        if cam.callbacks:
            img = self._image_now(cam)
            for fn in tuple(cam.callbacks):
                fn(self, t, img)

    def _camera_image(self, cam: "_Camera"):
        """The image of the camera's last tick, rendered once from that tick's kept poses: an
        array, or with the encoder's worker the Later of the render queued there."""
        if cam.image is None:
            renderer = self._ensure_renderer()
            render = _range_image_frozen if cam.spec.kind == "range" else _render_frozen
            args = (renderer, cam.spec.name, cam.poses, cam.tick_time, cam.current)
            cam.image = self._encoder.later(render, *args) if self._threaded else render(*args)
        return cam.image

    def _image_now(self, cam: "_Camera") -> np.ndarray:
        img = self._camera_image(cam)
        if isinstance(img, np.ndarray):
            return img
        try:
            return img.value()
        except RuntimeError:
            self._encoder.drain()          # dropped after a writer's error: raise that one
            raise

    def _camera(self, vehicle: str, camera: str) -> "_Camera":
        cam = self._cameras.get((vehicle, camera))
        if cam is None:
            valid = ", ".join(f"({v!r}, {c!r})" for v, c in self._cameras) or "none (the scene has no virtualCamera)"
            raise KeyError(f"unknown camera ({vehicle!r}, {camera!r}) (valid (vehicle, camera): {valid})")
        return cam

    @property
    def cameras(self) -> tuple[tuple[str, str], ...]:
        """The (vehicle, camera) names of the scene's virtual cameras."""
        return tuple(self._cameras)

    def image(self, vehicle: str, camera: str) -> np.ndarray | None:
        """The latest frame of a virtual camera: (h, w, 3) uint8 RGB ((h, w) for a grayscale
        camera; (h, w) float32 z-depth in m for a virtualRangeImage, docs/sensors.md, section 7),
        row 0 at the top, read-only; the same pixels as frames/ and the MCAP. It is
        rendered from the poses of the camera's last tick (at its rate), once per tick; None
        before the camera's first tick. KeyError naming the valid (vehicle, camera) pairs."""
        cam = self._camera(vehicle, camera)
        if cam.poses is None:
            return None
        t0 = _time.perf_counter()
        img = self._image_now(cam)
        self._render_wall += _time.perf_counter() - t0
        return img

    def camera_info(self, vehicle: str, camera: str):
        """uwscene.camera.CameraInfo (K (3,3), D, R, P (3,4), frame_id, width, height; top-left
        image origin) of a virtual camera. No rendering, no OpenGL."""
        return self._camera(vehicle, camera).spec.info()

    def on_image(self, vehicle: str, camera: str, fn) -> None:
        """Call fn(sim, t, image) at each later tick of the camera, after it is rendered and
        before the next control tick; fn may call the setpoint, mode and gains methods (they act
        from the next control tick). t: s, the tick's simulated time; image as `image()`."""
        if not callable(fn):
            raise ValueError(f"on_image: {fn!r} is not callable (expected fn(sim, t, image))")
        self._camera(vehicle, camera).callbacks.append(fn)

    # ---------------------------------------------------------------------------- servoing
    def _attach_servo(self):
        """The scenario's <servo> as an on_image callback (uwscene.servo.ServoLoop), or None."""
        if self.scenario.servo is None:
            return None
        from uwscene.servo import ServoLoop
        loop = ServoLoop.attach(self, self.scenario.servo)
        self._ensure_renderer()   # as for --frames: a missing libOSMesa fails before the run starts
        return loop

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
                jsp, jcmd = out.joint_setpoint, out.joint_efforts
                es.setpoint, es.error = out.position_setpoint, out.position_error
                es.velocity_setpoint, es.body_command = out.velocity_setpoint, out.body_wrench
                es.thruster_load, es.joint_setpoint, es.joint_command = out.thruster_load, jsp, jcmd
            elif lay.controlled:
                es.setpoint = es.error = es.velocity_setpoint = np.full(6, np.nan)
                es.body_command = np.zeros(6)
                es.thruster_load = np.zeros(len(lay.thrusters))
            ents.append(es)
        return Sample(world.steps / self.rate, self._log_index, ents, np.array(self.current.value, dtype=float),
                      extras=self.servo.row() if self.servo else ())

    def _log(self) -> None:
        if self.recorder is not None:
            sample = self._sample()
            sample.sensors = self._sensor_values()
            self.recorder.write(sample)
        self._log_index += 1
        self._next_log_step = _step_of(self._log_index / self.scenario.log_rate, self.rate)

    def step(self) -> bool:
        """One control tick: due sensors, due commands, controller update, physics to the next
        tick (sensor samples and log rows on the way). Returns False once the duration is
        reached (nothing more to do)."""
        if self.done:
            return False
        t0 = _time.perf_counter()
        world = self.world
        try:
            self._sensors_at(world.steps)
            self._control_tick()
            if world.steps == self._next_log_step:
                self._log()
            self._ctl_index += 1
            target = min(_step_of(self._ctl_index / self.scenario.control_rate, self.rate), self.total_steps)
            while world.steps < target:
                world.step(min(target, self._next_log_step, self._next_sensor_stop) - world.steps)
                self._sensors_at(world.steps)   # stepping chunks end at sensor ticks too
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
        wall0, sim0 = _time.perf_counter(), self.time   # `realtime` > 0: paced from here
        try:
            while not self.done:
                if self.stop_requested:
                    self.interrupted = True
                    break
                self.step()
                if self.realtime > 0:
                    self._pace(wall0, sim0)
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
                if self._encoder is not None:
                    self._encoder.abort()      # what is queued is dropped; the closes run inline
                for w in (self.recorder, *self._frame_writers.values()):
                    with suppress(OutputError):
                        w.close()
            elif self.recorder is not None:
                from uwscene.plots import write_plots
                from uwscene.record import write_run_json
                self.recorder.close()
                for fw in self._frame_writers.values():
                    fw.close()
                if self._encoder is not None:
                    self._drain_wall = self._encoder.drain()
                if self._plots and self.recorder.rows:
                    write_plots(self.outdir / "log.csv", self.outdir / "plots", self.layouts,
                                self.scenario.key_iterations)
                    self._write_sensor_plots()
                extra = {"error": self.error} if self.error else {}
                wall = self._wall + self._drain_wall   # deferred work is not hidden from the speed
                if self._encoder is not None:
                    extra["encoder_drain_time"] = self._drain_wall
                if self.servo:
                    extra.update(self.servo.summary())
                if self.scenario.success:    # the scenario's <success> criterion on the finished log
                    extra["success"] = evaluate_success(self.scenario, self.outdir / "log.csv", self.diag)
                if self._frame_writers:   # what the run costs without its frames, for comparison
                    extra["frames_wall_time"] = frames_wall = self._render_wall + self._drain_wall
                    rest = wall - frames_wall
                    extra["real_time_factor_without_frames"] = self.time / rest if rest > 0 else None
                for hook in self.close_hooks:
                    extra.update(hook(self) or {})
                info = write_run_json(
                    self.outdir / "run.json", scene=str(self.scene.path),
                    scenario=str(self.scenario.path) if self.scenario.path != self.scenario.scene else None,
                    seed=self.scenario.seed, steps=self.world.steps, sim_time=self.time,
                    wall_time=wall, interrupted=self.interrupted, warnings=self.diag.warnings, extra=extra)
        finally:
            renderer, self._renderer = self._renderer, None
            if renderer is not None and self._threaded:
                with suppress(Exception):          # an encoder error was raised above already
                    self._encoder.call(renderer.close)
            if self._encoder is not None:
                self._encoder.close()
            if renderer is not None:
                renderer.close()                   # safe twice; inline when the worker stopped
            close = getattr(self.world, "close", None)
            if close is not None:
                close()
        return info

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# --------------------------------------------------------------------------------------------
# Running a file into OUTDIR (`uwscene run`)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunOptions:
    """Overrides of a run, validated here (ValueError naming the bad value) and applied to the
    scenario by `apply`, the one place that does so.

    duration: s, replaces the scenario's (None: the scenario's, 10 s for a scene); current: (3,)
    m/s world frame, a constant current replacing the scenario's `<current>`; seed: >= 0,
    replaces the scenario's; frames: render the cameras (PNG + MP4, and their images in the MCAP
    unless mcap_images is False); mcap_images: the cameras' images and camera_info in log.mcap
    (None: as frames); progress: a progress line on a terminal (stdout); realtime: pace the loop
    to this multiple of the wall clock (0: as fast as it goes; the logs are the same either way)."""
    duration: float | None = None
    current: tuple[float, float, float] | None = None
    seed: int | None = None
    frames: bool = False
    mcap_images: bool | None = None
    progress: bool = True
    realtime: float = 0.0

    def __post_init__(self) -> None:
        if self.duration is not None:
            if isinstance(self.duration, bool) or not 0.0 < float(self.duration) < math.inf:
                raise ValueError(f"duration={self.duration!r} must be a positive number of seconds")
            object.__setattr__(self, "duration", float(self.duration))
        if self.current is not None:
            try:
                cur = tuple(float(c) for c in self.current)
            except (TypeError, ValueError):
                cur = ()
            if len(cur) != 3 or not all(math.isfinite(c) for c in cur):
                raise ValueError(f"current={self.current!r} must be (x, y, z): three finite "
                                 "numbers, m/s, world frame")
            object.__setattr__(self, "current", cur)
        if self.seed is not None:
            if isinstance(self.seed, bool) or int(self.seed) != self.seed or self.seed < 0:
                raise ValueError(f"seed={self.seed!r} must be an integer >= 0")
            object.__setattr__(self, "seed", int(self.seed))
        if isinstance(self.realtime, bool) or not 0.0 <= float(self.realtime) < math.inf:
            raise ValueError(f"realtime={self.realtime!r} must be a factor >= 0 (0: unpaced)")
        object.__setattr__(self, "realtime", float(self.realtime))

    def apply(self, scenario: Scenario) -> Scenario:
        """`scenario` with this run's duration, seed and current (what is None is kept)."""
        changes: dict = {}
        if self.duration is not None:
            changes["duration"] = self.duration
        if self.seed is not None:
            changes["seed"] = self.seed
        if self.current is not None:
            changes["current"] = CurrentSpec(self.current)
        return replace(scenario, **changes) if changes else scenario


@dataclass(frozen=True)
class RunSummary:
    """What `run` did. exit_code: OK; INTERRUPTED (SIGINT/SIGTERM, records finalized); SIMULATION
    (diverged: `error`, records up to the failing step, run.json "error"); BAD_INPUT (an output
    failed mid-run, e.g. the disk filled up: `error` is the one line, the rows written are kept
    in the staging folder `kept`, OUTDIR is left as it was). outdir: where the records were
    installed (None when they were not); steps, sim_time (s), wall_time (s of stepping) and
    interrupted as in run.json."""
    exit_code: ExitCode
    outdir: Path | None
    steps: int
    sim_time: float
    wall_time: float
    interrupted: bool = False
    error: str | None = None
    kept: Path | None = None


class _StopOnSignal:
    """SIGINT/SIGTERM set `sim.stop_requested`: the loop stops at the current tick, logs close."""

    def __init__(self, sim: Simulation):
        self.sim, self.old, self.signum = sim, {}, None

    def _handler(self, signum, frame) -> None:
        self.signum = signum
        self.sim.stop_requested = True

    def __enter__(self):
        for s in (signal.SIGINT, signal.SIGTERM):
            try:
                self.old[s] = signal.signal(s, self._handler)
            except ValueError:    # not the main thread (a sweep's worker thread): no handlers
                break
        return self

    def __exit__(self, *exc) -> None:
        for s, h in self.old.items():
            signal.signal(s, h)


def run(path: str | Path, outdir: str | Path = "out", options: RunOptions = RunOptions(),
        resolver=None, diag: Diagnostics | None = None, attach=None, prepare=None) -> RunSummary:
    """Run FILE (a scenario, or a scene run passively) into `outdir`, replaced as a whole.

    Returns a RunSummary whenever the run left records: installed in OUTDIR (exit OK,
    INTERRUPTED on SIGINT/SIGTERM, SIMULATION when it diverged) or, when an output failed after
    rows were written (disk full mid-run), kept in the staging folder the summary names. Raises,
    leaving nothing behind: SceneError for bad input (before anything is written), OutputError
    for an output that cannot be written before any row, SimulationError when the run diverged
    before its records existed. SIGINT/SIGTERM handlers are installed while it steps, when it
    runs in the main thread. attach(sim), when given, is called once the Simulation exists, before
    its first step and under the signal handlers (uwscene.live serves the run through it).
    `prepare(scenario, robots) -> (scenario, robots)` changes the model before the run (a sweep's
    parameters: uwscene.overrides; SceneError/ValueError for bad ones).
    """
    diag = diag if diag is not None else Diagnostics(echo=True)
    path, outdir = Path(path), Path(outdir)
    scenario, scene, robots, res = load_run_inputs(path, resolver, diag)
    scenario = options.apply(scenario)
    if prepare is not None:
        scenario, robots = prepare(scenario, robots)
    tmp = make_staging(outdir, "tmp")
    sim = None
    error = None
    try:
        sim = Simulation(scenario, scene, robots, outdir=tmp, frames=options.frames, resolver=res, diag=diag,
                         mcap_images=options.mcap_images)
        sim.realtime = options.realtime
        progress = Progress(scenario.duration) if options.progress else None
        try:
            with _StopOnSignal(sim):
                if attach is not None:
                    attach(sim)
                sim.run(progress)
        finally:
            if progress is not None:
                progress.close(sim.time)
            sim.close()
    except SimulationError as e:
        if sim is None or sim.recorder is None or not (tmp / "run.json").exists():
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        error = e                  # keep the log up to the failing step
    except OutputError as e:
        if sim is None or sim.recorder is None or sim.recorder.rows == 0:
            raise discard(tmp, outdir, e) from e   # nothing worth keeping: named in OUTDIR
        # the disk filled up mid-run: the rows written stay in the staging folder, named here
        failure = OutputError(e.path, f"{e.reason}; the run stopped at t={sim.time:.3f} s, what it "
                                      f"wrote is kept in {tmp} ({outdir} is left as it was)")
        return RunSummary(ExitCode.BAD_INPUT, None, sim.steps, sim.time, sim.wall_time,
                          sim.interrupted, str(failure), kept=tmp)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    install(tmp, outdir)
    code = ExitCode.SIMULATION if error is not None else \
        ExitCode.INTERRUPTED if sim.interrupted else ExitCode.OK
    return RunSummary(code, outdir, sim.steps, sim.time, sim.wall_time, sim.interrupted,
                      None if error is None else str(error))
