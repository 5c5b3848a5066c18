"""UWSim's ray-cast and rendered sensors: rangeSensor, multibeamSensor, virtualRangeImage.

Pure models (numpy + uwscene.camera): the simulation hands them a ray cast (uwscene.raycast,
`cast(origins, directions, far, near=, exclude=)` in the world frame) or depth images (the
renderer's `render_depth`); they never import the renderer or the physics.

Frames (notes/uwsim-sensors.md, sections 0 and 2): a sensor hangs from its `relativeTo` link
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

from .camera import CameraSpec, perspective
from .frames import axis_rotation, homogeneous, rpy_rotation

#: UWSim's multibeam depth cameras: near plane (m) and far plane as a multiple of `range`
#: (src/MultibeamSensor.cpp; notes/uwsim-sensors.md, section 2).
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
