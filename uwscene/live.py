"""`uwscene run --live`: the run served over Foxglove's WebSocket protocol (foxglove-sdk), paced
to the wall clock, with commands back from the viewer (`--live-control`).

Layer 7. One encoder feeds both outputs: `LiveView` is a listener of the run's McapLog
(`McapLog.add_listener`), so every topic of log.mcap is served under the same name, with the same
ROS 2 schema (ros2msg) and the same CDR bytes, at its sim-time stamp. Added for viewers only
(never in the MCAP): `/scene`, a foxglove.SceneUpdate with the seabed and the objects as embedded
STL models, and the sim clock (`time` capability, at each /clock message).

Latched topics (`/tf_static`, `/E/robot_description`, `/scene`) are written once; each new
subscriber gets their last message on its own (`sink_id`), never again to the MCAP. Once the run
has ended (`--live-hold`), every topic's last message is sent to a new subscriber.

Load: the SDK's log() never blocks; each client holds at most BACKLOG messages (the oldest data
message is dropped beyond that; the logs drop nothing). Incoming client messages and service
requests larger than MAX_INCOMING_BYTES are refused before decoding.

Commands (`--live-control`): for each controlled vehicle E, the client channels
`/E/cmd/body_setpoint` and `/E/cmd/joint_setpoint`, the service `/E/set_gains`, and the service
`/set_current` (schemas in BODY_SCHEMA ... and the README). They are parsed on the SDK's threads,
queued, and applied at the next control tick (`Simulation.live_commands`), exactly as timeline
commands; each applied command is logged on `/live/commands` (std_msgs/String, JSON) in the MCAP,
in run.json (`live_commands`), and in OUTDIR/commands.scenario.xml, the run's scenario with each
command as an `<at time=...>` at the tick that applied it, so `uwscene run` of that file replays
the run. A refused command gets an error status (a service reply, or a status message to its
client for a published one).
"""
from __future__ import annotations

import ipaddress
import json
import re
import struct
import sys
import threading
import time as _time
from dataclasses import replace
from pathlib import Path
from queue import SimpleQueue

import numpy as np

import foxglove
from foxglove import Channel, Schema
from foxglove.websocket import Capability, StatusLevel

from uwscene.errors import OutputError, os_reason, writing
from uwscene.conventions import AXES, JOINT_MODES, LOOPS, SCENARIO_BODY_MODES, SETPOINT_KEYS
from uwscene.mcap_ros2 import msgdef, ros_type
from uwscene.scenario import (BodyCommand, CurrentCommand, CurrentSpec, GainsCommand, JointsCommand,
                              TimedCommands, write_scenario)

DEFAULT_HOST, DEFAULT_PORT = "127.0.0.1", 8765
BACKLOG = 32                   # messages per client (SDK default 1024 held 264 MB with images)
MAX_INCOMING_BYTES = 64 * 1024  # a setpoint or a service request is < 1 kB
MAX_PENDING = 256              # queued commands; beyond, a flooding client is refused
COMMANDS_TOPIC = "/live/commands"
SCENE_TOPIC = "/scene"
COMMANDS_FILE = "commands.scenario.xml"
_LATCHED = re.compile(r"^(/tf_static|/.+/robot_description|/scene)$")
_ENDED_WAIT_S = 0.05

#: JSON schemas of the inputs (jsonschema), advertised with the services; README lists them
BODY_SCHEMA = {"type": "object", "required": ["mode"], "properties": {
    "mode": {"enum": list(SCENARIO_BODY_MODES)},
    **{k: {"type": "number"} for keys in SETPOINT_KEYS.values() for k in keys}},
    "description": "position: x y z roll pitch yaw (scene frame, m, rad); velocity: u v w p q r "
                   "(body frame); effort: fx fy fz tx ty tz (body frame, N, N m); depth: z"}
JOINT_SCHEMA = {"type": "object", "required": ["mode", "joints"], "properties": {
    "mode": {"enum": list(JOINT_MODES)},
    "joints": {"type": "object", "additionalProperties": {"type": "number"}}}}
GAINS_SCHEMA = {"type": "object", "required": ["name"], "properties": {
    "name": {"type": "string", "description": "body axis (x..yaw) or joint name"},
    "loop": {"enum": list(LOOPS)}, "p": {"type": "number"}, "i": {"type": "number"},
    "d": {"type": "number"}}}
CURRENT_SCHEMA = {"type": "object", "properties": {
    "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"},
    "tau": {"type": "number"}, "sigma": {"type": "number"}},
    "description": "world frame, m/s; tau (s) and sigma (m/s) for a Gauss-Markov current"}
REPLY_SCHEMA = {"type": "object", "properties": {"success": {"type": "boolean"},
                                                 "message": {"type": "string"},
                                                 "time": {"type": "number"}}}


class LiveError(Exception):
    """The live view cannot start (bad address, port in use): one line, exit 2."""


def parse_address(text: str) -> tuple[str, int]:
    """'HOST:PORT' (IPv6 as [::1]:PORT) -> (host, port); port 0 picks a free one. ValueError."""
    m = re.fullmatch(r"\[([0-9A-Fa-f:.]+)\]:(\d+)|([^:\s\[\]]+):(\d+)", text.strip())
    if m is None:
        raise ValueError(f"'{text}' is not HOST:PORT (e.g. 127.0.0.1:8765, port 0 for a free one)")
    host, port = (m.group(1), m.group(2)) if m.group(1) else (m.group(3), m.group(4))
    if not 0 <= int(port) <= 65535:
        raise ValueError(f"port {port} is not in 0..65535")
    return host, int(port)


def is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def url(host: str, port: int) -> str:
    return f"ws://[{host}]:{port}" if ":" in host else f"ws://{host}:{port}"


def _stl(positions: np.ndarray, triangles: np.ndarray) -> bytes:
    """Binary STL of triangles (m,3) over positions (n,3) (float32, normals left 0: viewers
    recompute them)."""
    tri = np.zeros(len(triangles), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    tri["v"] = positions[triangles]
    return b"uwscene".ljust(80, b"\0") + struct.pack("<I", len(tri)) + tri.tobytes()


def scene_models(sim) -> list[tuple[str, str, bytes]]:
    """(object name, frame id, STL bytes in that frame) of each scene object with a loadable
    mesh: static ones in 'world' (the scene frame, as /tf), dynamic ones in their own link frame."""
    from uwscene.meshes import load_mesh_file
    from uwscene.placement import object_mesh_transform, scene_pose
    dynamic = {lay.name: lay.root_link for lay in sim.layouts}
    out = []
    for obj in sim.scene.objects:
        if obj.path is None or not Path(obj.path).is_file():
            continue
        try:
            meshes = load_mesh_file(Path(obj.path))
        except Exception:   # a mesh the renderer also skips (warned at load): nothing to show
            continue
        M = object_mesh_transform(obj)
        frame = f"{obj.name}/{dynamic[obj.name]}" if obj.name in dynamic else "world"
        if obj.name not in dynamic:
            M = scene_pose(obj) @ M
        pos, tris, base = [], [], 0
        for m in meshes:
            p = np.asarray(m.positions, float)
            pos.append(p @ M[:3, :3].T + M[:3, 3])
            tris.append(np.asarray(m.indices, np.int64) + base)
            base += len(p)
        if pos:
            out.append((obj.name, frame, _stl(np.concatenate(pos), np.concatenate(tris))))
    return out


def _scene_update(models) -> bytes:
    from foxglove.messages import (Color, ModelPrimitive, Pose, Quaternion, SceneEntity, SceneUpdate,
                                   Vector3)
    ents = [SceneEntity(frame_id=frame, id=name, frame_locked=True, models=[ModelPrimitive(
        pose=Pose(position=Vector3(x=0, y=0, z=0), orientation=Quaternion(x=0, y=0, z=0, w=1)),
        scale=Vector3(x=1, y=1, z=1), color=Color(r=0.55, g=0.5, b=0.4, a=1.0), override_color=True,
        media_type="model/stl", data=data)]) for name, frame, data in models]
    return SceneUpdate(entities=ents).encode()


class LiveView:
    """A Foxglove WebSocket server for one run (see the module docstring). `attach(sim)` taps the
    run's McapLog; `end()` marks the run over (latched-all for late viewers); `stop()` closes
    the server and is safe twice. Raises LiveError when it cannot listen."""

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, *, control: bool = False,
                 backlog: int = BACKLOG):
        self.control = control
        self._ctx = foxglove.Context()
        self._channels: dict[str, Channel] = {}
        self._last: dict[str, tuple[bytes, int]] = {}
        self._client_channels: dict[tuple[int, int], object] = {}
        self._subscribed = threading.Event()
        self._ended = False
        self._pending = 0
        self._lock = threading.Lock()
        self._assets: dict[str, bytes] = {}
        self.sim = None
        self.applied: list[tuple[float, object, dict]] = []   # (t, command, its JSON form)
        caps = [Capability.Time] + ([Capability.ClientPublish, Capability.Services] if control else [])
        try:
            self.server = foxglove.start_server(
                name="uwscene", host=host, port=port, capabilities=caps, server_listener=self,
                supported_encodings=["json", "cdr"] if control else None, context=self._ctx,
                message_backlog_size=backlog, asset_handler=self._asset)
        except (RuntimeError, OSError, ValueError) as e:
            reason = str(e).split(": ", 1)[-1] if "FoxgloveError" in str(e) else str(e)
            raise LiveError(f"cannot listen on {host}:{port}: {reason}") from None
        self.host, self.port = host, self.server.port

    @property
    def url(self) -> str:
        return url(self.host, self.port)

    # ------------------------------------------------------------------ serving the run
    def attach(self, sim, wait: bool = False) -> None:
        """Serve `sim`'s MCAP messages and its scene; with control, take its commands. wait: hold
        until a client subscribes (or the run is asked to stop)."""
        self.sim = sim
        mcap = sim.recorder.mcap if sim.recorder is not None else None
        if mcap is None:
            raise LiveError("--live needs the run's log.mcap (it serves the same messages)")
        models = scene_models(sim)
        self._assets.update({f"package://uwscene/scene/{n}.stl": d for n, _, d in models})
        self._publish(SCENE_TOPIC, "protobuf", _scene_schema(), _scene_update(models), 0)
        mcap.add_listener(self._put)
        sim.close_hooks.append(self._on_close)
        if self.control:
            sim.live_commands = SimpleQueue()
            self.server.add_services(self._services(sim))
        if wait:
            while not self.wait_subscribed(0.1) and not sim.stop_requested:
                pass

    def wait_subscribed(self, timeout: float) -> bool:
        """True once a client has subscribed to a topic (False after `timeout` s without)."""
        return self._subscribed.wait(timeout)

    def _put(self, topic: str, datatype: str, payload, ns: int) -> None:
        """McapLog listener (the sim thread): the message to every subscriber of `topic`."""
        ch = self._channels.get(topic)
        if ch is None:
            ch = self._channel(topic, "cdr", Schema(name=ros_type(datatype), encoding="ros2msg",
                                                      data=msgdef(datatype).encode()))
        data = bytes(payload)      # the encoder reuses its buffer
        self._last[topic] = (data, ns)
        if ch.has_sinks():
            ch.log(data, log_time=ns)
        server = self.server
        if topic == "/clock" and server is not None:
            server.broadcast_time(ns)

    def _channel(self, topic: str, encoding: str, schema: Schema) -> Channel:
        ch = self._channels[topic] = Channel(topic, message_encoding=encoding, schema=schema,
                                             context=self._ctx)
        return ch

    def _publish(self, topic, encoding, schema, data: bytes, ns: int) -> None:
        ch = self._channels.get(topic) or self._channel(topic, encoding, schema)
        self._last[topic] = (data, ns)
        ch.log(data, log_time=ns)

    def _asset(self, uri: str) -> bytes | None:
        """fetchAsset: the scene's STL models by package://uwscene/scene/NAME.stl (nothing else)."""
        return self._assets.get(uri)

    def end(self) -> None:
        """The run is over: a viewer that subscribes from now on gets each topic's last message."""
        self._ended = True

    def hold(self) -> None:
        """Serve the last state until Ctrl-C (KeyboardInterrupt ends it, quietly)."""
        self.end()
        try:
            while True:
                _time.sleep(0.2)
        except KeyboardInterrupt:
            pass

    def stop(self) -> None:
        """Close the server (clients see the socket close). Safe twice."""
        server, self.server = getattr(self, "server", None), None
        if server is not None:
            server.stop()

    # ------------------------------------------------------------------ SDK callbacks (its threads)
    def on_subscribe(self, client, channel) -> None:
        self._subscribed.set()
        topic = channel.topic
        last = self._last.get(topic)
        if last is not None and (self._ended or _LATCHED.match(topic)):
            self._channels[topic].log(last[0], log_time=last[1], sink_id=client.id)

    def on_unsubscribe(self, client, channel) -> None:
        pass

    def on_client_advertise(self, client, channel) -> None:
        self._client_channels[(client.id, channel.id)] = channel

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        self._client_channels.pop((client.id, client_channel_id), None)

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        """A client publish on one of the input channels: parsed here, applied at the next tick;
        anything wrong is a status message to that client, never an exception."""
        ch = self._client_channels.get((client.id, client_channel_id))
        topic = getattr(ch, "topic", f"channel {client_channel_id}")
        try:
            if ch is None:
                raise ValueError("message on a channel the client did not advertise")
            if len(data) > MAX_INCOMING_BYTES:
                raise ValueError(f"message of {len(data)} bytes refused (limit {MAX_INCOMING_BYTES})")
            cmd = self._parse_published(ch, data)
        except (ValueError, KeyError, TypeError) as e:
            self._status(f"{topic}: {e}")
            return
        self._enqueue(cmd, lambda err: err and self._status(f"{topic}: {err}"))

    def _status(self, message: str) -> None:
        """An error status to the viewers (the SDK sends status messages to every client)."""
        server = self.server
        if server is not None:
            server.publish_status(message, StatusLevel.Error)

    # ------------------------------------------------------------------ commands
    def _vehicles(self) -> tuple[str, ...]:
        return tuple(self.sim.controllers) if self.sim is not None else ()

    def _inputs(self) -> str:
        return ", ".join(f"/{v}/cmd/body_setpoint, /{v}/cmd/joint_setpoint" for v in self._vehicles()) or "none"

    def _parse_published(self, ch, data: bytes):
        m = re.fullmatch(r"/(.+)/cmd/(body_setpoint|joint_setpoint)", ch.topic)
        if m is None or m.group(1) not in self._vehicles():
            raise ValueError(f"not an input channel (input channels: {self._inputs()})")
        vehicle, kind = m.groups()
        if ch.encoding == "json":
            msg = _json_object(data)
            if "pose" in msg or "name" in msg:      # a ROS message as JSON (Foxglove's publish tools)
                return _ros_command(vehicle, kind, msg)
            return (body_command if kind == "body_setpoint" else joint_command)(vehicle, msg)
        if ch.encoding == "cdr":
            return _cdr_command(vehicle, kind, ch, data)
        raise ValueError(f"encoding '{ch.encoding}' (expected json or cdr)")

    def _enqueue(self, cmd, reply) -> None:
        """Queue `cmd` for the next control tick; reply(error message or None) once it was applied
        or refused (on the sim thread), or at once when it cannot be queued."""
        sim = self.sim
        with self._lock:
            if sim is None or sim.live_commands is None or self._ended:
                reply("the run is not running (no command is applied)")
                return
            if self._pending >= MAX_PENDING:
                reply(f"{MAX_PENDING} commands already queued: refused")
                return
            self._pending += 1

        def done(step, error):
            with self._lock:
                self._pending -= 1
            if error is None:
                self._record(step / sim.rate, cmd)
            reply(None if error is None else _one_line(error))
        sim.live_commands.put((cmd, done))

    def _record(self, t: float, cmd) -> None:
        """An applied command: kept for run.json and the scenario file, and logged on the MCAP."""
        entry = {"time": t, "command": command_json(cmd)}
        self.applied.append((t, cmd, entry))
        rec = self.sim.recorder
        if rec is not None and rec.mcap is not None:
            try:
                rec.mcap.write_string(COMMANDS_TOPIC, json.dumps(entry), t)
            except OSError as e:     # disk full: the run stops as for any record (OutputError)
                raise OutputError(rec.mcap_path, os_reason(e)) from e

    def _services(self, sim) -> list:
        from foxglove import MessageSchema, Service, ServiceSchema

        def schema(name, js):
            return MessageSchema(encoding="json", schema=Schema(name=name, encoding="jsonschema",
                                                                 data=json.dumps(js).encode()))
        reply = schema("uwscene/Status", REPLY_SCHEMA)

        def service(name, js, make):
            return Service(name, schema=ServiceSchema(name, request=schema(name, js), response=reply),
                           handler=lambda req: self._call(req, make))
        out = [service(f"/{v}/set_gains", GAINS_SCHEMA, lambda m, v=v: gains_command(v, m))
               for v in sim.controllers]
        return out + [service("/set_current", CURRENT_SCHEMA, current_command)]

    def _call(self, request, make) -> bytes:
        """A service request: parsed, queued, and answered once the control tick applied (or
        refused) it: {"success", "message", "time"}."""
        result: dict = {}
        ready = threading.Event()

        def reply(err):
            result.update(success=err is None, message=err or "applied",
                          time=self.sim.time if self.sim is not None else None)
            ready.set()
        try:
            if len(request.payload) > MAX_INCOMING_BYTES:
                raise ValueError(f"request of {len(request.payload)} bytes refused (limit {MAX_INCOMING_BYTES})")
            cmd = make(_json_object(request.payload))
        except (ValueError, KeyError, TypeError) as e:
            reply(f"{request.service_name}: {e}")
        else:
            self._enqueue(cmd, reply)
        while not ready.wait(_ENDED_WAIT_S):
            if self._ended:       # the run stopped with the command still queued
                reply("the run ended before the command was applied")
        return json.dumps(result).encode()

    def _on_close(self, sim) -> dict:
        """Simulation.close hook: commands.scenario.xml (when commands are on) and run.json's list."""
        self._ended = True
        if sim.live_commands is None:
            return {}
        timeline = sim.scenario.timeline + tuple(TimedCommands(t, None, (cmd,)) for t, cmd, _ in self.applied)
        path = sim.outdir / COMMANDS_FILE
        with writing(path):
            write_scenario(replace(sim.scenario, timeline=timeline), path)
        return {"live_commands": [e for _, _, e in self.applied]}


def _scene_schema() -> Schema:
    from foxglove.messages import SceneUpdate
    return SceneUpdate.get_schema()


def _one_line(error) -> str:
    return " ".join(str(error).split()).strip("'\"")


def _json_object(data: bytes) -> dict:
    try:
        msg = json.loads(bytes(data).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"not JSON ({e})") from None
    if not isinstance(msg, dict):
        raise ValueError("expected a JSON object")
    return msg


def _number(msg: dict, key: str) -> float:
    v = msg[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise ValueError(f"'{key}': {v!r} is not a finite number")
    return float(v)


def body_command(vehicle: str, msg: dict) -> BodyCommand:
    """{"mode": position|velocity|effort|depth, KEY: value ...} (keys as Simulation.set_body_setpoint)."""
    mode = msg.get("mode")
    if mode not in SCENARIO_BODY_MODES:
        raise ValueError(f"mode {mode!r} (expected one of {', '.join(SCENARIO_BODY_MODES)})")
    keys = ("z",) if mode == "depth" else SETPOINT_KEYS[mode]
    extra = [k for k in msg if k != "mode" and k not in keys]
    if extra:
        raise ValueError(f"unknown {mode} setpoint {', '.join(map(repr, extra))} (expected {', '.join(keys)})")
    values = {("z" if mode == "depth" else AXES[keys.index(k)]): _number(msg, k) for k in keys if k in msg}
    if not values:
        raise ValueError(f"no setpoint given (keys: {', '.join(keys)})")
    return BodyCommand(vehicle, mode, values)


def joint_command(vehicle: str, msg: dict) -> JointsCommand:
    """{"mode": position|velocity|effort, "joints": {NAME: value}}."""
    mode, joints = msg.get("mode"), msg.get("joints")
    if mode not in JOINT_MODES:
        raise ValueError(f"mode {mode!r} (expected one of {', '.join(JOINT_MODES)})")
    if not isinstance(joints, dict) or not joints:
        raise ValueError("'joints' must be an object {name: value} with at least one joint")
    return JointsCommand(vehicle, mode, {str(k): _number(joints, k) for k in joints})


def gains_command(vehicle: str, msg: dict) -> GainsCommand:
    """{"name": axis or joint, "loop": position|velocity (default position), "p", "i", "d"}."""
    name, loop = msg.get("name"), msg.get("loop", "position")
    if not isinstance(name, str):
        raise ValueError("'name' (a body axis or joint) is required")
    if loop not in LOOPS:
        raise ValueError(f"loop {loop!r} (expected one of {', '.join(LOOPS)})")
    gains = {k: (_number(msg, k) if k in msg else None) for k in "pid"}
    if all(v is None for v in gains.values()):
        raise ValueError("changes nothing (give p, i and/or d)")
    return GainsCommand(vehicle, name, loop, gains["p"], gains["i"], gains["d"])


def current_command(msg: dict) -> CurrentCommand:
    """{"x", "y", "z"} m/s world frame (missing: 0), optional "tau" (s) and "sigma" (m/s)."""
    extra = [k for k in msg if k not in ("x", "y", "z", "tau", "sigma")]
    if extra:
        raise ValueError(f"unknown key {', '.join(map(repr, extra))} (expected x, y, z, tau, sigma)")
    mean = tuple(_number(msg, k) if k in msg else 0.0 for k in "xyz")
    tau = _number(msg, "tau") if "tau" in msg else None
    sigma = _number(msg, "sigma") if "sigma" in msg else None
    if (tau is None) != (sigma is None) or (tau is not None and not (tau > 0 and sigma >= 0)):
        raise ValueError("a Gauss-Markov current needs both tau > 0 and sigma >= 0 (or neither)")
    return CurrentCommand(CurrentSpec(mean, tau, sigma))


def command_json(cmd) -> dict:
    """A command as run.json and /live/commands list it."""
    if isinstance(cmd, CurrentCommand):
        c = cmd.current
        return {"kind": "current", "x": c.mean[0], "y": c.mean[1], "z": c.mean[2], "tau": c.tau, "sigma": c.sigma}
    if isinstance(cmd, BodyCommand):
        return {"kind": "body", "vehicle": cmd.vehicle, "mode": cmd.mode, "values": dict(cmd.values)}
    if isinstance(cmd, JointsCommand):
        return {"kind": "joints", "vehicle": cmd.vehicle, "mode": cmd.mode, "values": dict(cmd.values)}
    return {"kind": "gains", "vehicle": cmd.vehicle, "name": cmd.target, "loop": cmd.loop,
            "p": cmd.p, "i": cmd.i, "d": cmd.d}


def _cdr_command(vehicle: str, kind: str, ch, data: bytes):
    """A ROS 2 message published in CDR: geometry_msgs/PoseStamped on body_setpoint,
    sensor_msgs/JointState on joint_setpoint (as _ros_command), decoded with the client's schema."""
    from mcap_ros2._dynamic import generate_dynamic
    want = "geometry_msgs/PoseStamped" if kind == "body_setpoint" else "sensor_msgs/JointState"
    name = (ch.schema_name or "").replace("/msg/", "/")
    if name != want:
        raise ValueError(f"schema '{ch.schema_name}' (expected {ros_type(want)}, or JSON)")
    text = ch.schema.decode() if ch.schema else msgdef(want)
    try:
        msg = generate_dynamic(ros_type(want), text)[ros_type(want)](bytes(data))
    except Exception as e:      # a malformed CDR payload: the decoder raises anything
        raise ValueError(f"cannot decode {ros_type(want)} ({type(e).__name__}: {e})") from None
    return _ros_command(vehicle, kind, msg)


def _field(msg, name):
    return msg[name] if isinstance(msg, dict) else getattr(msg, name)


def _ros_command(vehicle: str, kind: str, msg):
    """geometry_msgs/PoseStamped -> position mode on x, y and yaw: Foxglove's 3D panel publishes
    the pose clicked on the ground plane (z = 0), so depth, roll and pitch keep their setpoints;
    sensor_msgs/JointState -> position mode (velocity mode when only velocities are given).
    `msg`: the decoded CDR message or its JSON form."""
    from uwscene.frames import quat_to_rpy
    try:
        if kind == "body_setpoint":
            pose = _field(msg, "pose")
            p, q = _field(pose, "position"), _field(pose, "orientation")
            yaw = quat_to_rpy(*(float(_field(q, k)) for k in ("x", "y", "z", "w")))[2]
            return body_command(vehicle, {"mode": "position", "x": float(_field(p, "x")),
                                          "y": float(_field(p, "y")), "yaw": yaw})
        names = [str(n) for n in _field(msg, "name")]
        pos = list(_field(msg, "position") or ())
        use, vals = ("position", pos) if pos else ("velocity", list(_field(msg, "velocity") or ()))
    except (KeyError, AttributeError, TypeError) as e:
        raise ValueError(f"not a {'PoseStamped' if kind == 'body_setpoint' else 'JointState'} ({e})") from None
    if len(vals) != len(names):
        raise ValueError(f"{len(names)} names for {len(vals)} {use} values")
    return joint_command(vehicle, {"mode": use, "joints": dict(zip(names, map(float, vals)))})


def run_live(path, outdir, options, resolver=None, diag=None, *, host: str = DEFAULT_HOST,
             port: int = DEFAULT_PORT, wait: bool = False, hold: bool = False, control: bool = False,
             stream=None):
    """simulation.run with the live view. Once the run's inputs are loaded and its world built,
    the server starts and says where on `stream` (stderr) in one line, `uwscene run: live at
    ws://HOST:PORT` (so bad input is still one line, and leaves nothing behind); it stops when the
    run ends or, with `hold`, at Ctrl-C after a run that was not interrupted. Returns
    simulation.run's RunSummary; raises LiveError (nothing written) when it cannot listen."""
    from uwscene.conventions import ExitCode
    from uwscene.simulation import run
    stream = stream if stream is not None else sys.stderr
    views: list[LiveView] = []

    def attach(sim) -> None:
        views.append(LiveView(host, port, control=control))
        print(f"uwscene run: live at {views[0].url}", file=stream, flush=True)
        views[0].attach(sim, wait)
    try:
        summary = run(path, outdir, options, resolver, diag, attach=attach)
        views[0].end()
        if hold and summary.exit_code != ExitCode.INTERRUPTED:
            views[0].hold()
        return summary
    finally:
        for v in views:
            v.stop()
