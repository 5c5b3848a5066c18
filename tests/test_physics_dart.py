"""PhysicsWorld against analytic solutions (named tolerances), on RobotSpecs built here and on the
project's own robots."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from uwscene.errors import Diagnostics, SimulationError
from uwscene.layouts import StateLayout
from uwscene.physics_dart import PhysicsWorld
from uwscene.robot import (Geometry, Hydro, Inertial, JointSpec, LinkSpec, Mimic, Origin,
                           RobotSpec, link_transforms, load_robot)
from uwscene.scene import OceanState, Scene, SceneObject, SimParams, Vehicle

from meshfaults import BAD_MESHES, write_bad_meshes

REPO = Path(__file__).resolve().parents[1]
G = 9.81

TOL_NEUTRAL_DRIFT_M = 1e-3        # neutral body over 10 s
TOL_TERMINAL_REL = 0.02           # terminal rise speed
TOL_CURRENT_REL = 0.01            # speed reached in a current
TOL_FLOAT_HEIGHT_M = 0.01         # floating height from the cosine fall-off
TOL_UPRIGHT_DEG = 1.0             # keel effect
PEAK_FLOOR_DEG = 1e-3             # roll peaks below this are round-off and sampling, not motion
TOL_REST_DRIFT_M = 1e-3           # box resting / landed on the seabed mesh
TOL_PERIOD_REL = 0.01             # pendulum small-angle period
TOL_POSE = 1e-9                   # compiled FK vs DART / robot.link_transforms
TOL_LIMIT_RAD = 0.01              # joint limit overshoot under a large effort
TOL_MIMIC_RAD = 1e-4              # mimic joint vs multiplier * master + offset (DART coupler)


# ----------------------------------------------------------------------------- builders
def box_inertial(m, size, xyz=(0.0, 0.0, 0.0)):
    a, b, c = size
    return Inertial(mass=m, origin=Origin(xyz=xyz), ixx=m * (b * b + c * c) / 12,
                    iyy=m * (a * a + c * c) / 12, izz=m * (a * a + b * b) / 12)


def box_robot(name="box", m=10.0, size=(0.4, 0.3, 0.2), hydro=None, collide=True):
    lk = LinkSpec("base_link", inertial=box_inertial(m, size),
                  collisions=(Geometry("box", size=size),) if collide else (), hydro=hydro)
    return RobotSpec(name=name, links=(lk,), joints=(), root="base_link", base_link="base_link")


def scene_of(*vehicles, objects=(), surface=0.0, sim=SimParams()):
    return Scene(path=Path("/nonexistent/test.xml"), ocean=OceanState(ocean_surface_height=surface),
                 sim=sim, vehicles=tuple(vehicles), objects=tuple(objects))


def world_of(robots: dict, *vehicles, **kw):
    diag = kw.pop("diag", Diagnostics())
    return PhysicsWorld(scene_of(*vehicles, **kw), robots, diag=diag)


def seabed_mesh(path: Path, half=4.0, n=17, amp=0.08) -> Path:
    """A gently undulating triangulated seabed around z = 0 (format by suffix)."""
    import trimesh
    xs = np.linspace(-half, half, n)
    X, Y = np.meshgrid(xs, xs)
    Z = amp * np.sin(0.7 * X) * np.cos(0.5 * Y)
    V = np.c_[X.ravel(), Y.ravel(), Z.ravel()]
    F = [[i * n + j, i * n + j + 1, (i + 1) * n + j + 1] for i in range(n - 1) for j in range(n - 1)]
    F += [[i * n + j, (i + 1) * n + j + 1, (i + 1) * n + j] for i in range(n - 1) for j in range(n - 1)]
    trimesh.Trimesh(V, np.array(F)).export(str(path))
    return path


def terrain(path: Path) -> SceneObject:
    return SceneObject("terrain", path.name, path=path)


def run_sampled(pw, seconds, every, fn):
    out = []
    for _ in range(int(round(seconds / every))):
        pw.step(int(round(every / pw.dt)))
        out.append(fn(pw))
    return np.array(out)


# ----------------------------------------------------------------------------- hydro statics/dynamics
def test_neutral_body_stays_put():
    spec = box_robot(hydro=Hydro(compensation=1.0))
    pw = world_of({"box": spec}, Vehicle("box", "b.urdf", position=(1.0, 2.0, -20.0)))
    p0 = pw.entity_state("box").position.copy()
    pw.step(10_000)
    assert pw.time == pytest.approx(10.0)
    assert np.linalg.norm(pw.entity_state("box").position - p0) < TOL_NEUTRAL_DRIFT_M


@pytest.mark.parametrize("kind", ["quadratic", "linear"])
def test_terminal_rise_speed(kind):
    m, k = 10.0, 20.0
    damp = (0, 0, k, 0, 0, 0)
    h = Hydro(compensation=1.02, quadratic=damp) if kind == "quadratic" else Hydro(compensation=1.02, linear=damp)
    pw = world_of({"box": box_robot(m=m, hydro=h)}, Vehicle("box", "b.urdf", position=(0, 0, -60.0)))
    pw.step(8000)
    vz = pw.entity_state("box").v_world[2]
    expect = math.sqrt(m * G * 0.02 / k) if kind == "quadratic" else m * G * 0.02 / k
    assert vz == pytest.approx(expect, rel=TOL_TERMINAL_REL)


def test_neutral_body_follows_current_without_overshoot():
    m, k, c = 10.0, 5.0, 0.2
    h = Hydro(compensation=1.0, linear=(k, k, k, 1, 1, 1))
    pw = world_of({"box": box_robot(m=m, hydro=h)}, Vehicle("box", "b.urdf", position=(0, 0, -30.0)))
    pw.set_current((c, 0.0, 0.0))
    vx = run_sampled(pw, 20.0, 0.01, lambda w: w.entity_state("box").v_world[0])
    assert abs(vx[-1] - c) < TOL_CURRENT_REL * c
    assert vx.max() <= c * (1 + 1e-9)
    # first order: v = c (1 - exp(-k t / m)), reached within 1% at t = -m/k ln 0.01 = 9.2 s
    t_reach = (np.argmax(np.abs(vx - c) < TOL_CURRENT_REL * c) + 1) * 0.01
    assert t_reach == pytest.approx(-m / k * math.log(TOL_CURRENT_REL), abs=0.05)


def test_floating_height_from_cosine_falloff():
    m, comp, r = 10.0, 2.0, 0.5
    h = Hydro(compensation=comp, limit_radius=r, linear=(0, 0, 60.0, 5, 5, 5))
    pw = world_of({"buoy": box_robot(name="buoy", m=m, hydro=h, collide=False)},
                  Vehicle("buoy", "b.urdf", position=(0, 0, -1.0)), surface=0.5)
    pw.step(12_000)
    # equilibrium: comp * cos(pi/4 (d/r + 1)) = 1  ->  d = r (4/pi acos(1/comp) - 1)
    d = r * (4 / math.pi * math.acos(1 / comp) - 1)
    assert pw.entity_state("buoy").position[2] == pytest.approx(0.5 + d, abs=TOL_FLOAT_HEIGHT_M)


def test_keel_rights_the_project_g500():
    diag = Diagnostics()
    spec = load_robot(REPO / "robots" / "g500" / "g500.xacro", None, diag)
    pw = world_of({"g500": spec}, Vehicle("g500", "g500.urdf", position=(0, 0, -60.0),
                                          orientation=(math.radians(30), 0, 0)), diag=diag)
    assert pw.entity_state("g500").rpy[0] == pytest.approx(math.radians(30), abs=1e-9)
    roll = np.degrees(run_sampled(pw, 30.0, 0.01, lambda w: w.entity_state("g500").rpy[0]))
    a = np.abs(roll)
    peaks = [a[i] for i in range(1, len(a) - 1)
             if a[i] >= a[i - 1] and a[i] > a[i + 1] and a[i] > PEAK_FLOOR_DEG]
    assert len(peaks) >= 2, "expected an oscillation"
    assert all(q < p for p, q in zip(peaks, peaks[1:]))
    assert a[-1] < TOL_UPRIGHT_DEG and max(a[-100:]) < TOL_UPRIGHT_DEG


# ----------------------------------------------------------------------------- contacts
def test_box_rests_on_seabed_mesh(tmp_path):
    mesh = seabed_mesh(tmp_path / "seabed.ply")   # .ply: OSG (so placement) turns an .obj
    spec = box_robot(hydro=Hydro(compensation=0.5, linear=(20, 20, 20, 2, 2, 2)))
    pw = world_of({"box": spec}, Vehicle("box", "b.urdf", position=(0.5, 0.5, 0.25)),
                  objects=[terrain(mesh)], surface=30.0)
    pw.step(1500)                              # settle on the mesh
    p0 = pw.entity_state("box").position.copy()
    pw.step(10_000)
    assert pw.contact_counts()["box"]["base_link"] > 0
    assert np.linalg.norm(pw.entity_state("box").position - p0) < TOL_REST_DRIFT_M


def test_dropped_box_lands_and_stays(tmp_path):
    mesh = seabed_mesh(tmp_path / "seabed.ply")   # .ply: OSG (so placement) turns an .obj
    spec = box_robot(hydro=Hydro(compensation=0.0, quadratic=(10, 10, 10, 1, 1, 1)))
    pw = world_of({"box": spec}, Vehicle("box", "b.urdf", position=(-1.0, 0.3, 1.5)),
                  objects=[terrain(mesh)], surface=30.0)
    pw.step(3000)
    p_land = pw.entity_state("box").position.copy()
    assert p_land[2] < 0.25 and pw.contact_counts()["box"]["base_link"] > 0
    pw.step(5000)
    assert np.linalg.norm(pw.entity_state("box").position - p_land) < TOL_REST_DRIFT_M


# ----------------------------------------------------------------------------- articulation
def pendulum_robot(L=0.8, m=2.0, size=(0.1, 0.1, 0.1)):
    """A 1e5 kg neutral pivot (it barely moves) and a box bob without hydro on a revolute joint."""
    pivot = LinkSpec("pivot", inertial=box_inertial(1e5, (1, 1, 1)), hydro=Hydro(compensation=1.0))
    bob = LinkSpec("bob", inertial=box_inertial(m, size, xyz=(0, 0, -L)))
    j = JointSpec("swing", "continuous", "pivot", "bob", axis=(0.0, 1.0, 0.0))
    return RobotSpec("pend", (pivot, bob), (j,), "pivot", "pivot")


def test_pendulum_small_angle_period():
    L, m, s = 0.8, 2.0, 0.1
    spec = pendulum_robot(L, m, (s, s, s))
    pw = world_of({"pend": spec}, Vehicle("pend", "p.urdf", position=(0, 0, -10), joint_values=(0.05,)))
    theta = run_sampled(pw, 6.0, 0.001, lambda w: w.entity_state("pend").q[0])
    I_pivot = m * s * s / 6 + m * L * L
    T = 2 * math.pi * math.sqrt(I_pivot / (m * G * L))
    # downward zero crossings, linearly interpolated
    t = (np.arange(len(theta)) + 1) * 0.001
    cross = [t[i] + theta[i] / (theta[i] - theta[i + 1]) * 0.001
             for i in range(len(theta) - 1) if theta[i] > 0 >= theta[i + 1]]
    period = np.diff(cross).mean()
    assert len(cross) >= 3
    assert period == pytest.approx(T, rel=TOL_PERIOD_REL)


def arm_robot(mimic=True):
    """A neutral base with a 2-joint arm (limits, effort limits, damping) and an optional mimic finger."""
    base = LinkSpec("base_link", inertial=box_inertial(50.0, (1, 0.6, 0.4)),
                    collisions=(Geometry("box", size=(1, 0.6, 0.4)),), hydro=Hydro(compensation=1.0))
    l1 = LinkSpec("l1", inertial=box_inertial(1.0, (0.1, 0.1, 0.4), xyz=(0, 0, -0.2)),
                  collisions=(Geometry("box", origin=Origin(xyz=(0, 0, -0.2)), size=(0.1, 0.1, 0.4)),),
                  hydro=Hydro(compensation=1.0, cob=(0, 0, -0.2)))
    l2 = LinkSpec("l2", inertial=box_inertial(0.5, (0.1, 0.1, 0.3), xyz=(0, 0, -0.15)),
                  hydro=Hydro(compensation=1.0, cob=(0, 0, -0.15), linear=(1, 1, 1, 0.1, 0.1, 0.1)))
    tip = LinkSpec("tip", inertial=box_inertial(0.1, (0.05, 0.05, 0.05)))
    fing = LinkSpec("finger", inertial=box_inertial(0.1, (0.05, 0.05, 0.05)))
    joints = [
        JointSpec("j1", "revolute", "base_link", "l1", origin=Origin(xyz=(0.3, 0, -0.2)),
                  axis=(0, 0, 1), lower=-1.0, upper=1.0, effort=5.0, velocity=1.0, damping=0.5),
        JointSpec("j2", "revolute", "l1", "l2", origin=Origin(xyz=(0, 0, -0.4), rpy=(0.1, 0.2, 0.3)),
                  axis=(0, 1, 0), lower=-0.5, upper=0.8, effort=2.0, velocity=1.0, friction=0.01),
        JointSpec("tip_mount", "fixed", "l2", "tip", origin=Origin(xyz=(0, 0, -0.3))),
        JointSpec("jf", "revolute", "l2", "finger", origin=Origin(xyz=(0.05, 0, -0.3)), axis=(1, 0, 0),
                  lower=-2, upper=2, effort=1.0, mimic=Mimic("j2", -1.0, 0.1) if mimic else None),
    ]
    links = (base, l1, l2, tip, fing)
    return RobotSpec("arm", links, tuple(joints), "base_link", "base_link")


def test_compiled_kinematics_match_dart_and_robot_module():
    spec = arm_robot()
    pw = world_of({"arm": spec}, Vehicle("arm", "a.urdf", position=(1, 2, -5), orientation=(0.3, -0.2, 0.5),
                                         joint_values=(0.4, 0.3)), sim=SimParams(offsetp=(1, 0, 2),
                                                                                 offsetr=(0.1, 0, 0.2)))
    pw.apply_control("arm", np.zeros(6), (0.7, -0.3))
    pw.set_current((0.1, 0.2, 0))
    pw.step(200)
    poses = pw.link_poses()["arm"]
    skel = pw.world.getSkeleton("arm")
    for name, T in poses.items():
        Td = skel.getBodyNode(name).getWorldTransform().matrix()
        assert np.allclose(T, Td, atol=TOL_POSE), name
    st = pw.entity_state("arm")
    q = dict(zip(st.joint_names, st.q))
    rel = link_transforms(spec, q)
    root = poses["base_link"]
    for name in ("l1", "l2", "tip"):
        assert np.allclose(root @ rel[name], poses[name], atol=1e-6), name
    # velocities: compiled (world) vs DART's body spatial velocity
    for name in ("l2", "tip"):
        b = skel.getBodyNode(name)
        w, v = pw.link_twists()["arm"][name]
        R = poses[name][:3, :3]
        sv = b.getSpatialVelocity()
        assert np.allclose(R.T @ w, sv[:3], atol=1e-9)
        assert np.allclose(R.T @ v, sv[3:], atol=1e-9)
    # entity state: scene frame position/orientation and body-frame velocities
    W = pw.world_from_scene
    Ts = np.linalg.inv(W) @ root
    assert np.allclose(st.position, Ts[:3, 3]) and st.joint_names == ("j1", "j2")
    from uwscene.frames import quaternion_matrix, rpy_rotation
    assert np.allclose(rpy_rotation(st.rpy), Ts[:3, :3]) and np.allclose(quaternion_matrix(st.quaternion_xyzw), Ts[:3, :3])
    assert np.allclose(Ts[:3, :3] @ st.v_body, st.v_world) and np.allclose(Ts[:3, :3] @ st.w_body, st.w_world)


def test_spawn_pose_in_scene_frame():
    spec = box_robot(hydro=Hydro(compensation=1.0))
    sim = SimParams(offsetp=(3.0, -1.0, 0.5), offsetr=(math.pi, 0.0, -math.pi / 2))
    pw = world_of({"box": spec}, Vehicle("box", "b.urdf", position=(1, 2, 3), orientation=(0.2, 0.1, -0.4)), sim=sim)
    st = pw.entity_state("box")
    from uwscene.frames import rpy_rotation
    from uwscene.placement import world_from_scene
    assert np.allclose(st.position, (1, 2, 3))
    assert np.allclose(world_from_scene(sim), pw.world_from_scene)
    assert np.allclose(rpy_rotation(st.rpy), rpy_rotation((0.2, 0.1, -0.4), "vehicle"))


def test_joint_limits_efforts_mimic():
    pw = world_of({"arm": arm_robot()}, Vehicle("arm", "a.urdf", position=(0, 0, -5), joint_values=(5.0, 0.0)))
    st = pw.entity_state("arm")
    assert st.q[0] == pytest.approx(1.0)                    # initial value clamped to the limit
    pw.apply_control("arm", np.zeros(6), (-100.0, 100.0))
    st = pw.entity_state("arm")
    assert list(st.effort) == [-5.0, 2.0] and list(st.effort_limit) == [5.0, 2.0]
    pw.step(3000)
    st = pw.entity_state("arm")
    assert st.q[0] >= -1.0 - TOL_LIMIT_RAD and st.q[1] <= 0.8 + TOL_LIMIT_RAD
    assert st.q[1] > 0.5                                     # it did move to the limit
    jf = pw.world.getSkeleton("arm").getJoint("jf").getPosition(0)
    assert jf == pytest.approx(-1.0 * st.q[1] + 0.1, abs=TOL_MIMIC_RAD)
    with pytest.raises(ValueError, match=r"efforts \(2,\) expected"):
        pw.apply_control("arm", np.zeros(6), (1.0,))


def test_body_wrench_in_base_frame_and_only_under_water():
    m = 10.0
    spec = box_robot(m=m, hydro=Hydro(compensation=1.0), collide=False)
    yaw = math.pi / 2
    pw = world_of({"box": spec}, Vehicle("box", "b.urdf", position=(0, 0, -5), orientation=(0, 0, yaw)))
    pw.apply_control("box", (2.0, 0, 0, 0, 0, 0))            # body +x is world +y
    pw.step(1000)
    v = pw.entity_state("box").v_world
    assert np.allclose(v, (0, 2.0 / m * 1.0, 0), atol=1e-6)
    assert np.allclose(pw.entity_state("box").v_body, (0.2, 0, 0), atol=1e-6)
    # above the surface thrust does nothing (and gravity acts: no buoyancy out of the water)
    pw2 = world_of({"box": spec}, Vehicle("box", "b.urdf", position=(0, 0, 5)))
    pw2.apply_control("box", (0, 0, 1000.0, 0, 0, 0))
    pw2.step(100)
    assert pw2.entity_state("box").v_world[2] == pytest.approx(-G * 0.1, rel=1e-6)


def test_body_torque_about_base_origin():
    m, size = 10.0, (0.4, 0.3, 0.2)
    spec = box_robot(m=m, size=size, hydro=Hydro(compensation=1.0), collide=False)
    pw = world_of({"box": spec}, Vehicle("box", "b.urdf", position=(0, 0, -5), orientation=(math.pi / 2, 0, 0)))
    pw.apply_control("box", (0, 0, 0, 0, 0, 0.1))            # about body z = world -y (rolled 90 deg)
    pw.step(100)
    izz = m * (size[0] ** 2 + size[1] ** 2) / 12
    st = pw.entity_state("box")
    assert np.allclose(st.w_body, (0, 0, 0.1 / izz * 0.1), atol=1e-9)
    assert np.allclose(st.w_world, (0, -0.1 / izz * 0.1, 0), atol=1e-9)
    assert np.allclose(st.v_world, 0, atol=1e-12)             # a pure torque: the origin (CoM) stays


def test_link_force_swings_its_joint():
    pw = world_of({"arm": arm_robot(mimic=False)}, Vehicle("arm", "a.urdf", position=(0, 0, -5)))
    q0 = pw.entity_state("arm").q.copy()
    pw.set_link_force("arm", "tip", (1.0, 0, 0))             # 0.3 m below j2 (axis y): torque -0.3 N m
    pw.step(50)
    assert pw.entity_state("arm").q[1] < q0[1] - 1e-4
    pw.set_link_force("arm", "tip", (0, 0, 0))
    with pytest.raises(KeyError, match="expected one of"):
        pw.set_link_force("arm", "nolink", (1, 0, 0))


def test_divergence_names_entity_link_time():
    spec = box_robot(hydro=Hydro(compensation=1.0), collide=False)
    pw = world_of({"box": spec}, Vehicle("box", "b.urdf", position=(0, 0, -50)))
    pw.apply_control("box", (2e7, 0, 0, 0, 0, 0))            # 2e6 m/s^2: 2e3 m/s after 1 ms
    with pytest.raises(SimulationError) as ei:
        pw.step(100)
    e = ei.value
    assert e.entity == "box" and e.link == "base_link" and e.time == pytest.approx(0.001)


def test_added_mass_is_simulated_without_warning():
    """Added mass is simulated (tests/test_added_mass.py): no 'not simulated' warning left."""
    diag = Diagnostics()
    spec = box_robot(hydro=Hydro(compensation=1.0, added_mass=tuple(np.eye(6).ravel())))
    world_of({"box": spec}, Vehicle("box", "b.urdf", position=(0, 0, -5)), diag=diag)
    assert not any("added mass" in w for w in diag.warnings), diag.warnings


def test_osg_terrain_warns_and_is_skipped(tmp_path):
    ive = tmp_path / "terrain.ive"
    ive.write_bytes(b"\0")
    diag = Diagnostics()
    pw = world_of({"box": box_robot(hydro=Hydro(compensation=0.0))}, Vehicle("box", "b.urdf", position=(0, 0, 1)),
                  objects=[terrain(ive)], diag=diag, surface=10.0)
    assert any("OSG mesh" in w for w in diag.warnings)
    assert pw.world.getNumSkeletons() == 1


def test_unreadable_meshes_warn_and_get_no_collision(tmp_path):
    """Missing, empty and corrupt meshes: as static objects and as a link's collision, one
    warning each and no collision shape; the vehicle is still built."""
    from uwscene.scene import ObjectPhysics
    objects = [SceneObject(f"o{k}", p.name, path=p, physics=ObjectPhysics(mass=0.0))
               for k, p in enumerate(write_bad_meshes(tmp_path / "objects").values())]
    collisions = tuple(Geometry("mesh", filename=str(p)) for p in write_bad_meshes(tmp_path / "links").values())
    lk = LinkSpec("base_link", inertial=box_inertial(2.0, (0.2, 0.2, 0.2)), collisions=collisions,
                  hydro=Hydro(compensation=1.0))
    spec = RobotSpec("m", (lk,), (), "base_link", "base_link")
    diag = Diagnostics()
    pw = world_of({"m": spec}, Vehicle("m", "m.urdf"), objects=objects, diag=diag, surface=10.0)
    assert pw.world.getNumSkeletons() == 1 and pw.entities == ("m",)
    assert pw.world.getSkeleton(0).getBodyNode(0).getNumShapeNodes() == 0
    for name in BAD_MESHES:
        for where in ("objects", "links"):
            hits = [w for w in diag.warnings if f"{where}/{name}" in w]
            assert len(hits) == 1 and ("could not be loaded" in hits[0] or "not found" in hits[0]), (name, diag.warnings)


def test_mesh_loader_programming_errors_are_not_swallowed(tmp_path, monkeypatch):
    """Only what the loaders raise for bad files becomes a warning: a TypeError propagates."""
    import trimesh

    from uwscene.scene import ObjectPhysics

    def broken(*args, **kwargs):
        raise TypeError("a bug, not a bad file")
    monkeypatch.setattr(trimesh, "load", broken)
    cube = SceneObject("cube", "cube.stl", path=tmp_path / "cube.stl", physics=ObjectPhysics(mass=0.0))
    with pytest.raises(TypeError, match="a bug"):
        world_of({}, objects=[cube])


def test_physics_object_falls_and_static_object_collides(tmp_path):
    import trimesh
    trimesh.creation.box(extents=(0.2, 0.2, 0.2)).export(str(tmp_path / "cube.stl"))
    from uwscene.scene import ObjectPhysics
    cube = SceneObject("cube", "cube.stl", path=tmp_path / "cube.stl", position=(0, 0, 2.0),
                       physics=ObjectPhysics(mass=2.0))
    slab = SceneObject("slab", "cube.stl", path=tmp_path / "cube.stl", position=(0, 0, 0.0), scale=(20, 20, 1),
                       physics=ObjectPhysics(mass=0.0))
    pw = world_of({}, objects=[cube, slab], surface=10.0)
    assert pw.entities == ("cube",)
    pw.step(300)
    # DART's semi-implicit Euler: z_n = z_0 - g dt^2 n (n + 1) / 2
    assert pw.entity_state("cube").position[2] == pytest.approx(2.0 - G * 1e-6 * 300 * 301 / 2, abs=1e-9)
    pw.step(1500)
    assert pw.entity_state("cube").position[2] == pytest.approx(0.2, abs=0.01)   # on the 0.2 m slab


def test_project_vehicle_has_no_self_contacts_at_rest():
    diag = Diagnostics()
    spec = load_robot(REPO / "robots" / "g500" / "g500_arm.xacro", None, diag)
    pw = world_of({"g500": spec}, Vehicle("g500", "g.urdf", position=(0, 0, -20)), diag=diag)
    pw.step(200)
    assert all(n == 0 for n in pw.contact_counts()["g500"].values())
    assert len(pw.contact_counts()["g500"]) >= 2


def test_same_world_twice_is_bit_identical(tmp_path):
    mesh = seabed_mesh(tmp_path / "seabed.ply")   # .ply: OSG (so placement) turns an .obj

    def run():
        spec = box_robot(hydro=Hydro(compensation=0.3, quadratic=(10, 10, 10, 1, 1, 1)))
        arm = arm_robot()
        pw = world_of({"box": spec, "arm": arm}, Vehicle("box", "b.urdf", position=(0.2, 0.1, 0.6)),
                      Vehicle("arm", "a.urdf", position=(0, 0, 3), joint_values=(0.2, 0.1)),
                      objects=[terrain(mesh)], surface=10.0)
        pw.set_current((0.1, -0.05, 0))
        pw.apply_control("arm", np.zeros(6), (0.5, 0.0))
        pw.step(700)
        pw.apply_control("arm", (1, 2, 3, 0.1, 0.2, 0.3), (0.5, 0.0))
        pw.step(700)
        return b"".join(s.getPositions().tobytes() + s.getVelocities().tobytes()
                        for s in (pw.world.getSkeleton("box"), pw.world.getSkeleton("arm")))
    assert run() == run()


def test_snapshot_restore_replays():
    pw = world_of({"arm": arm_robot()}, Vehicle("arm", "a.urdf", position=(0, 0, -5)))
    pw.apply_control("arm", np.zeros(6), (1.0, 0.0))
    snap = pw.snapshot()
    pw.step(300)
    a = pw.entity_state("arm").q.copy()
    pw.apply_control("arm", np.zeros(6), (-1.0, 0.0))
    pw.restore(snap)
    assert pw.time == 0.0 and pw.entity_state("arm").effort[0] == 1.0
    pw.step(300)
    assert np.array_equal(pw.entity_state("arm").q, a)


def test_project_blackbox_scene_builds_and_box_rests():
    from uwscene.resolve import Resolver
    from uwscene.scene import parse_scene
    path = REPO / "scenes" / "blackbox_recovery.xml"
    diag = Diagnostics()
    res = Resolver(path.parent)
    scene = parse_scene(path, res, diag)
    robots = {v.name: load_robot(v.source or v.path, res, diag) for v in scene.vehicles}
    pw = PhysicsWorld(scene, robots, diag=diag, resolver=res)
    assert pw.entities == tuple(v.name for v in scene.vehicles)
    g = pw.entity_state("g500")
    veh = scene.vehicle("g500")
    assert np.allclose(g.position, veh.position)
    assert np.allclose(g.q, veh.joint_values[:len(g.q)])
    assert pw.world.getNumSkeletons() >= 3                   # + the terrain mesh
    pw.step(500)
    p0 = pw.entity_state("blackbox").position.copy()
    pw.step(2000)
    counts = pw.contact_counts()
    assert counts["blackbox"]["blackbox_link"] > 0
    # the identity lookup counts what DART's contact list says, shape by shape name
    by_name: dict = {}
    for c in pw.world.getLastCollisionResult().getContacts():
        for obj in (c.collisionObject1, c.collisionObject2):
            ent, link = obj.getShapeFrame().getName().split("/")[:2]
            by_name[(ent, link)] = by_name.get((ent, link), 0) + 1
    assert {(e, lk): n for e, d in counts.items() for lk, n in d.items() if n} == \
        {k: n for k, n in by_name.items() if k[0] in counts}
    assert np.linalg.norm(pw.entity_state("blackbox").position - p0) < TOL_REST_DRIFT_M


def test_mesh_collision_shape_with_scale(tmp_path):
    import trimesh

    from uwscene.scene import ObjectPhysics
    trimesh.creation.box(extents=(0.2, 0.2, 0.2)).export(str(tmp_path / "cube.stl"))
    mesh = Geometry("mesh", filename=str(tmp_path / "cube.stl"), scale=(1.0, 1.0, 2.0))
    lk = LinkSpec("base_link", inertial=box_inertial(2.0, (0.2, 0.2, 0.4)), collisions=(mesh,),
                  hydro=Hydro(compensation=0.0, linear=(20, 20, 20, 1, 1, 1)))
    spec = RobotSpec("m", (lk,), (), "base_link", "base_link")
    slab = SceneObject("slab", "cube.stl", path=tmp_path / "cube.stl", scale=(20, 20, 1),
                       physics=ObjectPhysics(mass=0.0))
    pw = world_of({"m": spec}, Vehicle("m", "m.urdf", position=(0, 0, 0.6)), objects=[slab], surface=10.0)
    pw.step(2000)
    # slab top at z = 0.1; the mesh is 0.4 m tall after scaling: centre at 0.3
    assert pw.entity_state("m").position[2] == pytest.approx(0.3, abs=0.005)


def test_self_collision_between_arm_and_hull():
    def robot(collide_l2=True):
        base = LinkSpec("base_link", inertial=box_inertial(1e4, (1, 1, 0.4)),
                        collisions=(Geometry("box", size=(1, 1, 0.4)),), hydro=Hydro(compensation=1.0))
        l1 = LinkSpec("l1", inertial=box_inertial(0.1, (0.05, 0.05, 0.05)))
        bar = Geometry("box", origin=Origin(xyz=(0, 0, -0.3)), size=(0.04, 0.04, 0.6))
        l2 = LinkSpec("l2", inertial=box_inertial(0.5, (0.04, 0.04, 0.6), xyz=(0, 0, -0.3)),
                      collisions=(bar,) if collide_l2 else ())
        j1 = JointSpec("j1", "revolute", "base_link", "l1", origin=Origin(xyz=(0.6, 0, 0)), axis=(0, 0, 1),
                       lower=-0.1, upper=0.1, effort=10.0)
        j2 = JointSpec("j2", "revolute", "l1", "l2", axis=(0, 1, 0), lower=-1.5, upper=1.5, effort=10.0)
        return RobotSpec("arm", (base, l1, l2), (j1, j2), "base_link", "base_link")

    out = {}
    for collide in (True, False):
        pw = world_of({"arm": robot(collide)}, Vehicle("arm", "a.urdf", position=(0, 0, -5)))
        pw.apply_control("arm", np.zeros(6), (0.0, 5.0))      # j2 swings the bar's end towards the hull
        pw.step(1500)
        out[collide] = (pw.entity_state("arm").q[1], pw.contact_counts()["arm"])
    # the bar's point at z = -0.1 (inside the hull's height) reaches the hull side x = 0.5 at 45 deg
    assert out[True][0] < math.radians(45) and out[True][1]["l2"] > 0
    assert out[False][0] == pytest.approx(1.5, abs=TOL_LIMIT_RAD)


def wheel_robot(damping=0.0, friction=0.0, izz=0.01):
    """A 1e4 kg neutral base and a flywheel (no hydro) on a vertical continuous joint."""
    base = LinkSpec("base_link", inertial=box_inertial(1e4, (1, 1, 1)), hydro=Hydro(compensation=1.0))
    wheel = LinkSpec("wheel", inertial=Inertial(mass=1.0, ixx=izz / 2, iyy=izz / 2, izz=izz))
    j = JointSpec("spin", "continuous", "base_link", "wheel", origin=Origin(xyz=(0, 0, 1.0)),
                  axis=(0, 0, 1), effort=10.0, damping=damping, friction=friction)
    return RobotSpec("wheel", (base, wheel), (j,), "base_link", "base_link")


def test_joint_viscous_damping_terminal_speed():
    d, tau, izz = 0.5, 0.2, 0.01
    pw = world_of({"w": wheel_robot(damping=d, izz=izz)}, Vehicle("w", "w.urdf", position=(0, 0, -5)))
    pw.apply_control("w", np.zeros(6), (tau,))
    pw.step(100)                                              # 0.1 s = 5 time constants I/d
    expect = tau / d * (1 - math.exp(-d / izz * 0.1))
    assert pw.entity_state("w").qd[0] == pytest.approx(expect, rel=0.01)
    pw.step(900)
    assert pw.entity_state("w").qd[0] == pytest.approx(tau / d, rel=1e-3)


def test_joint_coulomb_friction_holds_then_slips():
    f, izz = 0.3, 0.01
    pw = world_of({"w": wheel_robot(friction=f, izz=izz)}, Vehicle("w", "w.urdf", position=(0, 0, -5)))
    pw.apply_control("w", np.zeros(6), (0.2,))                # below the friction: no motion
    pw.step(500)
    assert abs(pw.entity_state("w").qd[0]) < 1e-6
    pw.apply_control("w", np.zeros(6), (0.5,))                # above: accelerates at (0.5 - 0.3) / I
    pw.step(500)
    assert pw.entity_state("w").qd[0] == pytest.approx((0.5 - f) / izz * 0.5, rel=0.01)


def test_scene_gravity_scales_weight_and_buoyancy():
    sim = SimParams(gravity=(0.0, 0.0, -1.62))
    pw = world_of({"a": box_robot(name="a", hydro=Hydro(compensation=1.0), collide=False),
                   "b": box_robot(name="b", hydro=Hydro(compensation=0.0), collide=False)},
                  Vehicle("a", "a.urdf", position=(0, 0, -5)), Vehicle("b", "b.urdf", position=(3, 0, -5)), sim=sim)
    pw.step(1000)
    assert abs(pw.entity_state("a").position[2] + 5) < TOL_NEUTRAL_DRIFT_M
    assert pw.entity_state("b").v_world[2] == pytest.approx(-1.62, rel=1e-9)


def test_links_on_fixed_joints_keep_their_hydro():
    # the project's black box: body (9.6 kg) + handle (0.4 kg) on a fixed joint, both comp 0.725
    diag = Diagnostics()
    spec = load_robot(REPO / "robots" / "blackbox" / "blackbox.xacro", None, diag)
    masses = {lk.name: lk.inertial.mass for lk in spec.links}
    comps = {lk.name: lk.hydro.compensation for lk in spec.links}
    assert len(masses) == 2 and all(c > 0 for c in comps.values())
    pw = world_of({"bb": spec}, Vehicle("bb", "bb.urdf", position=(0, 0, -20)), diag=diag)
    pw.step(1)
    m = sum(masses.values())
    # from rest: no drag yet; the case's heave added mass (robots/STATICS.md, section 8) joins m
    m_a = np.reshape(spec.link("blackbox_link").hydro.added_mass, (6, 6))[2, 2]
    a = G * (sum(masses[k] * comps[k] for k in masses) - m) / (m + m_a)
    assert pw.entity_state("bb").v_world[2] == pytest.approx(a * pw.dt, rel=1e-6)


def test_object_limits_warn(tmp_path):
    import trimesh

    from uwscene.scene import ObjectPhysics
    trimesh.creation.box(extents=(0.2, 0.2, 0.2)).export(str(tmp_path / "cube.stl"))
    ph = ObjectPhysics(mass=1.0, min_linear_limit=(0, 0, 0), max_linear_limit=(0, 0, 0))
    diag = Diagnostics()
    world_of({}, objects=[SceneObject("c", "cube.stl", path=tmp_path / "cube.stl", physics=ph)], diag=diag)
    assert any("limits are not simulated" in w for w in diag.warnings)


def test_object_linear_damping_matches_bullet_decay(tmp_path):
    import trimesh

    from uwscene.scene import ObjectPhysics
    trimesh.creation.box(extents=(0.2, 0.2, 0.2)).export(str(tmp_path / "cube.stl"))
    d = 0.5                       # Bullet: v *= (1 - d)^dt, i.e. dv/dt = ln(1 - d) v - g
    obj = SceneObject("c", "cube.stl", path=tmp_path / "cube.stl", position=(0, 0, 50),
                      physics=ObjectPhysics(mass=3.0, linear_damping=d))
    pw = world_of({}, objects=[obj], surface=100.0)
    pw.step(1000)
    c = -math.log(1 - d)
    assert pw.entity_state("c").v_world[2] == pytest.approx(-G / c * (1 - math.exp(-c * 1.0)), rel=1e-3)


def test_read_state_is_entity_state_in_one_array():
    pw = world_of({"arm": arm_robot()}, Vehicle("arm", "a.urdf", position=(1, 2, -5), orientation=(0.3, -0.2, 0.5),
                                               joint_values=(0.4, 0.3)),
                  sim=SimParams(offsetp=(1, 0, 2), offsetr=(0.1, 0, 0.2)))
    pw.apply_control("arm", (3.0, -1.0, 2.0, 0.1, 0.2, -0.3), (0.7, -0.3))
    pw.step(200)
    st, s = pw.entity_state("arm"), pw.read_state("arm")
    nj = len(st.joint_names)
    lay = StateLayout(nj)
    assert s.shape == (lay.size,) == (22 + 3 * nj,) and pw.read_state("arm") is s     # one held array
    for name, sl in lay.slices.items():
        assert np.array_equal(getattr(st, name), s[sl]), name
    assert list(st.effort) == [0.7, -0.3]
    from uwscene.frames import quaternion_matrix, rpy_rotation
    assert np.allclose(rpy_rotation(st.rpy), quaternion_matrix(st.quaternion_xyzw), atol=1e-12)


def _arm_pair():
    return [world_of({"arm": arm_robot()}, Vehicle("arm", "a.urdf", position=(0, 0, -5), joint_values=(0.2, 0.1)))
            for _ in range(2)]


def test_apply_control_inputs_only_recompute_equals_the_full_one():
    """apply_control recomputes only the inputs' generalized forces on top of hydro's; a world
    whose inputs are then recomputed in full (restore) steps bit-identically; efforts clamp."""
    a, b = _arm_pair()
    rng = np.random.default_rng(2)
    for k in range(20):
        wrench = rng.normal(size=6) * (5.0, 5.0, 5.0, 1.0, 1.0, 1.0)
        eff = rng.normal(size=2) * 4.0                  # beyond j2's 2 N m limit at times
        a.apply_control("arm", wrench, eff)
        b.apply_control("arm", wrench, eff)
        b.restore(b.snapshot())                        # the full recompute instead
        assert np.array_equal(a.entity_state("arm").effort, np.clip(eff, (-5.0, -2.0), (5.0, 2.0))), k
        for w in (a, b):
            w.step(10)
        assert np.array_equal(a.read_state("arm"), b.read_state("arm")), k
    with pytest.raises(ValueError, match=r"efforts \(2,\) expected"):
        b.apply_control("arm", np.zeros(6), np.zeros(3))
    with pytest.raises(KeyError, match="expected one of"):
        b.apply_control("nope", np.zeros(6), np.zeros(2))


def test_step_bare_is_dart_alone_with_the_forces_held():
    """step_bare advances DART with the held generalized forces: a neutral box under a constant
    body force accelerates as F/m (no damping here), and the state is read back afterwards."""
    m = 10.0
    pw = world_of({"box": box_robot(m=m, hydro=Hydro(compensation=1.0), collide=False)},
                  Vehicle("box", "b.urdf", position=(0, 0, -5)))
    pw.apply_control("box", (2.0, 0, 0, 0, 0, 0))
    pw.step_bare(500)
    assert pw.steps == 500 and pw.time == pytest.approx(0.5)
    assert pw.entity_state("box").v_world[0] == pytest.approx(2.0 / m * 0.5, rel=1e-9)
