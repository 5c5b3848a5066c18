"""Named layouts of the flat float64 arrays the compiled kernels exchange (MuJoCo's mjtState idea).

One entity's state (`PhysicsWorld.read_state`, also `VehicleController.update`'s input) and one
control tick's result (the controller's result buffer, viewed as `ControlOutput`) are flat arrays,
so that each transfer is one compiled call. The tables below name their parts once: the kernels
read the fixed offsets as module constants (integers numba folds), Python reads `Layout.slices`,
and `EntityState` is a set of views through them. Fixed-size fields come first, so their offsets
do not depend on the joint or thruster counts.

numba's cache keys a compiled function on its own file only: after changing a table here, touch
physics_kernels.py and pid.py (or clear their __pycache__) so that their kernels recompile.
Pure Python + numpy (layer 0).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np


class Layout:
    """Named, contiguous slices of one flat array: `FIELDS` = ((name, size), ...), a size being an
    int or the name of a count given to the constructor (e.g. "nj")."""

    FIELDS: tuple[tuple[str, int | str], ...] = ()

    def __init__(self, **counts: int):
        self.counts = counts
        self.slices: dict[str, slice] = {}
        o = 0
        for name, size in self.FIELDS:
            n = size if isinstance(size, int) else int(counts[size])
            self.slices[name] = slice(o, o + n)
            o += n
        self.size = o

    def views(self, a: np.ndarray) -> dict[str, np.ndarray]:
        """{field: view of `a`} (a (size,) or longer)."""
        return {name: a[s] for name, s in self.slices.items()}

    def pack(self, **values) -> np.ndarray:
        """A new (size,) float64 array with the named fields filled (the others 0)."""
        unknown = set(values) - set(self.slices)
        if unknown:
            raise KeyError(f"{type(self).__name__}: unknown fields {sorted(unknown)} "
                           f"(expected {', '.join(self.slices)})")
        out = np.zeros(self.size)
        for name, val in values.items():
            out[self.slices[name]] = val
        return out

    @classmethod
    def offset(cls, name: str) -> int:
        """Start of a field that precedes every counted one (the same for every count)."""
        o = 0
        for field, size in cls.FIELDS:
            if field == name:
                return o
            if not isinstance(size, int):
                raise ValueError(f"{cls.__name__}.{name} follows the counted field '{field}'")
            o += size
        raise KeyError(f"{cls.__name__} has no field '{name}' (expected one of {[f for f, _ in cls.FIELDS]})")


class StateLayout(Layout):
    """One dynamic entity's state (root link origin; scene frame unless noted), nj movable joints.

    position (3,) m; quaternion_xyzw (4,); v_body, w_body (3,) base-link frame (v_body then w_body:
    the body twist, 6 entries from V_BODY); rpy (3,) URDF order; v_world, w_world (3,) scene
    frame; q, qd, effort (nj,) movable non-mimic joints in UWSim order (effort as applied, after
    clamping). The controller reads the first `control_size` entries (up to qd).
    """

    FIELDS = (("position", 3), ("quaternion_xyzw", 4), ("v_body", 3), ("w_body", 3), ("rpy", 3),
              ("v_world", 3), ("w_world", 3), ("q", "nj"), ("qd", "nj"), ("effort", "nj"))

    def __init__(self, nj: int):
        super().__init__(nj=nj)
        self.nj = nj
        self.control_size = self.slices["qd"].stop


class ControlLayout(Layout):
    """One control tick's result: ControlOutput's arrays, nj joints and n fixed thrusters.

    wrench_demand, position_setpoint, position_error, velocity_setpoint, body_wrench (6,) each
    (frames in ControlOutput); joint_efforts, joint_setpoint (nj,); thruster_efforts (the
    allocated u), thruster_load (n,) of the fixed thrusters.
    """

    FIELDS = (("wrench_demand", 6), ("position_setpoint", 6), ("position_error", 6),
              ("velocity_setpoint", 6), ("body_wrench", 6), ("joint_efforts", "nj"),
              ("joint_setpoint", "nj"), ("thruster_efforts", "n"), ("thruster_load", "n"))

    def __init__(self, nj: int, n: int):
        super().__init__(nj=nj, n=n)


# fixed offsets, as constants for the compiled kernels
POSITION = StateLayout.offset("position")
QUATERNION_XYZW = StateLayout.offset("quaternion_xyzw")
V_BODY = StateLayout.offset("v_body")
W_BODY = StateLayout.offset("w_body")
RPY = StateLayout.offset("rpy")
V_WORLD = StateLayout.offset("v_world")
W_WORLD = StateLayout.offset("w_world")
JOINTS = StateLayout.offset("q")            # q (nj) here, then qd (nj), effort (nj)

WRENCH_DEMAND = ControlLayout.offset("wrench_demand")
POSITION_SETPOINT = ControlLayout.offset("position_setpoint")
POSITION_ERROR = ControlLayout.offset("position_error")
VELOCITY_SETPOINT = ControlLayout.offset("velocity_setpoint")
BODY_WRENCH = ControlLayout.offset("body_wrench")
CONTROL_JOINTS = ControlLayout.offset("joint_efforts")   # joint efforts (nj), setpoints (nj), u (n), load (n)


@dataclass
class EntityState:
    """State of one dynamic entity: the fields of StateLayout (shapes and frames there), views
    of one state array, plus joint_names and effort_limit (nj,) (inf when the URDF gives none)."""
    position: np.ndarray
    quaternion_xyzw: np.ndarray
    rpy: np.ndarray
    v_world: np.ndarray
    w_world: np.ndarray
    v_body: np.ndarray
    w_body: np.ndarray
    joint_names: tuple[str, ...]
    q: np.ndarray
    qd: np.ndarray
    effort: np.ndarray
    effort_limit: np.ndarray

    @classmethod
    def of(cls, state: np.ndarray, joint_names: tuple[str, ...], effort_limit: np.ndarray) -> "EntityState":
        """Views of `state` (StateLayout(len(joint_names)))."""
        sl = state_layout(len(joint_names)).slices
        return cls(state[sl["position"]], state[sl["quaternion_xyzw"]], state[sl["rpy"]],
                   state[sl["v_world"]], state[sl["w_world"]], state[sl["v_body"]], state[sl["w_body"]],
                   joint_names, state[sl["q"]], state[sl["qd"]], state[sl["effort"]], effort_limit)


@lru_cache(maxsize=None)
def state_layout(nj: int) -> StateLayout:
    """StateLayout(nj), built once per joint count."""
    return StateLayout(nj)
