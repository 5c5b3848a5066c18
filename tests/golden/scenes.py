"""The render tests' own small world, built from the scene/robot dataclasses (no parser needed).

A seabed (seeded relief, sandy vertex colours, written to a .ply), a box-shaped ROV with thrusters
and a 2-joint arm ending in a hook that carries the eye-in-hand camera, and a black box on the
seabed. World frame = scene frame (no offsets), z up, surface at z = 0.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from uwscene.robot import link_transforms, Geometry, JointSpec, LinkSpec, Material, Origin, RobotSpec
from uwscene.frames import homogeneous, rpy_rotation
from uwscene.scene import Fog, MainCamera, OceanState, Scene, SceneObject, SimParams, Vehicle, VirtualCamera

SEABED_Z = -12.0
BOX_OFFSET = (0.2, 0.1)   # black box centre from where the eye-in-hand optical axis meets the seabed (m)
YELLOW = Material("yellow", (0.95, 0.8, 0.1, 1.0))
DARK = Material("dark", (0.15, 0.15, 0.15, 1.0))
ORANGE = Material("orange", (1.0, 0.45, 0.05, 1.0))
GREY = Material("grey", (0.6, 0.6, 0.6, 1.0))

CLEAR = OceanState(fog=Fog(0.02, (0.0, 0.05, 0.3)), color=(0.0, 0.05, 0.3), attenuation=(0.008, 0.003, 0.002))
TURBID = OceanState(fog=Fog(0.15, (0.05, 0.12, 0.12)), color=(0.05, 0.12, 0.12), attenuation=(0.12, 0.09, 0.07))


def seabed_mesh(path: Path, size: float = 30.0, n: int = 60, seed: int = 0) -> Path:
    """A (n x n)-vertex seabed of side `size` m at z ~ 0 with gentle seeded relief; writes .ply."""
    import trimesh
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.linspace(-size / 2, size / 2, n), np.linspace(-size / 2, size / 2, n))
    z = np.zeros_like(x)
    for _ in range(6):
        k = rng.uniform(0.2, 0.9, 2)
        z += rng.uniform(0.05, 0.2) * np.sin(k[0] * x + rng.uniform(0, 6)) * np.cos(k[1] * y + rng.uniform(0, 6))
    verts = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    faces = np.vstack([np.column_stack([a, a + 1, a + n]), np.column_stack([a + 1, a + n + 1, a + n])])
    shade = 0.85 + 0.15 * rng.random(len(verts))
    colors = np.column_stack([0.76 * shade, 0.70 * shade, 0.50 * shade, np.ones(len(verts))])
    mesh = trimesh.Trimesh(verts, faces, vertex_colors=(colors * 255).astype(np.uint8), process=False)
    path = Path(path)
    mesh.export(path)
    return path


def _visual(kind, xyz=(0, 0, 0), rpy=(0, 0, 0), mat=GREY, **kw) -> Geometry:
    return Geometry(kind, origin=Origin(tuple(map(float, xyz)), tuple(map(float, rpy))), material=mat, **kw)


def rov_robot() -> RobotSpec:
    """Hull (x forward, z up), two side thrusters, arm Slew(z) -> Shoulder(y) -> hook (fixed)."""
    links = (
        LinkSpec("base_link", visuals=(
            _visual("box", mat=YELLOW, size=(1.4, 0.9, 0.5)),
            _visual("cylinder", (0, 0.6, 0), (math.pi / 2, 0, 0), DARK, radius=0.12, length=0.5),
            _visual("cylinder", (0, -0.6, 0), (math.pi / 2, 0, 0), DARK, radius=0.12, length=0.5))),
        LinkSpec("arm1", visuals=(_visual("cylinder", (0, 0, -0.1), mat=GREY, radius=0.06, length=0.2),)),
        LinkSpec("arm2", visuals=(_visual("box", (0, 0, -0.35), mat=GREY, size=(0.08, 0.08, 0.7)),)),
        LinkSpec("hook", visuals=(_visual("sphere", mat=DARK, radius=0.07),)),
    )
    joints = (
        JointSpec("Slew", "revolute", "base_link", "arm1", Origin((0.6, 0.0, -0.25), (0, 0, 0)),
                  axis=(0, 0, 1), lower=-1.5, upper=1.5),
        JointSpec("Shoulder", "revolute", "arm1", "arm2", Origin((0.0, 0.0, -0.2), (0, 0, 0)),
                  axis=(0, 1, 0), lower=-1.5, upper=1.5),
        JointSpec("HookJoint", "fixed", "arm2", "hook", Origin((0.0, 0.0, -0.72), (0, 0, 0))),
    )
    return RobotSpec("rov", links, joints, root="base_link", base_link="base_link")


def blackbox_robot() -> RobotSpec:
    return RobotSpec("blackbox", (LinkSpec("link", visuals=(
        _visual("box", (0, 0, 0.15), mat=ORANGE, size=(0.5, 0.35, 0.3)),
        _visual("cylinder", (0, 0, 0.33), (0, math.pi / 2, 0), DARK, radius=0.03, length=0.35))),),
        (), root="link", base_link="link")


def golden_world(tmp_dir: Path, ocean: OceanState = OceanState(), eye_res=(320, 240),
                 std: float = 0.005) -> tuple[Scene, dict[str, RobotSpec]]:
    """The test world (scene, robots). The seabed mesh is written into tmp_dir."""
    seabed = seabed_mesh(Path(tmp_dir) / "seabed.ply")
    eye = VirtualCamera("eye_in_hand", "hook", resw=eye_res[0], resh=eye_res[1],
                        position=(0.0, 0.0, -0.1), orientation=(0.0, 0.0, math.pi / 2), std=std)
    rov = Vehicle("rov", "rov.urdf", position=(0.0, 0.0, SEABED_Z + 3.2), orientation=(0.0, 0.0, 0.3),
                  joint_values=(0.2, -0.3), virtual_cameras=(eye,))
    # the black box sits where the camera's optical axis meets the seabed, shifted a little
    rel = link_transforms(rov_robot(), {"Slew": 0.2, "Shoulder": -0.3})["hook"]
    hook = homogeneous(rpy_rotation(rov.orientation, "vehicle"), rov.position) @ rel
    axis = -hook[:3, 2]
    t = (SEABED_Z - hook[2, 3]) / axis[2]
    target = hook[:3, 3] + t * axis
    box = Vehicle("blackbox", "blackbox.urdf", position=(target[0] + BOX_OFFSET[0],
                  target[1] + BOX_OFFSET[1], SEABED_Z), orientation=(0.0, 0.0, 0.5))
    terrain = SceneObject("terrain", seabed.name, path=seabed, position=(0.0, 0.0, SEABED_Z))
    cam = MainCamera(free_motion=1, fov=60.0, aspect_ratio=4 / 3, position=(-4.0, 3.5, SEABED_Z + 5.0),
                     look_at=(0.3, 0.0, SEABED_Z + 2.5))
    scene = Scene(path=Path(tmp_dir) / "golden.xml", ocean=ocean, sim=SimParams(resw=400, resh=300),
                  camera=cam, vehicles=(rov, box), objects=(terrain,))
    return scene, {"rov": rov_robot(), "blackbox": blackbox_robot()}
