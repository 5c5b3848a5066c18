"""frames.py against hand-computed cases and scipy's Rotation (the maintained reference); its
compiled twins in kernels.py against the plain functions."""
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from uwscene import frames, kernels
from uwscene.frames import homogeneous, matrix_quaternion, matrix_rpy, quaternion_matrix, rpy_rotation

TOL = 1e-12
TOL_ROT = 1e-9           # rad, scalar rotation helpers vs scipy
TOL_COMPILED = 1e-15     # compiled vs plain: the same source, libm vs LLVM trigonometry
H = math.pi / 2
RNG = np.random.default_rng(7)
ANGLES = RNG.uniform(-math.pi, math.pi, size=(50, 3)) * np.array([1.0, 0.49, 1.0])


@pytest.mark.parametrize("rpy", ANGLES)
def test_rotation_orders_match_scipy(rpy):
    assert np.allclose(rpy_rotation(rpy, "urdf"), Rotation.from_euler("xyz", rpy).as_matrix(), atol=TOL)
    assert np.allclose(rpy_rotation(rpy, "vehicle"), Rotation.from_euler("XYZ", rpy).as_matrix(), atol=TOL)


@pytest.mark.parametrize("rpy", ANGLES)
def test_inverse_maps_match_scipy(rpy):
    R = Rotation.from_euler("xyz", rpy)
    assert np.allclose(matrix_rpy(R.as_matrix()), R.as_euler("xyz"), atol=1e-9)
    q = R.as_quat()
    q = q if q[3] >= 0 else -q
    assert np.allclose(matrix_quaternion(R.as_matrix()), q, atol=TOL)
    assert np.allclose(quaternion_matrix(2.0 * q), R.as_matrix(), atol=TOL)


def test_unknown_order_is_refused():
    with pytest.raises(ValueError, match="urdf or vehicle"):
        rpy_rotation((0, 0, 0), "zyx")


def test_compiled_kernel_is_the_same_function():
    """kernels.shepperd is frames.shepperd_into compiled: same quaternions, bit for bit."""
    from uwscene.kernels import shepperd
    for rpy in ANGLES[:10]:
        R = rpy_rotation(rpy, "urdf")
        out = np.empty(4)
        shepperd(R, out)
        assert tuple(out) == matrix_quaternion(R)


# --- hand-computed cases -----------------------------------------------------------------------
def test_vehicle_rotation_order():
    # Rx(90) Rz(90): Rz(90) = [[0,-1,0],[1,0,0],[0,0,1]], Rx(90) = [[1,0,0],[0,0,-1],[0,1,0]]
    expect = np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]], float)
    assert np.allclose(rpy_rotation((H, 0, H), "vehicle"), expect, atol=TOL)


def test_urdf_rotation_order():
    # Rz(90) Rx(90) = [[0,0,1],[1,0,0],[0,1,0]]
    expect = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)
    assert np.allclose(rpy_rotation((H, 0, H)), expect, atol=TOL)
    # pitch alone: Ry(90) maps x to -z
    assert np.allclose(rpy_rotation((0, H, 0)) @ [1, 0, 0], [0, 0, -1], atol=TOL)


def test_roll_pi_flips_yaw_between_orders():
    # docs/frames.md section 3: with roll = pi, the vehicle order equals URDF order with yaw negated
    y = 0.7
    assert np.allclose(rpy_rotation((math.pi, 0, y), "vehicle"), rpy_rotation((math.pi, 0, -y)), atol=TOL)


def test_quaternion_and_transform_hand_cases():
    # a rotation of 90 deg about z: q = (0, 0, sin 45, cos 45)
    s = math.sqrt(0.5)
    assert np.allclose(matrix_quaternion(rpy_rotation((0, 0, H))), (0, 0, s, s), atol=TOL)
    assert matrix_quaternion(rpy_rotation((0, 0, math.pi * 0.999)))[3] >= 0
    assert np.allclose(quaternion_matrix((0, 0, 2 * s, 2 * s)), rpy_rotation((0, 0, H)), atol=TOL)
    T = homogeneous(rpy_rotation((0, 0, H)), (1, 2, 3))
    assert np.allclose(T @ [1, 0, 0, 1], [1, 3, 3, 1], atol=TOL)


@pytest.mark.parametrize("rpy", [(0.0, H, 0.7), (1.0, -H, 0.0), (math.pi, 0.0, -H), (0.0, 0.0, 0.0)])
def test_matrix_rpy_round_trips_at_gimbal_lock_and_pi(rpy):
    for order in ("urdf", "vehicle"):
        R = rpy_rotation(rpy, order)
        assert np.allclose(rpy_rotation(matrix_rpy(R)), R, atol=TOL)
    if abs(abs(rpy[1]) - H) < 1e-15:
        assert matrix_rpy(rpy_rotation(rpy))[2] == 0.0        # gimbal lock: yaw 0, roll takes it all


def test_axis_angle_matches_scipy():
    for axis, th in (((0.0, 0.0, 1.0), 0.3), ((1.0, 2.0, -2.0), -2.5), ((0.6, 0.0, 0.8), 4.0)):
        k = np.asarray(axis) / np.linalg.norm(axis)
        out = np.empty((3, 3))
        frames.axis_angle_into(*k, th, out)
        assert np.allclose(out, Rotation.from_rotvec(th * k).as_matrix(), atol=TOL)


# --- scalar quaternion helpers (the controller's) ------------------------------------------------
@pytest.mark.parametrize("rpy", [(0.1, -0.2, 0.3), (2.0, 0.5, -2.5), (-0.4, 1.2, 3.1)])
def test_scalar_quaternion_helpers_match_scipy(rpy):
    ref = Rotation.from_euler("ZYX", rpy[::-1])           # URDF: Rz(y) Ry(p) Rx(r)
    np.testing.assert_allclose(frames.rpy_to_quat(*rpy), ref.as_quat(), atol=TOL_ROT)
    np.testing.assert_allclose(frames.quat_to_rpy(*ref.as_quat()), rpy, atol=TOL_ROT)
    v = (0.3, -1.2, 2.0)
    np.testing.assert_allclose(frames.rotate_inverse(*ref.as_quat(), *v), ref.inv().apply(v), atol=TOL_ROT)
    qd = Rotation.from_euler("ZYX", (0.5, 0.1, -0.3))
    np.testing.assert_allclose(frames.orientation_error(*ref.as_quat(), *qd.as_quat()),
                               (ref.inv() * qd).as_rotvec(), atol=TOL_ROT)


def test_compiled_kernels_are_frames_functions():
    """Each kernels.X is frames.X compiled: the same results (the arithmetic is bit for bit;
    libm and LLVM may round a sine differently in the last place)."""
    mats = [np.ascontiguousarray(m) for m in Rotation.random(50, random_state=7).as_matrix()]
    mats += [np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])]
    for R in mats:
        assert np.allclose(kernels.matrix_rpy(R), matrix_rpy(R), rtol=0, atol=TOL_COMPILED)
        q = frames.matrix_quaternion(R)
        args = (*q, 0.3, -1.2, 2.0)
        assert np.allclose(kernels.rotate_inverse(*args), frames.rotate_inverse(*args), atol=TOL_COMPILED)
        assert np.allclose(kernels.quat_to_rpy(*q), frames.quat_to_rpy(*q), atol=TOL_COMPILED)
        assert np.allclose(kernels.orientation_error(*q, 0.0, 0.0, 0.0, 1.0),
                           frames.orientation_error(*q, 0.0, 0.0, 0.0, 1.0), atol=TOL_COMPILED)
    for rpy in ANGLES[:10]:
        assert np.allclose(kernels.rpy_to_quat(*rpy), frames.rpy_to_quat(*rpy), atol=TOL_COMPILED)
        a, b = np.empty((3, 3)), np.empty((3, 3))
        kernels.axis_angle(0.6, 0.0, 0.8, rpy[0], a)
        frames.axis_angle_into(0.6, 0.0, 0.8, rpy[0], b)
        assert np.allclose(a, b, atol=TOL_COMPILED)


def test_pose_loops_match_scipy_and_their_plain_twins():
    """kernels.quats_from_matrices / relative_poses (frames' loops, compiled) against scipy, and
    bit for bit against frames' plain loops (Shepperd's method has no trigonometry)."""
    rots = Rotation.random(200, random_state=1)
    special = Rotation.from_rotvec([[math.pi, 0, 0], [0, math.pi, 0], [0, 0, math.pi], [0, 0, 0],
                                    [math.pi / math.sqrt(2), math.pi / math.sqrt(2), 0]])
    for r in (rots, special):
        q = kernels.quats_from_matrices(r.as_matrix())
        assert np.allclose(np.abs(np.sum(q * r.as_quat(), axis=1)), 1.0, atol=TOL_ROT)
        assert np.all(q[:, 3] >= 0)
        plain = np.empty_like(q)
        frames.quaternions_into(r.as_matrix(), plain)
        assert np.array_equal(q, plain)
    a = homogeneous(rpy_rotation([0.3, -0.2, 1.0]), [1, 2, 3])
    b = homogeneous(rpy_rotation([1.0, 0.1, -2.0]), [-1, 0.5, 2])
    parents, children = np.stack([a, np.eye(4)]), np.stack([b, b])
    got = kernels.relative_poses(parents, children)
    for row, ref in zip(got, (np.linalg.solve(a, b), b)):
        assert np.allclose(row[:3], ref[:3, 3], atol=TOL_ROT)
        assert np.allclose(Rotation.from_quat(row[3:]).as_matrix(), ref[:3, :3], atol=TOL_ROT) and row[6] >= 0
    plain = np.empty_like(got)
    frames.relative_poses_into(parents, children, plain)
    assert np.array_equal(got, plain)
