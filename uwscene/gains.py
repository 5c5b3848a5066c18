"""Freefloating-style gains YAML -> frozen Gains (docs/control.md, section 6).

`load_gains` reads one or more files, merged in order: a later loop block replaces an earlier
one, and each merge builds new frozen objects (`dataclasses.replace`); nothing here changes once
built. The controller copies the gains into its own channel table (uwscene.pid), so a retune at
run time (`VehicleController.set_gains`, a scenario's `<gains>`) never touches a Gains object.
Errors name FILE:LINE (PyYAML's node marks); names the robot lacks are warnings.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterable

from .allocation import Allocator
from .conventions import AXES, LOOPS
from .errors import Diagnostics, SceneError
from .robot import RobotSpec

# YAML keys: accepted PID keys that have no effect here (the clamps are the axis maxima)
_IGNORED_PID_KEYS = ("i_clamp", "i_clamp_min", "i_clamp_max", "antiwindup", "publish_state")
_CONFIG_KEYS = ("dynamic_reconfigure", "cascaded_position")


# ----------------------------------------------------------------------------------------- gains
@dataclass(frozen=True)
class LoopGains:
    """One PID's gains: output = p e + ki sum(e dt) - d dv_measured/dt."""
    p: float
    i: float = 0.0
    d: float = 0.0


@dataclass(frozen=True)
class ChannelGains:
    """Gains of one body axis or joint: either loop may be absent; `max_velocity` (body only)."""
    position: LoopGains | None = None
    velocity: LoopGains | None = None
    max_velocity: float | None = None
    file: str = ""
    line: int = 0


@dataclass(frozen=True)
class Gains:
    """Merged gains. `*_cascaded` is the YAML `config/{body,joints}/cascaded_position` (None: absent).
    `body` and `joints` are built once by `load_gains` and never changed afterwards."""
    body: dict[str, ChannelGains] = field(default_factory=dict)
    joints: dict[str, ChannelGains] = field(default_factory=dict)
    body_cascaded: bool | None = None
    joints_cascaded: bool | None = None
    files: tuple[str, ...] = ()


class _YamlDoc:
    """A composed YAML file: nodes keep their line numbers (yaml marks) for FILE:LINE errors."""

    def __init__(self, path: Path):
        import yaml  # lazy: only gains loading needs it

        self.path = str(path)
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise SceneError(path, 0, f"cannot read gains file ({exc.strerror})") from None
        self._yaml = yaml
        self.loader = yaml.SafeLoader(text)
        try:
            self.root = self.loader.get_single_node()
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            msg = " ".join(filter(None, [exc.context, exc.problem]))
            raise SceneError(path, mark.line + 1 if mark else 0,
                             f"malformed YAML: {msg} (a freefloating gains file)") from None
        except yaml.YAMLError as exc:
            raise SceneError(path, 0, f"malformed YAML: {exc}") from None

    @staticmethod
    def line(node) -> int:
        return node.start_mark.line + 1

    def mapping(self, node, what: str) -> list[tuple[str, object, object]]:
        """[(key, key_node, value_node)] of a mapping node; SceneError when it is not a mapping."""
        if not isinstance(node, self._yaml.MappingNode):
            raise SceneError(self.path, self.line(node), f"{what} must be a mapping (key: value)")
        out = []
        for k, v in node.value:
            if not isinstance(k, self._yaml.ScalarNode):
                raise SceneError(self.path, self.line(k), f"{what}: keys must be names")
            out.append((str(k.value), k, v))
        return out

    def value(self, node, what: str):
        if not isinstance(node, self._yaml.ScalarNode):
            raise SceneError(self.path, self.line(node), f"{what} must be a single value")
        return self.loader.construct_object(node)

    def number(self, node, what: str) -> float:
        val = self.value(node, what)
        if isinstance(val, bool) or not isinstance(val, (int, float, str)):
            raise SceneError(self.path, self.line(node), f"{what} must be a number, got '{node.value}'")
        try:
            x = float(val)
        except ValueError:
            raise SceneError(self.path, self.line(node),
                             f"{what} must be a number, got '{node.value}'") from None
        if not math.isfinite(x):
            raise SceneError(self.path, self.line(node), f"{what} must be finite, got '{node.value}'")
        return x

    def flag(self, node, what: str) -> bool:
        val = self.value(node, what)
        if not isinstance(val, bool):
            raise SceneError(self.path, self.line(node), f"{what} must be True or False, got '{node.value}'")
        return val


def _parse_loop(doc: _YamlDoc, node, what: str) -> LoopGains:
    gains: dict[str, float] = {}
    for key, knode, vnode in doc.mapping(node, what):
        if key in ("p", "i", "d"):
            x = doc.number(vnode, f"{what}/{key}")
            if x < 0:
                raise SceneError(doc.path, doc.line(vnode), f"{what}/{key} is negative ({x:g}; gains must be >= 0)")
            gains[key] = x
        elif key not in _IGNORED_PID_KEYS:
            raise SceneError(doc.path, doc.line(knode), f"{what}: unknown key '{key}' "
                             f"(expected p, i, d or one of {', '.join(_IGNORED_PID_KEYS)})")
    if "p" not in gains:
        raise SceneError(doc.path, doc.line(node), f"{what}: missing p (p is required; i and d default to 0)")
    return LoopGains(gains["p"], gains.get("i", 0.0), gains.get("d", 0.0))


def _parse_channel(doc: _YamlDoc, node, name: str, old: ChannelGains | None, body: bool) -> ChannelGains:
    """The block of `name` on top of `old` (an earlier block of the same name, or None): the keys
    given replace old's, the others keep old's values; file and line become this block's."""
    given: dict[str, object] = {}
    valid = LOOPS + (("max_velocity",) if body else ())
    for key, knode, vnode in doc.mapping(node, f"controllers/{name}"):
        if key in LOOPS:
            given[key] = _parse_loop(doc, vnode, f"controllers/{name}/{key}")
        elif key == "max_velocity" and body:
            x = doc.number(vnode, f"controllers/{name}/max_velocity")
            if x <= 0:
                raise SceneError(doc.path, doc.line(vnode), f"controllers/{name}/max_velocity must be > 0")
            given[key] = x
        else:
            raise SceneError(doc.path, doc.line(knode), f"controllers/{name}: unknown key '{key}' "
                             f"(expected {', '.join(valid)})")
    return replace(old if old is not None else ChannelGains(), **given, file=doc.path, line=doc.line(node))


def load_gains(paths: Iterable[str | Path], robot: RobotSpec, diag: Diagnostics | None = None) -> Gains:
    """Read freefloating-style gains YAML files, merged in order (a later loop block replaces an earlier one).

    Layout: `controllers: {config: {body|joints: {dynamic_reconfigure, cascaded_position}},
    <axis|joint>: {position: {p, i, d}, velocity: {p, i, d}, max_velocity}}`. Names the robot lacks
    and uncontrollable axes are warnings; malformed YAML, missing p, negative gains, unknown keys
    are SceneError(FILE, LINE). `dynamic_reconfigure` is accepted and has no effect.
    """
    diag = diag if diag is not None else Diagnostics()
    alloc = Allocator(robot)
    joint_names = [j.name for j in robot.movable_joints]
    # built up file by file, then frozen into one Gains
    body: dict[str, ChannelGains] = {}
    joints: dict[str, ChannelGains] = {}
    cascaded: dict[str, bool] = {}
    files = []
    for path in paths:
        doc = _YamlDoc(Path(path))
        files.append(doc.path)
        if doc.root is None:
            raise SceneError(doc.path, 1, "empty gains file (expected a 'controllers:' mapping)")
        top = doc.mapping(doc.root, "the gains file")
        if [k for k, _, _ in top] != ["controllers"]:
            bad = next(((k, kn) for k, kn, _ in top if k != "controllers"), None)
            line = doc.line(bad[1]) if bad else doc.line(doc.root)
            raise SceneError(doc.path, line, "expected exactly one top-level key 'controllers'"
                             + (f", got '{bad[0]}'" if bad else ""))
        for name, knode, vnode in doc.mapping(top[0][2], "controllers"):
            if name == "config":
                for group, gk, gv in doc.mapping(vnode, "controllers/config"):
                    if group not in ("body", "joints"):
                        raise SceneError(doc.path, doc.line(gk), f"controllers/config: unknown key "
                                         f"'{group}' (expected body, joints)")
                    for key, kk, kv in doc.mapping(gv, f"controllers/config/{group}"):
                        if key not in _CONFIG_KEYS:
                            raise SceneError(doc.path, doc.line(kk), f"controllers/config/{group}: unknown "
                                             f"key '{key}' (expected {', '.join(_CONFIG_KEYS)})")
                        flag = doc.flag(kv, f"controllers/config/{group}/{key}")
                        if key == "cascaded_position":
                            cascaded[group] = flag
            elif name in AXES:
                ch = _parse_channel(doc, vnode, name, body.get(name), body=True)
                if alloc.controllable[AXES.index(name)]:
                    body[name] = ch
                else:
                    diag.warn(doc.path, doc.line(knode), f"axis '{name}' is not controllable on robot "
                              f"'{robot.name}' (controllable: {', '.join(alloc.axes) or 'none'}): gains ignored")
            elif name in joint_names:
                joints[name] = _parse_channel(doc, vnode, name, joints.get(name), body=False)
            else:
                # still validated, so a typo in a gains block of an absent joint is caught
                _parse_channel(doc, vnode, name, None, body=False)
                diag.warn(doc.path, doc.line(knode), f"robot '{robot.name}' has no axis or movable joint "
                          f"'{name}' (axes: {', '.join(AXES)}; joints: {', '.join(joint_names) or 'none'}): ignored")
    return Gains(body, joints, cascaded.get("body"), cascaded.get("joints"), tuple(files))
