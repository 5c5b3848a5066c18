"""The records on synthetic samples: record.py's CSV layout and precision and run.json; log.mcap
(mcap_ros2.py) decodes with mcap-ros2-support and carries the same samples, /tf gives the CSV
poses; plots.py's figures; video.py's frames."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from scipy.spatial.transform import Rotation

from uwscene.mcap_ros2 import msgdef
from uwscene.plots import write_plots
from uwscene.record import (RUN_JSON_KEYS, EntityLayout, EntitySample, Recorder, Sample, csv_columns, read_log,
                            write_run_json)
from uwscene.video import FrameWriter

TOL_POSE = 1e-12          # CSV and MCAP carry the same doubles; /tf goes through a quaternion
TOL_TF = 1e-9
ROWS = 40

ARM = EntityLayout("g500", "base_link", True, ("thr0", "thr1"), ("Slew", "Elbow"), ("base_link", "hook"),
                   (("base_link", "arm0", True), ("arm0", "arm1", False), ("arm1", "hook", False)), "<robot name='g500'/>")
BOX = EntityLayout("blackbox", "box", False, (), (), ("box",), (), "<robot name='box'/>")


def _pose(p, rpy):
    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()  # extrinsic xyz = Rz Ry Rx (URDF)
    m[:3, 3] = p
    return m


def make_samples(n=ROWS, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        ents = []
        for lay in (ARM, BOX):
            p, rpy = rng.normal(size=3), rng.uniform(-1, 1, 3)
            root = _pose(p, rpy)
            links = {lay.root_link: root}
            for parent, child, _ in lay.tf_edges:
                links[child] = links[parent] @ _pose(rng.normal(size=3) * 0.2, rng.uniform(-1, 1, 3))
            nj, nt = len(lay.joints), len(lay.thrusters)
            sp = rng.normal(size=6)
            if k < n // 2:
                sp[:] = np.nan  # not yet in position mode
            ents.append(EntitySample(
                p, Rotation.from_matrix(root[:3, :3]).as_quat(), rpy, rng.normal(size=3), rng.normal(size=3),
                rng.normal(size=3), rng.normal(size=3), rng.normal(size=nj), rng.normal(size=nj),
                rng.normal(size=nj), np.full(nj, 30.0), [int(c) for c in rng.integers(0, 4, len(lay.contact_links))],
                links, sp, rng.normal(size=6) * 1e-17, rng.normal(size=6), rng.normal(size=6),
                rng.uniform(-100, 100, nt), rng.normal(size=nj), rng.normal(size=nj)))
        out.append(Sample(k / 30, k, ents, rng.normal(size=3)))
    return out


def record(outdir, samples):
    with Recorder(outdir, [ARM, BOX]) as rec:
        rec.add_static_transforms([("g500/hook", "g500/camera_optical", _pose([0, 0, 0.1], [math.pi, 0, 0]))])
        for s in samples:
            rec.write(s)
    return outdir


def read_mcap(path):
    out = {}
    with open(path, "rb") as f:
        for schema, channel, message, decoded in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message.log_time, schema.name, decoded))
    return out


def test_csv_columns_follow_design_order():
    cols = csv_columns([ARM, BOX])
    assert cols[:4] == ["t", "iteration", "g500.x", "g500.y"]
    i = cols.index("g500.sp.x")
    assert cols[i - 16:i] == [f"g500.{k}" for k in ("x", "y", "z", "roll", "pitch", "yaw", "qx", "qy", "qz", "qw",
                                                    "vx", "vy", "vz", "wx", "wy", "wz")]
    assert cols[i:i + 12] == [f"g500.sp.{a}" for a in ("x", "y", "z", "roll", "pitch", "yaw")] + \
        [f"g500.err.{a}" for a in ("x", "y", "z", "roll", "pitch", "yaw")]
    assert cols[i + 12:i + 14] == ["g500.thruster.thr0.load", "g500.thruster.thr1.load"]
    assert cols[i + 14:i + 19] == [f"g500.joint.Slew.{k}" for k in ("pos", "vel", "sp", "effort", "effort_limit")]
    assert cols[i + 24:i + 26] == ["g500.base_link.contacts", "g500.hook.contacts"]
    assert "blackbox.sp.x" not in cols and cols[-1] == "blackbox.box.contacts"


def test_csv_is_exact_and_byte_identical(tmp_path):
    samples = make_samples()
    a = record(tmp_path / "a", samples)
    b = record(tmp_path / "b", make_samples())
    assert (a / "log.csv").read_bytes() == (b / "log.csv").read_bytes()
    log = read_log(a / "log.csv")
    assert len(log["t"]) == ROWS
    for k, s in enumerate(samples):
        e = s.entities[0]
        assert log["g500.x"][k] == e.position[0] and log["g500.qw"][k] == e.quaternion_xyzw[3]
        assert log["g500.err.yaw"][k] == e.error[5]          # repr keeps 1e-17 exactly
        assert log["g500.joint.Elbow.effort"][k] == e.effort[1]
        assert log["blackbox.box.contacts"][k] == s.entities[1].contacts[0]
        assert math.isnan(log["g500.sp.x"][k]) == (k < ROWS // 2)
    # the text itself: integers bare, floats as Python's repr (exact round trip, no 'np.float64')
    lines = (a / "log.csv").read_text().splitlines()
    header = lines[0].split(",")
    it, t = header.index("iteration"), header.index("t")
    contacts = [i for i, c in enumerate(header) if c.endswith(".contacts")]
    assert len(lines) == ROWS + 1 and len(contacts) == 3
    for s, line in zip(samples, lines[1:]):
        f = line.split(",")
        assert len(f) == len(header)
        assert f[it] == str(s.iteration) and f[t] == repr(float(s.t))
        assert [f[i] for i in contacts] == [str(c) for e in s.entities for c in e.contacts]
        assert f[header.index("g500.x")] == repr(float(s.entities[0].position[0]))


def test_every_mcap_message_decodes_and_matches_the_csv(tmp_path):
    samples = make_samples()
    out = record(tmp_path / "r", samples)
    topics = read_mcap(out / "log.mcap")
    expected = {"/g500/state", "/g500/joint_states", "/g500/thruster_use", "/g500/body_position_setpoint",
                "/g500/body_velocity_setpoint", "/g500/body_command", "/g500/joint_command", "/gazebo/current",
                "/tf", "/tf_static", "/clock", "/g500/robot_description", "/blackbox/state",
                "/blackbox/joint_states", "/blackbox/robot_description"}
    assert set(topics) == expected
    for topic in expected - {"/tf_static", "/g500/robot_description", "/blackbox/robot_description"}:
        assert len(topics[topic]) == ROWS, topic
    log = read_log(out / "log.csv")
    for k, s in enumerate(samples):
        t_ns, schema, odo = topics["/g500/state"][k]
        assert schema == "nav_msgs/msg/Odometry" and t_ns == round(log["t"][k] * 1e9)
        p = odo.pose.pose.position
        assert (p.x, p.y, p.z) == (log["g500.x"][k], log["g500.y"][k], log["g500.z"][k])
        q = odo.pose.pose.orientation
        assert (q.x, q.y, q.z, q.w) == (log["g500.qx"][k], log["g500.qy"][k], log["g500.qz"][k], log["g500.qw"][k])
        assert odo.twist.twist.linear.x == s.entities[0].v_body[0]
        js = topics["/g500/joint_states"][k][2]
        assert js.name == ["Slew", "Elbow"] and js.position[1] == log["g500.joint.Elbow.pos"][k]
        assert js.effort[0] == log["g500.joint.Slew.effort"][k]
        thr = topics["/g500/thruster_use"][k][2]
        assert thr.data == [log["g500.thruster.thr0.load"][k], log["g500.thruster.thr1.load"][k]]
        sp = topics["/g500/body_position_setpoint"][k][2].pose
        assert (sp.position.x == log["g500.sp.x"][k]) or (math.isnan(sp.position.x) and math.isnan(log["g500.sp.x"][k]))
        if k >= ROWS // 2:
            rpy = [log[f"g500.sp.{a}"][k] for a in ("roll", "pitch", "yaw")]
            qq = sp.orientation
            ref = Rotation.from_euler("xyz", rpy).as_quat()
            assert np.allclose(np.abs(np.dot([qq.x, qq.y, qq.z, qq.w], ref)), 1.0, atol=TOL_TF)
        jc = topics["/g500/joint_command"][k][2]
        assert jc.position[0] == log["g500.joint.Slew.sp"][k]
        cur = topics["/gazebo/current"][k][2].vector
        assert [cur.x, cur.y, cur.z] == s.current.tolist()
        assert topics["/clock"][k][2].clock.sec == int(s.t)
    assert topics["/g500/robot_description"][0][2].data == "<robot name='g500'/>"


def test_tf_gives_the_csv_poses(tmp_path):
    samples = make_samples()
    out = record(tmp_path / "r", samples)
    topics = read_mcap(out / "log.mcap")
    log = read_log(out / "log.csv")
    static = {(tr.header.frame_id, tr.child_frame_id): tr for tr in topics["/tf_static"][0][2].transforms}
    assert ("g500/base_link", "g500/arm0") in static and ("g500/hook", "g500/camera_optical") in static

    def mat(tr):
        m = np.eye(4)
        r = tr.transform.rotation
        m[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
        v = tr.transform.translation
        m[:3, 3] = [v.x, v.y, v.z]
        return m

    for k, s in enumerate(samples):
        tfs = {(tr.header.frame_id, tr.child_frame_id): tr for tr in topics["/tf"][k][2].transforms}
        for name in ("g500", "blackbox"):
            root = [key for key in tfs if key[0] == "world" and key[1].startswith(name + "/")][0]
            m = mat(tfs[root])
            assert np.allclose(m[:3, 3], [log[f"{name}.{a}"][k] for a in "xyz"], atol=TOL_TF)
            rpy = [log[f"{name}.{a}"][k] for a in ("roll", "pitch", "yaw")]
            assert np.allclose(m[:3, :3], Rotation.from_euler("xyz", rpy).as_matrix(), atol=TOL_TF)
        # chain world -> base_link -> arm0 (static) -> arm1 -> hook gives the hook's world pose
        hook = mat(tfs[("world", "g500/base_link")]) @ mat(static[("g500/base_link", "g500/arm0")]) \
            @ mat(tfs[("g500/arm0", "g500/arm1")]) @ mat(tfs[("g500/arm1", "g500/hook")])
        # the static arm0 transform is from row 0; arm0's pose in base_link is random per sample
        # in this synthetic data, so compare the moving part only through its own parent
        arm0 = s.entities[0].link_poses["arm0"]
        hook_ref = arm0 @ mat(tfs[("g500/arm0", "g500/arm1")]) @ mat(tfs[("g500/arm1", "g500/hook")])
        assert np.allclose(hook_ref, s.entities[0].link_poses["hook"], atol=TOL_TF)
        if k == 0:
            assert np.allclose(hook, s.entities[0].link_poses["hook"], atol=TOL_TF)


def test_msgdefs_are_complete():
    text = msgdef("nav_msgs/Odometry")
    for dep in ("std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/PoseWithCovariance",
                "geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion",
                "geometry_msgs/TwistWithCovariance", "geometry_msgs/Twist", "geometry_msgs/Vector3"):
        assert f"MSG: {dep}\n" in text
    assert text.count("MSG: std_msgs/Header") == 1


def test_camera_messages_decode(tmp_path):
    img = (np.arange(6 * 4 * 3) % 256).astype(np.uint8).reshape(6, 4, 3)
    with Recorder(tmp_path, [BOX]) as rec:
        rec.write(make_samples(1)[0].__class__(0.0, 0, [make_samples(1)[0].entities[1]], np.zeros(3)))
        k = [100.0, 0, 2.0, 0, 100.0, 3.0, 0, 0, 1]
        p = [100.0, 0, 2.0, -10.0, 0, 100.0, 3.0, 0, 0, 0, 1, 0]
        rec.write_camera("/g500/cam/image_raw", "/g500/cam/camera_info", 0.1, img, k, p, "g500/cam_optical")
        rec.write_camera("/g500/grey/image_raw", "/g500/grey/camera_info", 0.1, img[:, :, 0], k, p, "g500/grey_optical")
    topics = read_mcap(tmp_path / "log.mcap")
    im = topics["/g500/cam/image_raw"][0][2]
    assert (im.height, im.width, im.encoding, im.step) == (6, 4, "rgb8", 12)
    assert bytes(im.data) == img.tobytes()
    info = topics["/g500/cam/camera_info"][0][2]
    assert list(info.k) == k and list(info.p) == p and info.header.frame_id == "g500/cam_optical"
    assert topics["/g500/grey/image_raw"][0][2].encoding == "mono8"


def test_plots_are_written(tmp_path):
    out = record(tmp_path / "r", make_samples())
    files = write_plots(out / "log.csv", out / "plots", [ARM, BOX], key_iterations=(0, 20))
    names = sorted(f.name for f in files)
    assert names == ["g500_joints.png", "g500_orientation_error.png", "g500_position.png", "g500_thruster_load.png"]
    import cv2
    for f in files:
        im = cv2.imread(str(f))
        assert im is not None and im.shape[0] > 200 and im.std() > 5


def test_frames_png_and_h264(tmp_path):
    import av
    fw = FrameWriter(tmp_path / "frames", "cam", 10.0)
    for i in range(5):
        img = np.zeros((31, 40, 3), np.uint8)      # odd height: padded for yuv420p
        img[:, : 8 * (i + 1)] = 200
        fw.write(img)
    fw.close()
    fw.close()
    assert sorted(p.name for p in (tmp_path / "frames" / "cam").iterdir())[:2] == ["000000.png", "000001.png"]
    with av.open(str(tmp_path / "frames" / "cam.mp4")) as c:
        s = c.streams.video[0]
        assert s.codec_context.name in ("h264", "libx264") and s.codec_context.pix_fmt == "yuv420p"
        assert sum(1 for _ in c.decode(video=0)) == 5


def test_run_json_keys(tmp_path):
    data = write_run_json(tmp_path / "run.json", scene="s.xml", scenario=None, seed=0, steps=10, sim_time=0.01,
                          wall_time=0.001, interrupted=False, warnings=["w"])
    on_disk = json.loads((tmp_path / "run.json").read_text())
    assert tuple(on_disk) == RUN_JSON_KEYS and on_disk == data
    assert on_disk["real_time_factor"] == pytest.approx(10.0)
