"""Camera models (numpy, no OpenGL): intrinsics, projections and poses of the scene's cameras.

Frames follow UWSim: a camera looks along -Z of its frame with +Y up; the ROS optical frame is
that frame rotated by Rx(pi) (CameraInfo, /tf). Projections are OpenGL's, with a bottom-left
image origin; the intrinsics (fx, fy, cx, cy) are for the top-left origin the renderer's images
have (docs/frames.md, section 6).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import Diagnostics
from .frames import homogeneous, rpy_rotation

#: UWSim virtual camera near/far without `parameters` (docs/image_formation.md, section 6).
VCAM_NEAR, VCAM_FAR = 0.18, 2000.0
#: Main camera near/far when the scene gives none: UWSim sets (1, 10) and lets OSG fit the far
#: plane to the scene's bounds every frame; we keep its near plane and a far plane beyond any scene.
MAIN_NEAR, MAIN_FAR = 1.0, 10000.0


@dataclass(frozen=True)
class CameraInfo:
    """sensor_msgs/CameraInfo as UWSim fills it, for an image with a TOP-LEFT pixel origin.

    K (3,3) = [fx 0 cx; 0 fy cy; 0 0 1]; D (4,) zeros (UWSim publishes no distortion); R (3,3)
    identity; P (3,4) = [fx 0 cx Tx; 0 fy cy 0; 0 0 1 0] with Tx = -fx * baseline. With
    `parameters`, cx = x0 and cy = height - y0, because UWSim's y0 counts from the BOTTOM row and
    the image is flipped to a top-left origin. frame_id: the camera's frameId, else its name.
    """
    width: int
    height: int
    K: np.ndarray
    D: np.ndarray
    R: np.ndarray
    P: np.ndarray
    frame_id: str
    distortion_model: str = "plumb_bob"


@dataclass(frozen=True)
class CameraSpec:
    """One camera as the renderer draws it: where it sits, its size, projection and intrinsics."""
    name: str
    kind: str                 # "virtual" | "range" | "main"
    entity: str | None        # vehicle carrying it (virtual/range)
    link: str | None
    local: np.ndarray         # (4,4) camera frame in the link frame (or in the world for "main")
    width: int
    height: int
    projection: np.ndarray    # (4,4) GL projection, bottom-left image origin
    fx: float
    fy: float
    cx: float                 # top-left origin
    cy: float
    baseline: float = 0.0
    grayscale: bool = False
    std: float = 0.0
    frame_id: str = ""
    particles_in_depth: bool = False
    track_offset: np.ndarray | None = None   # main camera tracking a link: eye - lookAt (world)
    line: int = 0             # of its element in the scene file
    resized: bool = False     # width/height given by the caller (--width/--height), not the scene

    def pose(self, links: dict | None = None) -> np.ndarray:
        """(4,4) camera frame in the OSG world (-Z forward, +Y up; optical frame = this @ Rx(pi)),
        given its entity's link -> (4,4) world poses (not needed by an untracked main camera)."""
        if self.entity is None:
            return self.local.copy()
        link = np.asarray(links[self.link], dtype=float)
        if self.kind == "main":   # tracking (NODE_CENTER): follows the link origin, keeps its rotation
            m = self.local.copy()
            m[:3, 3] = link[:3, 3] + self.track_offset
            return m
        return link @ self.local

    def info(self) -> CameraInfo:
        """CameraInfo of this camera; see CameraInfo for the conventions (cy = h - y0 after the flip)."""
        K = np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])
        P = np.zeros((3, 4))
        P[:, :3] = K
        P[0, 3] = -self.fx * self.baseline
        return CameraInfo(self.width, self.height, K, np.zeros(4), np.eye(3), P, self.frame_id)


def perspective(fovy_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """(4,4) OpenGL perspective (gluPerspective)."""
    f = 1.0 / math.tan(math.radians(fovy_deg) / 2.0)
    return np.array([[f / aspect, 0, 0, 0], [0, f, 0, 0],
                     [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
                     [0, 0, -1, 0]], dtype=float)


def parameters_projection(p, w: int, h: int) -> np.ndarray:
    """(4,4) projection from UWSim `parameters` (fx fy x0 y0 f n k) exactly as VirtualCamera builds it."""
    f, n = p.f, p.n
    return np.array([[2 * p.fx / w, 2 * p.k / w, 1 - 2 * p.x0 / w, 0],
                     [0, 2 * p.fy / h, 1 - 2 * p.y0 / h, 0],
                     [0, 0, (f + n) / (n - f), 2 * f * n / (n - f)],
                     [0, 0, -1, 0]], dtype=float)


def look_at(eye, center, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(4,4) camera-to-world pose looking from eye at center (-Z forward, +Y up)."""
    eye, center = np.asarray(eye, float), np.asarray(center, float)
    fwd = center - eye
    fwd /= np.linalg.norm(fwd)
    up = np.asarray(up, float)
    if abs(fwd @ up) > 0.999:
        up = np.array([0.0, 1.0, 0.0])
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, np.cross(right, fwd), -fwd, eye
    return m


def virtual_camera(vehicle, cam, kind: str, width, height) -> CameraSpec:
    """A vehicle's VirtualCamera (kind "virtual") or virtualRangeImage ("range"), at width x
    height when given (None: its resw x resh; the intrinsics scale with the size)."""
    w0, h0 = int(cam.resw), int(cam.resh)
    w, h = int(width or w0), int(height or h0)
    p = cam.parameters
    if p is None:
        proj = perspective(cam.fovy, w / h, VCAM_NEAR, VCAM_FAR)
        fy = (h / 2.0) / math.tan(math.radians(cam.fovy) / 2.0)
        fx, cx, cy = fy, w / 2.0, h / 2.0
    else:
        sx, sy = w / w0, h / h0  # an override keeps the field of view: intrinsics scale with size
        p = type(p)(fx=p.fx * sx, fy=p.fy * sy, x0=p.x0 * sx, y0=p.y0 * sy, f=p.f, n=p.n, k=p.k * sx)
        proj = parameters_projection(p, w, h)
        fx, fy, cx, cy = p.fx, p.fy, p.x0, h - p.y0
    local = homogeneous(rpy_rotation(cam.orientation), cam.position)
    return CameraSpec(name=cam.name, kind=kind, entity=vehicle.name, link=cam.relative_to, local=local,
                      width=w, height=h, projection=proj, fx=fx, fy=fy, cx=cx, cy=cy,
                      baseline=float(getattr(cam, "baseline", 0.0)),
                      grayscale=bool(getattr(cam, "grayscale", 0)),
                      std=float(getattr(cam, "std", 0.0)) if kind == "virtual" else 0.0,
                      frame_id=cam.frame_id or cam.name,
                      particles_in_depth=bool(getattr(cam, "underwater_particles", False)),
                      line=int(getattr(cam, "line", 0) or 0), resized=bool(width or height))


def main_camera(scene, robots: dict, width, height) -> CameraSpec:
    """The scene's <camera>. With freeMotion 0 and an objectToTrack "vehicle[/link]" that exists,
    UWSim uses osgGA's NodeTrackerManipulator in NODE_CENTER mode with (position, lookAt) as its
    home: the view keeps the home orientation and distance |position - lookAt| and centres on the
    tracked link's origin, so the eye is that origin + (position - lookAt). Otherwise the view
    stays at its home pose (the trackball UWSim falls back to)."""
    c = scene.camera
    w, h = int(width or scene.sim.resw), int(height or scene.sim.resh)
    near = c.near if c.near is not None else MAIN_NEAR
    far = c.far if c.far is not None else MAIN_FAR
    proj = perspective(c.fov, c.aspect_ratio, near, far)
    fy = (h / 2.0) * proj[1, 1]
    fx = (w / 2.0) * proj[0, 0]
    entity = link = offset = None
    if not c.free_motion and c.object_to_track:
        veh, _, lk = c.object_to_track.partition("/")
        spec = robots.get(veh)
        if spec is not None and (not lk or lk in {x.name for x in spec.links}):
            entity, link = veh, (lk or spec.root)
            offset = np.asarray(c.position, float) - np.asarray(c.look_at, float)
    return CameraSpec(name="main", kind="main", entity=entity, link=link,
                      local=look_at(c.position, c.look_at), width=w, height=h, projection=proj,
                      fx=fx, fy=fy, cx=w / 2.0, cy=h / 2.0, frame_id="main", track_offset=offset,
                      line=int(getattr(c, "line", 0) or 0), resized=bool(width or height))


def scene_cameras(scene, robots: dict, width: int | None = None, height: int | None = None,
                  diag: Diagnostics | None = None) -> dict[str, CameraSpec]:
    """name -> CameraSpec of the scene's cameras: "main" (its <camera>) first, then each
    vehicle's virtual cameras and range images. A camera on a link its vehicle lacks is dropped
    with a warning, as UWSim does. width/height: see virtual_camera."""
    diag = diag if diag is not None else Diagnostics()
    cams: dict[str, CameraSpec] = {}
    if scene.camera is not None:
        cams["main"] = main_camera(scene, robots, width, height)
    for v in scene.vehicles:
        spec = robots.get(v.name)
        links = {lk.name for lk in spec.links} if spec is not None else set()
        for kind, group in (("virtual", v.virtual_cameras), ("range", v.range_images)):
            for cam in group:
                if cam.relative_to not in links:
                    diag.warn(scene.path, cam.line,
                              f"camera '{cam.name}': vehicle '{v.name}' has no link "
                              f"'{cam.relative_to}' (the camera is dropped, as UWSim does)")
                    continue
                cams[cam.name] = virtual_camera(v, cam, kind, width, height)
    return cams
