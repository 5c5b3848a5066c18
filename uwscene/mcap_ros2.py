"""log.mcap: a run's samples as ROS 2 messages (CDR in MCAP, profile ros2), on freefloating's topics.

`McapLog` writes what `uwscene.record.Recorder` hands it: per log tick a `record.Sample` (read by
attribute; the layouts are fixed for the run), and camera images at the camera rate. The CDR
encoder is written by hand (`_Cdr` says why) and tested against mcap-ros2-support's decoder.
This module imports mcap and numba (the /tf pose kernels), not DART or OpenGL: record imports
it only when a run writes log.mcap.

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
  the topics of the scene's sensor rosInterfaces (ImuToROSImu, PressureSensorToROS, GPSSensorToROS,
  DVLSensorToROS, ForceSensorROS, contactSensorToROS): UWSim's types at the sensor's rate, one
  message per sample, header frame_id = the sensor frame 'E/S' (in /tf_static), fields = the
  E.sensor.S.* columns (docs/sensors.md, section 3): write_sensor; RangeSensorToROSRange
  (sensor_msgs/Range) and multibeamSensorToLaserScan (sensor_msgs/LaserScan, MCAP only) likewise;
  RangeImageSensorToROSImage: sensor_msgs/Image 32FC1 + CameraInfo at its rate (docs/sensors.md,
  section 7): write_camera
Not in the MCAP: E.err.* and E.L.contacts (no freefloating topic carries them).
"""
from __future__ import annotations

import errno
import functools
import os
import struct
from contextlib import suppress
from pathlib import Path
from typing import Sequence

import numpy as np

from mcap.data_stream import RecordBuilder
from mcap.records import DataEnd, Footer
from mcap.well_known import Profile
from mcap.writer import MCAP0_MAGIC, Writer

from uwscene.kernels import relative_poses, rpy_to_quat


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
# The sensors' types (uwscene/sensors.py): sensor_msgs from the ROS 2 interfaces;
# underwater_sensor_msgs (UWSim's package, BSD) written from its .msg files as ROS 2 msgdefs
_SENSOR_MSG = {
    "std_msgs/Bool": "bool data",
    "sensor_msgs/Imu": "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"
                       "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n"
                       "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n"
                       "float64[9] linear_acceleration_covariance",
    "sensor_msgs/FluidPressure": "std_msgs/Header header\nfloat64 fluid_pressure\nfloat64 variance",
    "sensor_msgs/NavSatStatus": "int8 status\nuint16 service",
    "sensor_msgs/NavSatFix": "std_msgs/Header header\nsensor_msgs/NavSatStatus status\nfloat64 latitude\n"
                             "float64 longitude\nfloat64 altitude\nfloat64[9] position_covariance\n"
                             "uint8 position_covariance_type",
    "underwater_sensor_msgs/Pressure": "std_msgs/Header header\nfloat32 pressure",
    "underwater_sensor_msgs/DVL": "std_msgs/Header header\nstring header_dvl\nstring date\n" + "".join(
        f"{t} {n}\n" for t, n in (
            *(("float64", n) for n in ("salinity", "temperature", "depth", "sound_speed")), ("int32", "test"),
            *((t, f"{p}_{a}") for p, axes in (("wi", "x_axis y_axis z_axis error"), ("bi", "x_axis y_axis z_axis error"),
                                              ("ws", "transverse longitudinal normal"),
                                              ("bs", "transverse longitudinal normal"),
                                              ("we", "east north upwards"), ("be", "east north upwards"))
              for t, a in [*(("float64", a) for a in axes.split()), ("string", "status")]),
            *(("float64", f"{p}_{a}") for p in ("wd", "bd") for a in ("east", "north", "upwards", "range", "time")),
        )) + "string raw_data",
}
_MSG.update(_SENSOR_MSG)
# the ray-cast sensors' types (uwscene/ray_sensors.py), from the ROS 2 sensor_msgs interfaces
_MSG.update({
    "sensor_msgs/Range": "std_msgs/Header header\nuint8 radiation_type\nfloat32 field_of_view\n"
                         "float32 min_range\nfloat32 max_range\nfloat32 range",
    "sensor_msgs/LaserScan": "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\n"
                             "float32 angle_increment\nfloat32 time_increment\nfloat32 scan_time\n"
                             "float32 range_min\nfloat32 range_max\nfloat32[] ranges\nfloat32[] intensities",
})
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
# CDR encoding
# --------------------------------------------------------------------------------------------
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

    def prim(self, code: str, value) -> None:
        """One primitive of struct format `code` ('<b', '<H', '<i', '<f', '<d', ...), aligned to its size."""
        st = _PRIM_STRUCTS[code]
        self._align(st.size)
        self.b += st.pack(value)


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


# ROS 2 primitive -> struct format (CDR: little endian, each aligned to its size)
_PRIMS = {"bool": "<?", "byte": "<B", "char": "<B", "uint8": "<B", "int8": "<b", "uint16": "<H",
          "int16": "<h", "uint32": "<I", "int32": "<i", "uint64": "<Q", "int64": "<q", "float32": "<f",
          "float64": "<d"}
_PRIM_STRUCTS = {c: struct.Struct(c) for c in set(_PRIMS.values())}
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
WORLD_FRAME = "world"
_ZERO36 = np.zeros(36)
_IDENTITY9 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


@functools.lru_cache(maxsize=None)
def _fields(datatype: str) -> list[tuple[str, int | None, str]]:
    """(type, array length (-1: unbounded sequence, None: scalar), name) of each field of `datatype`."""
    out = []
    for line in _MSG[datatype].splitlines():
        ftype, name = line.split()[:2]
        n = None
        if "[" in ftype:
            ftype, _, rest = ftype.partition("[")
            n = int(rest[:-1]) if rest[:-1] else -1
        out.append((ftype, n, name))
    return out


def _encode(c: _Cdr, datatype: str, msg, stamp: tuple[int, int], frame_id: str) -> None:
    """Any message of _MSG, generically from its msgdef (the sensors' types, at sensor rates):
    `msg` is a dict of field values, or for a struct a flat sequence in field order; a missing
    field is its zero (0, '', zeros, an empty sequence); every std_msgs/Header gets (stamp,
    frame_id)."""
    fields = _fields(datatype)
    if not isinstance(msg, dict):
        msg = dict(zip((f[2] for f in fields), msg if msg is not None else ()))
    run: list = []          # consecutive float64 scalars: contiguous in CDR, packed as one run
    for ftype, n, name in fields:
        v = msg.get(name)
        if ftype == "float64" and n is None:
            run.append(0.0 if v is None else v)
            continue
        if run:
            c.f64(run)
            run = []
        if ftype == "std_msgs/Header":
            c.header(stamp, frame_id)
        elif ftype == "string":
            if n is None:
                c.string("" if v is None else str(v))
            else:
                c.strings(list(v or ()))
        elif ftype in _PRIMS:
            code = _PRIMS[ftype]
            if n is None:
                c.prim(code, 0 if v is None else v)
                continue
            vals = list(v) if v is not None else ([0] * n if n > 0 else [])
            if n > 0 and len(vals) != n:
                raise ValueError(f"{datatype}.{name}: {len(vals)} values (expected {n})")
            if n < 0:
                c.u32(len(vals))
            if vals:   # one aligned pack for the whole array (a 121-beam LaserScan: 121 values)
                c._align(_PRIM_STRUCTS[code].size)
                c.b += struct.pack(f"<{len(vals)}{code[1:]}", *vals)
        else:                                  # a nested message
            items = list(v) if (n is not None and v is not None) else ([None] * max(n or 0, 0) if n else [v])
            if n is not None and n < 0:
                c.u32(len(items))
            for item in items:
                _encode(c, ftype, item, stamp, frame_id)
    if run:
        c.f64(run)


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
# Writing log.mcap (disk full: cut back to the last complete chunk)
# --------------------------------------------------------------------------------------------
MCAP_CHUNK_SIZE = 1 << 20   # uncompressed bytes per MCAP chunk (mcap's default); a hook, as open_mcap


def open_mcap(path: Path):
    """log.mcap opened unbuffered, so that `_Tracked` knows what reached the file. A hook:
    tests replace it (and MCAP_CHUNK_SIZE) to fill the disk after a few chunks."""
    return open(path, "wb", buffering=0)


def _mcap_closing() -> bytes:
    """DataEnd + Footer without a summary + the magic (50 bytes): what turns an MCAP cut after a
    complete record into a valid file (readers then scan its chunks in order)."""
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


class McapLog:
    """log.mcap at `path`: the messages of the module docstring for the entities of `layouts`
    (record.EntityLayout), in chunks of MCAP_CHUNK_SIZE bytes. `start()` writes the header and
    the robot descriptions, `write(sample)` one log row's messages, `close()` finalizes the file
    (summary, index) and is safe twice.

    The file is written unbuffered through `_Tracked`, which knows what reached it: after a write
    that failed (disk full, ...), `salvage()` cuts it back to its last complete chunk and, when
    its 50 bytes fit, closes it by a footer without summary (not finalized: the index and the
    chunk being filled may need space that is not there)."""

    def __init__(self, path: str | Path, layouts: Sequence) -> None:
        self.path = Path(path)
        self.layouts = list(layouts)
        self.rows = 0
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._templates: dict[str, _Fill] = {}   # topic -> its reused payload and slots
        self._static_tf: list = []
        self._listeners: list = []     # add_listener: the live view's tap
        self._early: list = []         # messages before the first row, for a listener added later
        self._file = _Tracked(open_mcap(self.path))
        self._writer = Writer(self._file, chunk_size=MCAP_CHUNK_SIZE)

    def start(self) -> None:
        """The MCAP header and each layout's /E/robot_description."""
        self._writer.start(profile=Profile.ROS2, library="uwscene")
        relative_poses(_EYE4[None], _EYE4[None])   # load the compiled kernels now, not at row 0
        for lay in self.layouts:
            if lay.robot_description:
                c = _Cdr()
                c.string(lay.robot_description)
                self._put(f"/{lay.name}/robot_description", "std_msgs/String", c, 0)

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
                sid = self._schemas[datatype] = self._writer.register_schema(
                    ros_type(datatype), "ros2msg", msgdef(datatype).encode())
            ch = self._channels[topic] = self._writer.register_channel(topic, "cdr", sid)
        self._writer.add_message(ch, log_time=ns, data=payload, publish_time=ns)
        if self.rows == 0:
            self._early.append((topic, datatype, bytes(payload), ns))
        for fn in self._listeners:
            fn(topic, datatype, payload, ns)

    def add_listener(self, fn) -> None:
        """Call fn(topic, datatype, payload, ns) after each message is written, on the writer's
        thread (uwscene.live serves them): `payload` is the CDR bytes, a buffer valid only during
        the call; datatype 'pkg/Name' (ros_type, msgdef give its schema). What was written before
        the first row (the robot descriptions, /tf_static) is handed to it at once."""
        for m in self._early:
            fn(*m)
        self._listeners.append(fn)

    def write_string(self, topic: str, text: str, t: float) -> None:
        """One std_msgs/String on `topic` at sim time t (s): e.g. the live view's commands."""
        c = _Cdr()
        c.string(text)
        self._put(topic, "std_msgs/String", c, int(round(t * 1e9)))

    def add_static_transforms(self, transforms: list[tuple[str, str, np.ndarray]]) -> None:
        """(parent_frame, child_frame, (4,4)) published with the first row on /tf_static."""
        self._static_tf.extend(transforms)

    def write(self, sample) -> None:
        """The messages of one log row (a record.Sample of this log's layouts)."""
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
                c.f64(np.concatenate((s.setpoint[:3], rpy_to_quat(*s.setpoint[3:]))))  # NaN in, NaN out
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
        self.rows += 1

    def write_camera(self, image_topic: str, info_topic: str, t: float, image: np.ndarray,
                     k: Sequence[float], p: Sequence[float], frame_id: str,
                     d: Sequence[float] = (0.0,) * 5) -> None:
        """sensor_msgs/Image on `image_topic` (rgb8 (h,w,3) or mono8 (h,w) uint8, or 32FC1 (h,w)
        float32 for a range image; top row first) and sensor_msgs/CameraInfo on `info_topic` (K
        (9,), P (12,), D plumb_bob; optical frame)."""
        ns = int(round(t * 1e9))
        st = divmod(ns, 1_000_000_000)
        h, w = image.shape[:2]
        if image.dtype == np.float32:      # a range image: 4 little-endian bytes per pixel
            enc, ch, image = "32FC1", 4, np.ascontiguousarray(image, "<f4").view(np.uint8)
        else:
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

    def write_sensor(self, topic: str, datatype: str, t: float, frame_id: str, msg: dict) -> None:
        """One sensor message (uwscene/sensors.py: Sensor.ros_message) on `topic` at sim time t (s),
        encoded from its msgdef; its header's frame_id is the sensor frame."""
        ns = int(round(t * 1e9))
        c = _Cdr()
        _encode(c, datatype, msg, divmod(ns, 1_000_000_000), frame_id)
        self._put(topic, datatype, c, ns)

    def close(self) -> None:
        """Finalize (summary, index) and close. Safe twice."""
        if self._writer is not None:
            self._writer.finish()
            self._file.close()
            self._writer = self._file = None

    def salvage(self) -> None:
        """After a failed write: close without finalizing, cut back to the last complete chunk
        (see the class). Raises nothing; safe twice."""
        f, self._file, self._writer = self._file, None, None
        if f is not None:
            with suppress(OSError):
                f.cut()
            with suppress(OSError):
                f.close()
