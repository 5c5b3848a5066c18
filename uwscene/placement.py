"""Where things start in the world: vehicle and object poses, mesh transforms, joint positions.

One home for the placement rules that physics, the renderer, sync and check share (numpy only,
no DART or OpenGL). Frames: the scene ("localized world") frame maps into the OSG/DART world by
`world_from_scene` (simParams offsetp/offsetr, the vehicle rotation order); a vehicle's
`orientation` uses UWSim's vehicle order Rx Ry Rz, an object's the URDF order Rz Ry Rx
(docs/frames.md, section 3). An object's .obj mesh is turned as OSG's OBJ reader turns it
(docs/scene_format.md, section 7).

Joint positions follow UWSim (docs/scene_format.md, section 4): `joint_values` here is the one
jointValues rule (fill order, clamp to the limits or +-pi, warnings), `robot.resolve_joint_positions`
the one mimic rule, and `initial_joint_positions` composes them into the spawn state that physics,
render, sync and check (uwscene.check) all use.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import Diagnostics
from .frames import homogeneous, rpy_rotation
from .robot import RobotSpec, link_transforms, resolve_joint_positions
from .scene import Vehicle


def world_from_scene(sim) -> np.ndarray:
    """(4,4) map of scene coordinates into the world (z up) for a scene's SimParams:
    p_world = Rx(offsetr.x) Ry(offsetr.y) Rz(offsetr.z) p + offsetp."""
    return homogeneous(rpy_rotation(sim.offsetr, "vehicle"), np.asarray(sim.offsetp, dtype=float))


def entity_rotation(entity) -> np.ndarray:
    """(3,3) rotation of a Vehicle's or SceneObject's `orientation` in the scene frame, in the
    order UWSim applies to that kind (vehicles "vehicle", objects "urdf")."""
    return rpy_rotation(entity.orientation, "vehicle" if isinstance(entity, Vehicle) else "urdf")


def scene_pose(entity) -> np.ndarray:
    """(4,4) pose of a vehicle's root link or an object's frame in the scene frame (no scale,
    no object offsets)."""
    return homogeneous(entity_rotation(entity), np.asarray(entity.position, dtype=float))


def world_pose(scene, entity) -> np.ndarray:
    """(4,4) pose of a vehicle's root link or an object's frame in the world."""
    return world_from_scene(scene.sim) @ scene_pose(entity)


def offset_rotation(obj) -> np.ndarray:
    """(3,3) rotation of an object's mesh `offsetr`: UWSim's vehicle order Rx Ry Rz."""
    return rpy_rotation(obj.offsetr, "vehicle")


#: What OpenSceneGraph's OBJ reader does to every .obj vertex unless told `-O noRotation`:
#: (x, y, z) -> (x, -z, y), Rx(+90 deg) (measured with osgconv; docs/scene_format.md, section 7).
OSG_OBJ_ROTATION = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def mesh_file_rotation(mesh) -> np.ndarray:
    """(3,3) rotation UWSim's loader (OSG) gives the vertices of scene object mesh file `mesh`:
    OSG_OBJ_ROTATION for an .obj, identity otherwise. Exact 0/1 entries, so a mesh authored
    with the inverse turn lands on bit-identical coordinates."""
    return OSG_OBJ_ROTATION if Path(str(mesh)).suffix.lower() == ".obj" else np.eye(3)


def object_mesh_transform(obj, mesh=None) -> np.ndarray:
    """(4,4) map of an object's mesh file vertices into its frame, as UWSim places them:
    diag(scale) Rx Ry Rz(offsetr) (R_osg x - offsetp), UWSim's offsets after OSG's read turn
    R_osg = mesh_file_rotation(mesh). `mesh`: the file as the scene names it (default the
    object's own file; its <collisionShape> for physics), never its twin or conversion."""
    mesh = mesh if mesh is not None else (obj.path if obj.path is not None else obj.file.strip())
    A = np.diag(obj.scale) @ offset_rotation(obj)
    M = np.eye(4)
    M[:3, :3] = A @ mesh_file_rotation(mesh)
    M[:3, 3] = -(A @ np.asarray(obj.offsetp, float))
    return M


def object_mesh_pose(obj, mesh=None) -> tuple[np.ndarray, np.ndarray, bool]:
    """object_mesh_transform split as SDF writes a mesh: a (4,4) rigid pose applied after a
    per-axis mesh scale (3,), and whether that split is exact. It is exact unless a
    non-uniform scaleFactor meets a non-zero offsetr (a scale then shears the turned axes); the
    read turn only permutes the scale's axes."""
    mesh = mesh if mesh is not None else (obj.path if obj.path is not None else obj.file.strip())
    Roff, Rosg = offset_rotation(obj), mesh_file_rotation(mesh)
    scale = np.asarray(obj.scale, float)
    pose = np.eye(4)
    pose[:3, :3] = Roff @ Rosg
    pose[:3, 3] = -scale * (Roff @ np.asarray(obj.offsetp, float))
    exact = not (np.any(obj.offsetr) and not np.allclose(scale, scale[0]))
    return pose, np.abs(Rosg.T) @ scale, exact


def joint_limits(joint) -> tuple[float, float]:
    """(lower, upper) UWSim clamps a joint value to: the URDF <limit> (urdfdom reads it for
    continuous joints too), or +-pi when the joint has none (or a degenerate one)."""
    lo, hi = joint.lower, joint.upper
    if lo is None or hi is None or lo >= hi:
        return (-np.pi, np.pi)
    return (float(lo), float(hi))


# jointValues: UWSim's rule, the one check, physics, render and sync apply (docs/scene_format.md,
# section 4); initial_joint_positions composes it with the mimic rule into the spawn state
def joint_values(vehicle, spec: RobotSpec, diag: Diagnostics | None = None,
                 file: str | Path | None = None) -> tuple[float, ...]:
    """A scene Vehicle's jointValues as UWSim applies them: one position per
    `spec.movable_joints` (rad or m), clamped to the joint's limits (+-pi without limits), 0 when
    missing (then clamped), extras ignored. Each clamp, missing or extra value is a warning on
    `diag` (an error under --strict); diag None: no warnings."""
    diag = diag if diag is not None else Diagnostics()
    movable = spec.movable_joints
    given = vehicle.joint_values
    line = vehicle.joint_values_line or vehicle.line
    if given and len(given) != len(movable):
        what = "ignored" if len(given) > len(movable) else "set to 0"
        diag.warn(file, line, f"vehicle '{vehicle.name}': {len(given)} jointValues for "
                  f"{len(movable)} movable joints {[j.name for j in movable]}; the extra/missing "
                  f"ones are {what}")
    out = []
    for i, j in enumerate(movable):
        q = float(given[i]) if i < len(given) else 0.0
        lo, hi = joint_limits(j)
        c = min(max(q, lo), hi)
        if c != q and i < len(given):
            at = vehicle.joint_lines[i] if i < len(vehicle.joint_lines) else line
            diag.warn(file, at, f"vehicle '{vehicle.name}': joint '{j.name}' value {q:g} is "
                      f"outside its limits [{lo:g}, {hi:g}] and is clamped to {c:g}")
        out.append(c)
    return tuple(out)


def initial_joint_positions(vehicle, spec: RobotSpec, diag: Diagnostics | None = None,
                            file: str | Path | None = None) -> dict[str, float]:
    """{joint: position} of every movable joint at spawn: `joint_values`, then mimic joints from
    their master (fixed and floating joints are left out)."""
    q = joint_values(vehicle, spec, diag, file)
    every = resolve_joint_positions(spec, {j.name: x for j, x in zip(spec.movable_joints, q)})
    return {j.name: every[j.name] for j in spec.joints if j.movable}


def initial_link_poses(scene, robots: dict[str, RobotSpec], *,
                       scaled: bool = False) -> dict[str, dict[str, np.ndarray]]:
    """entity -> link -> (4,4) world pose of every vehicle's links at spawn (vehicles without
    a robot in `robots` are left out). scaled: include the vehicle's scaleFactor (the renderer
    draws it; physics does not simulate it). No warnings (check gives them)."""
    out = {}
    for v in scene.vehicles:
        spec = robots.get(v.name)
        if spec is None:
            continue
        root = world_pose(scene, v)
        if scaled:
            root = root @ np.diag((*v.scale, 1.0))
        rel = link_transforms(spec, dict(zip((j.name for j in spec.movable_joints),
                                             joint_values(v, spec))))
        out[v.name] = {link: root @ m for link, m in rel.items()}
    return out
