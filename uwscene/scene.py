"""Frozen dataclasses for the UWSim scene tree + parse_scene() / write_scene().

CONTRACT (other modules rely on these names; the implementation may add fields and classes,
never rename these). Positions are metres, angles radians, in the scene ("localized world")
frame unless said otherwise. Values UWSim leaves undefined when absent take the values of UWSim's
default_oceanState macro (docs/scene_format.md, section 2), as the field defaults below.

Equality (`==`) compares content only: `line`, `file_line`, resolved paths and `Scene.path` are
excluded (compare=False), so parse -> write_scene -> parse gives an equal Scene.

Each XML element has a `_parse_<tag>` / `_write_<tag>` pair; `ELEMENT_ORDER` is the project's own
table of the children UWSim's DTD allows, in DTD order (docs/scene_format.md, section 1): the writer
follows it, and the parser warns about children it does not list (errors with --strict).
"""
from __future__ import annotations

import os
import re
import tempfile
from copy import deepcopy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from lxml import etree

from .errors import Diagnostics, SceneError
from .resolve import Resolver, expand_xacro
from .xmlutil import (children, elem_float, elem_int, find_child, fmt_float, parse_bool_attr,
                      parse_flag, parse_float, parse_floats, parse_xml_file, parse_xml_string,
                      require, text_of)

Vec3 = tuple[float, float, float]
_ZERO: Vec3 = (0.0, 0.0, 0.0)
_ONE: Vec3 = (1.0, 1.0, 1.0)


def _meta(default=0):
    """A bookkeeping field (line numbers, resolved paths) left out of equality."""
    return field(default=default, compare=False)


# --- model -------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RawElement:
    """An element the DTD allows but uwscene does not model (UWSim's networking extension:
    nedOrigin, netTracingScript, *Comms*, fdm, tf, vr): kept verbatim (canonical XML) so a
    written scene keeps it in its DTD place."""
    tag: str
    xml: str
    line: int = _meta()


@dataclass(frozen=True)
class Fog:
    density: float = 0.1
    color: Vec3 = (0.0, 0.05, 0.3)


@dataclass(frozen=True)
class OceanState:
    """oceanState; absent values take UWSim's default_oceanState values (docs/scene_format.md, s. 2).

    color: underwater diffuse (r, g, b); attenuation (r, g, b) per metre; ocean_surface_height:
    surface z in the OSG world (m); crest_foam_height is parsed but unused by UWSim.
    """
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
class ShowTrajectory:
    """simParams/showTrajectory: draw the path of `target` (a vehicle name)."""
    target: str
    color: Vec3 = (1.0, 0.0, 0.0)
    line_style: int = 1
    time_window: float = -1.0
    line: int = _meta()


PHYSICS_SOLVERS = ("Dantzig", "SolveProjectedGauss", "SequentialImpulse")


@dataclass(frozen=True)
class SimParams:
    """simParams. offsetp/offsetr map the scene frame into the OSG world (placement.world_from_scene);
    gravity None (absent) or all-zero means (0, 0, -9.81); physics_frequency in Hz;
    physics_sub_steps 0 = automatic; light_rate multiplies all lighting terms."""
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
    show_trajectory: tuple[ShowTrajectory, ...] = ()


@dataclass(frozen=True)
class MainCamera:
    """<camera>: position and lookAt in the OSG world (+Z up); fov is fovy in degrees;
    near/far None: UWSim's automatic near/far; object_to_track "vehicle/link" or None."""
    free_motion: int = 1
    object_to_track: str | None = None
    fov: float = 60.0
    aspect_ratio: float = 1.33
    near: float | None = None
    far: float | None = None
    position: Vec3 = (0.0, 0.0, 0.0)
    look_at: Vec3 = (1.0, 0.0, 0.0)
    line: int = _meta()


@dataclass(frozen=True)
class CameraParameters:
    """Intrinsics (pixels; y0 counts from the bottom row), far f / near n clip (m), skew k."""
    fx: float
    fy: float
    x0: float
    y0: float
    f: float
    n: float
    k: float


@dataclass(frozen=True)
class VirtualCamera:
    """virtualCamera: pose relative to link `relative_to` (URDF rotation order); looks along -Z,
    +Y up. fovy in degrees; baseline (m) for stereo; showpath (s); std: noise per channel."""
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
    line: int = _meta()


@dataclass(frozen=True)
class VirtualRangeImage:
    """virtualRangeImage: a depth-only virtual camera (same frame rules as VirtualCamera)."""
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
    line: int = _meta()


@dataclass(frozen=True)
class StructuredLightProjector:
    """structuredLightProjector: fov in degrees; image_name as written (image_path resolved);
    laser 1 replaces the colour, 0 adds to it. Pose relative to `relative_to` (URDF order)."""
    name: str
    relative_to: str
    fov: float
    image_name: str
    laser: int = 1
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Vec3 = (0.0, 0.0, 0.0)
    image_path: Path | None = _meta(None)
    line: int = _meta()


@dataclass(frozen=True)
class RangeSensor:
    """rangeSensor (sonar): range in m along the sensor's axis; visible draws the beam."""
    name: str
    relative_to: str
    range: float
    visible: int = 0
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Vec3 = (0.0, 0.0, 0.0)
    line: int = _meta()


@dataclass(frozen=True)
class ObjectPicker:
    """objectPicker: picks objects within `range` m; attached to the link's visual node."""
    name: str
    relative_to: str
    range: float
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Vec3 = (0.0, 0.0, 0.0)
    line: int = _meta()


@dataclass(frozen=True)
class Imu:
    """imu: pose relative to link `relative_to` (URDF order), std: noise standard deviation."""
    name: str
    relative_to: str
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Vec3 = (0.0, 0.0, 0.0)
    std: float = 0.0
    line: int = _meta()


@dataclass(frozen=True)
class PressureSensor(Imu):
    """pressureSensor: same fields as Imu."""


@dataclass(frozen=True)
class GpsSensor(Imu):
    """gpsSensor: same fields as Imu."""


@dataclass(frozen=True)
class DvlSensor(Imu):
    """dvlSensor: same fields as Imu."""


@dataclass(frozen=True)
class MultibeamSensor:
    """multibeamSensor: angles in degrees, beams (0, sin a, -cos a) about the sensor's X axis;
    range in m."""
    name: str
    relative_to: str
    init_angle: float
    final_angle: float
    angle_incr: float
    range: float
    visible: int = 0
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Vec3 = (0.0, 0.0, 0.0)
    underwater_particles: bool = False
    line: int = _meta()


@dataclass(frozen=True)
class EchoDevice:
    """echo plugin device (name, info), inside simulatedDevices or directly under vehicle."""
    name: str
    info: str
    line: int = _meta()


@dataclass(frozen=True)
class ForceSensor:
    """ForceSensor plugin device on link `target`, offsets as for objects (m, rad)."""
    name: str
    target: str
    offsetp: Vec3 = (0.0, 0.0, 0.0)
    offsetr: Vec3 = (0.0, 0.0, 0.0)
    line: int = _meta()


@dataclass(frozen=True)
class DredgeTool(ForceSensor):
    """DredgeTool plugin device: same fields as ForceSensor."""


@dataclass(frozen=True)
class LedArray:
    """LedArray (utility): radio = LED radius (m), space = spacing (m)."""
    name: str
    relative_to: str
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Vec3 = (0.0, 0.0, 0.0)
    radio: float = 0.02
    space: float = 0.2
    line: int = _meta()


@dataclass(frozen=True)
class Vehicle:
    """vehicle: `file` as written, `path` resolved (None when unresolved); orientation in the
    vehicle order R = Rx(r) Ry(p) Rz(y); joint_values in UWSim's movable-joint order.

    `source` is the full robot description to load: `path`, or for a named `X_uwsim.urdf` the
    `X.xacro` / `X.urdf.xacro` / `X.urdf` beside it (the paper's convention: sync writes the
    lean X_uwsim.urdf, which may therefore be absent)."""
    name: str
    file: str
    path: Path | None = _meta(None)
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    joint_values: tuple[float, ...] = ()
    virtual_cameras: tuple[VirtualCamera, ...] = ()
    range_images: tuple[VirtualRangeImage, ...] = ()
    structured_light_projectors: tuple[StructuredLightProjector, ...] = ()
    range_sensors: tuple[RangeSensor, ...] = ()
    object_pickers: tuple[ObjectPicker, ...] = ()
    imus: tuple[Imu, ...] = ()
    pressure_sensors: tuple[PressureSensor, ...] = ()
    gps_sensors: tuple[GpsSensor, ...] = ()
    dvl_sensors: tuple[DvlSensor, ...] = ()
    multibeam_sensors: tuple[MultibeamSensor, ...] = ()
    simulated_devices: tuple[EchoDevice, ...] = ()     # inside <simulatedDevices>
    echo_devices: tuple[EchoDevice, ...] = ()          # directly under <vehicle>
    force_sensors: tuple[ForceSensor, ...] = ()
    dredge_tools: tuple[DredgeTool, ...] = ()
    led_array: LedArray | None = None
    raw: tuple[RawElement, ...] = ()                   # fdm, tf, vr, *CommsDevice
    source: Path | None = _meta(None)
    line: int = _meta()
    file_line: int = _meta()
    joint_values_line: int = _meta()
    joint_lines: tuple[int, ...] = _meta(())          # line of each <joint> value

    def sensors(self) -> tuple:
        """Every sensor and device attached to a link (cameras included), in DTD order."""
        return (self.virtual_cameras + self.structured_light_projectors + self.range_sensors
                + self.object_pickers + self.imus + self.pressure_sensors + self.gps_sensors
                + self.dvl_sensors + self.range_images + self.multibeam_sensors
                + ((self.led_array,) if self.led_array else ()))


COLLISION_SHAPE_TYPES = ("box", "sphere", "trimesh", "compound box", "compound trimesh",
                         "compound cylinder")


@dataclass(frozen=True)
class ObjectPhysics:
    """object/physics (Bullet): mass kg (0 = static), inertia (x, y, z) kg m^2 (0 = from the
    shape), collision_shape: file of a separate collision mesh; min > max limits = free axis."""
    mass: float = 1.0
    inertia: Vec3 = (0.0, 0.0, 0.0)
    collision_shape_type: str = "box"
    collision_shape: str | None = None
    linear_damping: float = 0.0
    angular_damping: float = 0.0
    is_kinematic: int = 0
    min_linear_limit: Vec3 = (1.0, 1.0, 1.0)
    max_linear_limit: Vec3 = (0.0, 0.0, 0.0)
    min_angular_limit: Vec3 = (1.0, 1.0, 1.0)
    max_angular_limit: Vec3 = (0.0, 0.0, 0.0)
    collision_shape_path: Path | None = _meta(None)
    line: int = _meta()


@dataclass(frozen=True)
class SceneObject:
    """object: orientation in URDF order; mesh vertices x map to
    p = R(orientation) diag(scale) Rx(offsetr.x)Ry(offsetr.y)Rz(offsetr.z) (x - offsetp) + position,
    x as OSG reads the file (an .obj turned: placement.object_mesh_transform).
    buried: percent of the object covered by sand (None when absent)."""
    name: str
    file: str
    path: Path | None = _meta(None)
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    offsetp: Vec3 = (0.0, 0.0, 0.0)
    offsetr: Vec3 = (0.0, 0.0, 0.0)
    physics: ObjectPhysics | None = None
    buried: float | None = None
    line: int = _meta()
    file_line: int = _meta()


# --- rosInterfaces: one typed record per element shape; `kind` is the element tag -----------

@dataclass(frozen=True)
class VehicleTopicInterface:
    """ROSOdomToPAT, ROSTwistToPAT, ROSPoseToPAT, ROSJointStateToArm (topic -> vehicle) and
    PATToROSOdom, ArmToROSJointState (vehicle -> topic at `rate` Hz)."""
    kind: str
    topic: str
    vehicle_name: str
    rate: int = 10
    line: int = _meta()


@dataclass(frozen=True)
class SensorTopicInterface:
    """<sensor>ToROS kinds (RangeSensorToROSRange, ImuToROSImu, PressureSensorToROS,
    GPSSensorToROS, DVLSensorToROS, multibeamSensorToLaserScan, contactSensorToROS, echoROS,
    ForceSensorROS, CustomCommsDeviceROS, AcousticCommsDeviceROS): sensor `name` -> topic."""
    kind: str
    name: str
    topic: str
    rate: int = 10
    line: int = _meta()


@dataclass(frozen=True)
class CameraImageInterface:
    """VirtualCameraToROSImage (depth: also publish depth) and RangeImageSensorToROSImage."""
    kind: str
    camera_name: str
    image_topic: str
    info_topic: str
    rate: int = 10
    depth: int = 0
    line: int = _meta()


@dataclass(frozen=True)
class WorldToROSTF:
    kind: str
    root_name: str
    enable_objects: int = 0
    rate: int = 10
    line: int = _meta()


@dataclass(frozen=True)
class ROSImageToHUD:
    """An image topic drawn on the main view: width/height/posx/posy in pixels."""
    kind: str
    width: int
    height: int
    image_topic: str
    posx: int = 0
    posy: int = 0
    scale: float = 1.0
    black_white: int = 0
    info_topic: str | None = None
    line: int = _meta()


@dataclass(frozen=True)
class ROSPointCloudLoader:
    kind: str
    topic: str
    del_last_pcd: bool = True
    line: int = _meta()


@dataclass(frozen=True)
class RangeCameraToPCL:
    kind: str
    camera_name: str
    topic: str
    rate: int = 10
    line: int = _meta()


@dataclass(frozen=True)
class SimulatedDeviceROS:
    """SimulatedDeviceROS wrapping plugin-device interfaces (e.g. echoROS)."""
    kind: str
    devices: tuple[SensorTopicInterface, ...] = ()
    line: int = _meta()


@dataclass(frozen=True)
class Scene:
    path: Path = _meta(None)            # the scene file as given (the .xml.xacro for xacro scenes)
    ocean: OceanState = OceanState()
    sim: SimParams = SimParams()
    camera: MainCamera | None = None
    vehicles: tuple[Vehicle, ...] = ()
    objects: tuple[SceneObject, ...] = ()
    ros_interfaces: tuple = ()          # typed records, one per interface element, DTD order
    raw: tuple[RawElement, ...] = ()    # nedOrigin, netTracingScript, *CommsChannel

    def vehicle(self, name: str) -> Vehicle:
        for v in self.vehicles:
            if v.name == name:
                return v
        raise KeyError(f"no vehicle '{name}' (vehicles: {[v.name for v in self.vehicles]})")

# --- element order (the project's own table: docs/scene_format.md, section 1) ----------------

_XYZ, _RPY, _RGB = ("x", "y", "z"), ("r", "p", "y"), ("r", "g", "b")
_POSE = ("position", "orientation")
_SIMPLE_SENSOR = ("name", "relativeTo", *_POSE, "std")
_VEH_TOPIC = ("topic", "vehicleName")
_SENSOR_TOPIC = ("name", "topic", "rate")
# rosInterfaces children, in the DTD's order, with the record class of each
ROS_INTERFACE_KINDS: dict[str, type] = {
    "ROSOdomToPAT": VehicleTopicInterface, "PATToROSOdom": VehicleTopicInterface,
    "WorldToROSTF": WorldToROSTF, "ArmToROSJointState": VehicleTopicInterface,
    "ROSJointStateToArm": VehicleTopicInterface, "VirtualCameraToROSImage": CameraImageInterface,
    "ROSImageToHUD": ROSImageToHUD, "ROSTwistToPAT": VehicleTopicInterface,
    "RangeSensorToROSRange": SensorTopicInterface, "ROSPoseToPAT": VehicleTopicInterface,
    "ImuToROSImu": SensorTopicInterface, "PressureSensorToROS": SensorTopicInterface,
    "GPSSensorToROS": SensorTopicInterface, "DVLSensorToROS": SensorTopicInterface,
    "RangeImageSensorToROSImage": CameraImageInterface,
    "multibeamSensorToLaserScan": SensorTopicInterface, "SimulatedDeviceROS": SimulatedDeviceROS,
    "contactSensorToROS": SensorTopicInterface, "echoROS": SensorTopicInterface,
    "ForceSensorROS": SensorTopicInterface, "ROSPointCloudLoader": ROSPointCloudLoader,
    "RangeCameraToPCL": RangeCameraToPCL, "CustomCommsDeviceROS": SensorTopicInterface,
    "AcousticCommsDeviceROS": SensorTopicInterface,
}

ELEMENT_ORDER: dict[str, tuple[str, ...]] = {
    "UWSimScene": ("oceanState", "simParams", "camera", "nedOrigin", "netTracingScript",
                   "CustomCommsChannel", "AcousticCommsChannel", "vehicle", "object",
                   "rosInterfaces"),
    "oceanState": ("windx", "windy", "windSpeed", "depth", "reflectionDamping", "waveScale",
                   "isNotChoppy", "choppyFactor", "crestFoamHeight", "oceanSurfaceHeight", "fog",
                   "color", "attenuation"),
    "fog": ("density", "color"),
    "simParams": ("disableShaders", "resw", "resh", "offsetp", "offsetr", "enablePhysics",
                  "gravity", "physicsFrequency", "physicsSubSteps", "physicsSolver",
                  "showTrajectory", "lightRate"),
    "showTrajectory": ("target", "color", "lineStyle", "timeWindow"),
    "camera": ("freeMotion", "objectToTrack", "fov", "aspectRatio", "near", "far", "position",
               "lookAt"),
    "vehicle": ("name", "file", "fdm", "tf", "vr", "jointValues", *_POSE, "scaleFactor",
                "virtualCamera", "structuredLightProjector", "rangeSensor", "objectPicker", "imu",
                "pressureSensor", "gpsSensor", "dvlSensor", "virtualRangeImage",
                "multibeamSensor", "simulatedDevices", "echo", "ForceSensor", "DredgeTool",
                "CustomCommsDevice", "AcousticCommsDevice", "LedArray"),
    "jointValues": ("joint",),
    "virtualCamera": ("name", "relativeTo", "resw", "resh", *_POSE, "baseline", "frameId", "fovy",
                      "parameters", "showpath", "grayscale", "std"),
    "parameters": ("fx", "fy", "x0", "y0", "f", "n", "k"),
    "virtualRangeImage": ("name", "relativeTo", "resw", "resh", *_POSE, "frameId", "fovy",
                          "parameters"),
    "structuredLightProjector": ("name", "relativeTo", "fov", "image_name", "laser", *_POSE),
    "rangeSensor": ("name", "relativeTo", "range", "visible", *_POSE),
    "objectPicker": ("name", "relativeTo", "range", *_POSE),
    "imu": _SIMPLE_SENSOR, "pressureSensor": _SIMPLE_SENSOR, "gpsSensor": _SIMPLE_SENSOR,
    "dvlSensor": _SIMPLE_SENSOR,
    "multibeamSensor": ("name", "relativeTo", "visible", *_POSE, "initAngle", "finalAngle",
                        "angleIncr", "range"),
    "simulatedDevices": ("echo",),
    "echo": ("name", "info"),
    "ForceSensor": ("name", "target", "offsetp", "offsetr"),
    "DredgeTool": ("name", "target", "offsetp", "offsetr"),
    "LedArray": ("name", "relativeTo", *_POSE, "radio", "space"),
    "object": ("name", "file", *_POSE, "scaleFactor", "offsetp", "offsetr", "physics"),
    "physics": ("mass", "inertia", "collisionShapeType", "collisionShape", "linearDamping",
                "angularDamping", "isKinematic", "minLinearLimit", "maxLinearLimit",
                "minAngularLimit", "maxAngularLimit"),
    "rosInterfaces": tuple(ROS_INTERFACE_KINDS),
    "ROSOdomToPAT": _VEH_TOPIC, "ROSTwistToPAT": _VEH_TOPIC, "ROSPoseToPAT": _VEH_TOPIC,
    "ROSJointStateToArm": _VEH_TOPIC,
    "PATToROSOdom": (*_VEH_TOPIC, "rate"), "ArmToROSJointState": (*_VEH_TOPIC, "rate"),
    "WorldToROSTF": ("rootName", "enableObjects", "rate"),
    "VirtualCameraToROSImage": ("cameraName", "imageTopic", "infoTopic", "rate", "depth"),
    "RangeImageSensorToROSImage": ("cameraName", "imageTopic", "infoTopic", "rate"),
    "ROSImageToHUD": ("width", "height", "posx", "posy", "scale", "blackWhite", "imageTopic",
                      "infoTopic"),
    "ROSPointCloudLoader": ("topic",),
    "RangeCameraToPCL": ("cameraName", "topic", "rate"),
    "SimulatedDeviceROS": ("echoROS",),
    **{k: _SENSOR_TOPIC for k, cls in ROS_INTERFACE_KINDS.items() if cls is SensorTopicInterface},
    # vectors
    **{t: _XYZ for t in ("position", "scaleFactor", "offsetp", "offsetr", "gravity", "lookAt",
                         "inertia", "minLinearLimit", "maxLinearLimit", "minAngularLimit",
                         "maxAngularLimit")},
    "orientation": _RPY, "color": _RGB, "attenuation": _RGB,
}
# children that may repeat (everything else may appear once)
_REPEATABLE = {"CustomCommsChannel", "AcousticCommsChannel", "vehicle", "object", "joint",
               "showTrajectory", "virtualCamera", "structuredLightProjector", "rangeSensor",
               "objectPicker", "imu", "pressureSensor", "gpsSensor", "dvlSensor",
               "virtualRangeImage", "multibeamSensor", "echo", "ForceSensor", "DredgeTool",
               "CustomCommsDevice", "AcousticCommsDevice", *ROS_INTERFACE_KINDS}
_RAW_TAGS = {"nedOrigin", "netTracingScript", "CustomCommsChannel", "AcousticCommsChannel",
             "fdm", "tf", "vr", "CustomCommsDevice", "AcousticCommsDevice"}
# attributes each element may carry
_ATTRIBUTES = {"UWSimScene": {"{http://www.w3.org/2000/xmlns/}xacro"},
               "virtualRangeImage": {"underwaterParticles"},
               "multibeamSensor": {"underwaterParticles"},
               "ROSPointCloudLoader": {"delLastPCD"}, "object": {"buried"}}


# --- parsing -----------------------------------------------------------------------------------

class _Ctx:
    """What every _parse_x needs: the file named in messages, warnings, the resolver."""

    def __init__(self, file: Path, diag: Diagnostics, resolver, xacro: bool):
        self.file, self.diag, self.resolver, self.xacro = file, diag, resolver, xacro

    def check(self, elem) -> list:
        """Element children of `elem`; warns on unknown, repeated or out-of-order children
        and unknown attributes (UWSim's DTD validation would refuse them)."""
        allowed = ELEMENT_ORDER.get(elem.tag, ())
        kids = children(elem)
        last, seen = -1, set()
        for c in kids:
            if c.tag not in allowed:
                valid = ", ".join(allowed) if allowed else "none (text only)"
                self.diag.warn(self.file, c.sourceline, f"unknown element <{c.tag}> in "
                               f"<{elem.tag}> is ignored (valid children: {valid})")
                continue
            idx = allowed.index(c.tag)
            if c.tag in seen and c.tag not in _REPEATABLE:
                self.diag.warn(self.file, c.sourceline, f"<{c.tag}> repeated in <{elem.tag}>: "
                               "the first one is used (UWSim's DTD allows one)")
            elif idx < last:
                self.diag.warn(self.file, c.sourceline, f"<{c.tag}> is out of order in "
                               f"<{elem.tag}> (UWSim's DTD order: {', '.join(allowed)})")
            seen.add(c.tag)
            last = max(last, idx)
        for a in elem.attrib:
            if a not in _ATTRIBUTES.get(elem.tag, ()):
                self.diag.warn(self.file, elem.sourceline, f"unknown attribute '{a}' on "
                               f"<{elem.tag}> is ignored (valid: "
                               f"{sorted(_ATTRIBUTES.get(elem.tag, ())) or 'none'})")
        return [c for c in kids if c.tag in allowed]


def _child(elem, tag):
    return find_child(elem, tag)


def _req(elem, tag, ctx):
    return require(elem, tag, ctx.file)


def _str(elem, tag, ctx, default=None, required=False) -> str | None:
    c = _req(elem, tag, ctx) if required else _child(elem, tag)
    if c is None:
        return default
    ctx.check(c)
    return text_of(c).strip()


def _float(elem, tag, ctx, default=None, required=False) -> float | None:
    c = _req(elem, tag, ctx) if required else _child(elem, tag)
    if c is None:
        return default
    ctx.check(c)
    return elem_float(c, ctx.file)


def _int(elem, tag, ctx, default=None, required=False) -> int | None:
    c = _req(elem, tag, ctx) if required else _child(elem, tag)
    if c is None:
        return default
    ctx.check(c)
    return elem_int(c, ctx.file)


def _positive(elem, tag, ctx, default, kind=None):
    """_int (or `kind`) that must be > 0 when present (sizes in pixels, rates in Hz)."""
    v = (kind or _int)(elem, tag, ctx, default)
    if v is not None and v <= 0:
        raise SceneError(ctx.file, _child(elem, tag).sourceline,
                         f"<{tag}> is {v} (expected a positive value)")
    return v


def _flag(elem, tag, ctx, default: int) -> int:
    c = _child(elem, tag)
    if c is None:
        return default
    ctx.check(c)
    return parse_flag(text_of(c), ctx.file, c.sourceline, default, ctx.diag, f"<{tag}>")


def _vec(elem, tag, ctx, default=None, required=False):
    """A (3,) tuple from <tag><x/><y/><z/></tag> (r p y for orientation, r g b for colours)."""
    c = _req(elem, tag, ctx) if required else _child(elem, tag)
    if c is None:
        return default
    ctx.check(c)
    return parse_floats(c, ELEMENT_ORDER[tag], ctx.file)


def _pose(elem, ctx, required=False) -> dict:
    return dict(position=_vec(elem, "position", ctx, _ZERO, required),
                orientation=_vec(elem, "orientation", ctx, _ZERO, required))


def _parse_fog(e, ctx) -> Fog:
    ctx.check(e)
    return Fog(density=_float(e, "density", ctx, required=True),
               color=_vec(e, "color", ctx, required=True))


def _parse_oceanState(e, ctx) -> OceanState:
    ctx.check(e)
    d = OceanState()
    fog = _child(e, "fog")
    return OceanState(
        windx=_float(e, "windx", ctx, d.windx), windy=_float(e, "windy", ctx, d.windy),
        wind_speed=_float(e, "windSpeed", ctx, d.wind_speed),
        depth=_float(e, "depth", ctx, d.depth),
        reflection_damping=_float(e, "reflectionDamping", ctx, d.reflection_damping),
        wave_scale=_float(e, "waveScale", ctx, d.wave_scale),
        is_not_choppy=_flag(e, "isNotChoppy", ctx, d.is_not_choppy),
        choppy_factor=_float(e, "choppyFactor", ctx, d.choppy_factor),
        crest_foam_height=_float(e, "crestFoamHeight", ctx, d.crest_foam_height),
        ocean_surface_height=_float(e, "oceanSurfaceHeight", ctx, d.ocean_surface_height),
        fog=d.fog if fog is None else _parse_fog(fog, ctx),
        color=_vec(e, "color", ctx, d.color), attenuation=_vec(e, "attenuation", ctx, d.attenuation))


def _parse_showTrajectory(e, ctx) -> ShowTrajectory:
    ctx.check(e)
    d = ShowTrajectory("")
    return ShowTrajectory(target=_str(e, "target", ctx, required=True),
                          color=_vec(e, "color", ctx, d.color),
                          line_style=_int(e, "lineStyle", ctx, d.line_style),
                          time_window=_float(e, "timeWindow", ctx, d.time_window), line=e.sourceline)


def _parse_simParams(e, ctx) -> SimParams:
    ctx.check(e)
    d = SimParams()
    solver = _str(e, "physicsSolver", ctx, d.physics_solver)
    if solver not in PHYSICS_SOLVERS:
        raise SceneError(ctx.file, _child(e, "physicsSolver").sourceline,
                         f"unknown physicsSolver '{solver}' (valid: {', '.join(PHYSICS_SOLVERS)})")
    return SimParams(
        disable_shaders=_flag(e, "disableShaders", ctx, d.disable_shaders),
        resw=_positive(e, "resw", ctx, d.resw), resh=_positive(e, "resh", ctx, d.resh),
        offsetp=_vec(e, "offsetp", ctx, d.offsetp), offsetr=_vec(e, "offsetr", ctx, d.offsetr),
        enable_physics=_flag(e, "enablePhysics", ctx, d.enable_physics),
        gravity=_vec(e, "gravity", ctx, None),
        physics_frequency=_positive(e, "physicsFrequency", ctx, d.physics_frequency, _float),
        physics_sub_steps=_int(e, "physicsSubSteps", ctx, d.physics_sub_steps),
        physics_solver=solver, light_rate=_float(e, "lightRate", ctx, d.light_rate),
        show_trajectory=tuple(_parse_showTrajectory(c, ctx) for c in e.iter("showTrajectory")))


def _parse_camera(e, ctx) -> MainCamera:
    ctx.check(e)
    d = MainCamera()
    return MainCamera(
        free_motion=_flag(e, "freeMotion", ctx, d.free_motion),
        object_to_track=_str(e, "objectToTrack", ctx, None), fov=_angle(e, "fov", ctx, d.fov),
        aspect_ratio=_float(e, "aspectRatio", ctx, d.aspect_ratio),
        near=_float(e, "near", ctx, None), far=_float(e, "far", ctx, None),
        position=_vec(e, "position", ctx, d.position), look_at=_vec(e, "lookAt", ctx, d.look_at),
        line=e.sourceline)


def _angle(elem, tag, ctx, default, required=False) -> float:
    """A field of view in degrees: 0 < v < 180."""
    v = _float(elem, tag, ctx, default, required)
    if v is not None and not 0.0 < v < 180.0:
        raise SceneError(ctx.file, _child(elem, tag).sourceline,
                         f"<{tag}> is {v:g} degrees (expected 0 < {tag} < 180)")
    return v


def _parse_parameters(e, ctx) -> CameraParameters | None:
    if e is None:
        return None
    ctx.check(e)
    p = CameraParameters(*(_float(e, t, ctx, required=True) for t in ELEMENT_ORDER["parameters"]))
    if not (p.fx > 0 and p.fy > 0 and 0 < p.n < p.f):
        raise SceneError(ctx.file, e.sourceline, f"camera <parameters> fx={p.fx:g} fy={p.fy:g} "
                         f"n={p.n:g} f={p.f:g} (expected fx > 0, fy > 0 and 0 < n < f)")
    return p


def _named(e, ctx) -> dict:
    return dict(name=_str(e, "name", ctx, required=True),
                relative_to=_str(e, "relativeTo", ctx, required=True), line=e.sourceline)


def _parse_virtualCamera(e, ctx) -> VirtualCamera:
    ctx.check(e)
    d = VirtualCamera("", "")
    return VirtualCamera(
        **_named(e, ctx), resw=_positive(e, "resw", ctx, d.resw), resh=_positive(e, "resh", ctx, d.resh),
        **_pose(e, ctx), baseline=_float(e, "baseline", ctx, d.baseline),
        frame_id=_str(e, "frameId", ctx, d.frame_id), fovy=_angle(e, "fovy", ctx, d.fovy),
        parameters=_parse_parameters(_child(e, "parameters"), ctx),
        showpath=_float(e, "showpath", ctx, d.showpath),
        grayscale=_flag(e, "grayscale", ctx, d.grayscale), std=_float(e, "std", ctx, d.std))


def _particles(e, ctx) -> bool:
    return parse_bool_attr(e.get("underwaterParticles"), ctx.file, e.sourceline, False,
                           "underwaterParticles")


def _parse_virtualRangeImage(e, ctx) -> VirtualRangeImage:
    ctx.check(e)
    d = VirtualRangeImage("", "")
    return VirtualRangeImage(
        **_named(e, ctx), resw=_positive(e, "resw", ctx, d.resw), resh=_positive(e, "resh", ctx, d.resh),
        **_pose(e, ctx), frame_id=_str(e, "frameId", ctx, d.frame_id),
        fovy=_angle(e, "fovy", ctx, d.fovy),
        parameters=_parse_parameters(_child(e, "parameters"), ctx),
        underwater_particles=_particles(e, ctx))


def _resolve_optional(name: str, what: str, line: int, ctx) -> Path | None:
    """A file the scene names that UWSim only needs for looks (mesh, texture): warn if absent."""
    p = ctx.resolver.resolve(name, file=ctx.file, line=line)
    if p is None:
        ctx.diag.warn(ctx.file, line, f"{what} '{name}' not found (searched "
                      f"{[str(d) for d in ctx.resolver.search_dirs()]}, then the bare file name)")
    return p


def _parse_structuredLightProjector(e, ctx) -> StructuredLightProjector:
    ctx.check(e)
    image = _str(e, "image_name", ctx, required=True)
    return StructuredLightProjector(
        **_named(e, ctx), fov=_angle(e, "fov", ctx, None, required=True), image_name=image,
        laser=_flag(e, "laser", ctx, 1), **_pose(e, ctx),
        image_path=_resolve_optional(image, "projector image", _child(e, "image_name").sourceline, ctx))


def _parse_rangeSensor(e, ctx) -> RangeSensor:
    ctx.check(e)
    return RangeSensor(**_named(e, ctx), range=_float(e, "range", ctx, required=True),
                       visible=_flag(e, "visible", ctx, 0), **_pose(e, ctx))


def _parse_objectPicker(e, ctx) -> ObjectPicker:
    ctx.check(e)
    return ObjectPicker(**_named(e, ctx), range=_float(e, "range", ctx, required=True),
                        **_pose(e, ctx))


def _parse_simple_sensor(cls: type) -> Callable:
    def parse(e, ctx):
        ctx.check(e)
        return cls(**_named(e, ctx), **_pose(e, ctx), std=_float(e, "std", ctx, 0.0))
    return parse


_parse_imu = _parse_simple_sensor(Imu)
_parse_pressureSensor = _parse_simple_sensor(PressureSensor)
_parse_gpsSensor = _parse_simple_sensor(GpsSensor)
_parse_dvlSensor = _parse_simple_sensor(DvlSensor)


def _parse_multibeamSensor(e, ctx) -> MultibeamSensor:
    ctx.check(e)
    return MultibeamSensor(
        **_named(e, ctx), visible=_flag(e, "visible", ctx, 0), **_pose(e, ctx),
        init_angle=_float(e, "initAngle", ctx, required=True),
        final_angle=_float(e, "finalAngle", ctx, required=True),
        angle_incr=_float(e, "angleIncr", ctx, required=True),
        range=_float(e, "range", ctx, required=True), underwater_particles=_particles(e, ctx))


def _parse_echo(e, ctx) -> EchoDevice:
    ctx.check(e)
    return EchoDevice(name=_str(e, "name", ctx, required=True),
                      info=_str(e, "info", ctx, required=True), line=e.sourceline)


def _parse_plugin_tool(cls: type) -> Callable:
    def parse(e, ctx):
        ctx.check(e)
        return cls(name=_str(e, "name", ctx, required=True),
                   target=_str(e, "target", ctx, required=True),
                   offsetp=_vec(e, "offsetp", ctx, required=True),
                   offsetr=_vec(e, "offsetr", ctx, required=True), line=e.sourceline)
    return parse


_parse_ForceSensor = _parse_plugin_tool(ForceSensor)
_parse_DredgeTool = _parse_plugin_tool(DredgeTool)


def _parse_simulatedDevices(e, ctx) -> tuple[EchoDevice, ...]:
    ctx.check(e)
    return tuple(_parse_echo(c, ctx) for c in e if c.tag == "echo")


def _parse_LedArray(e, ctx) -> LedArray:
    ctx.check(e)
    return LedArray(**_named(e, ctx), **_pose(e, ctx, required=True),
                    radio=_float(e, "radio", ctx, 0.02), space=_float(e, "space", ctx, 0.2))


def _parse_jointValues(e, ctx) -> tuple[float, ...]:
    ctx.check(e)
    joints = [c for c in e if c.tag == "joint"]
    if not joints:
        raise SceneError(ctx.file, e.sourceline, "<jointValues> needs at least one <joint>")
    return tuple(elem_float(c, ctx.file) for c in joints)


def _parse_raw(e, ctx) -> RawElement:
    c = _canonical(e)
    return RawElement(tag=e.tag, xml=etree.tostring(c, encoding="unicode"), line=e.sourceline)


def _parse_raws(parent, kids, ctx) -> tuple[RawElement, ...]:
    """The unmodelled children, stably sorted into DTD order (the order write_scene uses)."""
    order = ELEMENT_ORDER[parent.tag]
    raws = [c for c in kids if c.tag in _RAW_TAGS]
    return tuple(_parse_raw(c, ctx) for c in sorted(raws, key=lambda c: order.index(c.tag)))


def _canonical(e):
    """A copy of `e` without comments, whitespace-only text or tails (stable serialisation)."""
    c = deepcopy(e)
    for node in list(c.iter()):
        if not isinstance(node.tag, str):
            node.getparent().remove(node)
    for node in c.iter():
        if node.text is not None and not node.text.strip():
            node.text = None
        if node.tail is not None and not node.tail.strip() or node is c:
            node.tail = None
    etree.cleanup_namespaces(c)
    return c


def _uwsim_sibling(path_name: str, path: Path | None, ctx, line: int) -> Path | None:
    """For a named X_uwsim.urdf: the X.xacro / X.urdf.xacro / X.urdf beside it (beside the
    resolved file when it exists, else wherever the search list finds that name)."""
    if not path_name.endswith("_uwsim.urdf"):
        return None
    stem = path_name[: -len("_uwsim.urdf")]
    for ext in (".xacro", ".urdf.xacro", ".urdf"):
        if path is not None:
            p = path.parent / (path.name[: -len("_uwsim.urdf")] + ext)
            p = p if p.is_file() else None
        else:
            p = ctx.resolver.resolve(stem + ext, file=ctx.file, line=line)
        if p is not None:
            return p
    return None


# names become file names (OUTDIR/V.urdf, OUTDIR/O.sdf), ROS frames and topics
_NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")


def _check_name(name: str, what: str, line: int, ctx) -> str:
    if not _NAME_RE.fullmatch(name) or ".." in name:
        raise SceneError(ctx.file, line, f"{what} name '{name}' is not usable as a file or frame "
                         "name (expected letters, digits, '_', '-' and '.', not starting with "
                         "'.' or '-', no '..')")
    return name


def _parse_vehicle(e, ctx) -> Vehicle:
    kids = ctx.check(e)
    name = _str(e, "name", ctx, required=True)
    if not name:
        raise SceneError(ctx.file, _child(e, "name").sourceline, "empty vehicle <name>")
    _check_name(name, "vehicle", _child(e, "name").sourceline, ctx)
    file_elem = _req(e, "file", ctx)
    file = _str(e, "file", ctx, required=True)
    path = ctx.resolver.resolve(file, file=ctx.file, line=file_elem.sourceline)
    sibling = _uwsim_sibling(file, path, ctx, file_elem.sourceline)
    if path is None and sibling is None:
        hint = (" (nor X.xacro / X.urdf beside it)" if file.endswith("_uwsim.urdf") else "")
        raise SceneError(ctx.file, file_elem.sourceline,
                         f"vehicle '{name}': robot file '{file}' not found{hint} (searched "
                         f"{[str(d) for d in ctx.resolver.search_dirs()]}, then the bare file "
                         "name; add --data-path or --package-path)")
    jv = _child(e, "jointValues")

    def many(tag, parse):
        return tuple(parse(c, ctx) for c in kids if c.tag == tag)

    led = _child(e, "LedArray")
    sim_dev = _child(e, "simulatedDevices")
    return Vehicle(
        name=name, file=file, path=path, **_pose(e, ctx),
        scale=_vec(e, "scaleFactor", ctx, _ONE),
        joint_values=() if jv is None else _parse_jointValues(jv, ctx),
        virtual_cameras=many("virtualCamera", _parse_virtualCamera),
        range_images=many("virtualRangeImage", _parse_virtualRangeImage),
        structured_light_projectors=many("structuredLightProjector", _parse_structuredLightProjector),
        range_sensors=many("rangeSensor", _parse_rangeSensor),
        object_pickers=many("objectPicker", _parse_objectPicker),
        imus=many("imu", _parse_imu), pressure_sensors=many("pressureSensor", _parse_pressureSensor),
        gps_sensors=many("gpsSensor", _parse_gpsSensor), dvl_sensors=many("dvlSensor", _parse_dvlSensor),
        multibeam_sensors=many("multibeamSensor", _parse_multibeamSensor),
        simulated_devices=() if sim_dev is None else _parse_simulatedDevices(sim_dev, ctx),
        echo_devices=many("echo", _parse_echo), force_sensors=many("ForceSensor", _parse_ForceSensor),
        dredge_tools=many("DredgeTool", _parse_DredgeTool),
        led_array=None if led is None else _parse_LedArray(led, ctx),
        raw=_parse_raws(e, kids, ctx),
        source=sibling or path, line=e.sourceline, file_line=file_elem.sourceline,
        joint_values_line=0 if jv is None else jv.sourceline,
        joint_lines=() if jv is None else tuple(c.sourceline for c in jv if c.tag == "joint"))


def _parse_physics(e, ctx) -> ObjectPhysics:
    ctx.check(e)
    d = ObjectPhysics()
    shape_type = _str(e, "collisionShapeType", ctx, d.collision_shape_type)
    if shape_type not in COLLISION_SHAPE_TYPES:
        raise SceneError(ctx.file, _child(e, "collisionShapeType").sourceline,
                         f"unknown collisionShapeType '{shape_type}' (valid: "
                         f"{', '.join(COLLISION_SHAPE_TYPES)})")
    shape = _str(e, "collisionShape", ctx, None)
    return ObjectPhysics(
        mass=_float(e, "mass", ctx, d.mass), inertia=_vec(e, "inertia", ctx, d.inertia),
        collision_shape_type=shape_type, collision_shape=shape,
        linear_damping=_float(e, "linearDamping", ctx, d.linear_damping),
        angular_damping=_float(e, "angularDamping", ctx, d.angular_damping),
        is_kinematic=_flag(e, "isKinematic", ctx, d.is_kinematic),
        min_linear_limit=_vec(e, "minLinearLimit", ctx, d.min_linear_limit),
        max_linear_limit=_vec(e, "maxLinearLimit", ctx, d.max_linear_limit),
        min_angular_limit=_vec(e, "minAngularLimit", ctx, d.min_angular_limit),
        max_angular_limit=_vec(e, "maxAngularLimit", ctx, d.max_angular_limit),
        collision_shape_path=None if shape is None else _resolve_optional(
            shape, "collision shape", _child(e, "collisionShape").sourceline, ctx),
        line=e.sourceline)


def _parse_object(e, ctx) -> SceneObject:
    ctx.check(e)
    name = _check_name(_str(e, "name", ctx, required=True), "object",
                       _req(e, "name", ctx).sourceline, ctx)
    file_elem = _req(e, "file", ctx)
    file = _str(e, "file", ctx, required=True)
    buried = e.get("buried")
    phys = _child(e, "physics")
    return SceneObject(
        name=name, file=file,
        path=_resolve_optional(file, f"object '{name}': mesh", file_elem.sourceline, ctx),
        **_pose(e, ctx, required=True), scale=_vec(e, "scaleFactor", ctx, _ONE),
        offsetp=_vec(e, "offsetp", ctx, _ZERO), offsetr=_vec(e, "offsetr", ctx, _ZERO),
        physics=None if phys is None else _parse_physics(phys, ctx),
        buried=None if buried is None else parse_float(buried, ctx.file, e.sourceline,
                                                       "attribute buried (%)"),
        line=e.sourceline, file_line=file_elem.sourceline)


def _parse_ros_interface(e, ctx):
    """One rosInterfaces child -> its typed record (ROS_INTERFACE_KINDS)."""
    ctx.check(e)
    cls, k, ln = ROS_INTERFACE_KINDS[e.tag], e.tag, e.sourceline
    if cls is VehicleTopicInterface:
        return cls(k, _str(e, "topic", ctx, required=True),
                   _str(e, "vehicleName", ctx, required=True), _positive(e, "rate", ctx, 10), ln)
    if cls is SensorTopicInterface:
        return cls(k, _str(e, "name", ctx, required=True), _str(e, "topic", ctx, required=True),
                   _positive(e, "rate", ctx, 10), ln)
    if cls is CameraImageInterface:
        return cls(k, _str(e, "cameraName", ctx, required=True),
                   _str(e, "imageTopic", ctx, required=True),
                   _str(e, "infoTopic", ctx, required=True), _positive(e, "rate", ctx, 10),
                   _flag(e, "depth", ctx, 0), ln)
    if cls is WorldToROSTF:
        return cls(k, _str(e, "rootName", ctx, required=True),
                   _flag(e, "enableObjects", ctx, 0), _positive(e, "rate", ctx, 10), ln)
    if cls is ROSImageToHUD:
        return cls(k, _int(e, "width", ctx, required=True), _int(e, "height", ctx, required=True),
                   _str(e, "imageTopic", ctx, required=True), _int(e, "posx", ctx, 0),
                   _int(e, "posy", ctx, 0), _float(e, "scale", ctx, 1.0),
                   _flag(e, "blackWhite", ctx, 0), _str(e, "infoTopic", ctx, None), ln)
    if cls is ROSPointCloudLoader:
        return cls(k, _str(e, "topic", ctx, required=True),
                   parse_bool_attr(e.get("delLastPCD"), ctx.file, ln, True, "delLastPCD"), ln)
    if cls is RangeCameraToPCL:
        return cls(k, _str(e, "cameraName", ctx, required=True),
                   _str(e, "topic", ctx, required=True), _positive(e, "rate", ctx, 10), ln)
    # SimulatedDeviceROS: its children are <X>ROS (name, topic, rate?) records
    devs = []
    for c in e:
        if c.tag == "echoROS":
            ctx.check(c)
            devs.append(SensorTopicInterface(c.tag, _str(c, "name", ctx, required=True),
                                             _str(c, "topic", ctx, required=True),
                                             _positive(c, "rate", ctx, 10), c.sourceline))
    return SimulatedDeviceROS(k, tuple(devs), ln)


def _parse_rosInterfaces(e, ctx) -> tuple:
    kinds = list(ROS_INTERFACE_KINDS)
    kids = ctx.check(e)
    # stable sort into DTD order so an out-of-order file and its rewrite compare equal
    return tuple(_parse_ros_interface(c, ctx) for c in sorted(kids, key=lambda c: kinds.index(c.tag)))


def _parse_UWSimScene(root, ctx, path: Path) -> Scene:
    kids = ctx.check(root)
    ocean, sim, cam, ros = (_child(root, t) for t in ("oceanState", "simParams", "camera",
                                                        "rosInterfaces"))
    vehicles = tuple(_parse_vehicle(c, ctx) for c in kids if c.tag == "vehicle")
    names: dict[str, Vehicle] = {}
    for v in vehicles:
        if v.name in names:
            raise SceneError(ctx.file, v.line, f"duplicate vehicle name '{v.name}' (first at line "
                             f"{names[v.name].line}; vehicle names must be unique)")
        names[v.name] = v
    objects = tuple(_parse_object(c, ctx) for c in kids if c.tag == "object")
    seen: dict[str, int] = {}
    for o in objects:
        if o.name in names or o.name in seen:
            ctx.diag.warn(ctx.file, o.line, f"object name '{o.name}' is used twice (first at line "
                          f"{seen.get(o.name) or names[o.name].line}); sync writes one file per name")
        seen.setdefault(o.name, o.line)
    return Scene(
        path=path, ocean=OceanState() if ocean is None else _parse_oceanState(ocean, ctx),
        sim=SimParams() if sim is None else _parse_simParams(sim, ctx),
        camera=None if cam is None else _parse_camera(cam, ctx), vehicles=vehicles,
        objects=objects, ros_interfaces=() if ros is None else _parse_rosInterfaces(ros, ctx),
        raw=_parse_raws(root, kids, ctx))


def parse_scene(path: str | Path, resolver=None, diag: Diagnostics | None = None) -> Scene:
    """Parse a UWSim scene (.xml, or .xml.xacro expanded first). Raises SceneError.

    resolver: a uwscene.resolve.Resolver (default: one for the scene's folder); diag collects
    warnings (unknown elements, missing meshes, ...). For a xacro scene, lines in messages are
    lines of the expanded text, which is exactly what the `xacro` command prints (said in the
    message); errors of the expansion itself name the xacro file with xacro's message.
    """
    path = Path(path)
    diag = diag if diag is not None else Diagnostics()
    resolver = resolver if resolver is not None else Resolver(path.parent)
    is_xacro = path.name.endswith(".xacro")
    if not is_xacro:
        root = parse_xml_file(path)
        return _parse_root(root, _Ctx(path, diag, resolver, False), path)
    text = expand_xacro(path, resolver, diag=diag)   # errors name the xacro file, its lines
    try:
        return _parse_root(parse_xml_string(text, path), _Ctx(path, diag, resolver, True), path)
    except SceneError as e:
        if e.file == str(path) and e.line:
            raise SceneError(e.file, e.line, e.message + " (a line of the xacro-expanded scene, "
                             f"as 'xacro {path}' prints it)") from None
        raise


def _parse_root(root, ctx: _Ctx, path: Path) -> Scene:
    if root.tag != "UWSimScene":
        hint = "; a <scenario> is run with 'uwscene run'" if root.tag == "scenario" else ""
        raise SceneError(path, root.sourceline, f"root element is <{root.tag}> (expected "
                         f"<UWSimScene>: this is not a UWSim scene{hint})")
    return _parse_UWSimScene(root, ctx, path)


# --- writing -----------------------------------------------------------------------------------

def _sub(parent, tag: str, text: str | None = None):
    assert tag in ELEMENT_ORDER.get(parent.tag, ()), (parent.tag, tag)   # the order table rules
    c = etree.SubElement(parent, tag)
    if text is not None:
        c.text = text
    return c


def _w_str(parent, tag, value: str | None) -> None:
    if value is not None:
        _sub(parent, tag, value)


def _w_float(parent, tag, value: float | None) -> None:
    if value is not None:
        _sub(parent, tag, fmt_float(value))


def _w_int(parent, tag, value: int | None) -> None:
    if value is not None:
        _sub(parent, tag, str(int(value)))


def _w_vec(parent, tag, value) -> None:
    if value is None:
        return
    c = _sub(parent, tag)
    for name, v in zip(ELEMENT_ORDER[tag], value):
        _w_float(c, name, v)


def _w_pose(parent, obj) -> None:
    _w_vec(parent, "position", obj.position)
    _w_vec(parent, "orientation", obj.orientation)


def _w_named(parent, obj) -> None:
    _w_str(parent, "name", obj.name)
    _w_str(parent, "relativeTo", obj.relative_to)


def _write_oceanState(parent, o: OceanState) -> None:
    e = _sub(parent, "oceanState")
    for tag, v in (("windx", o.windx), ("windy", o.windy), ("windSpeed", o.wind_speed),
                   ("depth", o.depth), ("reflectionDamping", o.reflection_damping),
                   ("waveScale", o.wave_scale)):
        _w_float(e, tag, v)
    _w_int(e, "isNotChoppy", o.is_not_choppy)
    for tag, v in (("choppyFactor", o.choppy_factor), ("crestFoamHeight", o.crest_foam_height),
                   ("oceanSurfaceHeight", o.ocean_surface_height)):
        _w_float(e, tag, v)
    fog = _sub(e, "fog")
    _w_float(fog, "density", o.fog.density)
    _w_vec(fog, "color", o.fog.color)
    _w_vec(e, "color", o.color)
    _w_vec(e, "attenuation", o.attenuation)


def _write_showTrajectory(parent, t: ShowTrajectory) -> None:
    e = _sub(parent, "showTrajectory")
    _w_str(e, "target", t.target)
    _w_vec(e, "color", t.color)
    _w_int(e, "lineStyle", t.line_style)
    _w_float(e, "timeWindow", t.time_window)


def _write_simParams(parent, s: SimParams) -> None:
    e = _sub(parent, "simParams")
    _w_int(e, "disableShaders", s.disable_shaders)
    _w_int(e, "resw", s.resw)
    _w_int(e, "resh", s.resh)
    _w_vec(e, "offsetp", s.offsetp)
    _w_vec(e, "offsetr", s.offsetr)
    _w_int(e, "enablePhysics", s.enable_physics)
    _w_vec(e, "gravity", s.gravity)
    _w_float(e, "physicsFrequency", s.physics_frequency)
    _w_int(e, "physicsSubSteps", s.physics_sub_steps)
    _w_str(e, "physicsSolver", s.physics_solver)
    for t in s.show_trajectory:
        _write_showTrajectory(e, t)
    _w_float(e, "lightRate", s.light_rate)


def _write_camera(parent, c: MainCamera) -> None:
    e = _sub(parent, "camera")
    _w_int(e, "freeMotion", c.free_motion)
    _w_str(e, "objectToTrack", c.object_to_track)
    _w_float(e, "fov", c.fov)
    _w_float(e, "aspectRatio", c.aspect_ratio)
    _w_float(e, "near", c.near)
    _w_float(e, "far", c.far)
    _w_vec(e, "position", c.position)
    _w_vec(e, "lookAt", c.look_at)


def _write_parameters(parent, p: CameraParameters | None) -> None:
    if p is None:
        return
    e = _sub(parent, "parameters")
    for tag, v in zip(ELEMENT_ORDER["parameters"], (p.fx, p.fy, p.x0, p.y0, p.f, p.n, p.k)):
        _w_float(e, tag, v)


def _write_virtualCamera(parent, c: VirtualCamera) -> None:
    e = _sub(parent, "virtualCamera")
    _w_named(e, c)
    _w_int(e, "resw", c.resw)
    _w_int(e, "resh", c.resh)
    _w_pose(e, c)
    _w_float(e, "baseline", c.baseline)
    _w_str(e, "frameId", c.frame_id or None)
    _w_float(e, "fovy", c.fovy)
    _write_parameters(e, c.parameters)
    _w_float(e, "showpath", c.showpath)
    _w_int(e, "grayscale", c.grayscale)
    _w_float(e, "std", c.std)


def _write_virtualRangeImage(parent, c: VirtualRangeImage) -> None:
    e = _sub(parent, "virtualRangeImage")
    if c.underwater_particles:
        e.set("underwaterParticles", "true")
    _w_named(e, c)
    _w_int(e, "resw", c.resw)
    _w_int(e, "resh", c.resh)
    _w_pose(e, c)
    _w_str(e, "frameId", c.frame_id or None)
    _w_float(e, "fovy", c.fovy)
    _write_parameters(e, c.parameters)


def _write_structuredLightProjector(parent, s: StructuredLightProjector) -> None:
    e = _sub(parent, "structuredLightProjector")
    _w_named(e, s)
    _w_float(e, "fov", s.fov)
    _w_str(e, "image_name", s.image_name)
    _w_int(e, "laser", s.laser)
    _w_pose(e, s)


def _write_rangeSensor(parent, s: RangeSensor) -> None:
    e = _sub(parent, "rangeSensor")
    _w_named(e, s)
    _w_float(e, "range", s.range)
    _w_int(e, "visible", s.visible)
    _w_pose(e, s)


def _write_objectPicker(parent, s: ObjectPicker) -> None:
    e = _sub(parent, "objectPicker")
    _w_named(e, s)
    _w_float(e, "range", s.range)
    _w_pose(e, s)


def _write_simple_sensor(tag: str) -> Callable:
    def write(parent, s: Imu) -> None:
        e = _sub(parent, tag)
        _w_named(e, s)
        _w_pose(e, s)
        _w_float(e, "std", s.std)
    return write


_write_imu = _write_simple_sensor("imu")
_write_pressureSensor = _write_simple_sensor("pressureSensor")
_write_gpsSensor = _write_simple_sensor("gpsSensor")
_write_dvlSensor = _write_simple_sensor("dvlSensor")


def _write_multibeamSensor(parent, s: MultibeamSensor) -> None:
    e = _sub(parent, "multibeamSensor")
    if s.underwater_particles:
        e.set("underwaterParticles", "true")
    _w_named(e, s)
    _w_int(e, "visible", s.visible)
    _w_pose(e, s)
    for tag, v in (("initAngle", s.init_angle), ("finalAngle", s.final_angle),
                   ("angleIncr", s.angle_incr), ("range", s.range)):
        _w_float(e, tag, v)


def _write_echo(parent, d: EchoDevice) -> None:
    e = _sub(parent, "echo")
    _w_str(e, "name", d.name)
    _w_str(e, "info", d.info)


def _write_plugin_tool(tag: str) -> Callable:
    def write(parent, d: ForceSensor) -> None:
        e = _sub(parent, tag)
        _w_str(e, "name", d.name)
        _w_str(e, "target", d.target)
        _w_vec(e, "offsetp", d.offsetp)
        _w_vec(e, "offsetr", d.offsetr)
    return write


_write_ForceSensor = _write_plugin_tool("ForceSensor")
_write_DredgeTool = _write_plugin_tool("DredgeTool")


def _write_LedArray(parent, d: LedArray) -> None:
    e = _sub(parent, "LedArray")
    _w_named(e, d)
    _w_pose(e, d)
    _w_float(e, "radio", d.radio)
    _w_float(e, "space", d.space)


def _write_raw(parent, r: RawElement) -> None:
    assert r.tag in ELEMENT_ORDER[parent.tag]
    parent.append(etree.fromstring(r.xml))


def _write_vehicle(parent, v: Vehicle) -> None:
    e = _sub(parent, "vehicle")
    _w_str(e, "name", v.name)
    _w_str(e, "file", v.file)
    raw = {t: [r for r in v.raw if r.tag == t] for t in _RAW_TAGS}
    for r in raw["fdm"] + raw["tf"] + raw["vr"]:
        _write_raw(e, r)
    if v.joint_values:
        jv = _sub(e, "jointValues")
        for q in v.joint_values:
            _w_float(jv, "joint", q)
    _w_pose(e, v)
    _w_vec(e, "scaleFactor", v.scale)
    for items, write in ((v.virtual_cameras, _write_virtualCamera),
                         (v.structured_light_projectors, _write_structuredLightProjector),
                         (v.range_sensors, _write_rangeSensor),
                         (v.object_pickers, _write_objectPicker), (v.imus, _write_imu),
                         (v.pressure_sensors, _write_pressureSensor),
                         (v.gps_sensors, _write_gpsSensor), (v.dvl_sensors, _write_dvlSensor),
                         (v.range_images, _write_virtualRangeImage),
                         (v.multibeam_sensors, _write_multibeamSensor)):
        for s in items:
            write(e, s)
    if v.simulated_devices:
        sd = _sub(e, "simulatedDevices")
        for d in v.simulated_devices:
            _write_echo(sd, d)
    for items, write in ((v.echo_devices, _write_echo), (v.force_sensors, _write_ForceSensor),
                         (v.dredge_tools, _write_DredgeTool)):
        for d in items:
            write(e, d)
    for r in raw["CustomCommsDevice"] + raw["AcousticCommsDevice"]:
        _write_raw(e, r)
    if v.led_array is not None:
        _write_LedArray(e, v.led_array)


def _write_physics(parent, p: ObjectPhysics) -> None:
    e = _sub(parent, "physics")
    _w_float(e, "mass", p.mass)
    _w_vec(e, "inertia", p.inertia)
    _w_str(e, "collisionShapeType", p.collision_shape_type)
    _w_str(e, "collisionShape", p.collision_shape)
    _w_float(e, "linearDamping", p.linear_damping)
    _w_float(e, "angularDamping", p.angular_damping)
    _w_int(e, "isKinematic", p.is_kinematic)
    _w_vec(e, "minLinearLimit", p.min_linear_limit)
    _w_vec(e, "maxLinearLimit", p.max_linear_limit)
    _w_vec(e, "minAngularLimit", p.min_angular_limit)
    _w_vec(e, "maxAngularLimit", p.max_angular_limit)


def _write_object(parent, o: SceneObject) -> None:
    e = _sub(parent, "object")
    if o.buried is not None:
        e.set("buried", fmt_float(o.buried))
    _w_str(e, "name", o.name)
    _w_str(e, "file", o.file)
    _w_pose(e, o)
    _w_vec(e, "scaleFactor", o.scale)
    _w_vec(e, "offsetp", o.offsetp)
    _w_vec(e, "offsetr", o.offsetr)
    if o.physics is not None:
        _write_physics(e, o.physics)


def _write_ros_interface(parent, r) -> None:
    """One typed record -> its element; children the kind's DTD entry lacks are not written."""
    e = _sub(parent, r.kind)
    allowed = ELEMENT_ORDER[r.kind]

    def put(tag, value, writer=_w_str):
        if tag in allowed:
            writer(e, tag, value)

    if isinstance(r, VehicleTopicInterface):
        put("topic", r.topic)
        put("vehicleName", r.vehicle_name)
        put("rate", r.rate, _w_int)
    elif isinstance(r, SensorTopicInterface):
        put("name", r.name)
        put("topic", r.topic)
        put("rate", r.rate, _w_int)
    elif isinstance(r, CameraImageInterface):
        put("cameraName", r.camera_name)
        put("imageTopic", r.image_topic)
        put("infoTopic", r.info_topic)
        put("rate", r.rate, _w_int)
        put("depth", r.depth, _w_int)
    elif isinstance(r, WorldToROSTF):
        put("rootName", r.root_name)
        put("enableObjects", r.enable_objects, _w_int)
        put("rate", r.rate, _w_int)
    elif isinstance(r, ROSImageToHUD):
        for tag, v in (("width", r.width), ("height", r.height), ("posx", r.posx),
                       ("posy", r.posy)):
            put(tag, v, _w_int)
        put("scale", r.scale, _w_float)
        put("blackWhite", r.black_white, _w_int)
        put("imageTopic", r.image_topic)
        put("infoTopic", r.info_topic)
    elif isinstance(r, ROSPointCloudLoader):
        if not r.del_last_pcd:
            e.set("delLastPCD", "false")
        put("topic", r.topic)
    elif isinstance(r, RangeCameraToPCL):
        put("cameraName", r.camera_name)
        put("topic", r.topic)
        put("rate", r.rate, _w_int)
    elif isinstance(r, SimulatedDeviceROS):
        for d in r.devices:
            _write_ros_interface(e, d)
    else:
        raise TypeError(f"not a rosInterfaces record: {r!r}")


def _write_rosInterfaces(parent, records: tuple) -> None:
    kinds = list(ROS_INTERFACE_KINDS)
    e = _sub(parent, "rosInterfaces")
    for r in sorted(records, key=lambda r: kinds.index(r.kind)):
        _write_ros_interface(e, r)


def scene_to_xml(scene: Scene) -> str:
    """The scene as DTD-valid UWSim XML text (with its DOCTYPE), floats written exactly (repr)."""
    root = etree.Element("UWSimScene")
    _write_oceanState(root, scene.ocean)
    _write_simParams(root, scene.sim)
    if scene.camera is not None:
        _write_camera(root, scene.camera)
    for tag in ("nedOrigin", "netTracingScript", "CustomCommsChannel", "AcousticCommsChannel"):
        for r in scene.raw:
            if r.tag == tag:
                _write_raw(root, r)
    for v in scene.vehicles:
        _write_vehicle(root, v)
    for o in scene.objects:
        _write_object(root, o)
    if scene.ros_interfaces:
        _write_rosInterfaces(root, scene.ros_interfaces)
    etree.indent(root, space="  ")
    body = etree.tostring(root, encoding="unicode")
    return ('<?xml version="1.0"?>\n<!DOCTYPE UWSimScene SYSTEM "UWSimScene.dtd">\n'
            + body + "\n")


def write_scene(scene: Scene, path: str | Path) -> None:
    """Write a DTD-valid UWSim scene (with DOCTYPE) that parses back to an equal Scene.

    Atomic: the text goes to a temporary file in the same folder, then replaces `path`.
    UWSim needs UWSimScene.dtd beside the written file to open it.
    """
    path = Path(path)
    text = scene_to_xml(scene)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
