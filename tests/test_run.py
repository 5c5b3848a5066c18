"""`uwscene run` end to end on the project's own scene: timing of rows and commands, outputs,
exit codes, byte-identical logs, signals, the Simulation API."""
from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from uwscene.errors import Diagnostics, SceneError
from uwscene.record import RUN_JSON_KEYS, read_log
from uwscene.conventions import ExitCode
from uwscene.simulation import RunOptions, RunSummary, Simulation, run
from scenexml import OCEAN_XML

ROOT = Path(__file__).resolve().parents[1]
PROJECT_SCENE = ROOT / "scenes" / "blackbox_recovery.xml"
ROBOTS = {"g500": ROOT / "robots" / "g500" / "g500_arm.xacro", "blackbox": ROOT / "robots" / "blackbox" / "blackbox.xacro"}
UWSCENE = [sys.executable, "-c", "import sys; from uwscene.cli import main; sys.exit(main(sys.argv[1:]))"]
TOL_T = 1e-12              # row times are step indices / physicsRate
SIGNAL_WAIT_S = 120.0


# A small scene of the project's own robots: the g500 with its arm at 10 m depth and the black
# box 3 m below (no terrain, so the run is fast; the black-box scene has its own test).
SCENE_XML = """<?xml version="1.0"?>
<UWSimScene>
""" + OCEAN_XML + """  <vehicle><name>g500</name><file>{g500}</file>
    <position><x>3</x><y>6.5</y><z>-10</z></position><orientation><r>0</r><p>0</p><y>0</y></orientation>
    <virtualCamera><name>eye_in_hand</name><relativeTo>base_link</relativeTo><resw>64</resw><resh>48</resh>
      <position><x>0.5</x><y>0</y><z>-0.2</z></position></virtualCamera>
  </vehicle>
  <vehicle><name>blackbox</name><file>{blackbox}</file>
    <position><x>5</x><y>7</y><z>-13.25</z></position><orientation><r>0</r><p>0</p><y>0</y></orientation></vehicle>
</UWSimScene>
"""


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("scene") / "two_vehicles.xml"
    p.write_text(SCENE_XML.format(**ROBOTS))
    return p


@pytest.fixture
def SCENE(scene_file):
    return scene_file


def scenario(tmp_path, body="", duration=1.0, name="sc.xml", extra="", scene=None):
    p = tmp_path / name
    p.write_text(f"""<scenario scene="{scene}" duration="{duration}" physicsRate="1000" controlRate="100"
          logRate="30" seed="3" {extra}>
  <vehicle name="g500" gains="{ROOT / 'robots/g500/body.yaml'} {ROOT / 'robots/arm/joints.yaml'}"
           controller="parallel" allocation="scale"/>
  <current x="0" y="0.1" z="0"/>
  {body}
</scenario>
""")
    return p


def run_cli(*argv, **kw):
    return subprocess.run([*UWSCENE, "run", *map(str, argv)], capture_output=True, text=True, cwd=ROOT, **kw)


def test_rows_and_commands_follow_the_design_clock(tmp_path, SCENE):
    sc = scenario(tmp_path, scene=SCENE, body= """<at iteration="6"><body vehicle="g500" mode="position" z="-1" yaw="0"/></at>""")
    with Simulation.from_file(sc, tmp_path / "out") as sim:
        assert sim.layouts[0].controlled
        ticks = []
        while sim.step():
            ticks.append((sim.steps, sim.controller("g500").body_mode("z")))
    log = read_log(tmp_path / "out" / "log.csv")
    # row k at the first physics step with t >= k/30
    expect = [math.ceil(k * 1000 / 30 - 1e-6) / 1000 for k in range(len(log["t"]))]
    assert np.allclose(log["t"], expect, atol=TOL_T, rtol=0)
    assert log["iteration"].tolist() == list(range(len(log["t"])))
    assert len(log["t"]) == 31             # t = 0 ... 1.0 s
    # the position command of iteration 6 (t = 0.2 s) is applied at the control tick t = 0.2
    sp = log["g500.sp.z"]
    first = int(np.argmax(np.isfinite(sp)))
    assert first == 6 and sp[first] == -1.0
    assert np.all(np.isnan(sp[:6]))
    run = json.loads((tmp_path / "out" / "run.json").read_text())
    assert tuple(run)[:len(RUN_JSON_KEYS)] == RUN_JSON_KEYS
    assert run["steps"] == 1000 and run["sim_time"] == 1.0 and run["interrupted"] is False


def test_cli_run_writes_everything_and_is_byte_identical(tmp_path, SCENE):
    sc = scenario(tmp_path, scene=SCENE, body= """<at iteration="0"><body vehicle="g500" mode="position" z="-1"/></at>""")
    a, b = tmp_path / "a", tmp_path / "b"
    r1 = run_cli(sc, "-o", a)
    assert r1.returncode == 0, r1.stderr
    r2 = run_cli(sc, "-o", b)
    assert r2.returncode == 0, r2.stderr
    assert (a / "log.csv").read_bytes() == (b / "log.csv").read_bytes()
    assert {p.name for p in a.iterdir()} >= {"log.csv", "log.mcap", "run.json", "plots"}
    assert sorted(p.name for p in (a / "plots").iterdir()) == [
        "g500_joints.png", "g500_orientation_error.png", "g500_position.png", "g500_thruster_load.png"]
    with open(a / "log.mcap", "rb") as f:
        n = sum(1 for _ in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    assert n > 31 * 10
    assert r1.stdout == ""                  # no progress bar when stdout is not a TTY
    assert not list(tmp_path.glob(".a.tmp-*"))


@pytest.mark.parametrize("which", ["two_vehicles", "project"])
def test_passive_scene_run_is_byte_identical(tmp_path, SCENE, which):
    """Issue 4: `uwscene run SCENE.xml` runs the scene without controllers, reproducibly."""
    scene = SCENE if which == "two_vehicles" else PROJECT_SCENE
    for out in ("p1", "p2"):
        r = run_cli(scene, "-o", tmp_path / out, "--duration", "0.5", "--current", "0.1,0,0")
        assert r.returncode == 0, r.stderr
    assert (tmp_path / "p1" / "log.csv").read_bytes() == (tmp_path / "p2" / "log.csv").read_bytes()
    log = read_log(tmp_path / "p1" / "log.csv")
    assert not any(c.startswith("g500.sp.") for c in log)          # passive: no controller columns
    assert any(c.endswith(".contacts") for c in log)
    run = json.loads((tmp_path / "p1" / "run.json").read_text())
    assert run["scenario"] is None and run["steps"] == 500


def test_bad_input_exits_2_and_leaves_no_output(tmp_path, SCENE):
    sc = scenario(tmp_path, scene=SCENE, body= """<at time="0.1"><joints vehicle="g500" mode="position">
    <joint name="NoSuchJoint" value="0"/></joints></at>""")
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep.txt").write_text("old")
    r = run_cli(sc, "-o", out)
    assert r.returncode == 2
    assert "NoSuchJoint" in r.stderr and f"{sc}:6: error:" in r.stderr and "Traceback" not in r.stderr
    assert [p.name for p in out.iterdir()] == ["keep.txt"]            # untouched
    assert not list(tmp_path.glob(".o.tmp-*"))
    bad = scenario(tmp_path, scene=SCENE, body= "", extra='', name="bad.xml")
    bad.write_text(bad.read_text().replace('name="g500" gains', 'name="g501" gains'))
    r = run_cli(bad, "-o", tmp_path / "o2")
    assert r.returncode == 2 and "vehicles: " in r.stderr and not (tmp_path / "o2").exists()
    r = run_cli(sc, "-o", tmp_path / "o3", "--current", "1,2")
    assert r.returncode == 2 and "X,Y,Z" in r.stderr


def test_success_replaces_outdir_as_a_whole(tmp_path, SCENE):
    out = tmp_path / "o"
    out.mkdir()
    (out / "stale.txt").write_text("old")
    r = run_cli(SCENE, "-o", out, "--duration", "0.1")
    assert r.returncode == 0, r.stderr
    assert not (out / "stale.txt").exists() and (out / "log.csv").is_file()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_and_keeps_readable_logs(tmp_path, sig, SCENE):
    sc = scenario(tmp_path, scene=SCENE, body= """<at iteration="0"><body vehicle="g500" mode="position" z="-1"/></at>""",
                  duration=600)
    out = tmp_path / "o"
    proc = subprocess.Popen([*UWSCENE, "run", str(sc), "-o", str(out)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + SIGNAL_WAIT_S
    rows = 0
    while time.monotonic() < deadline and rows < 5:
        for d in tmp_path.glob(".o.tmp-*"):
            if (d / "log.csv").exists():
                rows = (d / "log.csv").read_text().count("\n")
        time.sleep(0.2)
    assert rows >= 5, "the run did not start logging"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    run = json.loads((out / "run.json").read_text())
    assert run["interrupted"] is True and run["sim_time"] < 600
    text = (out / "log.csv").read_text()
    assert text.endswith("\n")
    log = read_log(out / "log.csv")
    width = len(text.splitlines()[0].split(","))
    assert all(len(line.split(",")) == width for line in text.splitlines())
    with open(out / "log.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_summary() is not None                     # finalized: summary present
        states = [m for _, ch, m, _ in reader.iter_decoded_messages(topics=["/g500/state"])]
    assert len(states) == len(log["t"])


def test_api_with_own_controller(tmp_path, SCENE):
    """The paper's main_control: a Python loop reading the state and sending setpoints."""
    sc = scenario(tmp_path, scene=SCENE, body= "", duration=2.0)
    diag = Diagnostics()
    with Simulation.from_file(sc, diag=diag) as sim:
        z0 = sim.state("g500").position[2]
        sim.set_body_setpoint("g500", "position", z=float(z0) - 0.5, yaw=0.0)
        sim.set_current(0.0, 0.0, 0.0)
        while sim.step():
            if sim.time >= 1.0:
                sim.set_gains("g500", "z", "position", p=400.0)
        assert sim.time == 2.0
        assert sim.state("g500").position[2] < z0 - 0.1
        # Python-API mistakes: KeyError / ValueError naming the valid options, no SceneError
        with pytest.raises(KeyError, match=r"'blackbox' is not controlled \(controlled: g500\)"):
            sim.set_body_setpoint("blackbox", "position", z=0.0)
        with pytest.raises(ValueError, match="expected one of position, velocity, effort, depth"):
            sim.set_body_setpoint("g500", "hover", z=0.0)
        with pytest.raises(ValueError, match="depth mode needs z="):
            sim.set_body_setpoint("g500", "depth")
        with pytest.raises(KeyError, match="expected x, y, z, roll, pitch, yaw"):
            sim.set_body_setpoint("g500", "position", heave=1.0)
        with pytest.raises(KeyError, match="Slew"):
            sim.set_joint_setpoint("g500", "position", {"Wrist": 0.0})
        with pytest.raises(ValueError, match="expected one of position, velocity, effort"):
            sim.set_joint_mode("g500", "torque")
        with pytest.raises(KeyError, match="axes: x, y, z, pitch, yaw"):
            sim.set_gains("g500", "heave", "position", p=1.0)
        with pytest.raises(ValueError, match="tau > 0"):
            sim.set_current(0.0, 0.1, 0.0, tau=0.0, sigma=0.01)
        with pytest.raises(KeyError, match="unknown entity 'nobody'"):
            sim.state("nobody")


def test_frames_png_mp4_and_mcap_images(tmp_path, SCENE):
    import av
    sc = scenario(tmp_path, scene=SCENE, body="", duration=0.35)
    r = run_cli(sc, "-o", tmp_path / "f", "--frames")
    assert r.returncode == 0, r.stderr
    pngs = sorted((tmp_path / "f" / "frames" / "eye_in_hand").iterdir())
    assert [p.name for p in pngs] == ["000000.png", "000001.png", "000002.png", "000003.png"]  # 10 Hz, t=0..0.3
    with av.open(str(tmp_path / "f" / "frames" / "eye_in_hand.mp4")) as c:
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    assert len(frames) == 4 and frames[0].shape == (48, 64, 3)
    with open(tmp_path / "f" / "log.mcap", "rb") as f:
        msgs = [(ch.topic, m) for _, ch, _, m in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
            topics=["/g500/eye_in_hand/image_raw", "/g500/eye_in_hand/camera_info"])]
    imgs = [m for t, m in msgs if t.endswith("image_raw")]
    infos = [m for t, m in msgs if t.endswith("camera_info")]
    assert len(imgs) == len(infos) == 4
    assert (imgs[0].width, imgs[0].height) == (64, 48) and len(infos[0].k) == 9
    import cv2
    png0 = cv2.cvtColor(cv2.imread(str(pngs[0])), cv2.COLOR_BGR2RGB)
    raw0 = np.frombuffer(bytes(imgs[0].data), np.uint8).reshape(48, 64, 3)
    assert np.array_equal(png0, raw0)                  # the PNG is the published image, lossless
    run = json.loads((tmp_path / "f" / "run.json").read_text())
    assert tuple(run)[:len(RUN_JSON_KEYS)] == RUN_JSON_KEYS
    # the frames' share of the wall time, and the run's speed without it
    assert 0 < run["frames_wall_time"] < run["wall_time"]
    assert run["real_time_factor_without_frames"] == pytest.approx(
        run["sim_time"] / (run["wall_time"] - run["frames_wall_time"]))


def test_divergence_exits_3_and_keeps_the_log(tmp_path, SCENE):
    out = tmp_path / "d"
    r = run_cli(SCENE, "-o", out, "--duration", "1", "--current", "100000,0,0")
    assert r.returncode == 3
    assert r.stderr.strip().splitlines()[-1].startswith("simulation error: state diverged")
    run = json.loads((out / "run.json").read_text())
    assert run["error"].startswith("simulation error") and run["interrupted"] is False
    log = read_log(out / "log.csv")
    assert len(log["t"]) >= 1 and log["t"][0] == 0.0          # the rows up to the failing step
    with open(out / "log.mcap", "rb") as f:
        assert make_reader(f).get_summary() is not None


# ------------------------------------------------------------------- run(): the typed `uwscene run`
RUN_S = 0.2                 # s of every run() below; 200 steps at the scenario's 1 kHz
RUN_SEED = 5
RUN_CURRENT = (0.1, 0.0, -0.05)


def test_run_summary_matches_run_json_and_options_match_the_api(tmp_path, SCENE):
    """run() with RunOptions writes what Simulation.from_file with the same overrides writes,
    byte for byte, and its summary holds run.json's figures."""
    sc = scenario(tmp_path, scene=SCENE)
    out = tmp_path / "o"
    s = run(sc, out, RunOptions(duration=RUN_S, seed=RUN_SEED, current=RUN_CURRENT, progress=False),
            diag=Diagnostics())
    assert isinstance(s, RunSummary) and s.exit_code == ExitCode.OK
    info = json.loads((out / "run.json").read_text())
    assert (s.outdir, s.kept, s.error) == (out, None, None)
    assert (s.steps, s.sim_time, s.wall_time, s.interrupted) == \
        (info["steps"], info["sim_time"], info["wall_time"], info["interrupted"])
    assert (s.steps, info["seed"]) == (round(RUN_S * 1000), RUN_SEED)
    with Simulation.from_file(sc, tmp_path / "api", duration=RUN_S, seed=RUN_SEED, current=RUN_CURRENT) as sim:
        sim.run()
    assert (out / "log.csv").read_bytes() == (tmp_path / "api" / "log.csv").read_bytes()


def test_run_summary_of_a_diverging_run(tmp_path, SCENE):
    out = tmp_path / "d"
    s = run(SCENE, out, RunOptions(duration=1.0, current=(1e5, 0.0, 0.0), progress=False), diag=Diagnostics())
    info = json.loads((out / "run.json").read_text())
    assert s.exit_code == ExitCode.SIMULATION and s.outdir == out
    assert s.error == info["error"] and s.error.startswith("simulation error: state diverged")
    assert (s.steps, s.sim_time) == (info["steps"], info["sim_time"]) and 0 < s.steps < 1000


@pytest.mark.parametrize("bad", [dict(duration=0), dict(duration=-1.0), dict(duration=math.inf),
                                 dict(duration=math.nan), dict(duration=True), dict(seed=-1),
                                 dict(seed=1.5), dict(seed=True), dict(current=(0.0, 0.0)),
                                 dict(current=(0.0, math.nan, 0.0)), dict(current="0,0,0")])
def test_run_options_refuse_bad_values(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        RunOptions(**bad)


def test_run_options_are_frozen_and_applied_in_one_place(tmp_path, SCENE):
    from dataclasses import FrozenInstanceError

    from uwscene.scenario import CurrentSpec, parse_scenario
    o = RunOptions(duration=2, current=[0, 1, 2], seed=4)
    assert (o.duration, o.current, o.seed) == (2.0, (0.0, 1.0, 2.0), 4)   # normalized types
    with pytest.raises(FrozenInstanceError):
        o.seed = 1
    sc = parse_scenario(scenario(tmp_path, scene=SCENE))
    assert RunOptions().apply(sc) is sc
    new = o.apply(sc)
    assert (new.duration, new.seed, new.current) == (2.0, 4, CurrentSpec((0.0, 1.0, 2.0)))
    assert (new.timeline, new.vehicles, sc.duration, sc.seed) == (sc.timeline, sc.vehicles, 1.0, 3)


class _Tty:
    def __init__(self, tty: bool):
        self.tty, self.text = tty, ""

    def isatty(self) -> bool:
        return self.tty

    def write(self, s: str) -> None:
        self.text += s

    def flush(self) -> None:
        pass


def test_progress_bar_only_on_a_terminal():
    from uwscene.simulation import Progress
    tty, pipe = _Tty(True), _Tty(False)
    for stream in (tty, pipe):
        p = Progress(10.0, stream=stream, min_interval=0.0)
        p.update(2.5)
        p.close(10.0)
    assert pipe.text == ""
    first = tty.text.split("\r")[1]
    assert "2.50/10.00 s" in first and "x real time" in first and "ETA" in first
    assert tty.text.endswith("\n") and "10.00/10.00 s" in tty.text


def test_objects_with_physics_are_logged_like_entities(tmp_path):
    scene = ROOT / "scenes" / "sync_bench_10.xml"
    with Simulation.from_file(scene, tmp_path / "o", duration=0.1, plots=False) as sim:
        objects = [e for e in sim.entities if e not in sim.robots]
        sim.run()
    assert objects, "the scene has objects with <physics>"
    log = read_log(tmp_path / "o" / "log.csv")
    with open(tmp_path / "o" / "log.mcap", "rb") as f:
        topics = {ch.topic for _, ch, _ in make_reader(f).iter_messages()}
    for name in objects:
        assert f"{name}.z" in log and f"{name}.qw" in log and f"/{name}/state" in topics
        assert not any(c.startswith(f"{name}.joint.") for c in log)


def test_run_without_frames_never_imports_gl(tmp_path, SCENE):
    code = ("import sys; from uwscene.simulation import Simulation; "
            f"s = Simulation.from_file({str(SCENE)!r}, {str(tmp_path / 'o')!r}, duration=0.05); s.run(); s.close(); "
            "bad = [m for m in sys.modules if m.split('.')[0] == 'OpenGL' or m.startswith('uwscene.render')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


def test_command_on_uncontrollable_roll_warns_and_is_ignored(tmp_path, SCENE):
    sc = scenario(tmp_path, scene=SCENE, body="""<at time="0.1"><body vehicle="g500" mode="position" roll="0.3" z="-10"/></at>""",
                  duration=0.3)
    diag = Diagnostics()
    with Simulation.from_file(sc, tmp_path / "o", diag=diag, plots=False) as sim:
        sim.run()
        assert sim.controller("g500").body_mode("z") == "position"
    assert any(":6: warning:" in w and "roll" in w and "not controllable" in w for w in diag.warnings), diag.warnings
    run = json.loads((tmp_path / "o" / "run.json").read_text())
    assert run["warnings"] == diag.warnings
    log = read_log(tmp_path / "o" / "log.csv")
    assert np.all(np.isnan(log["g500.sp.roll"])) and log["g500.sp.z"][-1] == -10.0
    with pytest.raises(SceneError):
        Simulation.from_file(sc, None, strict=True)


def test_real_run_mcap_matches_csv(tmp_path, SCENE):
    """On a simulated run: /E/state, /E/joint_states and /tf carry the CSV's numbers."""
    from scipy.spatial.transform import Rotation
    sc = scenario(tmp_path, scene=SCENE, body="""<at iteration="3"><body vehicle="g500" mode="position" z="-10.5" yaw="0.3"/></at>""",
                  duration=0.5)
    with Simulation.from_file(sc, tmp_path / "o", plots=False) as sim:
        sim.run()
    log = read_log(tmp_path / "o" / "log.csv")
    msgs: dict = {}
    with open(tmp_path / "o" / "log.mcap", "rb") as f:
        for _, ch, m, d in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            msgs.setdefault(ch.topic, []).append((m.log_time, d))
    n = len(log["t"])
    for e in ("g500", "blackbox"):
        states = msgs[f"/{e}/state"]
        assert len(states) == n
        for k, (t_ns, odo) in enumerate(states):
            assert t_ns == round(log["t"][k] * 1e9)
            p, q = odo.pose.pose.position, odo.pose.pose.orientation
            assert (p.x, p.y, p.z, q.w) == (log[f"{e}.x"][k], log[f"{e}.y"][k], log[f"{e}.z"][k], log[f"{e}.qw"][k])
            # twist is in the body frame: rotating it gives the CSV's scene-frame velocity
            R = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
            v = R @ [odo.twist.twist.linear.x, odo.twist.twist.linear.y, odo.twist.twist.linear.z]
            assert np.allclose(v, [log[f"{e}.v{a}"][k] for a in "xyz"], atol=1e-12)
    for k, (_, tf) in enumerate(msgs["/tf"]):
        roots = {t.child_frame_id: t.transform for t in tf.transforms if t.header.frame_id == "world"}
        for e, root in (("g500", "g500/base_link"), ("blackbox", "blackbox/blackbox_link")):
            tr = roots[root]
            assert np.allclose([tr.translation.x, tr.translation.y, tr.translation.z],
                               [log[f"{e}.{a}"][k] for a in "xyz"], atol=1e-12)
            qq = [tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w]
            assert abs(abs(np.dot(qq, [log[f"{e}.q{a}"][k] for a in "xyzw"])) - 1.0) < 1e-12
    js = msgs["/g500/joint_states"]
    assert [d.position[1] for _, d in js] == log["g500.joint.Shoulder.pos"].tolist()
    sp = [d.pose.position.z for _, d in msgs["/g500/body_position_setpoint"]]
    assert np.isnan(sp[0]) and sp[-1] == -10.5


def test_scene_offsets_tf_stays_in_the_scene_frame(tmp_path):
    """With simParams offsetp/offsetr the scene frame is not DART's world: the CSV and /tf both
    give scene-frame poses (UWSim's usual NED scene: offsetr = (pi, 0, -pi/2))."""
    text = SCENE_XML.format(**ROBOTS).replace(
        "<resh>600</resh></simParams>",
        "<resh>600</resh><offsetp><x>1</x><y>-2</y><z>0</z></offsetp>"
        "<offsetr><x>M_PI</x><y>0</y><z>-M_PI_2</z></offsetr></simParams>")
    scene = tmp_path / "ned.xml"
    scene.write_text(text.replace("<z>-10</z>", "<z>10</z>").replace("<z>-13.25</z>", "<z>13.25</z>"))
    with Simulation.from_file(scene, tmp_path / "o", duration=0.2, plots=False) as sim:
        sim.run()
    log = read_log(tmp_path / "o" / "log.csv")
    assert abs(log["g500.z"][0] - 10.0) < 1e-9            # the spawn pose, in the scene frame
    with open(tmp_path / "o" / "log.mcap", "rb") as f:
        tfs = [d for _, _, _, d in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=["/tf"])]
    for k, tf in enumerate(tfs):
        tr = next(t.transform for t in tf.transforms if t.child_frame_id == "g500/base_link")
        assert np.allclose([tr.translation.x, tr.translation.y, tr.translation.z],
                           [log[f"g500.{a}"][k] for a in "xyz"], atol=1e-9)


def test_axes_without_values_hold_the_measured_pose(tmp_path, SCENE):
    sc = scenario(tmp_path, scene=SCENE, body="""<at time="0.2"><body vehicle="g500" mode="position" axes="x y z yaw"/></at>
  <at time="0.5"><body vehicle="g500" mode="depth" depth="-10.2"/></at>""", duration=0.8)
    with Simulation.from_file(sc, tmp_path / "o", plots=False) as sim:
        sim.run()
    log = read_log(tmp_path / "o" / "log.csv")
    k = int(np.argmax(np.isfinite(log["g500.sp.x"])))
    assert log["t"][k] == pytest.approx(0.2, abs=1 / 30)
    for a in ("x", "y", "z", "yaw"):
        assert abs(log[f"g500.sp.{a}"][k] - log[f"g500.{a}"][k]) < 0.01      # held where it was
    assert np.isnan(log["g500.sp.pitch"][k])                                   # not named: untouched
    # depth alias: z and pitch in position mode at -10.2 and 0, x, y and yaw in velocity mode
    assert log["g500.sp.z"][-1] == -10.2 and log["g500.sp.pitch"][-1] == 0.0
    assert all(np.isnan(log[f"g500.sp.{a}"][-1]) for a in ("x", "y", "yaw"))


def test_example_main_control_runs(tmp_path):
    """examples/main_control.py: its own high-level controller reaches its first waypoint."""
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "main_control.py"), str(tmp_path / "o"), "6"],
                       capture_output=True, text=True, cwd=ROOT)
    assert "waypoint 0 reached" in r.stdout, r.stdout + r.stderr
    assert (tmp_path / "o" / "log.csv").is_file() and (tmp_path / "o" / "run.json").is_file()


def test_gauss_markov_current_in_a_run_is_seeded(tmp_path, SCENE):
    sc = scenario(tmp_path, scene=SCENE, body="""<at time="0"><current x="0.2" y="0" z="0" tau="2" sigma="0.05"/></at>""",
                  duration=0.4)
    logs = []
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        with Simulation.from_file(sc, tmp_path / name, seed=seed, plots=False) as sim:
            sim.run()
        logs.append((tmp_path / name / "log.csv").read_bytes())
        with open(tmp_path / name / "log.mcap", "rb") as f:
            cur = [d.vector.x for _, _, _, d in make_reader(f, decoder_factories=[DecoderFactory()])
                   .iter_decoded_messages(topics=["/gazebo/current"])]
        assert len(set(cur[1:])) == len(cur) - 1            # it moves every row...
        assert all(abs(c - 0.2) < 6 * 0.05 for c in cur)     # ...around its mean
    assert logs[0] == logs[1] and logs[0] != logs[2]
