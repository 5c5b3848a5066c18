"""The ray-cast sensors and range images in runs (flat_seabed.xml): CSV column, sim.sensor,
sim.image, MCAP messages decoded by mcap_ros2 and by rosbags, --frames .npy, /tf_static, the
scenario's selfHits and gl options (gl="off": OpenGL never imported)."""
from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uwscene.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
FLAT = ROOT / "tests" / "data" / "scenes" / "flat_seabed.xml"
H_BASE = 4.0                   # probe base_link above the seabed
H_MULTIBEAM = 3.8              # the multibeam sits 0.2 m lower
H_CAMERA = 3.75                # the range image 0.25 m lower
TOL_F32_M = 2e-5               # float32 fields, Embree's float32 casts
DURATION = 0.25                # s: 3 ticks of the 10 Hz sensors


def _scenario(tmp_path: Path, sensors: str = "") -> Path:
    p = tmp_path / "flat.scenario.xml"
    p.write_text(f'<scenario scene="{FLAT}" duration="{DURATION}" physicsRate="1000" controlRate="100" '
                 f'logRate="20" seed="1">{sensors}</scenario>\n')
    return p


def _csv(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return {k: np.array([float(r[i]) for r in rows[1:]]) for i, k in enumerate(rows[0])}


def _messages(path: Path) -> dict[str, list]:
    """topic -> [(log ns, schema name, mcap_ros2 message, rosbags message)]."""
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    first = {}
    for m in read_ros2_messages(str(path)):
        first.setdefault((m.channel.topic, m.log_time_ns), (m.schema.name, m.ros_msg))
    out: dict[str, list] = {}
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as r:
        for con, ns, raw in r.messages():
            if con.topic.startswith("/probe/"):
                out.setdefault(con.topic, []).append((ns, *first[(con.topic, ns)],
                                                      r.deserialize(raw, con.msgtype)))
    return out


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("flat")
    sim = Simulation.from_file(_scenario(tmp), outdir=tmp / "out", frames=True)
    sim.run()
    latest = {"altimeter": sim.sensor("probe", "altimeter"), "multibeam": sim.sensor("probe", "multibeam"),
              "image": np.array(sim.image("probe", "depthcam"))}
    sim.close()
    return tmp / "out", latest


def test_altimeter_column_sample_and_message_agree(run):
    out, latest = run
    log = _csv(out / "log.csv")
    assert np.allclose(log["probe.sensor.altimeter.range"], H_BASE, atol=TOL_F32_M)
    assert latest["altimeter"].range == pytest.approx(H_BASE, abs=TOL_F32_M)
    assert latest["altimeter"].frame_id == "probe/altimeter"
    msgs = _messages(out / "log.mcap")["/probe/altimeter"]
    assert len(msgs) == 3                                     # t = 0, 0.1, 0.2 at 10 Hz
    for ns, schema, a, b in msgs:
        assert schema == "sensor_msgs/msg/Range"
        for m in (a, b):
            assert m.header.frame_id == "probe/altimeter"
            assert m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec == ns
            assert m.range == pytest.approx(H_BASE, abs=TOL_F32_M)
            assert (m.radiation_type, m.min_range, m.max_range) == (0, 0.0, 20.0)
        row = np.flatnonzero(np.isclose(log["t"], ns * 1e-9))
        assert len(row) == 1 and log["probe.sensor.altimeter.range"][row[0]] == pytest.approx(a.range, abs=1e-6)


def test_multibeam_laserscan_reads_h_over_cos_and_is_only_in_the_mcap(run):
    out, latest = run
    assert not [c for c in _csv(out / "log.csv") if "multibeam" in c]
    a_deg = np.arange(-70, 71, 1.0)
    want = H_MULTIBEAM / np.cos(np.radians(a_deg))
    assert np.asarray(latest["multibeam"].ranges) == pytest.approx(want, abs=TOL_F32_M)
    msgs = _messages(out / "log.mcap")["/probe/multibeam"]
    assert len(msgs) == 3
    for _, schema, a, b in msgs:
        assert schema == "sensor_msgs/msg/LaserScan"
        for m in (a, b):
            assert m.header.frame_id == "probe/multibeam"
            assert np.asarray(m.ranges) == pytest.approx(want, abs=TOL_F32_M)
            assert m.range_min == pytest.approx(0.8) and m.range_max == 20.0
            assert m.angle_min == pytest.approx(math.radians(-70)) and m.angle_max == pytest.approx(math.radians(70))
            assert m.angle_increment == pytest.approx(math.radians(1))
            assert len(m.ranges) == round((m.angle_max - m.angle_min) / m.angle_increment) + 1


def test_range_image_goes_to_the_mcap_as_32fc1_and_to_npy_frames(run):
    out, latest = run
    img = latest["image"]
    assert img.dtype == np.float32 and img.shape == (120, 160)
    assert np.allclose(img, H_CAMERA, atol=1e-5)        # level camera over a level floor: z-depth constant
    msgs = _messages(out / "log.mcap")["/probe/depthcam/image_raw"]
    frames = sorted((out / "frames" / "depthcam").glob("*.npy"))
    assert [f.name for f in frames] == ["000000.npy", "000001.npy", "000002.npy"] and len(msgs) == 3
    for (_, schema, a, b), f in zip(msgs, frames):
        assert schema == "sensor_msgs/msg/Image"
        for m in (a, b):
            assert (m.encoding, m.height, m.width, m.step, m.is_bigendian) == ("32FC1", 120, 160, 640, 0)
            pix = np.frombuffer(bytes(m.data), "<f4").reshape(120, 160)
            assert np.array_equal(pix, np.load(f))
    assert np.array_equal(np.load(frames[-1]), img)
    assert "/probe/depthcam/camera_info" in _messages(out / "log.mcap")


def test_sensor_frames_are_in_tf_static(run):
    from mcap_ros2.reader import read_ros2_messages
    out, _ = run
    tf = {}
    for m in read_ros2_messages(str(out / "log.mcap"), topics=["/tf_static"]):
        for t in m.ros_msg.transforms:
            tf[t.child_frame_id] = t
    alt, mb = tf["probe/altimeter"], tf["probe/multibeam"]
    assert alt.header.frame_id == "probe/base_link" and mb.header.frame_id == "probe/base_link"
    # the altimeter is turned by pitch pi/2; the scan frame by Ry(pi/2) too (LaserScan's x-y plane)
    s = math.sqrt(0.5)
    for t in (alt, mb):
        q = t.transform.rotation
        assert (q.x, q.y, q.z, q.w) == pytest.approx((0.0, s, 0.0, s), abs=1e-9)
    assert (mb.transform.translation.x, mb.transform.translation.z) == pytest.approx((-0.2, -0.2))
    # the range image's optical frame (its frameId, else its name): the camera frame turned by Rx(pi)
    cam = tf["depthcam"]
    assert cam.header.frame_id == "probe/base_link"
    q = cam.transform.rotation
    assert (abs(q.x), q.y, q.z, q.w) == pytest.approx((1.0, 0.0, 0.0, 0.0), abs=1e-9)   # +-q: one rotation
    assert (cam.transform.translation.x, cam.transform.translation.z) == pytest.approx((0.2, -0.25))


def test_self_hits_option_restores_uwsims_own_hull_hits(tmp_path):
    with Simulation.from_file(_scenario(tmp_path, '<sensors selfHits="on"/>'), duration=0.01) as sim:
        sim.step()
        assert sim.sensor("probe", "altimeter").range == pytest.approx(0.2, abs=TOL_F32_M)   # the hull's bottom


def test_realistic_dvl_bottom_lock_casts_past_its_own_hull(tmp_path):
    """The DVL sits inside the hull: its altitude cast (realistic model) reaches the seabed 4 m
    below, so it keeps bottom lock (its own hull would read 0.2 m, under its 0.3 m minimum)."""
    scen = _scenario(tmp_path, '<sensors model="realistic" noise="off"/>')
    with Simulation.from_file(scen, duration=0.01) as sim:
        sim.step()
        dvl = next(x for x in sim.sensors if x.kind == "dvl")
        assert dvl.altitude == pytest.approx(H_BASE, abs=TOL_F32_M)
        assert sim.sensor("probe", "dvl").valid == 1.0


def test_gl_off_skips_range_images_and_never_imports_opengl(tmp_path):
    """<sensors gl="off"/>: the range image is dropped with a warning, the ray sensors stay."""
    scen = _scenario(tmp_path, '<sensors gl="off"/>')
    code = f"""
import sys
from uwscene.simulation import Simulation
from uwscene.errors import Diagnostics
d = Diagnostics()
sim = Simulation.from_file({str(scen)!r}, outdir={str(tmp_path / 'out')!r}, diag=d)
sim.run(); sim.close()
print(sim.sensor("probe", "altimeter").range, "OpenGL" in sys.modules, sim.cameras)
print(any("range image 'depthcam' is off" in w for w in d.warnings))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.split("\n")
    rng, gl, cams = lines[0].split(" ", 2)
    assert float(rng) == pytest.approx(H_BASE, abs=TOL_F32_M)
    assert gl == "False" and "depthcam" not in cams
    assert lines[1] == "True"
    assert "/probe/depthcam/image_raw" not in _messages(tmp_path / "out" / "log.mcap")
    assert "/probe/altimeter" in _messages(tmp_path / "out" / "log.mcap")


def test_without_gl_sensors_a_run_does_not_import_opengl_but_a_range_image_does(tmp_path):
    """The range image is a sensor: with its RangeImageSensorToROSImage and an MCAP it renders
    (GL) even without --frames; without records nothing renders."""
    code = f"""
import sys
from uwscene.simulation import Simulation
sim = Simulation.from_file({str(_scenario(tmp_path))!r}, duration=0.05)
sim.run(); sim.close()
print("OpenGL" in sys.modules)
sim = Simulation.from_file({str(_scenario(tmp_path))!r}, outdir={str(tmp_path / 'out')!r}, duration=0.05)
sim.run(); sim.close()
print("OpenGL" in sys.modules)
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "True"]
