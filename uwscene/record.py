"""Records of a run: what is logged (layouts, samples, log.csv), the Recorder, run.json, read_log.

docs/cli.md, section 4 is the contract. The run loop fills one `Sample` per log tick
(all poses and world velocities in the scene frame, body velocities in the base-link frame) and
hands it to `Recorder.write`, which writes the same numbers to the CSV row and, through
`uwscene.mcap_ros2.McapLog`, to the MCAP messages (its docstring maps each topic to its CSV
columns). Beside this module: plots.py (plots/*.png) and video.py (frames/). Importing it
loads neither mcap nor numba: a Recorder that writes log.mcap imports mcap_ros2.
"""
from __future__ import annotations

import csv
import json
import os
import sys
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from uwscene.conventions import AXES
from uwscene.errors import OutputError, os_reason, writing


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
    sensors: Sequence[float] = ()   # the sensor columns' values (sensor_columns order), latest samples
    extras: tuple = ()              # values of the Recorder's extra_columns (scenario extras), in order


def csv_columns(layouts: Sequence[EntityLayout], extras: Sequence[str] = ()) -> list[str]:
    """log.csv header, in the order of docs/cli.md, section 4; `extras` (scenario extras such as
    servo.error_px) last."""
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
    return cols + list(extras)


def sensor_columns(sensors: Sequence[tuple[str, str, Sequence[str]]]) -> list[str]:
    """`E.sensor.S.FIELD` per field of each (vehicle E, sensor S, fields), after the entity columns
    (docs/sensors.md, section 3)."""
    return [f"{e}.sensor.{s}.{f}" for e, s, fields in sensors for f in fields]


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
    vals += [float(v) for v in sample.sensors]
    vals += [float(x) for x in sample.extras]
    return ",".join(map(repr, vals)) + "\n"


# --------------------------------------------------------------------------------------------
# Recorder
# --------------------------------------------------------------------------------------------
def open_csv(path: Path):
    """log.csv opened for writing text. A hook: tests replace it to fill the disk after a few
    rows."""
    return open(path, "w", newline="")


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
    complete: log.csv cut to its last complete row, log.mcap cut to its last complete chunk
    (`McapLog.salvage`). The recorder is then closed (`failed`). extra_columns: names of the
    CSV columns after the entities' (each Sample's `extras`, in order; not in the MCAP).

    With an `encoder` (uwscene.encoder.Encoder) log.mcap is written by its worker thread (samples
    and images handed over must not change afterwards); its errors surface as OutputError at a
    later write or at the encoder's drain."""

    def __init__(self, outdir: str | Path, layouts: Sequence[EntityLayout], *, mcap: bool = True,
                 sensors: Sequence[tuple[str, str, Sequence[str]]] = (), encoder=None,
                 extra_columns: Sequence[str] = ()):
        self.outdir = Path(outdir)
        self.layouts = list(layouts)
        self.columns = csv_columns(self.layouts) + sensor_columns(sensors) + list(extra_columns)
        self.rows = 0
        self.failed = False
        self._csv = self._mcap = None
        with self._guard(self.outdir):
            self.outdir.mkdir(parents=True, exist_ok=True)
        with self._guard(self.csv_path):
            self._csv = open_csv(self.csv_path)
            self._csv.write(",".join(self.columns) + "\n")
        if mcap:
            from uwscene.mcap_ros2 import McapLog
            with self._guard(self.mcap_path):
                self._mcap = McapLog(self.mcap_path, self.layouts)
                self._mcap.start()
            if encoder is not None:   # an encoder.Encoder: EVERY MCAP call through its FIFO, in order
                self._mcap = encoder.defer(self._mcap, self.mcap_path, on_error=self._mcap.salvage)

    @property
    def csv_path(self) -> Path:
        return self.outdir / "log.csv"

    @property
    def mcap(self):
        """The McapLog being written (None without log.mcap, or once closed)."""
        return self._mcap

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
        mcap, self._mcap = self._mcap, None
        if mcap is not None:
            # on the encoder's worker, after its queued writes, even if the run drops them
            cleanup = getattr(mcap, "cleanup", None)
            cleanup("salvage") if cleanup is not None else mcap.salvage()

    def add_static_transforms(self, transforms: list[tuple[str, str, np.ndarray]]) -> None:
        """(parent_frame, child_frame, (4,4)) published with the first row on /tf_static."""
        if self._mcap is not None:
            self._mcap.add_static_transforms(transforms)

    def write(self, sample: Sample) -> None:
        """One log row and its MCAP messages."""
        if self.failed:
            raise RuntimeError("the recorder failed on an earlier write and is closed")
        with self._guard(self.csv_path):
            self._csv.write(_csv_row(sample, self.layouts))
        if self._mcap is not None:
            with self._guard(self.mcap_path):
                self._mcap.write(sample)
        self.rows += 1

    def write_camera(self, image_topic: str, info_topic: str, t: float, image: np.ndarray,
                     k: Sequence[float], p: Sequence[float], frame_id: str,
                     d: Sequence[float] = (0.0,) * 5) -> None:
        """One camera image and its CameraInfo on log.mcap (none without it): McapLog.write_camera."""
        if self._mcap is None:
            return
        with self._guard(self.mcap_path):
            self._mcap.write_camera(image_topic, info_topic, t, image, k, p, frame_id, d)

    def write_sensor(self, topic: str, datatype: str, t: float, frame_id: str, msg: dict) -> None:
        """One sensor message on log.mcap (none without it): McapLog.write_sensor."""
        if self._mcap is None:
            return
        with self._guard(self.mcap_path):
            self._mcap.write_sensor(topic, datatype, t, frame_id, msg)

    def close(self) -> None:
        """Flush and close the CSV and finalize the MCAP (summary, index). Safe twice."""
        if self._csv is not None:
            with self._guard(self.csv_path):
                self._csv.close()
            self._csv = None
        if self._mcap is not None:
            with self._guard(self.mcap_path):
                self._mcap.close()
            self._mcap = None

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
