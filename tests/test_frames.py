"""frames.py against scipy's Rotation (the maintained reference) on random angles."""
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from uwscene.frames import matrix_quaternion, matrix_rpy, quaternion_matrix, rpy_rotation

TOL = 1e-12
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
