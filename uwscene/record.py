"""Records of a run: log.csv, log.mcap (ROS 2 messages), run.json, plots/, frames (PNG + MP4).

docs/cli.md, section 4 is the contract. The run loop fills one `Sample` per log tick
(all poses and world velocities in the scene frame, body velocities in the base-link frame) and
hands it to `Recorder.write`, which writes the same numbers to the CSV row and the MCAP messages.
Nothing here imports DART or OpenGL; matplotlib, PyAV and numba (the pose kernels) are imported
only when used.

MCAP topics (one message per log row unless said) and the CSV columns they carry:

  /E/state                  nav_msgs/Odometry        pose = E.x E.y E.z, E.qx..E.qw (frame 'world' =
                                                     the scene frame); twist in the body frame (child
                                                     'E/<root link>'): R^T (E.vx..E.vz), R^T (E.wx..E.wz)
  /E/joint_states           sensor_msgs/JointState   E.joint.J.pos / .vel / .effort
  /E/thruster_use           std_msgs/Float64MultiArray  E.thruster.T.load (%)       (controlled E)
  /E/body_position_setpoint geometry_msgs/PoseStamped   E.sp.x..E.sp.yaw (rpy as a quaternion)
  /E/body_velocity_setpoint geometry_msgs/TwistStamped  body frame; NaN outside velocity mode
  /E/body_command           geometry_msgs/WrenchStamped the thrusters' wrench T u, base-link frame
  /E/joint_command          sensor_msgs/JointState   position = E.joint.J.sp, effort = PID command
  /E/robot_description      std_msgs/String          the expanded URDF (once)
  /gazebo/current           geometry_msgs/Vector3Stamped  the water current, world frame
  /tf                       tf2_msgs/TFMessage       world -> E/<root> (the CSV pose) and every
                                                     movable joint parent -> child
  /tf_static                tf2_msgs/TFMessage       fixed joints, cameras (once, with row 0)
  /clock                    rosgraph_msgs/Clock      t
  image/info topics of the scene's VirtualCameraToROSImage (default /E/CAM/image_raw, camera_info):
                            sensor_msgs/Image + CameraInfo at the camera rate, with --frames
Not in the MCAP: E.err.* and E.L.contacts (no freefloating topic carries them).
"""
from __future__ import annotations

import csv
import errno
import json
import os
import struct
import sys
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from uwscene.conventions import AXES
from uwscene.errors import OutputError, os_reason, writing
from uwscene.frames import shepperd_into as _shepperd  # compiled on first use (_compiled)


# --------------------------------------------------------------------------------------------
# ROS 2 message definitions (ros2msg text as mcap-ros2-support expects: the type, then each
# dependency after a separator line and "MSG: pkg/Name"). Written from the ROS 2 interfaces.
# --------------------------------------------------------------------------------------------
_MSG = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id",
    "std_msgs/String": "string data",
    "std_msgs/MultiArrayDimension": "string label\nuint32 size\nuint32 stride",
    "std_msgs/MultiArrayLayout": "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset",
    "std_msgs/Float64MultiArray": "std_msgs/MultiArrayLayout layout\nfloat64[] data",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Quaternion": "float64 x\nfloat64 y\nfloat64 z\nfloat64 w",
    "geometry_msgs/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation",
    "geometry_msgs/PoseWithCovariance": "geometry_msgs/Pose pose\nfloat64[36] covariance",
    "geometry_msgs/Twist": "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular",
    "geometry_msgs/TwistWithCovariance": "geometry_msgs/Twist twist\nfloat64[36] covariance",
    "geometry_msgs/Wrench": "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque",
    "geometry_msgs/Transform": "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation",
    "geometry_msgs/TransformStamped":
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform",
    "geometry_msgs/PoseStamped": "std_msgs/Header header\ngeometry_msgs/Pose pose",
    "geometry_msgs/TwistStamped": "std_msgs/Header header\ngeometry_msgs/Twist twist",
    "geometry_msgs/WrenchStamped": "std_msgs/Header header\ngeometry_msgs/Wrench wrench",
    "geometry_msgs/Vector3Stamped": "std_msgs/Header header\ngeometry_msgs/Vector3 vector",
    "nav_msgs/Odometry": "std_msgs/Header header\nstring child_frame_id\n"
                         "geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist",
    "sensor_msgs/JointState": "std_msgs/Header header\nstring[] name\nfloat64[] position\n"
                              "float64[] velocity\nfloat64[] effort",
    "sensor_msgs/RegionOfInterest": "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\n"
                                    "bool do_rectify",
    "sensor_msgs/Image": "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n"
                         "uint8 is_bigendian\nuint32 step\nuint8[] data",
    "sensor_msgs/CameraInfo": "std_msgs/Header header\nuint32 height\nuint32 width\n"
                              "string distortion_model\nfloat64[] d\nfloat64[9] k\nfloat64[9] r\n"
                              "float64[12] p\nuint32 binning_x\nuint32 binning_y\n"
                              "sensor_msgs/RegionOfInterest roi",
    "tf2_msgs/TFMessage": "geometry_msgs/TransformStamped[] transforms",
    "rosgraph_msgs/Clock": "builtin_interfaces/Time clock",
}
_SEP = "=" * 80


def msgdef(datatype: str) -> str:
    """The full ros2msg text of `datatype` ('pkg/Name') with its dependencies, depth first."""
    order: list[str] = []

    def visit(t: str) -> None:
        for line in _MSG[t].splitlines():
            ftype = line.split()[0].split("[")[0]
            if "/" in ftype and ftype not in order:
                visit(ftype)
                order.append(ftype)

    visit(datatype)
    return _MSG[datatype] + "".join(f"\n{_SEP}\nMSG: {t}\n{_MSG[t]}" for t in order)


def ros_type(datatype: str) -> str:
    """'nav_msgs/Odometry' -> 'nav_msgs/msg/Odometry' (the ROS 2 schema name)."""
    pkg, name = datatype.split("/")
    return f"{pkg}/msg/{name}"


# --------------------------------------------------------------------------------------------
# What is logged
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class EntityLayout:
    """The columns/topics of one dynamic entity, fixed for the run.

    tf_edges: (parent_link, child_link, fixed) for every joint of the robot; frames are named
    'E/link'; the root link hangs from 'world' (the scene frame).
    """
    name: str
    root_link: str
    controlled: bool = False
    thrusters: tuple[str, ...] = ()
    joints: tuple[str, ...] = ()
    contact_links: tuple[str, ...] = ()
    tf_edges: tuple[tuple[str, str, bool], ...] = ()
    robot_description: str = ""


@dataclass
class EntitySample:
    """One entity at one log tick. Poses/world velocities in the scene frame, of the root link
    origin; v_body, w_body in the base-link frame. Controller views are NaN where not active."""
    position: np.ndarray            # (3,) m
    quaternion_xyzw: np.ndarray     # (4,)
    rpy: np.ndarray                 # (3,) rad, URDF order
    v_world: np.ndarray             # (3,) m/s
    w_world: np.ndarray             # (3,) rad/s
    v_body: np.ndarray              # (3,) m/s
    w_body: np.ndarray              # (3,) rad/s
    q: np.ndarray                   # (nj,) joint positions
    qd: np.ndarray                  # (nj,)
    effort: np.ndarray              # (nj,) applied joint efforts
    effort_limit: np.ndarray        # (nj,)
    contacts: Sequence[int]         # (nl,) contact points per collision link
    link_poses: dict                # link -> (4,4) scene frame
    setpoint: np.ndarray | None = None           # (6,) position setpoint x..yaw, NaN outside position mode
    error: np.ndarray | None = None              # (6,) body-frame position error (angle-axis for rpy)
    velocity_setpoint: np.ndarray | None = None  # (6,) u v w p q r, NaN outside velocity mode
    body_command: np.ndarray | None = None       # (6,) wrench applied by the thrusters, base-link frame
    thruster_load: np.ndarray | None = None      # (nt,) signed % of max effort
    joint_setpoint: np.ndarray | None = None     # (nj,) NaN outside position mode
    joint_command: np.ndarray | None = None      # (nj,) commanded joint efforts


@dataclass
class Sample:
    t: float
    iteration: int
    entities: list                  # EntitySample per layout, same order
    current: np.ndarray             # (3,) m/s, world frame, as given to the physics


def csv_columns(layouts: Sequence[EntityLayout]) -> list[str]:
    """log.csv header, in the order of docs/cli.md, section 4."""
    cols = ["t", "iteration"]
    for e in layouts:
        n = e.name
        cols += [f"{n}.{k}" for k in ("x", "y", "z", "roll", "pitch", "yaw", "qx", "qy", "qz", "qw",
                                      "vx", "vy", "vz", "wx", "wy", "wz")]
        if e.controlled:
            cols += [f"{n}.sp.{a}" for a in AXES] + [f"{n}.err.{a}" for a in AXES]
            cols += [f"{n}.thruster.{t}.load" for t in e.thrusters]
        for j in e.joints:
            cols += [f"{n}.joint.{j}.{k}" for k in ("pos", "vel", "sp", "effort", "effort_limit")]
        cols += [f"{n}.{lk}.contacts" for lk in e.contact_links]
    return cols


def _csv_row(sample: Sample, layouts: Sequence[EntityLayout]) -> str:
    # repr of Python floats/ints round-trips exactly (numpy scalars would print 'np.float64(..)')
    vals: list = [float(sample.t), int(sample.iteration)]
    for lay, s in zip(layouts, sample.entities):
        vals += s.position.tolist()
        vals += s.rpy.tolist()
        vals += s.quaternion_xyzw.tolist()
        vals += s.v_world.tolist()
        vals += s.w_world.tolist()
        if lay.controlled:
            vals += s.setpoint.tolist()
            vals += s.error.tolist()
            vals += s.thruster_load.tolist()
        if lay.joints:
            sp = s.joint_setpoint if s.joint_setpoint is not None else np.full(len(lay.joints), np.nan)
            vals += np.column_stack((s.q, s.qd, sp, s.effort, s.effort_limit)).ravel().tolist()
        vals += [int(c) for c in s.contacts]
    return ",".join(map(repr, vals)) + "\n"


# --------------------------------------------------------------------------------------------
# Small pose helpers (numpy, per log tick only)
# --------------------------------------------------------------------------------------------
def quat_from_rpy(rpy) -> np.ndarray:
    """URDF-order rpy (R = Rz(y) Ry(p) Rx(r)) -> quaternion (x, y, z, w); NaN in, NaN out."""
    from uwscene.kernels import rpy_to_quat  # the controller's compiled closed form (scipy: ~40 us)
    return np.array(rpy_to_quat(*(float(a) for a in rpy)))


def _quats(m, out) -> None:
    for i in range(m.shape[0]):
        _shepperd(m[i], out[i])


def _relative_poses(parents, children, out) -> None:
    """out (n,7) = translation and quaternion (x, y, z, w) of parents[i]^-1 children[i], for
    rigid (n,4,4) transforms (the transpose inverts the rotation)."""
    r = np.empty((3, 3))
    for i in range(parents.shape[0]):
        P, C = parents[i], children[i]
        for a in range(3):
            out[i, a] = (P[0, a] * (C[0, 3] - P[0, 3]) + P[1, a] * (C[1, 3] - P[1, 3])
                         + P[2, a] * (C[2, 3] - P[2, 3]))
            for b in range(3):
                r[a, b] = P[0, a] * C[0, b] + P[1, a] * C[1, b] + P[2, a] * C[2, b]
        _shepperd(r, out[i, 3:7])


def _compiled() -> None:
    """Compile the pose kernels with numba on first use (importing this module does not load
    numba)."""
    global _shepperd, _quats, _relative_poses, _compiled_done
    if not _compiled_done:
        from uwscene.kernels import njit, shepperd
        _shepperd = shepperd
        _quats = njit(_quats)
        _relative_poses = njit(_relative_poses)
        _compiled_done = True


_compiled_done = False


def quats_from_matrices(m: np.ndarray) -> np.ndarray:
    """(n,3,3) rotations -> (n,4) quaternions (x, y, z, w), w >= 0, unit.

    Shepperd's closed form, compiled: scipy's Rotation.from_matrix validates and orthogonalises
    and costs about 40 us a call, too much for every link at every log tick.
    """
    _compiled()
    m = np.ascontiguousarray(m, dtype=float)
    q = np.empty((len(m), 4))
    _quats(m, q)
    return q


def relative_poses(parents: np.ndarray, children: np.ndarray) -> np.ndarray:
    """(n,7): translation and quaternion (x, y, z, w), w >= 0, of parents[i]^-1 children[i] for
    rigid (n,4,4) transforms (what /tf carries)."""
    _compiled()
    out = np.empty((len(parents), 7))
    _relative_poses(np.ascontiguousarray(parents, dtype=float), np.ascontiguousarray(children, dtype=float), out)
    return out


class _Cdr:
    """Little-endian XCDR1 payload writer for the few ROS 2 types logged at the log rate.

    mcap-ros2-support's generic encoder costs about 1 ms per log tick for our topics; these
    direct encoders do the same bytes in a fraction of that. Every message written is decoded by
    mcap_ros2.decoder in tests/test_record.py, so the layout is checked against the reference.
    Alignment counts from the end of the 4-byte encapsulation header, as CDR requires.
    `holes` records where the stamps and float64 runs went: a topic's later messages differ only
    there (constant frame ids, names and lengths), so `_Fill` rewrites just those bytes in a
    reused copy of the first payload.
    """
    __slots__ = ("b", "holes", "stamps")

    def __init__(self) -> None:
        self.b = bytearray(b"\x00\x01\x00\x00")
        self.holes: list[tuple[int, int]] = []
        self.stamps: set[int] = set()       # indices into holes that are stamps

    def _align(self, n: int) -> None:
        pad = -(len(self.b) - 4) % n
        if pad:
            self.b += bytes(pad)

    def u8(self, v: int) -> None:
        self.b.append(v & 0xFF)

    def u32(self, v: int) -> None:
        self._align(4)
        self.b += _U32.pack(v)

    def string(self, s: str) -> None:
        e = s.encode()
        self.u32(len(e) + 1)
        self.b += e + b"\x00"

    def strings(self, items: Sequence[str]) -> None:
        self.u32(len(items))
        for s in items:
            self.string(s)

    def f64(self, values) -> None:
        """Fixed-size float64 run (a struct's fields or a float64[N] array)."""
        self._align(8)
        data = np.asarray(values, dtype="<f8").tobytes()
        self.holes.append((len(self.b), len(data)))
        self.b += data

    def f64_seq(self, values) -> None:
        self.u32(len(values))
        if len(values):
            self.f64(values)

    def stamp(self, stamp: tuple[int, int]) -> None:
        self._align(4)
        self.stamps.add(len(self.holes))
        self.holes.append((len(self.b), 8))
        self.b += _TIME.pack(*stamp)

    def header(self, stamp: tuple[int, int], frame_id: str) -> None:
        self.stamp(stamp)
        self.string(frame_id)

    def bytes_seq(self, data: bytes) -> None:
        self.u32(len(data))
        self.b += data


class _Fill:
    """Stands in for _Cdr once a topic's first message has fixed its layout: the same builder
    calls write only the variable bytes (stamps, float64 runs), in the same order, straight into
    the topic's payload buffer (float64 runs through numpy views of it)."""
    __slots__ = ("buf", "slots", "i", "topic")

    def __init__(self, topic: str, buf: bytearray, slots: list) -> None:
        self.topic, self.buf, self.slots, self.i = topic, buf, slots, 0

    def _next(self):
        if self.i >= len(self.slots):
            raise RuntimeError(f"MCAP {self.topic}: message layout changed (more fields than "
                               f"the {len(self.slots)} of its first message)")
        slot = self.slots[self.i]
        self.i += 1
        return slot

    def stamp(self, stamp: tuple[int, int]) -> None:
        _TIME.pack_into(self.buf, self._next(), *stamp)

    def header(self, stamp: tuple[int, int], frame_id: str) -> None:
        _TIME.pack_into(self.buf, self._next(), *stamp)

    def f64(self, values) -> None:
        """A 1-D run of floats (sequence or array) into its view."""
        view = self._next()
        if len(values) != len(view):    # numpy would broadcast a wrong size silently
            raise RuntimeError(f"MCAP {self.topic}: a field changed size ({len(values)} values, "
                               f"expected {len(view)})")
        view[:] = values

    def f64_seq(self, values) -> None:
        if len(values):
            self.f64(values)

    def u8(self, v) -> None:
        pass

    u32 = string = strings = u8


_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
WORLD_FRAME = "world"
_ZERO36 = np.zeros(36)
_IDENTITY9 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def _transforms(c: _Cdr, stamp, items: Sequence[tuple[str, str, np.ndarray | None, np.ndarray]]) -> None:
    """tf2_msgs/TFMessage body: items of (parent frame, child frame, parent pose (4,4) or None
    for the identity, child pose (4,4)); each transform is parent^-1 child (one compiled call)."""
    c.u32(len(items))
    if not items:
        return
    rows = relative_poses(np.array([_EYE4 if p is None else p for _, _, p, _ in items]),
                          np.array([m for _, _, _, m in items]))
    for (parent, child, _, _), row in zip(items, rows):
        c.header(stamp, parent)
        c.string(child)
        c.f64(row)


_EYE4 = np.eye(4)


# --------------------------------------------------------------------------------------------
# Recorder
# --------------------------------------------------------------------------------------------
MCAP_CHUNK_SIZE = 1 << 20   # uncompressed bytes per MCAP chunk (mcap's default)


def _open_output(path: Path, mode: str):
    """The file a Recorder writes: log.csv as text ("w"), log.mcap unbuffered ("wb", so that
    `_Tracked` knows what reached the file). Tests replace it to fill the disk."""
    if mode == "w":
        return open(path, "w", newline="")
    return open(path, "wb", buffering=0)


def _mcap_closing() -> bytes:
    """DataEnd + Footer without a summary + the magic (50 bytes): what turns an MCAP cut after a
    complete record into a valid file (readers then scan its chunks in order)."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import DataEnd, Footer
    from mcap.writer import MCAP0_MAGIC
    b = RecordBuilder()
    DataEnd(data_section_crc=0).write(b)
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(b)
    return bytes(b.end()) + MCAP0_MAGIC


class _Tracked:
    """The MCAP writer's stream: writes every byte it is given (a short write is continued) and
    keeps `good`, the offset after the last write that completed. mcap writes whole records per
    call, so after a failed write (disk full) `cut()` drops the partial record: the MCAP then reads
    up to its last complete chunk."""

    def __init__(self, raw):
        self.raw, self.pos, self.good = raw, 0, 0

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        done = 0
        while done < len(view):
            n = self.raw.write(view[done:])
            if not n:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            done += n
            self.pos += n
        self.good = self.pos
        return done

    def tell(self) -> int:
        return self.pos

    def cut(self) -> None:
        """Truncate to `good` (that frees the partial record's space), then close the file with
        `_mcap_closing()` when it fits; when it does not, the file ends at its last complete
        record (a streaming reader, mcap's NonSeekingReader, still reads every chunk)."""
        self.raw.truncate(self.good)
        self.raw.seek(self.good)
        self.pos = self.good
        try:
            self.write(_mcap_closing())
        except OSError:
            self.raw.truncate(self.good)

    def flush(self) -> None:
        pass   # unbuffered: every write went to the file

    def close(self) -> None:
        self.raw.close()


def _cut_after_last_newline(path: Path, block: int = 1 << 16) -> None:
    """Truncate `path` just after its last newline (drops a partly written CSV row; truncating
    needs no free space)."""
    with open(path, "r+b") as f:
        end = f.seek(0, os.SEEK_END)
        pos = end
        while pos > 0:
            start = max(0, pos - block)
            f.seek(start)
            k = f.read(pos - start).rfind(b"\n")
            if k >= 0:
                f.truncate(start + k + 1)
                return
            pos = start
        f.truncate(0)


class Recorder:
    """Writes log.csv and log.mcap into `outdir` as samples come; `close()` flushes both and is
    safe twice (an interrupted run keeps a complete CSV and a finalized MCAP).

    A write that fails (disk full, ...) raises OutputError naming the file, after keeping what is
    complete: log.csv cut to its last complete row, log.mcap cut to its last complete chunk and,
    when its 50 bytes fit, closed by a footer without summary (not finalized: the index and the
    chunk being filled may need space that is not there). The recorder is then closed (`failed`)."""

    def __init__(self, outdir: str | Path, layouts: Sequence[EntityLayout], *, mcap: bool = True):
        self.outdir = Path(outdir)
        self.layouts = list(layouts)
        self.columns = csv_columns(self.layouts)
        self.rows = 0
        self.failed = False
        self._csv = self._mcap_file = self._mcap = None
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._templates: dict[str, _Fill] = {}   # topic -> its reused payload and slots
        self._static_tf: list = []
        with self._guard(self.outdir):
            self.outdir.mkdir(parents=True, exist_ok=True)
        with self._guard(self.csv_path):
            self._csv = _open_output(self.csv_path, "w")
            self._csv.write(",".join(self.columns) + "\n")
        if mcap:
            from mcap.writer import Writer
            from mcap.well_known import Profile
            with self._guard(self.mcap_path):
                self._mcap_file = _Tracked(_open_output(self.mcap_path, "wb"))
                self._mcap = Writer(self._mcap_file, chunk_size=MCAP_CHUNK_SIZE)
                self._mcap.start(profile=Profile.ROS2, library="uwscene")
            relative_poses(_EYE4[None], _EYE4[None])   # load the compiled kernels now, not at row 0
            with self._guard(self.mcap_path):
                for lay in self.layouts:
                    if lay.robot_description:
                        c = _Cdr()
                        c.string(lay.robot_description)
                        self._put(f"/{lay.name}/robot_description", "std_msgs/String", c, 0)

    @property
    def csv_path(self) -> Path:
        return self.outdir / "log.csv"

    @property
    def mcap_path(self) -> Path:
        return self.outdir / "log.mcap"

    @contextmanager
    def _guard(self, path: Path):
        """An OSError inside the block: keep what is complete (see the class), raise OutputError."""
        try:
            yield
        except OSError as exc:
            self._salvage()
            raise OutputError(path, os_reason(exc)) from exc

    def _salvage(self) -> None:
        """Close both files without finalizing; cut each back to its last complete unit."""
        self.failed = True
        csv_file, self._csv = self._csv, None
        if csv_file is not None:
            try:
                csv_file.close()        # flushes what it can; the descriptor is closed either way
            except OSError:
                pass
            with suppress(OSError):
                _cut_after_last_newline(self.csv_path)
        mcap_file, self._mcap_file, self._mcap = self._mcap_file, None, None
        if mcap_file is not None:
            with suppress(OSError):
                mcap_file.cut()
            with suppress(OSError):
                mcap_file.close()

    def _new(self, topic: str):
        """The encoder for the next message on `topic`: a _Cdr the first time, then its _Fill."""
        f = self._templates.get(topic)
        if f is None:
            return _Cdr()
        f.i = 0
        return f

    def _put(self, topic: str, datatype: str, c, ns: int) -> None:
        """Write the message encoded in `c` (a _Cdr or a _Fill) on `topic` at `ns` (sim time, ns)."""
        if isinstance(c, _Fill):
            if c.i != len(c.slots):
                raise RuntimeError(f"MCAP {topic}: message layout changed ({c.i} fields, expected {len(c.slots)})")
            payload = c.buf      # mcap copies it into the chunk at once: the buffer is reused
        else:
            payload = bytes(c.b)
            if topic not in self._templates:
                buf = bytearray(payload)
                # stamps (8 bytes) are packed in place; float64 runs are numpy views of the buffer
                slots = [start if (n == 8 and k in c.stamps) else
                         np.frombuffer(buf, dtype="<f8", count=n // 8, offset=start)
                         for k, (start, n) in enumerate(c.holes)]
                self._templates[topic] = _Fill(topic, buf, slots)
        ch = self._channels.get(topic)
        if ch is None:
            sid = self._schemas.get(datatype)
            if sid is None:
                sid = self._schemas[datatype] = self._mcap.register_schema(
                    ros_type(datatype), "ros2msg", msgdef(datatype).encode())
            ch = self._channels[topic] = self._mcap.register_channel(topic, "cdr", sid)
        self._mcap.add_message(ch, log_time=ns, data=payload, publish_time=ns)

    def add_static_transforms(self, transforms: list[tuple[str, str, np.ndarray]]) -> None:
        """(parent_frame, child_frame, (4,4)) published with the first row on /tf_static."""
        self._static_tf.extend(transforms)

    def write(self, sample: Sample) -> None:
        """One log row and its MCAP messages."""
        if self.failed:
            raise RuntimeError("the recorder failed on an earlier write and is closed")
        with self._guard(self.csv_path):
            self._csv.write(_csv_row(sample, self.layouts))
        if self._mcap is not None:
            with self._guard(self.mcap_path):
                self._write_mcap(sample)
        self.rows += 1

    def _write_mcap(self, sample: Sample) -> None:
        ns = int(round(sample.t * 1e9))
        st = divmod(ns, 1_000_000_000)
        tf, static = [], []
        for lay, s in zip(self.layouts, sample.entities):
            n = lay.name
            root = f"{n}/{lay.root_link}"
            c = self._new(f"/{n}/state")  # nav_msgs/Odometry
            c.header(st, WORLD_FRAME)
            c.string(root)
            c.f64(np.concatenate((s.position, s.quaternion_xyzw, _ZERO36, s.v_body, s.w_body, _ZERO36)))
            self._put(f"/{n}/state", "nav_msgs/Odometry", c, ns)
            c = self._new(f"/{n}/joint_states")  # sensor_msgs/JointState
            c.header(st, "")
            c.strings(lay.joints)
            c.f64_seq(s.q)
            c.f64_seq(s.qd)
            c.f64_seq(s.effort)
            self._put(f"/{n}/joint_states", "sensor_msgs/JointState", c, ns)
            if lay.controlled:
                c = self._new(f"/{n}/thruster_use")  # std_msgs/Float64MultiArray
                c.u32(1)
                c.string("thrusters")
                c.u32(len(lay.thrusters))
                c.u32(1)
                c.u32(0)
                c.f64_seq(s.thruster_load)
                self._put(f"/{n}/thruster_use", "std_msgs/Float64MultiArray", c, ns)
                c = self._new(f"/{n}/body_position_setpoint")  # geometry_msgs/PoseStamped
                c.header(st, WORLD_FRAME)
                c.f64(np.concatenate((s.setpoint[:3], quat_from_rpy(s.setpoint[3:]))))
                self._put(f"/{n}/body_position_setpoint", "geometry_msgs/PoseStamped", c, ns)
                c = self._new(f"/{n}/body_velocity_setpoint")  # geometry_msgs/TwistStamped
                c.header(st, root)
                c.f64(s.velocity_setpoint)
                self._put(f"/{n}/body_velocity_setpoint", "geometry_msgs/TwistStamped", c, ns)
                c = self._new(f"/{n}/body_command")  # geometry_msgs/WrenchStamped
                c.header(st, root)
                c.f64(s.body_command)
                self._put(f"/{n}/body_command", "geometry_msgs/WrenchStamped", c, ns)
                if lay.joints:
                    c = self._new(f"/{n}/joint_command")  # sensor_msgs/JointState (commands)
                    c.header(st, "")
                    c.strings(lay.joints)
                    c.f64_seq(s.joint_setpoint)
                    c.f64_seq(())
                    c.f64_seq(s.joint_command)
                    self._put(f"/{n}/joint_command", "sensor_msgs/JointState", c, ns)
            poses = s.link_poses
            tf.append((WORLD_FRAME, root, None, poses[lay.root_link]))
            for parent, child, fixed in lay.tf_edges:
                if parent in poses and child in poses and (not fixed or self.rows == 0):
                    (static if fixed else tf).append((f"{n}/{parent}", f"{n}/{child}", poses[parent],
                                                      poses[child]))
        if self.rows == 0:
            c = self._new("/tf_static")
            _transforms(c, st, static + [(p, ch, None, m) for p, ch, m in self._static_tf])
            self._put("/tf_static", "tf2_msgs/TFMessage", c, ns)
        c = self._new("/tf")
        _transforms(c, st, tf)
        self._put("/tf", "tf2_msgs/TFMessage", c, ns)
        c = self._new("/gazebo/current")  # geometry_msgs/Vector3Stamped
        c.header(st, WORLD_FRAME)
        c.f64(sample.current)
        self._put("/gazebo/current", "geometry_msgs/Vector3Stamped", c, ns)
        c = self._new("/clock")  # rosgraph_msgs/Clock
        c.stamp(st)
        self._put("/clock", "rosgraph_msgs/Clock", c, ns)

    def write_camera(self, image_topic: str, info_topic: str, t: float, image: np.ndarray,
                     k: Sequence[float], p: Sequence[float], frame_id: str,
                     d: Sequence[float] = (0.0,) * 5) -> None:
        """sensor_msgs/Image on `image_topic` (rgb8 (h,w,3) or mono8 (h,w), top row first) and
        sensor_msgs/CameraInfo on `info_topic` (K (9,), P (12,), D plumb_bob; optical frame)."""
        if self._mcap is None:
            return
        with self._guard(self.mcap_path):
            self._write_camera(image_topic, info_topic, t, image, k, p, frame_id, d)

    def _write_camera(self, image_topic, info_topic, t, image, k, p, frame_id, d) -> None:
        ns = int(round(t * 1e9))
        st = divmod(ns, 1_000_000_000)
        h, w = image.shape[:2]
        enc, ch = ("rgb8", 3) if image.ndim == 3 else ("mono8", 1)
        c = _Cdr()
        c.header(st, frame_id)
        c.u32(h)
        c.u32(w)
        c.string(enc)
        c.u8(0)
        c.u32(w * ch)
        c.bytes_seq(np.ascontiguousarray(image, dtype=np.uint8).tobytes())
        self._put(image_topic, "sensor_msgs/Image", c, ns)
        c = _Cdr()
        c.header(st, frame_id)
        c.u32(h)
        c.u32(w)
        c.string("plumb_bob")
        c.f64_seq(d)
        c.f64(np.concatenate((np.asarray(k, float), _IDENTITY9, np.asarray(p, float))))
        c.u32(0)
        c.u32(0)
        for _ in range(4):
            c.u32(0)
        c.u8(0)
        self._put(info_topic, "sensor_msgs/CameraInfo", c, ns)

    def close(self) -> None:
        """Flush and close the CSV and finalize the MCAP (summary, index). Safe twice."""
        if self._csv is not None:
            with self._guard(self.csv_path):
                self._csv.close()
            self._csv = None
        if self._mcap is not None:
            with self._guard(self.mcap_path):
                self._mcap.finish()
                self._mcap_file.close()
            self._mcap = self._mcap_file = None

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# --------------------------------------------------------------------------------------------
# run.json
# --------------------------------------------------------------------------------------------
RUN_JSON_KEYS = ("scene", "scenario", "seed", "steps", "sim_time", "wall_time", "real_time_factor",
                 "interrupted", "warnings", "versions")


# beyond pyproject's runtime requirements: transitive packages that shape the numbers
_TRANSITIVE = ("llvmlite",)


def versions(extra: tuple[str, ...] = ()) -> dict:
    """Installed versions of uwscene, every runtime requirement it declares, llvmlite, and `extra`
    (e.g. ("ray",) in a sweep): None for a package that is not installed."""
    import re
    from importlib import metadata
    names = ["uwscene"]
    try:
        reqs = metadata.requires("uwscene") or []
    except metadata.PackageNotFoundError:  # running from a source tree without an install
        reqs = []
    for req in reqs:
        if "extra ==" not in req:  # optional-dependency groups (dev, sweep) are not runtime
            names.append(re.match(r"[A-Za-z0-9_.-]+", req).group(0))
    out = {}
    for pkg in dict.fromkeys([*names, *_TRANSITIVE, *extra]):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def write_run_json(path: str | Path, *, scene: str, scenario: str | None, seed: int, steps: int,
                   sim_time: float, wall_time: float, interrupted: bool, warnings: list[str],
                   extra: dict | None = None) -> dict:
    """Write run.json with the keys of docs/cli.md, section 4 (plus `extra`, e.g. an `error` on exit 3)."""
    data = {"scene": scene, "scenario": scenario, "seed": seed, "steps": steps, "sim_time": sim_time,
            "wall_time": wall_time, "real_time_factor": (sim_time / wall_time) if wall_time > 0 else None,
            "interrupted": interrupted, "warnings": list(warnings),
            "versions": versions(("ray",) if "ray" in sys.modules else ())}  # a Ray worker: a sweep
    data.update(extra or {})
    with writing(path):
        Path(path).write_text(json.dumps(data, indent=2) + "\n")
    return data


# --------------------------------------------------------------------------------------------
# Reading log.csv back (tests, plots)
# --------------------------------------------------------------------------------------------
def read_log(path: str | Path) -> dict[str, np.ndarray]:
    """log.csv -> {column: (rows,) float array}."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        data = np.array([[float(x) for x in row] for row in reader], dtype=float).reshape(-1, len(header))
    return {name: data[:, i] for i, name in enumerate(header)}


# --------------------------------------------------------------------------------------------
# Plots: the paper's figures 6 to 8
# --------------------------------------------------------------------------------------------
def write_plots(csv_path: str | Path, plots_dir: str | Path, layouts: Sequence[EntityLayout],
                key_iterations: Sequence[int] = ()) -> list[Path]:
    """Per controlled vehicle: E_position.png (fig. 6a), E_orientation_error.png (fig. 6b, deg),
    E_thruster_load.png (fig. 7, %), E_joints.png (fig. 8); x axis in log iterations, key
    iterations as vertical dotted lines. Returns the files written."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = read_log(csv_path)
    it = log["iteration"]
    out = Path(plots_dir)
    with writing(out):
        out.mkdir(parents=True, exist_ok=True)
    written = []

    def finish(fig, ax, name, ylabel, title):
        for k in key_iterations:
            ax.axvline(k, color="0.4", linestyle=":", linewidth=1)
        ax.set_xlabel("iteration (log rate)")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        path = out / name
        try:
            with writing(path):
                fig.savefig(path, dpi=100)
        finally:
            plt.close(fig)
        written.append(path)

    for lay in layouts:
        if not lay.controlled and not lay.joints:
            continue
        n = lay.name
        if lay.controlled:
            fig, ax = plt.subplots(figsize=(8, 4))
            for a, c in zip(("x", "y", "z"), ("tab:blue", "tab:green", "tab:red")):
                ax.plot(it, log[f"{n}.{a}"], color=c, label=a)
                ax.plot(it, log[f"{n}.sp.{a}"], color=c, linestyle=":", label=f"{a} setpoint")
            finish(fig, ax, f"{n}_position.png", "position (m, scene frame)",
                   f"{n}: body position (plain) and setpoint (dotted)")
            fig, ax = plt.subplots(figsize=(8, 4))
            for a, c in zip(("roll", "pitch", "yaw"), ("magenta", "cyan", "gold")):
                err = log[f"{n}.err.{a}"]
                if np.isnan(err).all() and a == "roll":
                    # an uncontrollable roll has no error: show its angle from upright (the keel's work)
                    ax.plot(it, np.degrees(log[f"{n}.roll"]), color=c, linestyle="--",
                            label="roll (uncontrolled, measured)")
                else:
                    ax.plot(it, np.degrees(err), color=c, label=a)
            finish(fig, ax, f"{n}_orientation_error.png", "orientation error (deg)",
                   f"{n}: body orientation error")
            if lay.thrusters:
                fig, ax = plt.subplots(figsize=(8, 4))
                for tname in lay.thrusters:
                    ax.plot(it, log[f"{n}.thruster.{tname}.load"], label=tname)
                finish(fig, ax, f"{n}_thruster_load.png", "thruster load (%)", f"{n}: thruster load")
        if lay.joints:
            fig, ax = plt.subplots(figsize=(8, 4))
            colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
            for i, j in enumerate(lay.joints):
                c = colors[i % len(colors)]
                ax.plot(it, log[f"{n}.joint.{j}.pos"], color=c, label=j)
                ax.plot(it, log[f"{n}.joint.{j}.sp"], color=c, linestyle=":")
            finish(fig, ax, f"{n}_joints.png", "joint position (rad)",
                   f"{n}: joint positions (plain) and setpoints (dotted)")
    return written


# --------------------------------------------------------------------------------------------
# Frames: PNG per image + H.264 MP4 per camera
# --------------------------------------------------------------------------------------------
class FrameWriter:
    """frames/CAMERA/000000.png ... and frames/CAMERA.mp4 (H.264, yuv420p, PyAV) for one camera."""

    def __init__(self, frames_dir: str | Path, camera: str, rate: float):
        self.dir = Path(frames_dir) / camera
        with writing(self.dir):
            self.dir.mkdir(parents=True, exist_ok=True)
        self.mp4 = Path(frames_dir) / f"{camera}.mp4"
        self.rate = rate
        self.count = 0
        self._container = self._stream = None

    def write(self, image: np.ndarray) -> None:
        """image: (h, w, 3) uint8 RGB or (h, w) uint8 grey, top row first."""
        import cv2
        rgb = image if image.ndim == 3 else np.repeat(image[:, :, None], 3, axis=2)
        png = self.dir / f"{self.count:06d}.png"
        # imencode + write, not imwrite: imwrite only returns False, the OS's reason is lost
        ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        if not ok:
            raise OutputError(png, "OpenCV could not encode the frame as PNG")
        with writing(png):
            png.write_bytes(buf)
        with writing(self.mp4):
            self._encode(rgb)
        self.count += 1

    def _encode(self, rgb: np.ndarray) -> None:
        import av
        if self._container is None:
            from fractions import Fraction
            self._container = av.open(str(self.mp4), mode="w")
            self._stream = self._container.add_stream("libx264", rate=Fraction(self.rate).limit_denominator(1000))
            h, w = rgb.shape[:2]
            # yuv420p needs even sizes: pad by one row/column when odd
            self._pad = (h % 2, w % 2)
            self._stream.width, self._stream.height = w + self._pad[1], h + self._pad[0]
            self._stream.pix_fmt = "yuv420p"
        if any(self._pad):
            rgb = np.pad(rgb, ((0, self._pad[0]), (0, self._pad[1]), (0, 0)), mode="edge")
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        for packet in self._stream.encode(frame):
            self._container.mux(packet)

    def close(self) -> None:
        if self._container is not None:
            container, self._container = self._container, None
            with writing(self.mp4):
                try:
                    for packet in self._stream.encode():
                        container.mux(packet)
                finally:
                    container.close()
