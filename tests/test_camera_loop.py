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
  <oceanState>
    <windx>1.0</windx><windy>1.0</windy><windSpeed>12</windSpeed><depth>1000</depth>
    <reflectionDamping>0.35</reflectionDamping><waveScale>1e-8</waveScale><isNotChoppy>0</isNotChoppy>
    <choppyFactor>-2.5</choppyFactor><crestFoamHeight>2.2</crestFoamHeight><oceanSurfaceHeight>0</oceanSurfaceHeight>
    <fog><density>0.1</density><color><r>0.017</r><g>0.027</g><b>0.079</b></color></fog>
    <color><r>0.017</r><g>0.027</g><b>0.079</b></color>
    <attenuation><r>0.015</r><g>0.0075</g><b>0.005</b></attenuation>
  </oceanState>
  <simParams><disableShaders>0</disableShaders><resw>800</resw><resh>600</resh></simParams>
  <vehicle><name>g500</name><file>{g500}</file>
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
