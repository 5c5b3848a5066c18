"""Cameras in the loop (issue 13): sim.image / camera_info / on_image, camera scheduling (a camera
renders only when consumed), the MCAP-images option and the off-thread encoder (byte-identical
outputs, errors surfacing in the main thread)."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader

from uwscene.simulation import Simulation
from scenexml import OCEAN_XML

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = {"g500": ROOT / "robots" / "g500" / "g500_arm.xacro", "blackbox": ROOT / "robots" / "blackbox" / "blackbox.xacro"}
W, H, FOVY = 64, 48, 50.0
RATE = 20                 # Hz, the camera's VirtualCameraToROSImage rate (not the 10 Hz default)
DURATION = 0.32             # s: ticks at 0, 0.05, ..., 0.3 -> 7 frames
N_TICKS = math.floor(DURATION * RATE) + 1
IMAGE_TOPIC = "/g500/cam/image_raw"

# the g500 above the black box, looking down at it; no terrain, so a run takes a second
SCENE_XML = """<?xml version="1.0"?>
<UWSimScene>
""" + OCEAN_XML + """  <vehicle><name>g500</name><file>{g500}</file>
    <position><x>5</x><y>7</y><z>-11</z></position><orientation><r>0</r><p>0</p><y>0</y></orientation>
    <virtualCamera><name>cam</name><relativeTo>base_link</relativeTo><resw>{w}</resw><resh>{h}</resh>
      <position><x>0.5</x><y>0</y><z>-0.3</z></position><orientation><r>0</r><p>0</p><y>0</y></orientation>
      <fovy>{fovy}</fovy><std>0.01</std></virtualCamera>
  </vehicle>
  <vehicle><name>blackbox</name><file>{blackbox}</file>
    <position><x>5</x><y>7</y><z>-13.25</z></position><orientation><r>0</r><p>0</p><y>0</y></orientation></vehicle>
  <rosInterfaces>
    <VirtualCameraToROSImage><cameraName>cam</cameraName><imageTopic>/g500/cam/image_raw</imageTopic>
      <infoTopic>/g500/cam/camera_info</infoTopic><rate>{rate}</rate></VirtualCameraToROSImage>
  </rosInterfaces>
</UWSimScene>
"""

# the vehicle sinks and turns (yaw velocity), so every tick sees a different image
SCENARIO_XML = """<scenario scene="{scene}" duration="{duration}" physicsRate="1000" controlRate="100"
          logRate="30" seed="3">
  <vehicle name="g500" gains="{root}/robots/g500/body.yaml {root}/robots/arm/joints.yaml"
           controller="parallel" allocation="scale"/>
  <at iteration="0"><body vehicle="g500" mode="velocity" r="1.5" w="-0.5"/></at>
</scenario>
"""


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("camloop")
    scene = d / "scene.xml"
    scene.write_text(SCENE_XML.format(w=W, h=H, fovy=FOVY, rate=RATE, **ROBOTS))
    sc = d / "sc.xml"
    sc.write_text(SCENARIO_XML.format(scene=scene, duration=DURATION, root=ROOT))
    return sc


def _pngs(folder: Path) -> list[np.ndarray]:
    return [cv2.cvtColor(cv2.imread(str(p)), cv2.COLOR_BGR2RGB) for p in sorted(folder.glob("*.png"))]


def _mcap_topics(path: Path) -> dict[str, int]:
    with open(path, "rb") as f:
        stats = make_reader(f).get_summary()
    return {ch.topic: stats.statistics.channel_message_counts.get(cid, 0) for cid, ch in stats.channels.items()}


# --------------------------------------------------------------------------------------------
# The API
# --------------------------------------------------------------------------------------------
def test_camera_info_is_uwsims_pinhole_without_rendering(scenario_file):
    with Simulation.from_file(scenario_file) as sim:
        info = sim.camera_info("g500", "cam")
        f = (H / 2) / math.tan(math.radians(FOVY) / 2)          # UWSim: fy from fovy, fx = fy
        assert np.allclose(info.K, [[f, 0, W / 2], [0, f, H / 2], [0, 0, 1]], rtol=0, atol=1e-12)
        assert np.allclose(info.P[:, :3], info.K, atol=0) and np.all(info.P[:, 3] == 0)
        assert (info.width, info.height, info.frame_id) == (W, H, "cam") and not np.any(info.D)
        assert sim.cameras == (("g500", "cam"),)
        assert sim._renderer is None                         # nothing rendered for camera_info


def test_unknown_camera_names_list_the_valid_pairs(scenario_file):
    with Simulation.from_file(scenario_file) as sim:
        for args in (("g500", "eye"), ("blackbox", "cam")):
            with pytest.raises(KeyError, match=r"valid \(vehicle, camera\): \('g500', 'cam'\)"):
                sim.image(*args)
        with pytest.raises(KeyError, match="unknown camera"):
            sim.camera_info("nobody", "cam")
        with pytest.raises(KeyError, match="unknown camera"):
            sim.on_image("g500", "nope", lambda *a: None)
        with pytest.raises(ValueError, match="not callable"):
            sim.on_image("g500", "cam", 3)


def test_image_renders_lazily_the_poses_of_the_tick_as_frames_do(scenario_file, tmp_path):
    """sim.image() called at every control tick, physics moving on between camera ticks, gives
    the pixels --frames wrote for that tick: it renders from the poses the tick kept."""
    with Simulation.from_file(scenario_file, tmp_path / "f", frames=True, plots=False) as sim:
        sim.run()
    frames = _pngs(tmp_path / "f" / "frames" / "cam")
    assert len(frames) == N_TICKS
    seen: dict[float, np.ndarray] = {}
    with Simulation.from_file(scenario_file) as sim:
        assert sim.image("g500", "cam") is None                # before the first tick
        while sim.step():
            img = sim.image("g500", "cam")
            assert img.shape == (H, W, 3) and img.dtype == np.uint8 and not img.flags.writeable
            k = (sim.steps - 1) * RATE // 1000                  # the last tick done (1 kHz physics):
            # a tick due at this very step happens at the start of the next step()
            if k in seen:
                assert img is seen[k]                         # one render per tick
            seen[k] = img
    assert sorted(seen) == list(range(N_TICKS))
    for k, img in seen.items():
        assert np.array_equal(img, frames[k]), f"tick {k}"
    assert not np.array_equal(frames[0], frames[-1])          # the view moved


def test_on_image_runs_at_the_camera_rate_and_steers_the_next_tick(scenario_file):
    calls = []

    def servo(sim, t, image):
        calls.append((t, sim.time, image.shape))
        sim.set_body_setpoint("g500", "velocity", u=0.1 * len(calls))

    with Simulation.from_file(scenario_file) as sim:
        sim.on_image("g500", "cam", servo)
        while not sim.done:
            before = len(calls)
            sim.step()
            # the setpoint a callback set is the one the controller acts on at the next tick
            u = sim.outputs["g500"].velocity_setpoint[0]
            assert u == pytest.approx(0.1 * before) if before else math.isnan(u)   # x: not yet commanded
    assert [c[0] for c in calls] == pytest.approx([k / RATE for k in range(N_TICKS)], abs=1e-12)
    assert all(t == now for t, now, _ in calls)               # before physics moves on
    assert all(shape == (H, W, 3) for *_, shape in calls)


def test_a_run_without_camera_consumer_never_imports_opengl(scenario_file, tmp_path):
    code = (f"import sys, json; from uwscene.simulation import Simulation\n"
            f"sim = Simulation.from_file({str(scenario_file)!r}, {str(tmp_path / 'o')!r}, plots=False)\n"
            f"sim.camera_info('g500', 'cam'); sim.run(); sim.close()\n"
            f"print(json.dumps('OpenGL' in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1]) is False
    assert IMAGE_TOPIC not in _mcap_topics(tmp_path / "o" / "log.mcap")


# --------------------------------------------------------------------------------------------
# MCAP images: their own option
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("flags, frames, images", [
    (["--mcap-images"], False, N_TICKS),
    (["--frames", "--no-mcap-images"], True, 0),
    (["--frames"], True, N_TICKS),            # --frames alone: PNG + MP4 and the MCAP images
])
def test_mcap_images_and_frames_are_separate_options(scenario_file, tmp_path, flags, frames, images, capsys):
    from uwscene import cli
    out = tmp_path / "o"
    assert cli.main(["run", str(scenario_file), "-o", str(out), *flags]) == 0, capsys.readouterr().err
    assert (out / "frames").is_dir() == frames
    if frames:
        assert len(list((out / "frames" / "cam").glob("*.png"))) == N_TICKS
    topics = _mcap_topics(out / "log.mcap")
    assert topics.get(IMAGE_TOPIC, 0) == topics.get("/g500/cam/camera_info", 0) == images
    run = json.loads((out / "run.json").read_text())
    assert run["real_time_factor"] == pytest.approx(run["sim_time"] / run["wall_time"])
    assert 0 <= run["encoder_drain_time"] < run["wall_time"]


# --------------------------------------------------------------------------------------------
# The off-thread encoder
# --------------------------------------------------------------------------------------------
def test_worker_outputs_are_byte_identical_to_the_synchronous_path(scenario_file, tmp_path):
    """The same run with the encoder's worker thread and inline: every PNG, the MP4, log.mcap
    (images included, in the same order) and log.csv are the same bytes."""
    files, seen = {}, {}
    for threaded in (True, False):
        out = tmp_path / ("thread" if threaded else "inline")
        with Simulation.from_file(scenario_file, out, frames=True, plots=False, encode_thread=threaded) as sim:
            assert (sim._encoder is not None) == threaded
            # a callback needs its image now: with the worker it waits for the render queued there
            seen[threaded] = []
            sim.on_image("g500", "cam", lambda s, t, img, got=seen[threaded]: got.append(img))
            sim.run()
        files[threaded] = {p.relative_to(out).as_posix(): p.read_bytes()
                           for p in sorted(out.rglob("*")) if p.is_file() and p.name != "run.json"}
        pngs = _pngs(out / "frames" / "cam")
        assert len(seen[threaded]) == len(pngs) == N_TICKS
        assert all(np.array_equal(img, png) for img, png in zip(seen[threaded], pngs))
    names = sorted(files[True])
    assert names == sorted(files[False])
    assert {"frames/cam.mp4", "log.mcap", "log.csv", "frames/cam/000000.png",
            f"frames/cam/{N_TICKS - 1:06d}.png"} <= set(names) and len(names) == N_TICKS + 3
    for name in names:
        assert files[True][name] == files[False][name], name


def test_encoder_runs_calls_in_order_and_waits_when_full():
    import threading
    from uwscene.encoder import Encoder
    gate = threading.Event()
    seen: list[int] = []
    enc = Encoder(maxsize=2)
    enc.submit(gate.wait)                      # the worker blocks: the queue fills
    enc.submit(seen.append, 0)
    enc.submit(seen.append, 1)
    t = threading.Thread(target=enc.submit, args=(seen.append, 2))
    t.start()
    t.join(0.2)
    assert t.is_alive() and seen == []         # a full queue makes the caller wait: nothing dropped
    gate.set()
    t.join(10)
    for i in range(3, 50):
        enc.submit(seen.append, i)
    assert enc.drain() >= 0.0 and seen == list(range(50))
    enc.close()
    enc.close()


def test_encoder_error_surfaces_in_the_caller_then_runs_inline(tmp_path):
    from uwscene.encoder import Encoder
    from uwscene.errors import OutputError

    class Writer:
        def __init__(self):
            self.calls, self.salvaged = [], 0

        def write(self, i):
            if i == 3:
                raise OSError(28, "No space left on device")
            self.calls.append(i)

        def salvage(self):
            self.salvaged += 1

    w = Writer()
    enc = Encoder()
    d = enc.defer(w, tmp_path / "x.bin", on_error=w.salvage)
    for i in range(6):
        d.write(i)                              # 4 and 5 are dropped: the worker stopped at 3
    with pytest.raises(OutputError, match=r"cannot write .*x\.bin: No space left on device"):
        enc.drain()
    assert w.calls == [0, 1, 2] and w.salvaged == 1 and not enc.threaded
    d.write(7)                                  # after the error: inline, in this thread
    assert w.calls == [0, 1, 2, 7] and d.calls == [0, 1, 2, 7]
    enc.drain()


def test_mcap_disk_full_on_the_worker_is_one_error_line_and_keeps_staging(scenario_file, tmp_path,
                                                                           monkeypatch, capsys):
    """log.mcap written by the encoder's worker on a disk that fills up: the run stops with one
    `cannot write .../log.mcap` line (exit 2), the staging folder keeps a complete CSV and a
    valid MCAP cut to its last complete chunk, OUTDIR is not created."""
    import errno
    import os
    from uwscene import cli, mcap_ros2

    class Full:
        def __init__(self, f, free):
            self.f, self.free = f, free

        def write(self, data):
            if self.free <= 0:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            n = self.f.write(bytes(data[: self.free]))
            self.free -= n
            return n

        def truncate(self, size):
            self.free += self.f.seek(0, os.SEEK_END) - size
            return self.f.truncate(size)

        def seek(self, *a):
            return self.f.seek(*a)

        def close(self):
            self.f.close()

    real = mcap_ros2.open_mcap
    free = 60_000                                        # a few 16 KiB chunks, less than the images
    monkeypatch.setattr(mcap_ros2, "open_mcap", lambda path: Full(real(path), free))
    monkeypatch.setattr(mcap_ros2, "MCAP_CHUNK_SIZE", 16 << 10)
    out = tmp_path / "out"
    assert cli.main(["run", str(scenario_file), "-o", str(out), "--mcap-images"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    [staging] = tmp_path.glob(".out.tmp-*")
    assert err[0].startswith(f"uwscene run: error: cannot write {staging / 'log.mcap'}: "
                             f"{os.strerror(errno.ENOSPC)}; the run stopped at t=")
    assert not out.exists()
    lines = (staging / "log.csv").read_text().splitlines()
    assert len(lines) > 1 and all(len(x.split(",")) == len(lines[0].split(",")) for x in lines)
    with open(staging / "log.mcap", "rb") as f:
        clock = [m.log_time for _, ch, m in make_reader(f).iter_messages(topics=["/clock"])]
    assert 1 <= len(clock) <= len(lines) - 1 and (staging / "log.mcap").stat().st_size <= free
