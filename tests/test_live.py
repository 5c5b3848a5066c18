"""`uwscene run --live`: a real `websockets` client (subprotocol foxglove.sdk.v1) against the
command-line run, the served CDR against the CSV and the MCAP of the same run, commands back and
their replay, latched topics, limits, the CLI's live options and the Foxglove layout."""
from __future__ import annotations

import json
import re
import struct
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2._dynamic import generate_dynamic
from websockets.sync.client import connect

from test_run import ROBOTS, SCENE_XML, UWSCENE, scenario
from uwscene.record import read_log

ROOT = Path(__file__).resolve().parents[1]
LIVE_LINE = re.compile(r"^uwscene run: live at (ws://127\.0\.0\.1:(\d+))$")
START_TIMEOUT_S = 120.0      # the child imports dartpy, numba, foxglove on a shared machine
RECV_TIMEOUT_S = 120.0     # the first tick loads numba kernels and the renderer, under load
SUBPROTOCOL = "foxglove.sdk.v1"


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("scene") / "two_vehicles.xml"
    p.write_text(SCENE_XML.format(**ROBOTS))
    return p


# ------------------------------------------------------------------ a minimal foxglove.sdk.v1 client
class Client:
    """The ws-protocol as the Foxglove app speaks it: JSON control ops, binary data frames."""

    def __init__(self, url: str):
        self._conn = connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=RECV_TIMEOUT_S)
        self.channels: dict[str, dict] = {}       # topic -> advertised channel
        self.services: dict[str, dict] = {}
        self.subs: dict[int, str] = {}            # subscription id -> topic
        self.data: dict[str, list] = {}           # topic -> [(timestamp ns, payload)]
        self.status: list[str] = []
        self.replies: dict[int, bytes] = {}
        self.json: list[dict] = []

    def _handle(self, m) -> None:
        if isinstance(m, str):
            op = json.loads(m)
            self.json.append(op)
            if op["op"] == "advertise":
                self.channels.update({c["topic"]: c for c in op["channels"]})
            elif op["op"] == "advertiseServices":
                self.services.update({s["name"]: s for s in op["services"]})
            elif op["op"] == "status":
                self.status.append(op["message"])
        elif m[0] == 1:
            sub, ts = struct.unpack_from("<IQ", m, 1)
            self.data.setdefault(self.subs[sub], []).append((ts, bytes(m[13:])))
        elif m[0] == 3:
            _, call, n = struct.unpack_from("<III", m, 1)
            self.replies[call] = bytes(m[13 + n:])

    def pump(self, until, timeout: float = RECV_TIMEOUT_S):
        """Read until `until()` is true; TimeoutError after `timeout` s."""
        end = time.monotonic() + timeout
        while not until():
            left = end - time.monotonic()
            if left <= 0:
                raise TimeoutError("no such message from the live view")
            try:
                self._handle(self.ws.recv(timeout=min(left, 1.0)))
            except TimeoutError:
                pass

    def drain(self) -> None:
        """Read every message until the server closes the connection (the run ended)."""
        from websockets.exceptions import ConnectionClosed
        try:
            while True:
                self._handle(self.ws.recv(timeout=RECV_TIMEOUT_S))
        except ConnectionClosed:
            pass

    def subscribe(self, *topics: str) -> None:
        self.pump(lambda: all(t in self.channels for t in topics))
        subs = []
        for t in topics:
            sid = len(self.subs) + 1
            self.subs[sid] = t
            subs.append({"id": sid, "channelId": self.channels[t]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def advertise(self, cid: int, topic: str, encoding: str = "json", schema_name: str = "uwscene/Json",
                  schema: str | None = None) -> None:
        ch = {"id": cid, "topic": topic, "encoding": encoding, "schemaName": schema_name}
        if schema is not None:
            ch.update(schema=schema, schemaEncoding="ros2msg")
        self.ws.send(json.dumps({"op": "advertise", "channels": [ch]}))

    def publish(self, cid: int, payload: bytes) -> None:
        self.ws.send(b"\x01" + struct.pack("<I", cid) + payload)

    def call(self, name: str, request: dict, call_id: int) -> dict:
        self.pump(lambda: name in self.services)
        enc = b"json"
        self.ws.send(b"\x02" + struct.pack("<III", self.services[name]["id"], call_id, len(enc)) + enc
                     + json.dumps(request).encode())
        self.pump(lambda: call_id in self.replies)
        return json.loads(self.replies[call_id])

    def decode(self, topic: str, payload: bytes):
        ch = self.channels[topic]
        return generate_dynamic(ch["schemaName"], ch["schema"])[ch["schemaName"]](payload)

    def __enter__(self) -> "Client":
        self.ws = self._conn.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self._conn.__exit__(*exc)


def start_live(*argv) -> tuple[subprocess.Popen, str]:
    """`uwscene run ... --live --live-address 127.0.0.1:0 ...` and the URL its stderr line gives."""
    proc = subprocess.Popen([*UWSCENE, "run", *map(str, argv), "--live", "--live-address", "127.0.0.1:0"],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    end = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < end:
        line = proc.stderr.readline()
        if not line:
            break
        m = LIVE_LINE.match(line.rstrip("\n"))
        if m:
            return proc, m.group(1)
    proc.kill()
    raise AssertionError(f"no 'live at' line from uwscene run (exit {proc.wait()})")


def finish(proc: subprocess.Popen) -> str:
    _, err = proc.communicate(timeout=START_TIMEOUT_S)
    assert proc.returncode == 0, err
    return err


def mcap_messages(path: Path) -> dict[str, list]:
    out: dict = {}
    with open(path, "rb") as f:
        for _, ch, m in make_reader(f).iter_messages():
            out.setdefault(ch.topic, []).append((m.log_time, bytes(m.data)))
    return out


# ------------------------------------------------------------------ the live run against its own logs
def test_live_state_and_images_match_the_csv_and_mcap_of_the_run(tmp_path, scene_file):
    """The served /g500/state decodes to the CSV rows of the same run, with the MCAP's bytes; the
    camera images are the MCAP's and the PNG frames; latched /tf_static reaches a late subscriber;
    pacing (realtime 1, the default with --live) keeps the run at or below the wall clock."""
    import cv2
    sc = scenario(tmp_path, scene=scene_file, duration=1.5,
                  body='<at time="0"><body vehicle="g500" mode="position" z="-10.2"/></at>')
    out = tmp_path / "o"
    proc, url = start_live(sc, "-o", out, "--frames", "--live-wait")
    t0 = time.monotonic()
    with Client(url) as c:
        info = json.loads(c.ws.recv(timeout=RECV_TIMEOUT_S))
        assert info["op"] == "serverInfo" and "time" in info["capabilities"]
        assert "clientPublish" not in info["capabilities"]        # no commands without --live-control
        c.subscribe("/g500/robot_description")                    # releases --live-wait
        c.subscribe("/g500/state", "/g500/eye_in_hand/image_raw", "/tf_static")
        c.drain()
    wall = time.monotonic() - t0
    finish(proc)
    log = read_log(out / "log.csv")
    mcap = mcap_messages(out / "log.mcap")
    assert wall >= 1.5                                            # paced: 1.5 s of sim, not faster
    # the URDF, latched, is what the MCAP holds; /tf_static came once, after its row 0
    assert c.data["/g500/robot_description"] == mcap["/g500/robot_description"]
    assert c.data["/tf_static"] == mcap["/tf_static"]
    states = c.data["/g500/state"]
    assert len(states) >= 0.8 * len(log["t"])                      # backlog 32: a live client keeps up
    by_time = dict(mcap["/g500/state"])
    rows = {round(t * 1e9): k for k, t in enumerate(log["t"])}
    for ts, payload in states:
        assert payload == by_time[ts]                              # the same CDR bytes
        odo, k = c.decode("/g500/state", payload), rows[ts]
        p, q = odo.pose.pose.position, odo.pose.pose.orientation
        assert (p.x, p.y, p.z, q.x, q.y, q.z, q.w) == tuple(log[f"g500.{a}"][k] for a in
                                                            ("x", "y", "z", "qx", "qy", "qz", "qw"))
    assert states[-1][0] == round(log["t"][-1] * 1e9)             # the last row arrived
    images = c.data["/g500/eye_in_hand/image_raw"]
    mimg = dict(mcap["/g500/eye_in_hand/image_raw"])
    assert images[0][0] <= 2e8                                    # from its first frames on,
    assert [ts for ts, _ in images] == [ts for ts in mimg if ts >= images[0][0]]   # none lost
    for ts, payload in images:
        assert payload == mimg[ts]
        img = c.decode("/g500/eye_in_hand/image_raw", payload)
        assert (img.width, img.height, img.encoding) == (64, 48, "rgb8")
        png = cv2.imread(str(out / "frames" / "eye_in_hand" / f"{round(ts / 1e8):06d}.png"))
        assert np.array_equal(np.frombuffer(bytes(img.data), np.uint8).reshape(48, 64, 3),
                              cv2.cvtColor(png, cv2.COLOR_BGR2RGB))
    # every MCAP topic was advertised under the same name and schema
    with open(out / "log.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    for ch in summary.channels.values():
        adv = c.channels[ch.topic]
        sch = summary.schemas[ch.schema_id]
        assert (adv["encoding"], adv["schemaName"], adv["schema"]) == ("cdr", sch.name, sch.data.decode())
    assert "/scene" in c.channels and c.channels["/scene"]["schemaName"] == "foxglove.SceneUpdate"


def test_live_commands_move_the_vehicle_and_replay_exactly(tmp_path, scene_file):
    """--live-control: a body setpoint published by the client moves the vehicle; a bad one gets an
    error status; the gains and current services reply; commands.scenario.xml replays the log."""
    sc = scenario(tmp_path, scene=scene_file, duration=2.0,
                  body='<at time="0"><body vehicle="g500" mode="position" x="3" y="6.5" z="-10" yaw="0"/></at>')
    out = tmp_path / "o"
    proc, url = start_live(sc, "-o", out, "--live-control", "--live-wait")
    with Client(url) as c:
        c.pump(lambda: "/g500/set_gains" in c.services and "/set_current" in c.services)
        c.advertise(1, "/g500/cmd/body_setpoint")
        c.advertise(2, "/g500/cmd/joint_setpoint")
        c.advertise(3, "/g500/state")                                  # an output topic: not an input
        c.subscribe("/g500/robot_description")
        c.subscribe("/clock")
        c.pump(lambda: len(c.data.get("/clock", ())) >= 10)            # the run is going (t >= 0.3 s)
        c.publish(1, json.dumps({"mode": "position", "x": 3.6}).encode())
        c.publish(2, json.dumps({"mode": "position", "joints": {"NoSuchJoint": 0.1}}).encode())
        c.publish(1, b"{not json")
        c.publish(1, b" " * 70_000)
        c.publish(3, b"{}")
        reply = c.call("/g500/set_gains", {"name": "z", "loop": "position", "p": 150.0}, 7)
        assert reply["success"] is True and reply["time"] > 0
        bad = c.call("/g500/set_gains", {"name": "nope", "p": 1.0}, 8)
        assert bad["success"] is False and "nope" in bad["message"]
        cur = c.call("/set_current", {"x": 0.05, "y": 0.1}, 9)
        assert cur["success"] is True
        c.pump(lambda: len(c.status) >= 4)
        c.drain()
    finish(proc)
    assert any("NoSuchJoint" in s and "Slew" in s for s in c.status)         # names the valid joints
    assert any("not JSON" in s for s in c.status)
    assert any("70000 bytes refused" in s for s in c.status)
    assert any("/g500/state" in s and "not an input channel" in s for s in c.status)
    run = json.loads((out / "run.json").read_text())
    cmds = run["live_commands"]
    assert [e["command"]["kind"] for e in cmds] == ["body", "gains", "current"]
    t_body = cmds[0]["time"]
    assert round(t_body * 100) == pytest.approx(t_body * 100, abs=1e-9)      # at a control tick
    log = read_log(out / "log.csv")
    applied = log["t"] >= t_body
    assert np.all(log["g500.sp.x"][~applied] == 3.0) and np.all(log["g500.sp.x"][applied] == 3.6)
    assert log["g500.x"][-1] - log["g500.x"][np.argmax(applied)] > 0.05      # it moves toward x = 3.6
    # every command is on the MCAP at the tick that applied it
    logged = mcap_messages(out / "log.mcap")["/live/commands"]
    assert [ts for ts, _ in logged] == [round(e["time"] * 1e9) for e in cmds]
    # the replay of commands.scenario.xml gives the same log, byte for byte
    replay = tmp_path / "replay"
    r = subprocess.run([*UWSCENE, "run", str(out / "commands.scenario.xml"), "-o", str(replay)],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (replay / "log.csv").read_bytes() == (out / "log.csv").read_bytes()
    a, b = mcap_messages(out / "log.mcap"), mcap_messages(replay / "log.mcap")
    assert a.pop("/live/commands") and a == b


def test_live_hold_serves_the_last_state_until_ctrl_c(tmp_path, scene_file):
    """--live-hold: after the run (records installed) a new viewer still gets each topic's last
    message; Ctrl-C then ends the process with the run's exit code."""
    import signal
    sc = scenario(tmp_path, scene=scene_file, duration=0.5)
    out = tmp_path / "o"
    proc, url = start_live(sc, "-o", out, "--live-hold", "--realtime", "0")
    try:
        end = time.monotonic() + START_TIMEOUT_S
        while not (out / "run.json").exists() and time.monotonic() < end:
            time.sleep(0.1)
        time.sleep(0.5)
        with Client(url) as c:
            c.subscribe("/g500/state", "/clock")
            c.pump(lambda: "/g500/state" in c.data and "/clock" in c.data)
        log = read_log(out / "log.csv")
        assert [ts for ts, _ in c.data["/g500/state"]] == [round(log["t"][-1] * 1e9)]
        assert c.data["/g500/state"][0][1] == mcap_messages(out / "log.mcap")["/g500/state"][-1][1]
    finally:
        proc.send_signal(signal.SIGINT)
    finish(proc)


# ------------------------------------------------------------------ in-process: the server itself
@pytest.fixture
def sim(tmp_path, scene_file):
    from uwscene.simulation import Simulation
    with Simulation.from_file(scenario(tmp_path, scene=scene_file, duration=0.2), tmp_path / "o",
                              plots=False) as s:
        yield s


def test_latched_topics_reach_each_new_subscriber(sim):
    """Two clients subscribing one after the other, after row 0, each get /tf_static,
    robot_description and /scene once (a client that never reads does not hold the run)."""
    from uwscene.live import LiveView
    view = LiveView("127.0.0.1", 0)
    try:
        view.attach(sim)
        with Client(view.url) as stalled:
            stalled.subscribe("/g500/robot_description", "/scene")
            sim.run()
        got = []
        for _ in range(2):
            with Client(view.url) as c:
                c.subscribe("/tf_static", "/g500/robot_description", "/scene")
                c.pump(lambda: all(len(c.data.get(t, ())) for t in ("/tf_static", "/g500/robot_description", "/scene")))
                got.append({t: c.data[t] for t in c.data})
        assert got[0] == got[1] and all(len(v) == 1 for v in got[0].values())
        assert got[0]["/g500/robot_description"][0][0] == 0
    finally:
        view.stop()
        view.stop()   # safe twice


def test_scene_update_models_are_the_object_meshes(tmp_path):
    """/scene: each object of the project's scene as an embedded binary STL in its frame, with the
    same triangles as the mesh file placed as the scene says; fetchAsset serves the same bytes."""
    from uwscene.live import LiveView, scene_models
    from uwscene.meshes import load_mesh_file
    from uwscene.placement import object_mesh_transform, scene_pose
    from uwscene.simulation import Simulation
    sc = ROOT / "scenes" / "blackbox_recovery.scenario.xml"
    with Simulation.from_file(sc, tmp_path / "o", plots=False, duration=0.05) as sim:
        models = {n: (f, d) for n, f, d in scene_models(sim)}
        terrain = next(o for o in sim.scene.objects if o.name == "terrain")
        frame, stl = models["terrain"]
        assert frame == "world"
        mesh = load_mesh_file(Path(terrain.path))
        n = sum(len(m.indices) for m in mesh)
        assert struct.unpack_from("<I", stl, 80)[0] == n and len(stl) == 84 + 50 * n
        M = scene_pose(terrain) @ object_mesh_transform(terrain)
        first = np.frombuffer(stl, "<f4", count=9, offset=84 + 12).reshape(3, 3)
        m0 = mesh[0]
        expect = m0.positions[m0.indices[0]] @ M[:3, :3].T + M[:3, 3]
        assert np.allclose(first, expect, atol=1e-4)
        view = LiveView("127.0.0.1", 0)
        try:
            view.attach(sim)
            with Client(view.url) as c:
                c.ws.send(json.dumps({"op": "fetchAsset", "uri": "package://uwscene/scene/terrain.stl", "requestId": 5}))
                c.ws.send(json.dumps({"op": "fetchAsset", "uri": "file:///etc/passwd", "requestId": 6}))
                frames = []
                while len(frames) < 2:
                    m = c.ws.recv(timeout=RECV_TIMEOUT_S)
                    if isinstance(m, bytes) and m[0] == 4:
                        frames.append(m)
                ok = next(f for f in frames if struct.unpack_from("<I", f, 1)[0] == 5)
                refused = next(f for f in frames if struct.unpack_from("<I", f, 1)[0] == 6)
                assert ok[5] == 0 and ok[10:] == stl           # status 0, u32 error length 0, the data
                assert refused[5] == 1
        finally:
            view.stop()


def test_command_parsers_refuse_bad_input_with_the_valid_options():
    from uwscene.live import body_command, current_command, gains_command, joint_command, parse_address
    assert parse_address("127.0.0.1:0") == ("127.0.0.1", 0)
    assert parse_address("[::1]:8765") == ("::1", 8765)
    for bad in ("8765", "host:", "h:70000", "a:b:c"):
        with pytest.raises(ValueError):
            parse_address(bad)
    assert body_command("g", {"mode": "velocity", "u": 0.5, "r": 0.1}).values == {"x": 0.5, "yaw": 0.1}
    assert body_command("g", {"mode": "depth", "z": -3}).values == {"z": -3.0}
    with pytest.raises(ValueError, match="expected one of position, velocity, effort, depth"):
        body_command("g", {"mode": "fly"})
    with pytest.raises(ValueError, match="unknown velocity setpoint 'x'"):
        body_command("g", {"mode": "velocity", "x": 1})
    with pytest.raises(ValueError, match="finite"):
        body_command("g", {"mode": "position", "x": float("nan")})
    with pytest.raises(ValueError, match="'joints'"):
        joint_command("g", {"mode": "position", "joints": []})
    with pytest.raises(ValueError, match="changes nothing"):
        gains_command("g", {"name": "z"})
    with pytest.raises(ValueError, match="tau > 0"):
        current_command({"x": 1, "tau": 2})
    assert current_command({"y": 0.2}).current.mean == (0.0, 0.2, 0.0)


def test_write_scenario_round_trips_the_timeline(tmp_path):
    """The scenario writer: parse(write(s)) is s (paths absolute, every <at> as an exact time)."""
    from dataclasses import replace
    from uwscene.scenario import parse_scenario, write_scenario
    s = parse_scenario(ROOT / "scenes" / "blackbox_recovery.scenario.xml")
    write_scenario(s, tmp_path / "w.xml")
    w = parse_scenario(tmp_path / "w.xml")

    def norm(sc):
        return replace(sc, path=None, scene=sc.scene.resolve(), current=replace(sc.current, line=0),
                       vehicles=tuple(replace(v, line=0, gains=tuple(g.resolve() for g in v.gains)) for v in sc.vehicles),
                       timeline=tuple((a.time, tuple(replace(c, line=0) for c in a.commands)) for a in sc.timeline),
                       success=tuple(replace(c, line=0) for c in sc.success),
                       servo=None if sc.servo is None else replace(sc.servo, line=0))
    assert norm(w) == norm(s)
    assert s.success     # the demo's criterion is written too


def test_write_scenario_writes_sensors_and_servo(tmp_path):
    """<sensors> and <servo> round-trip too (the servoing scenario, with a realistic sensor model)."""
    from dataclasses import replace
    from uwscene.scenario import parse_scenario, write_scenario
    from uwscene.sensors import SensorOptions
    s = parse_scenario(ROOT / "scenes" / "visual_servoing.scenario.xml")
    s = replace(s, sensors=SensorOptions(model="realistic", noise=False, self_hits=True, gl=False))
    write_scenario(s, tmp_path / "w.xml")
    w = parse_scenario(tmp_path / "w.xml")
    assert w.sensors == s.sensors and s.servo is not None
    assert replace(w.servo, line=0) == replace(s.servo, line=0)


# ------------------------------------------------------------------ the CLI's live options
def test_cli_live_options_refuse_bad_use_in_one_line(tmp_path, scene_file):
    sc = scenario(tmp_path, scene=scene_file, duration=0.1)
    cases = [("--live-wait",), ("--live", "--live-address", "nohost"), ("--live", "--realtime", "-1")]
    for extra in cases:
        r = subprocess.run([*UWSCENE, "run", str(sc), "-o", str(tmp_path / "o"), *extra], cwd=ROOT,
                           capture_output=True, text=True)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, (extra, r.stderr)
        assert "Traceback" not in r.stderr and not (tmp_path / "o").exists()
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = subprocess.run([*UWSCENE, "run", str(sc), "-o", str(tmp_path / "o"), "--live", "--live-address",
                            f"127.0.0.1:{port}"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip() == \
        f"uwscene run: error: cannot listen on 127.0.0.1:{port}: Failed to bind port: Address already in use (os error 98)"
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------ docs/foxglove_layout.json
def test_foxglove_layout_names_only_served_topics():
    """The layout has the 3D view, the camera image and the paper's plots; every topic it names is
    one the live view serves for the project's scenario (the MCAP's topics + /scene), or one of
    its input channels."""
    layout = json.loads((ROOT / "docs" / "foxglove_layout.json").read_text())
    panels = layout["configById"]
    kinds = {k.split("!")[0] for k in panels}
    assert {"3D", "Image", "Plot"} <= kinds
    served = {"/scene", "/tf", "/tf_static", "/clock", "/gazebo/current", "/g500/eye_in_hand/image_raw",
              "/g500/eye_in_hand/camera_info", "/g500/robot_description", "/blackbox/robot_description",
              *(f"/{e}/{t}" for e in ("g500", "blackbox") for t in ("state", "joint_states")),
              *(f"/g500/{t}" for t in ("thruster_use", "body_position_setpoint", "body_velocity_setpoint",
                                       "body_command", "joint_command"))}
    named = set()
    for cfg in panels.values():
        text = json.dumps(cfg)
        named |= set(re.findall(r'"(/[A-Za-z0-9_/]+)(?:[".])', text))
    inputs = {"/g500/cmd/body_setpoint"}        # the 3D panel's Publish pose tool (--live-control)
    assert panels["3D!uwscene"]["publish"]["poseTopic"] in inputs
    assert named and named <= served | inputs, named - served - inputs
    plots = [cfg for k, cfg in panels.items() if k.startswith("Plot")]
    paths = [p["value"] for cfg in plots for p in cfg["paths"]]
    assert any("/g500/state.pose.pose.position.z" in p for p in paths)
    assert any("/g500/body_position_setpoint.pose.position.z" in p for p in paths)
    assert any("/g500/thruster_use.data" in p for p in paths)
    assert any("/g500/joint_states.position" in p for p in paths)
    assert panels[next(k for k in panels if k.startswith("Image"))]["imageMode"]["imageTopic"] == \
        "/g500/eye_in_hand/image_raw"


def test_ros_messages_as_setpoints_json_and_cdr():
    """A PoseStamped (Foxglove's 3D-panel pose, JSON or CDR) sets x, y and yaw; a JointState sets
    joint positions; a payload that is not the advertised message is refused."""
    from types import SimpleNamespace
    from mcap_ros2._dynamic import serialize_dynamic
    from uwscene.live import _cdr_command, _ros_command
    from uwscene.mcap_ros2 import msgdef
    yaw = 0.4
    pose = {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "world"},
            "pose": {"position": {"x": 4.0, "y": 6.0, "z": 0.0},
                     "orientation": {"x": 0.0, "y": 0.0, "z": np.sin(yaw / 2), "w": np.cos(yaw / 2)}}}
    expect = {"x": 4.0, "y": 6.0, "yaw": pytest.approx(yaw, abs=1e-12)}
    assert _ros_command("g500", "body_setpoint", pose).values == expect
    text = msgdef("geometry_msgs/PoseStamped")
    cdr = serialize_dynamic("geometry_msgs/msg/PoseStamped", text)["geometry_msgs/msg/PoseStamped"](pose)
    ch = SimpleNamespace(topic="/g500/cmd/body_setpoint", encoding="cdr", schema_name="geometry_msgs/msg/PoseStamped",
                         schema=text.encode())
    cmd = _cdr_command("g500", "body_setpoint", ch, cdr)
    assert (cmd.mode, cmd.values) == ("position", expect)
    with pytest.raises(ValueError, match="cannot decode"):
        _cdr_command("g500", "body_setpoint", ch, cdr[:20])
    with pytest.raises(ValueError, match="expected geometry_msgs/msg/PoseStamped"):
        _cdr_command("g500", "body_setpoint", SimpleNamespace(**{**vars(ch), "schema_name": "std_msgs/msg/String"}), cdr)
    js = _ros_command("g500", "joint_setpoint", {"name": ["Slew", "Elbow"], "position": [0.1, -0.2], "velocity": []})
    assert (js.mode, js.values) == ("position", {"Slew": 0.1, "Elbow": -0.2})
    with pytest.raises(ValueError, match="2 names for 1 position values"):
        _ros_command("g500", "joint_setpoint", {"name": ["Slew", "Elbow"], "position": [0.1]})
