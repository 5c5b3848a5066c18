"""`uwscene check`: a scene against the robots it names (layer 3, above scene and robot).

`check_scene` parses the scene, loads every vehicle's robot and warns where UWSim would drop or
change something silently: jointValues that do not fit (uwscene.placement's rule, clamped),
sensors relative to unknown links, a camera tracking nothing, rosInterfaces naming no vehicle,
camera or sensor. Warnings become errors under --strict (Diagnostics). Imports neither dartpy,
OpenGL, yourdfpy nor trimesh.
"""
from __future__ import annotations

from pathlib import Path

from .errors import Diagnostics, SceneError
from .placement import joint_values
from .resolve import Resolver
from .robot import load_robot
from .scene import (CameraImageInterface, RangeCameraToPCL, Scene, SensorTopicInterface,
                    VehicleTopicInterface, parse_scene)


def _link_names(spec) -> set[str]:
    return {lk.name for lk in spec.links}


def check_scene(path: str | Path, resolver=None, diag: Diagnostics | None = None):
    """Parse a scene and check it against its robots: -> (Scene, {vehicle name: RobotSpec}).

    Loads every vehicle's robot (`Vehicle.source`) with uwscene.robot.load_robot, checks the
    jointValues (uwscene.placement.joint_values: clamped + warned), that every sensor's `relativeTo`, the camera's objectToTrack
    and the rosInterfaces name things that exist (UWSim drops them otherwise: warnings).
    Raises SceneError on the first error. Imports neither dartpy, OpenGL, yourdfpy nor trimesh.
    """
    diag = diag if diag is not None else Diagnostics()
    scene = parse_scene(path, resolver, diag)
    if resolver is None:
        resolver = Resolver(Path(path).parent)
    file = scene.path
    robots = {}
    for v in scene.vehicles:
        try:
            spec = load_robot(v.source, resolver, diag)
        except SceneError as e:
            if e.file == str(file):
                raise
            # the fault is in the robot file; name it and where the scene names it
            raise SceneError(e.file, e.line, f"{e.message} (robot of vehicle '{v.name}', named "
                             f"at {file}:{v.file_line})") from None
        robots[v.name] = spec
        joint_values(v, spec, diag, file)   # warns about clamped, missing, extra values
        links = _link_names(spec)
        for s in v.sensors():
            if s.relative_to not in links:
                diag.warn(file, s.line, f"vehicle '{v.name}': {type(s).__name__} '{s.name}' is "
                          f"relative to unknown link '{s.relative_to}', UWSim drops it (links: "
                          f"{sorted(links)})")
        for d in v.force_sensors + v.dredge_tools:
            if d.target not in links:
                diag.warn(file, d.line, f"vehicle '{v.name}': {type(d).__name__} '{d.name}' "
                          f"targets unknown link '{d.target}' (links: {sorted(links)})")
    _check_references(scene, robots, diag)
    return scene, robots


def _check_references(scene: Scene, robots: dict, diag: Diagnostics) -> None:
    file = scene.path
    vnames = [v.name for v in scene.vehicles]
    cam = scene.camera
    if cam is not None and cam.object_to_track:
        veh, _, link = cam.object_to_track.partition("/")
        ok = veh in vnames and (not link or veh not in robots or link in _link_names(robots[veh]))
        if not ok:
            diag.warn(file, cam.line, f"camera objectToTrack '{cam.object_to_track}' names no "
                      f"vehicle/link (vehicles: {vnames}); UWSim uses a free trackball")
    cameras = {c.name for v in scene.vehicles for c in v.virtual_cameras + v.range_images}
    sensors = {s.name for v in scene.vehicles for s in v.sensors()} | {
        d.name for v in scene.vehicles
        for d in v.force_sensors + v.dredge_tools + v.echo_devices + v.simulated_devices}
    for r in scene.ros_interfaces:
        if isinstance(r, VehicleTopicInterface) and r.vehicle_name not in vnames:
            diag.warn(file, r.line, f"{r.kind}: unknown vehicleName '{r.vehicle_name}' "
                      f"(vehicles: {vnames})")
        elif isinstance(r, (CameraImageInterface, RangeCameraToPCL)) and r.camera_name not in cameras:
            diag.warn(file, r.line, f"{r.kind}: unknown cameraName '{r.camera_name}' "
                      f"(cameras: {sorted(cameras)})")
        elif (isinstance(r, SensorTopicInterface) and r.kind != "contactSensorToROS"
              and r.name not in sensors):
            diag.warn(file, r.line, f"{r.kind}: unknown sensor name '{r.name}' "
                      f"(sensors: {sorted(sensors)})")
