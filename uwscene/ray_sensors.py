"""UWSim's ray-cast and rendered sensors: rangeSensor, multibeamSensor, virtualRangeImage.

Pure models (numpy + uwscene.camera): the simulation hands them a ray cast (uwscene.raycast,
`cast(origins, directions, far, near=, exclude=)` in the world frame) or depth images (the
renderer's `render_depth`); they never import the renderer or the physics. `RangeFinder` and
`Multibeam` are uwscene.sensors `Sensor`s (built by `build_ray_sensors`, scheduled, logged and
published by the simulation like the others); range images are cameras of the run loop
(`Simulation.image` serves them, `DepthFrames` writes them with --frames).

Frames (docs/sensors.md, sections 2 and 7): a sensor hangs from its `relativeTo` link
frame at its `position`, turned by its `orientation` (URDF RPY, R = Rz Ry Rx).
- rangeSensor: one ray along the sensor's local +X, up to `range`; `range` when nothing is hit.
- multibeamSensor: beam a (rad) is d = (0, sin a, -cos a) in the sensor frame, a = initAngle +
  k angleIncr (k = 0 .. int(|final - init| / incr)); UWSim renders it with nCams 1-pixel-wide
  depth cameras (one per 120 degrees), each turned about the sensor's X axis to the centre of its
  share of the fan, near plane 0.8 m: a beam sees nothing nearer than 0.8 m along its camera's
  axis, so its ray starts at 0.8 / cos(a - centre). Slant ranges are clamped to `range`.
- virtualRangeImage: z-depth (m) along the camera's axis, float32 (h,w); +inf where nothing is
  hit, -inf nearer than the near plane (UWSim's D == near), as the renderer's depth pass gives it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pathlib import Path

from .camera import CameraSpec, perspective
from .errors import writing
from .frames import axis_rotation, homogeneous, rpy_rotation
from .sensors import DEFAULT_RATE_HZ, FIELDS, MODELS, Sensor, SensorOptions, SensorSample, StateView

#: UWSim's multibeam depth cameras: near plane (m) and far plane as a multiple of `range`
#: (UWSim's src/MultibeamSensor.cpp; docs/sensors.md, section 7).
MULTIBEAM_NEAR = 0.8
MULTIBEAM_FAR_FACTOR = 1.2
#: UWSim splits a fan into one depth camera per this many degrees.
MULTIBEAM_CAMERA_SPAN_DEG = 120.00000001


def sensor_local(sensor) -> np.ndarray:
    """(4,4) sensor frame in its `relativeTo` link frame (URDF RPY order, as UWSim's PAT)."""
    return homogeneous(rpy_rotation(sensor.orientation), np.asarray(sensor.position, float))


def sensor_pose(sensor, link_poses: dict) -> np.ndarray:
    """(4,4) sensor frame in the world, given its vehicle's link -> (4,4) world poses."""
    return np.asarray(link_poses[sensor.relative_to], float) @ sensor_local(sensor)


# ---------------------------------------------------------------------------- range sensor
def range_reading(sensor, link_poses: dict, cast, exclude: str | None = None) -> float:
    """Range (m) of a rangeSensor: the first hit along its local +X within `range`, else
    `range` (UWSim's value when nothing is hit). exclude: the vehicle the ray goes through."""
    T = sensor_pose(sensor, link_poses)
    d = float(cast(T[:3, 3][None], T[:3, 0][None], float(sensor.range), exclude=exclude)[0])
    return min(d, float(sensor.range))


# ------------------------------------------------------------------------------- multibeam
@dataclass(frozen=True)
class MultibeamGeometry:
    """UWSim's beam layout of one multibeamSensor (angles in rad, sensor frame).

    angles (n,): the LaserScan's beams; directions (n,3) = (0, sin a, -cos a); cam (n,) the depth
    camera each beam falls in; centres (nCams,): the camera axes' angles; fov (rad) and pixels
    (rows) of each camera; near (n,): where each beam's ray starts (0.8 m on its camera's axis).
    """
    angles: np.ndarray
    directions: np.ndarray
    cam: np.ndarray
    centres: np.ndarray
    fov: float
    pixels: int
    near: np.ndarray
    range: float

    @classmethod
    def of(cls, mb) -> "MultibeamGeometry":
        init, final, incr = float(mb.init_angle), float(mb.final_angle), float(mb.angle_incr)
        span = final - init
        n_cams = int(int(span) / MULTIBEAM_CAMERA_SPAN_DEG + 1)
        cam_fov = span / n_cams
        pixels = int(cam_fov / incr + 1)
        n = int(abs(span) / incr) + 1
        deg = init + incr * np.arange(n)
        cam = np.minimum(((deg - init) / cam_fov).astype(int), n_cams - 1)
        centres = np.radians(init + cam_fov * (np.arange(n_cams) + 0.5))
        a = np.radians(deg)
        dirs = np.stack([np.zeros(n), np.sin(a), -np.cos(a)], axis=1)
        near = MULTIBEAM_NEAR / np.cos(a - centres[cam])
        return cls(a, dirs, cam, centres, math.radians(cam_fov), pixels, near, float(mb.range))

    def camera_specs(self, mb, entity: str) -> list[CameraSpec]:
        """UWSim's depth cameras of this fan (1 x pixels, fovy = its share of the fan, near 0.8,
        far 1.2 range), each turned about the sensor's X axis to its centre; named
        `<sensor>#<i>`. For reading the multibeam from depth buffers (Renderer.render_depth)."""
        fy = (self.pixels / 2.0) / math.tan(self.fov / 2.0)
        proj = perspective(math.degrees(self.fov), 1.0 / self.pixels, MULTIBEAM_NEAR,
                           MULTIBEAM_FAR_FACTOR * self.range)
        out = []
        for i, c in enumerate(self.centres):
            local = sensor_local(mb) @ homogeneous(axis_rotation(0, float(c)), np.zeros(3))
            out.append(CameraSpec(name=f"{mb.name}#{i}", kind="range", entity=entity, link=mb.relative_to,
                                  local=local, width=1, height=self.pixels, projection=proj, fx=fy, fy=fy,
                                  cx=0.5, cy=self.pixels / 2.0, frame_id=mb.name))
        return out

    def from_depth(self, depths: list[np.ndarray]) -> np.ndarray:
        """(n,) slant ranges from the cameras' (pixels, 1) z-depth images (camera_specs order).

        Each beam's row is found from its angle to its camera's axis, phi: row = h/2 - fy tan(phi)
        - 1/2 (row centres; UWSim's half-pixel offset is not kept). Between two rows (beyond the
        outer row centres at the edges) 1/z is interpolated linearly (exact on a plane: 1/z is
        affine in image coordinates), then
        slant = z / cos(phi), clamped to `range` (no hit: `range`)."""
        h = self.pixels
        fy = (h / 2.0) / math.tan(self.fov / 2.0)
        phi = self.angles - self.centres[self.cam]
        row = h / 2.0 - fy * np.tan(phi) - 0.5          # in [-1/2, h - 1/2]
        r0 = np.clip(np.floor(row).astype(int), 0, max(h - 2, 0))
        r1 = np.minimum(r0 + 1, h - 1)
        w = row - r0            # outside [0, 1] at the fan's edges: extrapolated half a row
        inv = np.stack([1.0 / np.asarray(d, float).reshape(-1) for d in depths])   # (nCams, h)
        iz = (1.0 - w) * inv[self.cam, r0] + w * inv[self.cam, r1]
        with np.errstate(divide="ignore"):
            slant = 1.0 / (iz * np.cos(phi))
        return np.where(iz > 0, np.minimum(slant, self.range), self.range)

    def from_rays(self, mb, link_poses: dict, cast, exclude: str | None = None) -> np.ndarray:
        """(n,) slant ranges by ray casting each beam from its near plane to `range`."""
        T = sensor_pose(mb, link_poses)
        dirs = self.directions @ T[:3, :3].T
        origins = np.broadcast_to(T[:3, 3], dirs.shape)
        d = cast(origins, dirs, self.range, near=self.near, exclude=exclude)
        return np.minimum(d, self.range)


# --------------------------------------------------------------------------- range images
def range_image(depth: np.ndarray, near: float) -> np.ndarray:
    """A virtualRangeImage's 32FC1 image from the renderer's z-depth (h,w): UWSim's values,
    +inf where nothing is hit (the far plane) and -inf nearer than the near plane (m)."""
    out = np.array(depth, dtype=np.float32, copy=True)
    out[out < near] = -np.inf
    return out


def camera_near(spec: CameraSpec) -> float:
    """Near plane (m) of a camera from its GL projection (m22, m23 of gluPerspective)."""
    a, b = float(spec.projection[2, 2]), float(spec.projection[2, 3])
    return b / (a - 1.0)


# ------------------------------------------------------------------- the run loop's sensors
#: ROS interface tag -> sensor kind (UWSim matches them to sensors by name, across vehicles)
RAY_INTERFACE_KIND = {"RangeSensorToROSRange": "range", "multibeamSensorToLaserScan": "multibeam"}
RANGE_ULTRASOUND = 0       # sensor_msgs/Range radiation_type, what UWSim sends
for _m in MODELS:          # the CSV fields of the kinds this module adds (uwscene.sensors.FIELDS)
    FIELDS.setdefault(("range", _m), ("range",))
    FIELDS.setdefault(("multibeam", _m), ())          # the multibeam goes to the MCAP only
#: the multibeam's scan frame: the sensor frame turned by Ry(pi/2), so beam a lies along
#: (cos a, sin a, 0) as LaserScan expects (UWSim's TF does the same)
SCAN_FROM_SENSOR = homogeneous(axis_rotation(1, math.pi / 2), np.zeros(3))


class RangeFinder(Sensor):
    """rangeSensor: the range (m) along the sensor's +X to the first visual triangle, `range`
    when none is nearer; its own vehicle is not hit unless SensorOptions.self_hits (UWSim's
    behaviour). No noise (UWSim has none). sensor_msgs/Range (ULTRASOUND, fov 0, min 0)."""
    kind, msg_type = "range", "sensor_msgs/Range"

    def __init__(self, *a, max_range: float, self_hits: bool = False, **kw):
        super().__init__(*a, **kw)
        self.max_range = float(max_range)
        self.exclude = None if self_hits else self.vehicle

    def _measure(self, view: StateView) -> dict:
        T = self._pose(view)
        d = float(view.cast(T[None, :3, 3], T[None, :3, 0], self.max_range, exclude=self.exclude)[0])
        return {"range": min(d, self.max_range)}

    def ros_message(self, s) -> dict:
        return {"radiation_type": RANGE_ULTRASOUND, "field_of_view": 0.0, "min_range": 0.0,
                "max_range": self.max_range, "range": s.range}


@dataclass(frozen=True)
class MultibeamSample(SensorSample):
    """A multibeam scan: ranges (n,) m, slant, clamped to the sensor's range, at angles (n,) rad
    (beam a along (0, sin a, -cos a) of the sensor frame). No CSV columns (FIELDS empty)."""
    angles: tuple = ()
    ranges: tuple = ()
    FIELDS = ()


class Multibeam(Sensor):
    """multibeamSensor by ray casts (MultibeamGeometry.from_rays; the renderer's depth buffers,
    UWSim's way, agree with it and cost more: docs/sensors.md). Its frame (header and
    /tf_static) is the scan frame, SCAN_FROM_SENSOR. sensor_msgs/LaserScan with UWSim's
    angle_min/max/increment and range_max, range_min = the 0.8 m near clip (UWSim sends an
    uninitialised value)."""
    kind, msg_type = "multibeam", "sensor_msgs/LaserScan"

    def __init__(self, vehicle, name, link, spec, *, self_hits: bool = False, **kw):
        super().__init__(vehicle, name, link, sensor_local(spec) @ SCAN_FROM_SENSOR, **kw)
        self.spec = spec
        self.geometry = MultibeamGeometry.of(spec)
        self.exclude = None if self_hits else vehicle
        self._angles = tuple(self.geometry.angles.tolist())

    def sample(self, view: StateView, t: float) -> MultibeamSample:
        r = self.geometry.from_rays(self.spec, view.poses[self.vehicle], view.cast, self.exclude)
        return MultibeamSample(stamp=float(t), frame_id=self.frame_id, angles=self._angles,
                               ranges=tuple(r.tolist()))

    def ros_message(self, s: MultibeamSample) -> dict:
        mb = self.spec
        return {"angle_min": math.radians(mb.init_angle), "angle_max": math.radians(mb.final_angle),
                "angle_increment": math.radians(mb.angle_incr), "time_increment": 0.0, "scan_time": 0.0,
                "range_min": MULTIBEAM_NEAR, "range_max": float(mb.range), "ranges": s.ranges}


def build_ray_sensors(scene, options: SensorOptions = SensorOptions(), seed: int = 0, *,
                      links: dict[str, tuple[str, ...]] | None = None, diag=None) -> list[Sensor]:
    """The rangeSensor and multibeamSensor of every vehicle, in scene order, at their
    rosInterface's rate (UWSim's 10 Hz without one). links: vehicle -> its link names (a sensor
    on an unknown link is dropped with a warning, as UWSim does); None: not checked."""
    ifaces = {}
    for ri in getattr(scene, "ros_interfaces", ()):
        kind = RAY_INTERFACE_KIND.get(getattr(ri, "kind", ""))
        if kind is not None:
            ifaces.setdefault((kind, ri.name), ri)
    out: list[Sensor] = []
    for v in scene.vehicles:
        for kind, items in (("range", v.range_sensors), ("multibeam", v.multibeam_sensors)):
            for s in items:
                if links is not None and s.relative_to not in links.get(v.name, ()):
                    if diag is not None:
                        diag.warn(scene.path, s.line, f"{kind} sensor '{s.name}' of vehicle '{v.name}': no "
                                  f"link '{s.relative_to}' (links: {', '.join(links.get(v.name, ())) or 'none'}): dropped")
                    continue
                ri = ifaces.get((kind, s.name))
                kw = dict(rate=float(ri.rate) if ri is not None and ri.rate else DEFAULT_RATE_HZ,
                          topic=ri.topic if ri is not None else None, model=options.model, noise=False,
                          seed=seed, line=s.line, self_hits=options.self_hits)
                if kind == "range":
                    out.append(RangeFinder(v.name, s.name, s.relative_to, sensor_local(s),
                                           max_range=s.range, **kw))
                else:
                    out.append(Multibeam(v.name, s.name, s.relative_to, s, **kw))
    return out


class DepthFrames:
    """frames/CAMERA/000000.npy ...: a range image's float32 (h,w) z-depth frames (--frames)."""

    def __init__(self, frames_dir: str | Path, camera: str):
        self.dir = Path(frames_dir) / camera
        with writing(self.dir):
            self.dir.mkdir(parents=True, exist_ok=True)
        self.count = 0

    def write(self, image: np.ndarray) -> None:
        path = self.dir / f"{self.count:06d}.npy"
        with writing(path):
            np.save(path, np.asarray(image, np.float32))
        self.count += 1

    def close(self) -> None:
        """Nothing is held open (the same interface as video.FrameWriter)."""
