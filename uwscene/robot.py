"""URDF (+xacro) -> RobotSpec: links, joints, inertials, visuals/collisions, hydro tags, thrusters.

Frames: every `origin` is (xyz, rpy) of the child frame in the parent frame, URDF convention
(R = Rz(y) Ry(p) Rx(r)). Thruster maps are columns of T in the base-link frame, torques about the
base-link origin. Pure Python + numpy + lxml: no DART, OpenGL, yourdfpy or trimesh here.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Origin:
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Inertial:
    """Mass (kg), centre of mass frame `origin` in the link frame, inertia about the CoM in that frame."""
    mass: float
    origin: Origin = Origin()
    ixx: float = 0.0
    ixy: float = 0.0
    ixz: float = 0.0
    iyy: float = 0.0
    iyz: float = 0.0
    izz: float = 0.0


@dataclass(frozen=True)
class Material:
    name: str = ""
    rgba: tuple[float, float, float, float] | None = None
    texture: str | None = None  # resolved absolute path, or the file name as written when unresolved


@dataclass(frozen=True)
class Geometry:
    """One visual or collision element.

    kind: "box" (size xyz, m), "cylinder" (radius, length along z), "sphere" (radius),
    "mesh" (filename: resolved absolute path, or as written when unresolved; scale xyz).
    """
    kind: str
    origin: Origin = Origin()
    size: Vec3 | None = None
    radius: float | None = None
    length: float | None = None
    filename: str | None = None
    filename_as_written: str | None = None
    scale: Vec3 = (1.0, 1.0, 1.0)
    material: Material | None = None
    name: str = ""


@dataclass(frozen=True)
class Hydro:
    """freefloating's <buoyancy> / <fluid> tags of one link (notes/freefloating-gazebo.md section 1).

    compensation: buoyancy / weight; cob: centre of buoyancy in the link frame (m);
    limit_radius: surface fall-off half-width (m, 0 = step); density: multiplier of buoyancy,
    drag and added mass; linear/quadratic: (6,) damping on (x y z roll pitch yaw) of the link
    frame, N/(m/s) or N/(m/s)^2 (N m for the angular ones); added_mass: (36,) row-major or None.
    """
    compensation: float = 0.0
    cob: Vec3 = (0.0, 0.0, 0.0)
    limit_radius: float = 0.0
    density: float = 1.0
    linear: tuple[float, ...] = (0.0,) * 6
    quadratic: tuple[float, ...] = (0.0,) * 6
    added_mass: tuple[float, ...] | None = None
    source: str = "fluid"  # "fluid" | "buoyancy" | "both"
    line: int = 0


@dataclass(frozen=True)
class LinkSpec:
    name: str
    inertial: Inertial | None = None
    visuals: tuple[Geometry, ...] = ()
    collisions: tuple[Geometry, ...] = ()
    hydro: Hydro | None = None
    line: int = 0


@dataclass(frozen=True)
class Mimic:
    joint: str
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class JointSpec:
    """type: revolute | continuous | prismatic | fixed | floating | planar.

    lower/upper in rad or m (None when absent), effort (N or N m) and velocity (rad/s or m/s)
    limits (None when absent), damping/friction from <dynamics>.
    """
    name: str
    type: str
    parent: str
    child: str
    origin: Origin = Origin()
    axis: Vec3 = (1.0, 0.0, 0.0)
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None
    damping: float = 0.0
    friction: float = 0.0
    mimic: Mimic | None = None
    line: int = 0

    @property
    def movable(self) -> bool:
        return self.type in ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class ThrusterSpec:
    """One <thruster> of the freefloating_gazebo_control plugin.

    kind "fixed": `map` is its (6,) column of T (force xyz, torque about the base-link origin,
    base-link frame). kind "steering": `link` is a link on a moving joint; it pushes (0,0,-u) in
    that link's frame. effort: max |thrust| (N). name: <name> or thr<i> in file order.
    """
    name: str
    kind: str
    effort: float = 100.0
    map: tuple[float, ...] | None = None
    link: str | None = None
    line: int = 0


@dataclass(frozen=True)
class RobotSpec:
    name: str
    links: tuple[LinkSpec, ...]
    joints: tuple[JointSpec, ...]
    root: str
    base_link: str                      # the plugin's <link>, else the root
    thrusters: tuple[ThrusterSpec, ...] = ()
    body_command_topic: str | None = None
    joint_command_topic: str | None = None
    source: str = ""                    # the file it was read from (the xacro, when expanded)
    urdf_xml: str = ""                  # the expanded URDF text the spec was read from

    def link(self, name: str) -> LinkSpec:
        for lk in self.links:
            if lk.name == name:
                return lk
        raise KeyError(name)

    def joint(self, name: str) -> JointSpec:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)

    @property
    def movable_joints(self) -> tuple[JointSpec, ...]:
        """Movable, non-mimic joints in UWSim's order (depth-first from the root, children by joint name)."""
        raise NotImplementedError  # filled by the robot.py implementation


def load_robot(path: str | Path, resolver=None, diag=None) -> RobotSpec:
    """Read a URDF or xacro file into a RobotSpec (xacro expanded with `resolver` for $(find))."""
    raise NotImplementedError
