"""Names every layer shares: axes, setpoint keys, modes, loops, controllers, gravity, exit codes.

Layer 0: plain Python, imports nothing from the package, so the parser, the controller, the
recorder and the CLI agree on one spelling of each (docs/cli.md).
"""
from __future__ import annotations

from enum import IntEnum

AXES: tuple[str, ...] = ("x", "y", "z", "roll", "pitch", "yaw")   # body axes, in this order
VELOCITY_KEYS: tuple[str, ...] = ("u", "v", "w", "p", "q", "r")      # body frame, one per axis
EFFORT_KEYS: tuple[str, ...] = ("fx", "fy", "fz", "tx", "ty", "tz")  # body frame, one per axis
SETPOINT_KEYS: dict[str, tuple[str, ...]] = {   # a body mode's setpoint names, one per axis
    "position": AXES,
    "velocity": VELOCITY_KEYS,
    "effort": EFFORT_KEYS,
}

# Two vocabularies, so that neither accepts the other's extra word by accident:
CONTROLLER_BODY_MODES: tuple[str, ...] = ("position", "velocity", "effort", "thruster")
"""The controller's body modes; "thruster" is direct efforts per thruster (<thrusters> command)."""
SCENARIO_BODY_MODES: tuple[str, ...] = ("position", "velocity", "effort", "depth")
"""The scenario's `<body mode=>` values; "depth" is freefloating's alias, expanded by the parser."""
JOINT_MODES: tuple[str, ...] = ("position", "velocity", "effort")
LOOPS: tuple[str, ...] = ("position", "velocity")          # the PID loops a gain belongs to
CONTROLLERS: tuple[str, ...] = ("parallel", "cascaded")
ALLOCATION_MODES: tuple[str, ...] = ("scale", "saturate")  # eq. (5) scaling, eq. (4) saturation
WRENCH_CLAMPS: tuple[str, ...] = ("none", "axis")  # raw PID wrench into T+ (freefloating), or per-axis clamp first

G_STD = 9.81                                  # m/s^2, freefloating's and UWSim's standard gravity
DEFAULT_GRAVITY: tuple[float, float, float] = (0.0, 0.0, -G_STD)   # world frame, z up


# What the simulator gives a rigid group (a link and the links fixed to it) in which no link has an
# <inertial> (docs/hydro.md, section 1): a URDF link without <inertial> has no mass, but a moving
# joint or a free root needs some inertia to be integrable.
MASS_FLOOR_KG = 1e-3              # such a group on a moving joint: nearly massless, with a warning
INERTIA_FLOOR_KGM2 = 1e-6         # its principal moments, about the link origin
PLACEHOLDER_MASS_KG = 1.0         # such a group at the root: a visual-only robot, dynamics not meaningful
PLACEHOLDER_INERTIA_KGM2 = 1e-2   # its principal moments, about the link origin


def gravity_vector(gravity) -> tuple[float, float, float]:
    """World gravity (m/s^2): simParams' `gravity` unless it is absent (None) or all zero."""
    if gravity is not None and any(gravity):
        return tuple(float(g) for g in gravity)
    return DEFAULT_GRAVITY


class ExitCode(IntEnum):
    """`uwscene` exit codes (docs/cli.md, section 2)."""
    OK = 0
    BAD_INPUT = 2       # usage, scene, scenario, URDF, gains, unwritable output
    SIMULATION = 3      # NaN or divergence
    INTERRUPTED = 130   # Ctrl-C (128 + SIGINT)
