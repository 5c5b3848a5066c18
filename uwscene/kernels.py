"""The project's numba decorator and the compiled math kernels several modules share.

numba (a dependency) compiles the 1 kHz loop's kernels in hydro, physics_dart, allocation, pid
and record; `cache=True` keeps the machine code in __pycache__ so only the first run after a change
pays the compilation. Importing this module imports numba: modules that must start fast (scene,
sync, check) do not import it.
"""
from __future__ import annotations

from uwscene import frames as _frames

try:
    import numba as _numba
    njit = _numba.njit(cache=True)
except ImportError:  # pragma: no cover - numba is a dependency; plain Python, same results, slow
    def njit(f):
        return f

# frames' scalar rotation functions, compiled once here (the loops call these; Python callers
# call frames' own): one source, so the two agree to rounding.
shepperd = njit(_frames.shepperd_into)             # (3,3) rotation -> (4,) quaternion, in place
matrix_rpy = njit(_frames.matrix_rpy)              # (3,3) rotation -> URDF (r, p, y)
axis_angle = njit(_frames.axis_angle_into)         # (axis, angle) -> (3,3), in place
quat_to_rpy = njit(_frames.quat_to_rpy)
rpy_to_quat = njit(_frames.rpy_to_quat)
orientation_error = njit(_frames.orientation_error)
rotate_inverse = njit(_frames.rotate_inverse)
