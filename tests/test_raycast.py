"""uwscene.raycast and uwscene.ray_sensors: analytic ranges over a flat seabed, the Embree BVH
against trimesh's pure-numpy ray_triangle, the multibeam from rays against the multibeam from
the renderer's depth buffers (UWSim's way), range images against the ray cast."""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from uwscene.check import check_scene
from uwscene.frames import homogeneous, rpy_rotation
from uwscene.placement import initial_link_poses
from uwscene.ray_sensors import (MULTIBEAM_NEAR, MultibeamGeometry, camera_near, range_image,
                                 range_reading, sensor_pose)
from uwscene.raycast import RayScene

ROOT = Path(__file__).resolve().parents[1]
FLAT = ROOT / "tests" / "data" / "scenes" / "flat_seabed.xml"
DEMO = ROOT / "scenes" / "blackbox_recovery.xml"
FLOOR_Z = -10.0                # flat_seabed.xml's seabed
HULL_HALF_H = 0.2              # probe.urdf's box hull, 0.4 m high about base_link
TOL_RAY_M = 2e-5               # Embree works in float32 about each BVH's centre
TOL_BACKENDS_M = 1e-4          # Embree (float32) against ray_triangle (float64), up to 30 m
TOL_DEPTH_VS_RAY_FLAT_M = 1e-4 # depth buffer (float32, 1/z interpolated) vs rays, flat seabed
# the demo terrain's relief between two depth pixels (1 degree apart) is interpolated, not cast:
TOL_DEPTH_VS_RAY_RELIEF_MEDIAN_M = 0.01    # measured 1.6 to 6 mm
TOL_DEPTH_VS_RAY_RELIEF_P90_M = 0.05       # measured 11 to 32 mm (silhouettes are the rest)
PITCHES = (0.0, 0.3, -0.5, 0.8)


@pytest.fixture(scope="module")
def flat():
    scene, robots = check_scene(FLAT)
    return scene, robots, RayScene(scene, robots)


@pytest.fixture(scope="module")
def demo():
    scene, robots = check_scene(DEMO)
    return scene, robots, RayScene(scene, robots), initial_link_poses(scene, robots)


def _probe_poses(scene, robots, rpy=(0.0, 0.0, 0.0), xyz=(0.0, 0.0, -6.0)) -> dict:
    """The probe's link poses with its base_link turned by URDF rpy at xyz (world)."""
    poses = initial_link_poses(scene, robots)
    poses["probe"] = {"base_link": homogeneous(rpy_rotation(rpy), xyz)}
    return poses


def _caster(rs, poses):
    return lambda o, d, far, near=0.0, exclude=None: rs.cast(o, d, far, poses, near=near, exclude=exclude)


def _plane_distance(T: np.ndarray, axis_local) -> float:
    """Distance from frame T's origin along its local `axis_local` to the plane z = FLOOR_Z."""
    a = T[:3, :3] @ np.asarray(axis_local, float)
    return (FLOOR_Z - T[2, 3]) / a[2]


# ------------------------------------------------------------------------------ range sensor
@pytest.mark.parametrize("backend", ["embree", "numpy"])
@pytest.mark.parametrize("pitch", PITCHES)
def test_range_to_flat_seabed_under_pitched_vehicle_is_h_over_cos_pitch(flat, pitch, backend):
    scene, robots, rs = flat
    if backend != rs.backend:
        rs = RayScene(scene, robots, backend=backend)
    alt = scene.vehicles[0].range_sensors[0]          # at the hull's centre, +X turned down
    poses = _probe_poses(scene, robots, (0.0, pitch, 0.0))
    h = -6.0 - FLOOR_Z
    got = range_reading(alt, poses["probe"], _caster(rs, poses), exclude="probe")
    assert got == pytest.approx(h / math.cos(pitch), abs=TOL_RAY_M)


@pytest.mark.parametrize("pitch", PITCHES)
def test_range_sensor_hits_its_own_hull_only_when_asked(flat, pitch):
    """UWSim's behaviour (no exclusion): the ray from the hull's centre stops at its bottom face,
    0.2 m away whatever the pitch (the hull turns with the sensor); excluded, it reaches the
    seabed (the test above)."""
    scene, robots, rs = flat
    alt = scene.vehicles[0].range_sensors[0]
    poses = _probe_poses(scene, robots, (0.0, pitch, 0.0))
    own = range_reading(alt, poses["probe"], _caster(rs, poses), exclude=None)
    assert own == pytest.approx(HULL_HALF_H, abs=TOL_RAY_M)


def test_range_is_the_maximum_when_nothing_is_hit(flat):
    scene, robots, rs = flat
    alt = scene.vehicles[0].range_sensors[0]
    poses = _probe_poses(scene, robots, (0.0, -math.pi / 2, 0.0))   # +X turned up: open water
    assert range_reading(alt, poses["probe"], _caster(rs, poses), exclude="probe") == alt.range
    short = replace(alt, range=3.0)                                  # the seabed 4 m away
    poses = _probe_poses(scene, robots)
    assert range_reading(short, poses["probe"], _caster(rs, poses), exclude="probe") == 3.0


def test_moving_links_are_cast_in_their_own_frames(flat):
    """A second caster's probe hull, moved and turned, is hit where its box is: from 3 m above
    its centre, straight down, the top face is 3 - 0.2 m away."""
    scene, robots, rs = flat
    poses = _probe_poses(scene, robots, (0.0, 0.0, 1.1), (4.0, -2.0, -7.0))
    d = rs.cast([[4.0, -2.0, -4.0]], [[0.0, 0.0, -1.0]], 30.0, poses)
    assert d[0] == pytest.approx(3.0 - HULL_HALF_H, abs=TOL_RAY_M)
    assert rs.cast([[4.0, -2.0, -4.0]], [[0.0, 0.0, -1.0]], 30.0, poses, exclude="probe")[0] == \
        pytest.approx(-4.0 - FLOOR_Z, abs=TOL_RAY_M)


def test_embree_and_numpy_backends_agree_on_the_demo_scene(demo):
    scene, robots, rs, poses = demo
    ref = RayScene(scene, robots, backend="numpy")
    rng = np.random.default_rng(7)
    n = 300
    o = np.array([3.0, 6.5, -10.0]) + rng.uniform(-1.5, 1.5, (n, 3))
    d = rng.normal(size=(n, 3))
    d[:, 2] = -np.abs(d[:, 2])                  # mostly down, onto the seabed and the box
    a, b = rs.cast(o, d, 30.0, poses), ref.cast(o, d, 30.0, poses)
    assert np.array_equal(np.isfinite(a), np.isfinite(b))
    assert np.isfinite(a).sum() > n // 2
    ok = np.isfinite(a)
    assert np.max(np.abs(a[ok] - b[ok])) < TOL_BACKENDS_M


def test_near_limit_skips_hits_before_it(flat):
    scene, robots, rs = flat
    poses = _probe_poses(scene, robots)
    o, d = [[0.0, 0.0, -6.0]] * 2, [[0.0, 0.0, -1.0]] * 2
    got = rs.cast(o, d, 30.0, poses, near=np.array([0.0, 0.5]))
    assert got[0] == pytest.approx(HULL_HALF_H, abs=TOL_RAY_M)        # the hull's bottom face
    assert got[1] == pytest.approx(4.0, abs=TOL_RAY_M)                # past it: the seabed


# ------------------------------------------------------------------------------- multibeam
def test_multibeam_geometry_is_uwsims(flat):
    mb = flat[0].vehicles[0].multibeam_sensors[0]       # -70 .. 70 by 1 degree
    g = MultibeamGeometry.of(mb)
    assert len(g.angles) == 141 and g.angles[70] == 0.0
    assert np.degrees(g.centres) == pytest.approx([-35.0, 35.0])       # two 70-degree cameras
    assert g.pixels == 71 and math.degrees(g.fov) == pytest.approx(70.0)
    assert np.allclose(g.directions[:, 1], np.sin(g.angles)) and np.allclose(g.directions[:, 2], -np.cos(g.angles))
    one = MultibeamGeometry.of(replace(mb, init_angle=-60, final_angle=60, angle_incr=0.5))
    assert len(one.centres) == 1 and one.pixels == 241 and len(one.angles) == 241


@pytest.mark.parametrize("roll", [0.0, 0.2, -0.35])
def test_multibeam_over_a_flat_seabed_reads_h_over_cos(flat, roll):
    """Down-looking fan: the centre beam reads the altitude, beam a reads h / cos(a + roll) (the
    fan lies in the body's y-z plane, so a roll about x shifts every beam's angle); `range` where
    that is farther or the beam does not point down."""
    scene, robots, rs = flat
    mb = scene.vehicles[0].multibeam_sensors[0]
    poses = _probe_poses(scene, robots, (roll, 0.0, 0.0))
    g = MultibeamGeometry.of(mb)
    got = g.from_rays(mb, poses["probe"], _caster(rs, poses), exclude="probe")
    h = sensor_pose(mb, poses["probe"])[2, 3] - FLOOR_Z
    if roll == 0.0:
        assert got[70] == pytest.approx(h, abs=TOL_RAY_M)
    c = np.cos(g.angles + roll)
    want = np.where(c > 0, h / np.where(c > 0, c, 1.0), np.inf)       # level or up: no floor
    assert got == pytest.approx(np.minimum(want, mb.range), abs=TOL_RAY_M)


def test_multibeam_clamps_to_range_and_clips_nearer_than_its_near_plane(flat):
    scene, robots, rs = flat
    mb = replace(scene.vehicles[0].multibeam_sensors[0], range=5.0)
    g = MultibeamGeometry.of(mb)
    poses = _probe_poses(scene, robots)
    got = g.from_rays(mb, poses["probe"], _caster(rs, poses), exclude="probe")
    h = 3.8
    assert got == pytest.approx(np.minimum(h / np.cos(g.angles), 5.0), abs=TOL_RAY_M)
    assert np.sum(got == 5.0) > 40
    # 0.5 m above the floor: a beam sees the floor only where it lies beyond 0.8 m along its
    # camera's axis (UWSim's near plane), elsewhere nothing: `range`
    poses = _probe_poses(scene, robots, xyz=(0.0, 0.0, FLOOR_Z + 0.7))
    got = g.from_rays(mb, poses["probe"], _caster(rs, poses), exclude="probe")
    slant = 0.5 / np.cos(g.angles)
    along_axis = slant * np.cos(g.angles - g.centres[g.cam])
    want = np.where(along_axis >= MULTIBEAM_NEAR, np.minimum(slant, 5.0), 5.0)
    assert got == pytest.approx(want, abs=TOL_RAY_M)
    assert (along_axis < MULTIBEAM_NEAR).sum() > 10 and (along_axis >= MULTIBEAM_NEAR).sum() > 10


@pytest.fixture(scope="module")
def renderer(flat):
    from uwscene.render_osmesa import Renderer
    scene, robots, _ = flat
    with Renderer(scene, robots) as r:
        yield r


@pytest.fixture(scope="module")
def demo_renderer(demo):
    from uwscene.render_osmesa import Renderer
    with Renderer(demo[0], demo[1]) as r:
        yield r


def _depth_multibeam(renderer, mb, entity, poses) -> np.ndarray:
    g = MultibeamGeometry.of(mb)
    specs = g.camera_specs(mb, entity)
    for s in specs:
        renderer.add_camera(s)
    return g.from_depth([renderer.render_depth(s.name, poses) for s in specs])


@pytest.mark.parametrize("rpy", [(0.0, 0.0, 0.0), (0.25, 0.1, 0.7), (-0.4, -0.2, 0.0)])
def test_multibeam_from_depth_buffers_agrees_with_the_ray_cast(flat, renderer, rpy):
    scene, robots, rs = flat
    mb = scene.vehicles[0].multibeam_sensors[0]
    poses = _probe_poses(scene, robots, rpy)
    rays = MultibeamGeometry.of(mb).from_rays(mb, poses["probe"], _caster(rs, poses), exclude="probe")
    depth = _depth_multibeam(renderer, mb, "probe", poses)
    assert depth == pytest.approx(rays, abs=TOL_DEPTH_VS_RAY_FLAT_M)


@pytest.mark.parametrize("yaw", [0.0, 0.8, -1.5])
def test_forward_multibeam_over_the_demo_relief_agrees_with_its_depth_buffers(demo, demo_renderer, yaw):
    """The demo's forward multibeam, turned about the vehicle's vertical: rays against UWSim's
    1-pixel depth cameras (both see the vehicle itself here, as the depth cameras do)."""
    scene, robots, rs, poses = demo
    mb = scene.vehicles[0].multibeam_sensors[0]
    base = poses["g500"]["base_link"][:3, 3]
    turn = homogeneous(np.eye(3), base) @ homogeneous(rpy_rotation((0.0, 0.0, yaw)), (0, 0, 0)) @ homogeneous(np.eye(3), -base)
    moved = {**poses, "g500": {k: turn @ m for k, m in poses["g500"].items()}}
    rays = MultibeamGeometry.of(mb).from_rays(mb, moved["g500"], _caster(rs, moved))
    depth = _depth_multibeam(demo_renderer, mb, "g500", moved)
    err = np.abs(depth - rays)
    assert np.median(err) < TOL_DEPTH_VS_RAY_RELIEF_MEDIAN_M
    assert np.percentile(err, 90) < TOL_DEPTH_VS_RAY_RELIEF_P90_M
    assert (rays < mb.range).sum() > 100          # the fan does see the seabed


# ------------------------------------------------------------------------------ range image
@pytest.mark.parametrize("pitch", [0.0, 0.3, -0.2])
def test_range_image_centre_depth_equals_the_depth_cameras(flat, renderer, pitch):
    """The range image's centre (the mean of 1/z over its four centre pixels: 1/z is affine over
    a plane) is the distance along the optical axis to the floor, and equals the co-located
    RGB camera's depth pass; every pixel agrees with the ray cast through its centre."""
    scene, robots, rs = flat
    poses = _probe_poses(scene, robots, (0.0, pitch, 0.0))
    spec = renderer._camera("depthcam")
    img = range_image(renderer.render_depth("depthcam", poses), camera_near(spec))
    assert img.dtype == np.float32 and img.shape == (120, 160)
    T = renderer.camera_pose("depthcam", poses)
    axis = _plane_distance(T, (0.0, 0.0, -1.0))
    c = img[59:61, 79:81]
    assert 1.0 / np.mean(1.0 / c) == pytest.approx(axis, abs=1e-4)
    cam = renderer.render_depth("cam", poses)
    assert img[59:61, 79:81] == pytest.approx(cam[59:61, 79:81], abs=1e-5)
    # every pixel against a ray through its centre (z-depth = t * cos of its angle to the axis)
    v, u = np.mgrid[0:spec.height, 0:spec.width] + 0.5
    dc = np.stack([(u - spec.cx) / spec.fx, -(v - spec.cy) / spec.fy, -np.ones_like(u)], -1).reshape(-1, 3)
    dw = dc @ T[:3, :3].T
    t = rs.cast(np.broadcast_to(T[:3, 3], dw.shape), dw, 100.0, poses)
    z = (t / np.linalg.norm(dc, axis=1)).reshape(img.shape)
    assert np.max(np.abs(z - img)) < 1e-3


def test_range_image_marks_nearer_than_the_near_plane_minus_inf():
    depth = np.array([[0.1, 0.5, np.inf], [2.0, 0.17, 0.18]], np.float32)
    out = range_image(depth, 0.18)
    assert out.dtype == np.float32
    assert out.tolist() == [[-np.inf, 0.5, np.inf], [2.0, -np.inf, np.float32(0.18)]]
