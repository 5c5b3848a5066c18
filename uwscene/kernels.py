"""The project's numba decorator and the compiled math kernels several modules share.

numba (a dependency) compiles the 1 kHz loop's kernels in hydro, physics_dart, allocation and
pid, and the per-log-tick pose loops of mcap_ros2; `cache=True` keeps the machine code in
__pycache__ so only the first run after a change pays the compilation. Importing this module imports numba: modules that must start fast (scene,
sync, check) do not import it.
"""
from __future__ import annotations

import numpy as np

from uwscene import frames as _frames

try:
    import numba as _numba
    from numba.extending import register_jitable
    njit = _numba.njit(cache=True)
except ImportError:  # pragma: no cover - numba is a dependency; plain Python, same results, slow
    def njit(f):
        return f

    def register_jitable(f):
        return f

# frames' array loops call frames.shepperd_into by name: registered, it compiles inside them
register_jitable(_frames.shepperd_into)

# frames' scalar rotation functions, compiled once here (the loops call these; Python callers
# call frames' own): one source, so the two agree to rounding.
shepperd = njit(_frames.shepperd_into)             # (3,3) rotation -> (4,) quaternion, in place
matrix_rpy = njit(_frames.matrix_rpy)              # (3,3) rotation -> URDF (r, p, y)
axis_angle = njit(_frames.axis_angle_into)         # (axis, angle) -> (3,3), in place
quat_to_rpy = njit(_frames.quat_to_rpy)
rpy_to_quat = njit(_frames.rpy_to_quat)
orientation_error = njit(_frames.orientation_error)
rotate_inverse = njit(_frames.rotate_inverse)
quaternions_into = njit(_frames.quaternions_into)        # (n,3,3) -> (n,4), in place
relative_poses_into = njit(_frames.relative_poses_into)  # (n,4,4), (n,4,4) -> (n,7), in place


def quats_from_matrices(m: np.ndarray) -> np.ndarray:
    """(n,3,3) rotations -> (n,4) quaternions (x, y, z, w), w >= 0, unit.

    Shepperd's closed form, compiled: scipy's Rotation.from_matrix validates and orthogonalises
    and costs about 40 us a call, too much for every link at every log tick.
    """
    m = np.ascontiguousarray(m, dtype=float)
    q = np.empty((len(m), 4))
    quaternions_into(m, q)
    return q


def relative_poses(parents: np.ndarray, children: np.ndarray) -> np.ndarray:
    """(n,7): translation and quaternion (x, y, z, w), w >= 0, of parents[i]^-1 children[i] for
    rigid (n,4,4) transforms (what /tf carries)."""
    out = np.empty((len(parents), 7))
    relative_poses_into(np.ascontiguousarray(parents, dtype=float), np.ascontiguousarray(children, dtype=float), out)
    return out
