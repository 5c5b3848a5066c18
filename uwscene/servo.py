"""Image-based visual servoing (IBVS) on an ArUco marker, from the rendered camera images.

The law (Chaumette & Hutchinson, "Visual servo control, part I", IEEE RAM 2006):
- features s (8,): the 4 marker corners in normalized image coordinates x = (u - cx) / fx,
  y = (v - cy) / fy (ROS optical frame: x right, y down, z along the optical axis);
- the goal s* (8,): the marker centred, its edges along the image axes, its top up, seen from
  `goal_depth` m (`desired_features`);
- the interaction matrix L_s (8, 6) of the 4 points (`interaction_matrix`) at the depth Z that
  the marker's known side gives (`marker_depth`: Z = size / mean side in normalized units);
- ds/dt = L_s V_cb nu_b, with V_cb (6, 6) the twist transform from the body (base link) to the
  optical frame (`twist_body_to_camera`; its inverse `twist_camera_to_body` maps a camera
  twist to the body);
- only the controllable (servoed) body axes are solved for: nu_b[axes] = -gain pinv(J) e,
  J = (L_s V_cb)[:, axes], e = s - s*. The g500's roll is not controllable, so it is left out
  of J rather than solved for and dropped;
- the body twist (u v w p q r, base-link frame) is saturated (linear norm <= vmax, angular norm
  <= wmax, each scaled as a whole, so its direction is kept) and becomes the PID's velocity
  setpoints at the camera's rate. A frame without the marker gives the zero twist: the vehicle
  holds still instead of chasing a stale error.

Twists are (v, w) stacked: linear m/s then angular rad/s, each in the frame named. Pure numpy
plus cv2.aruco (imported on first detection); no renderer, no physics.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DICTIONARY = "DICT_4X4_50"
MARKER_SIZE = 0.25        # m, the black square of scenes/objects/aruco_plate.obj

#: ROS optical frame in UWSim's camera frame (-Z forward, +Y up): Rx(pi) (uwscene.camera)
OPTICAL_FROM_CAMERA = np.diag([1.0, -1.0, -1.0, 1.0])


# --------------------------------------------------------------------------------------------
# The law: pure functions
# --------------------------------------------------------------------------------------------
def skew(t) -> np.ndarray:
    """(3,3) cross-product matrix: skew(t) @ w == cross(t, w)."""
    x, y, z = (float(c) for c in t)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def twist_camera_to_body(T_body_camera: np.ndarray) -> np.ndarray:
    """(6,6) V_bc: a twist (v_c, w_c) of the camera frame, in the camera frame, -> the twist
    (v_b, w_b) of the rigidly attached body at its origin, in the body frame.

    T_body_camera (4,4): the camera frame in the body frame (R, t). w_b = R w_c and
    v_b = R v_c - w_b x t = R v_c + skew(t) R w_c (the body origin sits at -t from the camera)."""
    R, t = T_body_camera[:3, :3], T_body_camera[:3, 3]
    V = np.zeros((6, 6))
    V[:3, :3] = R
    V[:3, 3:] = skew(t) @ R
    V[3:, 3:] = R
    return V


def twist_body_to_camera(T_body_camera: np.ndarray) -> np.ndarray:
    """(6,6) V_cb = inv(V_bc): body twist (body frame, at its origin) -> camera twist (camera
    frame): w_c = R^T w_b, v_c = R^T (v_b + w_b x t)."""
    R, t = T_body_camera[:3, :3], T_body_camera[:3, 3]
    V = np.zeros((6, 6))
    V[:3, :3] = R.T
    V[:3, 3:] = -R.T @ skew(t)
    V[3:, 3:] = R.T
    return V


def interaction_matrix(points: np.ndarray, depth) -> np.ndarray:
    """(2n, 6) interaction matrix of n image points (n,2) in normalized coordinates at depth(s)
    Z (m, scalar or (n,)): d(x, y)/dt = L (v_c, w_c) for a camera twist in the optical frame,
        [-1/Z   0   x/Z   x y   -(1 + x^2)   y]
        [  0  -1/Z  y/Z  1 + y^2   -x y     -x]
    (rows x then y for each point in turn)."""
    p = np.asarray(points, float).reshape(-1, 2)
    x, y = p[:, 0], p[:, 1]
    iz = 1.0 / np.broadcast_to(np.asarray(depth, float), x.shape)
    L = np.empty((2 * len(p), 6))
    L[0::2] = np.column_stack([-iz, 0 * x, x * iz, x * y, -(1 + x * x), y])
    L[1::2] = np.column_stack([0 * x, -iz, y * iz, 1 + y * y, -x * y, -x])
    return L


def normalized(pixels: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(n,2) pixel coordinates (top-left origin) -> normalized coordinates with K (3,3)."""
    p = np.asarray(pixels, float).reshape(-1, 2)
    return np.column_stack([(p[:, 0] - K[0, 2]) / K[0, 0], (p[:, 1] - K[1, 2]) / K[1, 1]])


def pixels(points: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(n,2) normalized coordinates -> pixel coordinates (inverse of `normalized`)."""
    p = np.asarray(points, float).reshape(-1, 2)
    return np.column_stack([p[:, 0] * K[0, 0] + K[0, 2], p[:, 1] * K[1, 1] + K[1, 2]])


def marker_depth(points: np.ndarray, size: float = MARKER_SIZE) -> float:
    """Depth Z (m) of a square marker of side `size` (m) from its 4 corners (4,2) in normalized
    coordinates: its sides measure size / Z there when it faces the camera."""
    p = np.asarray(points, float).reshape(4, 2)
    side = np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1).mean()
    return size / side


def desired_features(goal_depth: float, size: float = MARKER_SIZE) -> np.ndarray:
    """(4,2) normalized corners of the goal view: the marker centred, facing the camera at
    `goal_depth` m, its top up; in ArUco's corner order (its top-left, top-right, bottom-right,
    bottom-left; image y grows down)."""
    h = size / 2.0 / goal_depth
    return np.array([[-h, -h], [h, -h], [h, h], [-h, h]])


def ibvs_twist(points: np.ndarray, goal: np.ndarray, depth: float, V_cb: np.ndarray,
               axes: np.ndarray, gain: float) -> np.ndarray:
    """(6,) body twist (u v w p q r) that drives the normalized corners `points` (4,2) to `goal`
    (4,2): nu[axes] = -gain pinv((L_s V_cb)[:, axes]) (s - s*), zero on the other axes.
    depth: Z (m) in L_s; V_cb (6,6): twist_body_to_camera; axes: (6,) bool, the servoed axes."""
    e = (np.asarray(points, float) - np.asarray(goal, float)).ravel()
    J = interaction_matrix(points, depth) @ V_cb
    nu = np.zeros(6)
    nu[axes] = -gain * (np.linalg.pinv(J[:, axes]) @ e)
    return nu


def saturate(nu: np.ndarray, vmax: float, wmax: float) -> np.ndarray:
    """nu (6,) with its linear part scaled to norm <= vmax (m/s) and its angular part to
    norm <= wmax (rad/s): each as a whole, so the direction of motion is kept."""
    out = np.array(nu, float)
    for sl, lim in ((slice(0, 3), vmax), (slice(3, 6), wmax)):
        n = np.linalg.norm(out[sl])
        if n > lim:
            out[sl] *= lim / n
    return out


def goal_body_pose(T_world_marker: np.ndarray, T_body_camera: np.ndarray, goal_depth: float) -> np.ndarray:
    """(4,4) body pose whose camera sees the marker exactly as `desired_features` does.

    T_world_marker: the marker frame (x its right, y its top, z out of its face); T_body_camera:
    the optical frame in the body frame. At the goal the optical frame sits goal_depth along
    the marker's normal, looking back at it: optical x = marker x, y = -marker y, z = -marker z."""
    T_opt = T_world_marker @ np.diag([1.0, -1.0, -1.0, 1.0])
    T_opt[:3, 3] = T_world_marker[:3, 3] + goal_depth * T_world_marker[:3, 2]
    return T_opt @ np.linalg.inv(T_body_camera)


# --------------------------------------------------------------------------------------------
# Detection
# --------------------------------------------------------------------------------------------
class MarkerDetector:
    """cv2.aruco detection of one marker id of one predefined dictionary."""

    def __init__(self, marker_id: int = 0, dictionary: str = DICTIONARY):
        import cv2
        self._cv2 = cv2
        self.marker_id = int(marker_id)
        code = getattr(cv2.aruco, dictionary, None)
        if not isinstance(code, int) or not dictionary.startswith("DICT_"):
            raise ValueError(f"unknown ArUco dictionary '{dictionary}' (e.g. {DICTIONARY}, DICT_5X5_100)")
        params = cv2.aruco.DetectorParameters()
        # sub-pixel corners: integer ones leave a 0.5 px floor on the error at the goal
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(code), params)

    def detect(self, image: np.ndarray) -> np.ndarray | None:
        """(4,2) pixel corners (float, ArUco order) of the marker in an (H,W,3) RGB uint8
        image (or (H,W) from a grayscale camera), or None when it is not found. In CameraInfo's convention: OpenCV puts pixel
        centres on integers, the renderer's K (cx = width / 2 for a centred axis) puts them at
        +0.5, so 0.5 is added."""
        img = np.ascontiguousarray(image)
        gray = img if img.ndim == 2 else self._cv2.cvtColor(img, self._cv2.COLOR_RGB2GRAY)
        corners, ids, _ = self._detector.detectMarkers(gray)
        if ids is None:
            return None
        for c, i in zip(corners, ids.ravel()):
            if int(i) == self.marker_id:
                return np.asarray(c, float).reshape(4, 2) + 0.5
        return None


# --------------------------------------------------------------------------------------------
# The controller the run loop calls at each camera tick
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ServoStep:
    """What one camera frame gave: the body twist setpoint (6,) u v w p q r (base-link frame;
    zeros when lost), whether the marker was detected, and the mean corner error in pixels
    (NaN when not detected)."""
    twist: np.ndarray
    detected: bool
    error_px: float


class IBVSController:
    """IBVS of one camera on one marker. Counts `frames` and `lost` (frames without the marker).

    K (3,3): the camera's intrinsics (CameraInfo.K); axes: the servoed body axes (names of
    conventions.AXES, e.g. the vehicle's controllable ones); spec: a scenario.ServoSpec (marker,
    dictionary, size, gain, goal_depth, vmax, wmax; its vehicle and camera are not used here).
    ValueError for an unknown dictionary."""

    def __init__(self, K: np.ndarray, axes, spec):
        from uwscene.conventions import AXES
        self.K = np.asarray(K, float)
        self.axes = tuple(axes)
        self.mask = np.array([a in self.axes for a in AXES])
        self.size, self.gain, self.vmax, self.wmax = spec.size, spec.gain, spec.vmax, spec.wmax
        self.goal = desired_features(spec.goal_depth, self.size)
        self.goal_px = pixels(self.goal, self.K)
        self.detector = MarkerDetector(spec.marker, spec.dictionary)
        self.frames = 0
        self.lost = 0
        self.last = ServoStep(np.zeros(6), False, math.nan)

    def step(self, image: np.ndarray, T_body_camera: np.ndarray) -> ServoStep:
        """One frame (H,W,3) RGB with the optical frame's pose in the body (4,4) -> ServoStep."""
        self.frames += 1
        corners = self.detector.detect(image)
        if corners is None:
            self.lost += 1
            self.last = ServoStep(np.zeros(6), False, math.nan)
            return self.last
        pts = normalized(corners, self.K)
        nu = ibvs_twist(pts, self.goal, marker_depth(pts, self.size), twist_body_to_camera(T_body_camera),
                        self.mask, self.gain)
        err = float(np.linalg.norm(corners - self.goal_px, axis=1).mean())
        self.last = ServoStep(saturate(nu, self.vmax, self.wmax), True, err)
        return self.last


class ServoLoop:
    """A `<servo>` (scenario.ServoSpec) bound to a run: the on_image callback of its camera.

    `ServoLoop.attach(sim, spec)` checks the spec against the run (a controlled vehicle, one of
    its virtual cameras, controllable axes: SceneError at the `<servo>` line otherwise), puts
    the servoed axes in velocity mode at 0 and registers the loop with `sim.on_image`; each
    frame then sets the axes' velocity setpoints from `IBVSController.step`. `last` is the
    latest ServoStep (error NaN, not detected, before the first frame)."""

    COLUMNS = ("servo.error_px", "servo.detected")   # log.csv, after the entities' columns

    def __init__(self, spec, ibvs: IBVSController, camera_link: str, camera_local: np.ndarray,
                 root_link: str):
        from uwscene.conventions import AXES, VELOCITY_KEYS
        self.spec, self.ibvs = spec, ibvs
        self._link, self._root = camera_link, root_link
        self._local = np.asarray(camera_local, float) @ OPTICAL_FROM_CAMERA
        self._keys = [(VELOCITY_KEYS[AXES.index(a)], AXES.index(a)) for a in ibvs.axes]

    @classmethod
    def attach(cls, sim, spec) -> "ServoLoop":
        from uwscene.camera import scene_cameras
        from uwscene.errors import SceneError
        file = sim.scenario.path

        def bad(what: str):
            return SceneError(file, spec.line, f"<servo>: {what}")
        if spec.vehicle not in sim.controllers:
            raise bad(f"vehicle '{spec.vehicle}' is not controlled (add <vehicle name='{spec.vehicle}' "
                      f"gains=...>; controlled: {', '.join(sim.controllers) or 'none'})")
        ctl = sim.controllers[spec.vehicle]
        vehicle = next(v for v in sim.scene.vehicles if v.name == spec.vehicle)
        names = [c.name for c in vehicle.virtual_cameras]
        if spec.camera not in names:
            raise bad(f"vehicle '{spec.vehicle}' has no virtualCamera '{spec.camera}' "
                      f"(virtual cameras: {', '.join(names) or 'none'})")
        axes = spec.axes or ctl.body_axes
        extra = [a for a in axes if a not in ctl.body_axes]
        if extra:
            raise bad(f"axes {', '.join(extra)} of '{spec.vehicle}' are not controllable "
                      f"(controllable: {', '.join(ctl.body_axes)})")
        cam = scene_cameras(sim.scene, sim.robots)[spec.camera]
        try:
            ibvs = IBVSController(cam.info().K, axes, spec)
        except ValueError as e:
            raise bad(str(e)) from None
        loop = cls(spec, ibvs, cam.link, cam.local, sim.robots[spec.vehicle].root)
        loop.hold(sim)
        sim.on_image(spec.vehicle, spec.camera, loop)
        return loop

    @property
    def last(self) -> ServoStep:
        return self.ibvs.last

    def row(self) -> tuple[float, float]:
        """The log.csv values of COLUMNS: the latest frame's mean corner error (px, NaN when the
        marker was not detected) and 1.0 / 0.0 for detected."""
        return self.last.error_px, float(self.last.detected)

    def summary(self) -> dict:
        """run.json's servo keys: frames processed, frames without the marker."""
        return {"servo_frames": self.ibvs.frames, "servo_lost": self.ibvs.lost}

    def hold(self, sim) -> None:
        """Zero velocity setpoints on the servoed axes."""
        sim.set_body_setpoint(self.spec.vehicle, "velocity", **{k: 0.0 for k, _ in self._keys})

    def __call__(self, sim, t: float, image: np.ndarray) -> None:
        links = sim.world.link_poses()[self.spec.vehicle]   # the poses of this camera tick
        T_body_camera = np.linalg.solve(links[self._root], links[self._link]) @ self._local
        nu = self.ibvs.step(image, T_body_camera).twist
        sim.set_body_setpoint(self.spec.vehicle, "velocity", **{k: float(nu[i]) for k, i in self._keys})
