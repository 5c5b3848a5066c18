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


def _view_intrinsics(nb):
    """as2, as3, borrow for compiled code.

    as2, as3: a C-contiguous 1-D array seen as (n0, n1) or (n0, n1, n2), its size not checked
    (the callers slice exactly that many items). numba's own reshape calls a C helper and
    measured 25 ns a call, 20 times these; the packed step buffers take about 40 views a call.

    borrow(a): the same array without its owner (meminfo), so that numba does not count the
    references of its views: on the step's buffers its atomic increments and decrements took a
    third of the added-mass kernel's time (perf, here). Only for an argument the caller keeps
    alive for the call, and never for an array that goes back to Python (it would not keep its
    memory alive).
    """
    from numba.core import types
    from numba.core.imputils import impl_ret_borrowed
    from numba.extending import intrinsic
    from numba.np.arrayobj import make_array, populate_array

    def codegen_for(nd):
        def codegen(context, builder, sig, args):
            a = make_array(sig.args[0])(context, builder, args[0])
            shape = [context.cast(builder, v, t, types.intp) for v, t in zip(args[1:], sig.args[1:])]
            strides, s = [None] * nd, a.itemsize
            for i in reversed(range(nd)):        # C order
                strides[i] = s
                s = builder.mul(s, shape[i])
            out = make_array(sig.return_type)(context, builder)
            populate_array(out, data=a.data, shape=shape, strides=strides, itemsize=a.itemsize,
                           meminfo=a.meminfo, parent=a.parent)      # a view: shares a's owner
            return impl_ret_borrowed(context, builder, sig.return_type, out._getvalue())
        return codegen

    @intrinsic
    def borrow(typingctx, ary):
        if not isinstance(ary, types.Array):
            raise nb.errors.TypingError("borrow: an array expected")

        def codegen(context, builder, sig, args):
            a = make_array(sig.args[0])(context, builder, args[0])
            out = make_array(sig.return_type)(context, builder)
            populate_array(out, data=a.data, shape=a.shape, strides=a.strides, itemsize=a.itemsize,
                           meminfo=None)
            return out._getvalue()
        return ary(ary), codegen

    def check(ary):
        if not (isinstance(ary, types.Array) and ary.ndim == 1 and ary.layout == "C"):
            raise nb.errors.TypingError("as2/as3: a C-contiguous 1-D array expected")

    @intrinsic
    def as2(typingctx, ary, n0, n1):
        check(ary)
        return types.Array(ary.dtype, 2, "C")(ary, n0, n1), codegen_for(2)

    @intrinsic
    def as3(typingctx, ary, n0, n1, n2):
        check(ary)
        return types.Array(ary.dtype, 3, "C")(ary, n0, n1, n2), codegen_for(3)

    return as2, as3, borrow


try:
    import numba as _numba
    from numba.extending import register_jitable
    import os as _os
    if not _os.environ.get("NUMBA_CACHE_DIR"):    # a user's own cache folder wins
        _numba.config.CACHE_DIR = _cache_dir()
    njit = _numba.njit(cache=True)
    as2, as3, borrow = _view_intrinsics(_numba)
except ImportError:  # pragma: no cover - numba is a dependency; plain Python, same results, slow
    def njit(f):
        return f

    def register_jitable(f):
        return f

    def as2(a, n0, n1):
        return a.reshape((n0, n1))

    def as3(a, n0, n1, n2):
        return a.reshape((n0, n1, n2))

    def borrow(a):
        return a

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
