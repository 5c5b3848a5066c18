"""The project's numba decorator and the compiled math kernels several modules share.

numba (a dependency) compiles the 1 kHz loop's kernels in hydro, physics_dart, allocation, pid
and record; `cache=True` keeps the machine code in __pycache__ so only the first run after a change
pays the compilation. Importing this module imports numba: modules that must start fast (scene,
sync, check) do not import it.
"""
from __future__ import annotations

from uwscene.frames import shepperd_into

try:
    import numba as _numba
    njit = _numba.njit(cache=True)
except ImportError:  # pragma: no cover - numba is a dependency; plain Python, same results, slow
    def njit(f):
        return f

shepperd = njit(shepperd_into)   # (3,3) rotation -> (4,) quaternion (x, y, z, w), in place
