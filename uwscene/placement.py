"""Where things start in the world: vehicle and object poses, mesh transforms, joint positions.

One home for the placement rules that physics, the renderer, sync and check share (numpy only,
no DART or OpenGL). Frames: the scene ("localized world") frame maps into the OSG/DART world by
`world_from_scene` (simParams offsetp/offsetr, the vehicle rotation order); a vehicle's
`orientation` uses UWSim's vehicle order Rx Ry Rz, an object's the URDF order Rz Ry Rx
(docs/frames.md, section 3).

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


def object_mesh_transform(obj) -> np.ndarray:
    """(4,4) map of an object's mesh vertices into its frame: diag(scale) Rx Ry Rz(offsetr)
    (x - offsetp), UWSim's offsets."""
    M = np.eye(4)
    M[:3, :3] = np.diag(obj.scale) @ offset_rotation(obj)
    M[:3, 3] = -(M[:3, :3] @ np.asarray(obj.offsetp, float))
    return M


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
