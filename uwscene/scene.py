"""Frozen dataclasses for the UWSim scene tree + parse_scene() / write_scene().

CONTRACT (other modules rely on these names; the implementation may add fields and classes,
never rename these). Positions are metres, angles radians, in the scene ("localized world")
frame unless said otherwise.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

Vec3 = tuple[float, float, float]


# --- frames (notes/uwsim-scene-format.md section 5) -------------------------------------------

def vehicle_rotation(rpy) -> np.ndarray:
    """(3,3) rotation of a vehicle `orientation` (r, p, y): UWSim's order R = Rx(r) Ry(p) Rz(y)."""
    from scipy.spatial.transform import Rotation
    return Rotation.from_euler("XYZ", np.asarray(rpy, dtype=float)).as_matrix()


def urdf_rotation(rpy) -> np.ndarray:
    """(3,3) rotation of an object/sensor/camera `orientation` or a URDF rpy:
    R = Rz(y) Ry(p) Rx(r)."""
    from scipy.spatial.transform import Rotation
    return Rotation.from_euler("xyz", np.asarray(rpy, dtype=float)).as_matrix()


def rpy_from_matrix(R) -> Vec3:
    """(r, p, y) with urdf_rotation(rpy) == R (3,3); pitch in [-pi/2, pi/2]."""
    from scipy.spatial.transform import Rotation
    import warnings
    with warnings.catch_warnings():   # gimbal lock: scipy picks yaw=0, which is a valid answer
        warnings.simplefilter("ignore", UserWarning)
        r, p, y = Rotation.from_matrix(np.asarray(R, dtype=float)).as_euler("xyz")
    return (float(r), float(p), float(y))


def quat_xyzw(R) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w), w >= 0, of a (3,3) rotation matrix."""
    from scipy.spatial.transform import Rotation
    q = Rotation.from_matrix(np.asarray(R, dtype=float)).as_quat()
    if q[3] < 0:
        q = -q
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def quat_to_matrix(q_xyzw) -> np.ndarray:
    """(3,3) rotation of a quaternion (x, y, z, w) (normalised first)."""
    from scipy.spatial.transform import Rotation
    return Rotation.from_quat(np.asarray(q_xyzw, dtype=float)).as_matrix()


def transform(R, t) -> np.ndarray:
    """(4,4) homogeneous transform from a (3,3) rotation and a (3,) translation."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=float)
    T[:3, 3] = np.asarray(t, dtype=float)
    return T


def scene_to_world(sim: "SimParams") -> np.ndarray:
    """(4,4) map of scene ("localized world") coordinates into the OSG world (z up):
    p_world = Rx(offsetr.x) Ry(offsetr.y) Rz(offsetr.z) p + offsetp (the vehicle order)."""
    return transform(vehicle_rotation(sim.offsetr), sim.offsetp)


@dataclass(frozen=True)
class Fog:
    density: float = 0.1
    color: Vec3 = (0.0, 0.05, 0.3)


@dataclass(frozen=True)
class OceanState:
    """oceanState; absent values take the notes' "std" defaults (common.xacro default_oceanState)."""
    windx: float = 0.04
    windy: float = 0.04
    wind_speed: float = 12.0
    depth: float = 1000.0
    reflection_damping: float = 0.35
    wave_scale: float = 1e-7
    is_not_choppy: int = 0
    choppy_factor: float = 2.5
    crest_foam_height: float = 2.2
    ocean_surface_height: float = 0.0
    fog: Fog = Fog()
    color: Vec3 = (0.0, 0.05, 0.3)
    attenuation: Vec3 = (0.015, 0.0075, 0.005)


@dataclass(frozen=True)
class SimParams:
    disable_shaders: int = 0
    resw: int = 800
    resh: int = 600
    offsetp: Vec3 = (0.0, 0.0, 0.0)
    offsetr: Vec3 = (0.0, 0.0, 0.0)
    enable_physics: int = 0
    gravity: Vec3 | None = None        # None or all-zero: use (0, 0, -9.81)
    physics_frequency: float = 60.0
    physics_sub_steps: int = 0
    physics_solver: str = "Dantzig"
    light_rate: float = 1.0
    # show_trajectory: tuple[ShowTrajectory, ...]  (implementation adds it)


@dataclass(frozen=True)
class MainCamera:
    """<camera>: position and lookAt in the OSG world (+Z up); fov is fovy in degrees."""
    free_motion: int = 1
    object_to_track: str | None = None
    fov: float = 60.0
    aspect_ratio: float = 1.33
    near: float | None = None
    far: float | None = None
    position: Vec3 = (0.0, 0.0, 0.0)
    look_at: Vec3 = (1.0, 0.0, 0.0)
    line: int = 0


@dataclass(frozen=True)
class CameraParameters:
    fx: float
    fy: float
    x0: float
    y0: float
    f: float
    n: float
    k: float


@dataclass(frozen=True)
class VirtualCamera:
    """virtualCamera: pose relative to link `relative_to` (URDF rotation order); looks along -Z, +Y up."""
    name: str
    relative_to: str
    resw: int = 160
    resh: int = 120
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Vec3 = (0.0, 0.0, 0.0)
    baseline: float = 0.0
    frame_id: str = ""
    fovy: float = 50.0
    parameters: CameraParameters | None = None
    showpath: float = 0.0
    grayscale: int = 0
    std: float = 0.005
    line: int = 0


@dataclass(frozen=True)
class VirtualRangeImage:
    name: str
    relative_to: str
    resw: int = 160
    resh: int = 120
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Vec3 = (0.0, 0.0, 0.0)
    frame_id: str = ""
    fovy: float = 50.0
    parameters: CameraParameters | None = None
    underwater_particles: bool = False
    line: int = 0


@dataclass(frozen=True)
class Vehicle:
    """vehicle: `file` as written, `path` resolved (None when unresolved); orientation in the
    vehicle order R = Rx(r) Ry(p) Rz(y); joint_values in UWSim's movable-joint order."""
    name: str
    file: str
    path: Path | None = None
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    joint_values: tuple[float, ...] = ()
    virtual_cameras: tuple[VirtualCamera, ...] = ()
    range_images: tuple[VirtualRangeImage, ...] = ()
    # ... every other sensor/device tuple (implementation adds them)
    line: int = 0
    file_line: int = 0


@dataclass(frozen=True)
class ObjectPhysics:
    mass: float = 1.0
    inertia: Vec3 = (0.0, 0.0, 0.0)
    collision_shape_type: str = "box"
    collision_shape: str | None = None
    linear_damping: float = 0.0
    angular_damping: float = 0.0
    is_kinematic: int = 0
    line: int = 0


@dataclass(frozen=True)
class SceneObject:
    """object: orientation in URDF order; mesh vertices x map to
    p = R(orientation) diag(scale) Rx(offsetr.x)Ry(offsetr.y)Rz(offsetr.z) (x - offsetp) + position."""
    name: str
    file: str
    path: Path | None = None
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    offsetp: Vec3 = (0.0, 0.0, 0.0)
    offsetr: Vec3 = (0.0, 0.0, 0.0)
    physics: ObjectPhysics | None = None
    buried: float | None = None
    line: int = 0
    file_line: int = 0


@dataclass(frozen=True)
class Scene:
    path: Path                          # the scene file as given (the .xml.xacro for xacro scenes)
    ocean: OceanState = OceanState()
    sim: SimParams = SimParams()
    camera: MainCamera | None = None
    vehicles: tuple[Vehicle, ...] = ()
    objects: tuple[SceneObject, ...] = ()
    ros_interfaces: tuple = ()          # typed records, one per interface element

    def vehicle(self, name: str) -> Vehicle:
        for v in self.vehicles:
            if v.name == name:
                return v
        raise KeyError(name)


def parse_scene(path: str | Path, resolver=None, diag=None) -> Scene:
    """Parse a UWSim scene (.xml, or .xml.xacro expanded first). Raises SceneError."""
    raise NotImplementedError


def write_scene(scene: Scene, path: str | Path) -> None:
    """Write a DTD-valid UWSim scene (with DOCTYPE) that parses back to an equal Scene."""
    raise NotImplementedError
