"""The project's numba decorator and the compiled math kernels several modules share.

numba (a dependency) compiles the 1 kHz loop's kernels in hydro, physics_dart, allocation and
pid, and the per-log-tick pose loops of mcap_ros2; `cache=True` keeps the machine code in
__pycache__/numba-HASH (HASH over every compiled module's source) so only the first run after a
change pays the compilation. Importing this module imports numba: modules that must start fast (scene,
sync, check) do not import it.
"""
from __future__ import annotations

import numpy as np

from uwscene import frames as _frames

# numba's cache checks only the source file of each cached function, not the files whose compiled
# functions it calls: a change to hydro.py or layouts.py would reuse stale machine code from
# physics_kernels.py's cache. So the cache folder is keyed by the sources of every compiled module.
_COMPILED_SOURCES = ("kernels.py", "frames.py", "hydro.py", "allocation.py", "layouts.py",
                     "physics_kernels.py", "pid.py", "mcap_ros2.py", "record.py")


def _cache_dir() -> str:
    """`uwscene/__pycache__/numba-HASH`, HASH over the compiled modules' sources."""
    import hashlib
    from pathlib import Path
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for name in _COMPILED_SOURCES:
        f = here / name
        h.update(name.encode() + b"\0" + (f.read_bytes() if f.is_file() else b""))
    return str(here / "__pycache__" / f"numba-{h.hexdigest()[:16]}")


try:
    import numba as _numba
    from numba.extending import register_jitable
    import os as _os
    if not _os.environ.get("NUMBA_CACHE_DIR"):    # a user's own cache folder wins
        _numba.config.CACHE_DIR = _cache_dir()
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
