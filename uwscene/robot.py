"""URDF (+xacro) -> RobotSpec: links, joints, inertials, visuals/collisions, hydro tags, thrusters.

Frames: every `origin` is (xyz, rpy) of the child frame in the parent frame, URDF convention
(R = Rz(y) Ry(p) Rx(r)). Thruster maps are columns of T in the base-link frame, torques about the
base-link origin. Pure Python + numpy + lxml: no DART, OpenGL, yourdfpy or trimesh here.

Validation (each a SceneError at the offending element's file:line; for a xacro the line is
looked up in the xacro source): joints naming missing links, duplicate link or joint names,
a link with two parents, cycles, zero or several root links, unknown joint types, maps not of
6 numbers, non-finite numbers, mass <= 0, effort <= 0, compensation < 0, added_mass not of 36
numbers, a thruster naming a missing link.

A link without <inertial> keeps `inertial=None` (no mass, as URDF says); `mass_fills` names the
ones the simulator must give a small mass, and loading warns about each of them.
"""
from __future__ import annotations

import dataclasses
import functools
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from lxml import etree

from .conventions import (INERTIA_FLOOR_KGM2, MASS_FLOOR_KG, PLACEHOLDER_INERTIA_KGM2,
                          PLACEHOLDER_MASS_KG)
from .errors import SceneError
from .frames import axis_angle_into, homogeneous, rpy_rotation
from .xmlutil import (children, find_child, fmt_float, parse_float, parse_xml_file,
                      parse_xml_string, require, text_of)

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Origin:
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Inertial:
    """Mass (kg), centre of mass frame `origin` in the link frame, inertia about the CoM in that frame."""
    mass: float
    origin: Origin = Origin()
    ixx: float = 0.0
    ixy: float = 0.0
    ixz: float = 0.0
    iyy: float = 0.0
    iyz: float = 0.0
    izz: float = 0.0


@dataclass(frozen=True)
class Material:
    name: str = ""
    rgba: tuple[float, float, float, float] | None = None
    texture: str | None = None  # resolved absolute path, or the file name as written when unresolved


@dataclass(frozen=True)
class Geometry:
    """One visual or collision element.

    kind: "box" (size xyz, m), "cylinder" (radius, length along z), "sphere" (radius),
    "mesh" (filename: resolved absolute path, or as written when unresolved; scale xyz).
    """
    kind: str
    origin: Origin = Origin()
    size: Vec3 | None = None
    radius: float | None = None
    length: float | None = None
    filename: str | None = None
    filename_as_written: str | None = None
    scale: Vec3 = (1.0, 1.0, 1.0)
    material: Material | None = None
    name: str = ""


@dataclass(frozen=True)
class Hydro:
    """freefloating's <buoyancy> / <fluid> tags of one link (docs/hydro.md, section 2).

    compensation: buoyancy / weight; cob: centre of buoyancy in the link frame (m);
    limit_radius: surface fall-off half-width (m, 0 = step); density: multiplier of buoyancy,
    drag and added mass; linear/quadratic: (6,) damping on (x y z roll pitch yaw) of the link
    frame, N/(m/s) or N/(m/s)^2 (N m for the angular ones); added_mass: (36,) row-major or None.
    Defaults: compensation 0, CoB at the link origin, limit 0, density 1, no damping; a legacy
    <damping> without type="linear" is quadratic. Several <damping>/<drag> elements combine
    as in freefloating: each sets the xyz / rpy part it states of its own kind (the last one
    wins). A link with both forms: <buoyancy> is read first, then <fluid> replaces each value
    it states itself (`source` = "both"); density is the last one stated, for both forms.
    """
    compensation: float = 0.0
    cob: Vec3 = (0.0, 0.0, 0.0)
    limit_radius: float = 0.0
    density: float = 1.0
    linear: tuple[float, ...] = (0.0,) * 6
    quadratic: tuple[float, ...] = (0.0,) * 6
    added_mass: tuple[float, ...] | None = None
    source: str = field(default="fluid", compare=False)  # "fluid" | "buoyancy" | "both"
    line: int = field(default=0, compare=False)   # source line, not part of the value


@dataclass(frozen=True)
class LinkSpec:
    name: str
    inertial: Inertial | None = None
    visuals: tuple[Geometry, ...] = ()
    collisions: tuple[Geometry, ...] = ()
    hydro: Hydro | None = None
    line: int = field(default=0, compare=False)   # source line, not part of the value


@dataclass(frozen=True)
class Mimic:
    joint: str
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class JointSpec:
    """type: revolute | continuous | prismatic | fixed | floating | planar.

    lower/upper in rad or m (None when absent), effort (N or N m) and velocity (rad/s or m/s)
    limits (None when absent), damping/friction from <dynamics>.
    """
    name: str
    type: str
    parent: str
    child: str
    origin: Origin = Origin()
    axis: Vec3 = (1.0, 0.0, 0.0)
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None
    damping: float = 0.0
    friction: float = 0.0
    mimic: Mimic | None = None
    line: int = field(default=0, compare=False)   # source line, not part of the value

    @property
    def movable(self) -> bool:
        return self.type in ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class ThrusterSpec:
    """One <thruster> of the freefloating_gazebo_control plugin.

    kind "fixed": `map` is its (6,) column of T (force xyz, torque about the base-link origin,
    base-link frame). kind "steering": `link` is a link on a moving joint; it pushes (0,0,-u) in
    that link's frame. effort: max |thrust| (N). name: <name> or thr<i> in file order.
    """
    name: str
    kind: str
    effort: float = 100.0
    map: tuple[float, ...] | None = None
    link: str | None = None
    line: int = field(default=0, compare=False)   # source line, not part of the value


@dataclass(frozen=True)
class RobotSpec:
    name: str
    links: tuple[LinkSpec, ...]
    joints: tuple[JointSpec, ...]
    root: str
    base_link: str                      # the plugin's <link>, else the root
    thrusters: tuple[ThrusterSpec, ...] = ()
    body_command_topic: str | None = None
    joint_command_topic: str | None = None
    source: str = ""                    # the file it was read from (the xacro, when expanded)
    urdf_xml: str = ""                  # the expanded URDF text the spec was read from

    def link(self, name: str) -> LinkSpec:
        for lk in self.links:
            if lk.name == name:
                return lk
        raise KeyError(name)

    def joint(self, name: str) -> JointSpec:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)

    @functools.cached_property
    def link_names(self) -> frozenset[str]:
        return frozenset(lk.name for lk in self.links)

    @functools.cached_property
    def parent_joints(self) -> dict[str, JointSpec]:
        """{child link: the joint whose child it is}."""
        return {j.child: j for j in self.joints}

    @functools.cached_property
    def tree_joints(self) -> tuple[JointSpec, ...]:
        """All joints in UWSim's order: depth-first from the root, each link's children sorted
        by joint name (urdfdom keeps them in a std::map); a parent always precedes its child."""
        kids: dict[str, list[JointSpec]] = {}
        for j in self.joints:
            kids.setdefault(j.parent, []).append(j)
        out: list[JointSpec] = []
        stack = sorted(kids.get(self.root, []), key=lambda j: j.name, reverse=True)
        while stack:   # iterative pre-order: pop the smallest name first
            j = stack.pop()
            out.append(j)
            stack += sorted(kids.get(j.child, []), key=lambda j: j.name, reverse=True)
        return tuple(out)

    @property
    def movable_joints(self) -> tuple[JointSpec, ...]:
        """Movable, non-mimic joints in UWSim's order (depth-first from the root, children by
        joint name): the joints a scene's jointValues fill, in order."""
        return tuple(j for j in self.tree_joints if j.movable and j.mimic is None)


# ----------------------------------------------------------------------------------------------
# Implementation. Everything below reads the URDF with lxml (through the safe xmlutil parser).

VALID_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
MOVABLE_JOINT_TYPES = ("revolute", "continuous", "prismatic")
CONTROL_PLUGIN = "freefloating_gazebo_control"
DEFAULT_THRUSTER_EFFORT = 100.0          # N, freefloating's default <effort>
_THRUSTER_AXIS = (0.0, 0.0, -1.0)        # a link-named thruster pushes along -z of its link


class _Reader:
    """Per-file parsing context: error locations, number parsing, asset resolution.

    For a xacro-expanded file the expanded text has no useful line numbers (xacro writes one
    line), so `where(elem)` looks the element up in the xacro source (and its relative includes)
    by the `name` of its nearest named ancestor; the error then names that source file.
    """

    def __init__(self, path: Path, resolver, diag, xacro_sources: list[tuple[Path, str]] | None):
        self.path = path
        self.resolver = resolver
        self.diag = diag
        self.base_dir = path.parent
        self.xacro_sources = xacro_sources

    # -- locations ----------------------------------------------------------------------------
    def where(self, elem) -> tuple[Path, int]:
        if self.xacro_sources is None:
            return self.path, int(elem.sourceline or 0)
        return _xacro_location(elem, self.xacro_sources, self.path)

    def error(self, elem, message: str) -> SceneError:
        f, line = self.where(elem)
        return SceneError(f, line, message)

    def warn(self, elem, message: str) -> None:
        if self.diag is not None:
            f, line = self.where(elem)
            self.diag.warn(f, line, message)

    # -- numbers ------------------------------------------------------------------------------
    def float_text(self, text: str | None, elem, what: str) -> float:
        try:   # locate only on failure: a xacro lookup per number would be slow
            return parse_float(text, None, 0, what)
        except SceneError as e:
            raise self.error(elem, e.message) from None

    def floats(self, text: str | None, elem, what: str, n: int | None = None) -> tuple[float, ...]:
        toks = (text or "").split()
        if n is not None and len(toks) != n:
            raise self.error(elem, f"{what}: '{(text or '').strip()}' has {len(toks)} numbers "
                             f"(expected {n})")
        return tuple(self.float_text(t, elem, what) for t in toks)

    def vec3_attr(self, elem, attr: str, default: Vec3) -> Vec3:
        v = elem.get(attr)
        if v is None:
            return default
        return self.floats(v, elem, f"<{elem.tag} {attr}>", 3)  # type: ignore[return-value]

    def float_attr(self, elem, attr: str, default: float | None) -> float | None:
        v = elem.get(attr)
        if v is None:
            return default
        return self.float_text(v, elem, f"<{elem.tag} {attr}>")

    def elem_float(self, elem) -> float:
        return self.float_text(text_of(elem), elem, f"<{elem.tag}>")

    def require(self, elem, tag: str):
        """The first child `tag` of `elem`, or a SceneError at `elem` (xmlutil.require, relocated)."""
        try:
            return require(elem, tag, None)
        except SceneError as e:
            raise self.error(elem, e.message) from None

    def name_attr(self, elem) -> str:
        name = (elem.get("name") or "").strip()
        if not name:
            raise self.error(elem, f"<{elem.tag}> has no name attribute (expected name=\"...\")")
        return name

    # -- assets -------------------------------------------------------------------------------
    def asset(self, elem, name: str, what: str) -> tuple[str, str]:
        """(resolved absolute path or `name` as written, `name` as written); warns when missing."""
        f, line = self.where(elem)
        p = resolve_asset(name, self.resolver, self.base_dir, f, line)
        if p is None:
            self.warn(elem, f"{what} '{name}' not found (searched beside {self.path.name}, the "
                      "data paths, ~/.uwsim/data and the package roots); kept as written")
            return name, name
        return str(p), name


def resolve_asset(name: str, resolver, base_dir: Path | None, file=None, line: int = 0) -> Path | None:
    """Absolute path of a mesh/texture named in a URDF (package://, file://, relative to the URDF,
    then the resolver's search list), or None when it does not exist."""
    if resolver is None:
        from .resolve import Resolver
        resolver = Resolver(base_dir)
    p = resolver.resolve(name, base_dir=base_dir, file=file, line=line)
    return Path(p).resolve() if p is not None else None


_INCLUDE_RE = re.compile(r"<xacro:include\s[^>]*filename\s*=\s*[\"']([^\"'$]+)[\"']")


def _xacro_sources(path: Path) -> list[tuple[Path, str]]:
    """The xacro file and the files it includes by plain relative names (recursively)."""
    out: list[tuple[Path, str]] = []
    todo, seen = [path.resolve()], set()
    while todo:
        p = todo.pop(0)
        if p in seen or not p.is_file():
            continue
        seen.add(p)
        try:
            text = p.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        out.append((p, text))
        todo += [(p.parent / m).resolve() for m in _INCLUDE_RE.findall(text)]
    return out


def _line_at(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


def _xacro_location(elem, sources: list[tuple[Path, str]], top: Path) -> tuple[Path, int]:
    """Best-effort (file, line) in the xacro sources of an element of the expanded document."""
    anchor = elem
    while anchor is not None and not (anchor.get("name") and anchor.tag in ("link", "joint", "material")):
        anchor = anchor.getparent()
    if anchor is not None:
        pat = re.compile(r"<%s\b[^>]*\bname\s*=\s*[\"']%s[\"']" % (re.escape(anchor.tag),
                                                                   re.escape(anchor.get("name"))))
        for f, text in sources:
            m = pat.search(text)
            if m is None:
                continue
            if anchor is elem:
                return f, _line_at(text, m.start())
            end = text.find(f"</{anchor.tag}>", m.end())
            sub = re.compile(r"<%s\b" % re.escape(elem.tag)).search(
                text, m.end(), end if end > 0 else len(text))
            return f, _line_at(text, (sub or m).start())
        return top, 0
    # unnamed (e.g. a <thruster>): the k-th element of its tag in document order
    root = elem.getroottree().getroot()
    k = [e for e in root.iter(elem.tag)].index(elem)
    pat = re.compile(r"<%s\b" % re.escape(str(elem.tag)))
    for f, text in sources:
        hits = [m.start() for m in pat.finditer(text)]
        if k < len(hits):
            return f, _line_at(text, hits[k])
        k -= len(hits)
    return top, 0


# -- element parsers --------------------------------------------------------------------------
def _parse_origin(rd: _Reader, elem) -> Origin:
    if elem is None:
        return Origin()
    return Origin(rd.vec3_attr(elem, "xyz", (0.0, 0.0, 0.0)), rd.vec3_attr(elem, "rpy", (0.0, 0.0, 0.0)))


def _parse_inertial(rd: _Reader, elem) -> Inertial:
    mass_e = rd.require(elem, "mass")
    mass = rd.float_attr(mass_e, "value", None)
    if mass is None:
        raise rd.error(mass_e, "<mass> has no value attribute (expected value=\"kg\")")
    if mass <= 0.0:
        raise rd.error(mass_e, f"mass {mass} kg is not positive (expected mass > 0)")
    ine = find_child(elem, "inertia")
    vals = {k: 0.0 for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    if ine is not None:
        for k in vals:
            vals[k] = rd.float_attr(ine, k, 0.0)  # type: ignore[assignment]
    return Inertial(mass=mass, origin=_parse_origin(rd, find_child(elem, "origin")), **vals)


def _parse_material(rd: _Reader, elem, materials: dict[str, Material]) -> Material:
    name = (elem.get("name") or "").strip()
    color, tex = find_child(elem, "color"), find_child(elem, "texture")
    rgba = None
    texture = None
    if color is not None:
        rgba = rd.floats(color.get("rgba"), color, "<color rgba>", 4)
    if tex is not None and tex.get("filename"):
        texture = rd.asset(tex, tex.get("filename"), "texture")[0]
    if color is None and tex is None and name in materials:
        return materials[name]
    return Material(name=name, rgba=rgba, texture=texture)  # type: ignore[arg-type]


def _parse_geometry(rd: _Reader, elem, materials: dict[str, Material], visual: bool) -> Geometry:
    geo_e = rd.require(elem, "geometry")
    shapes = children(geo_e)
    if len(shapes) != 1 or shapes[0].tag not in ("box", "cylinder", "sphere", "mesh"):
        raise rd.error(geo_e, "<geometry> needs exactly one of <box>, <cylinder>, <sphere>, <mesh> "
                       f"(found {[s.tag for s in shapes] or 'none'})")
    s = shapes[0]
    kw: dict = {"kind": s.tag, "origin": _parse_origin(rd, find_child(elem, "origin")),
                "name": (elem.get("name") or "").strip()}
    if s.tag == "box":
        kw["size"] = rd.floats(s.get("size"), s, "<box size>", 3)
    elif s.tag == "sphere":
        kw["radius"] = _required_attr(rd, s, "radius")
    elif s.tag == "cylinder":
        kw["radius"] = _required_attr(rd, s, "radius")
        kw["length"] = _required_attr(rd, s, "length")
    else:
        fn = (s.get("filename") or "").strip()
        if not fn:
            raise rd.error(s, "<mesh> has no filename attribute (expected filename=\"...\")")
        kw["filename"], kw["filename_as_written"] = rd.asset(s, fn, "mesh")
        kw["scale"] = rd.vec3_attr(s, "scale", (1.0, 1.0, 1.0))
    mat_e = find_child(elem, "material") if visual else None
    if mat_e is not None:
        kw["material"] = _parse_material(rd, mat_e, materials)
    return Geometry(**kw)


def _required_attr(rd: _Reader, elem, attr: str) -> float:
    v = rd.float_attr(elem, attr, None)
    if v is None:
        raise rd.error(elem, f"<{elem.tag}> has no {attr} attribute (expected {attr}=\"metres\")")
    return v


def _parse_damping(rd: _Reader, elem, out: dict) -> None:
    """Merge one <damping>/<drag xyz rpy type> into out["linear"] / out["quadratic"] as
    freefloating does: type="linear" is linear, anything else quadratic; xyz and rpy each
    replace that kind's part only when stated, so a linear and a quadratic element both act
    and a part stated twice keeps the last value (freefloating assigns, it never sums)."""
    key = "linear" if (elem.get("type") or "").strip() == "linear" else "quadratic"
    d = list(out.get(key, (0.0,) * 6))
    for attr, at in (("xyz", 0), ("rpy", 3)):
        part = rd.vec3_attr(elem, attr, None)  # type: ignore[arg-type]
        if part is None:
            continue
        if min(part) < 0.0:   # negative damping would feed energy into the body
            raise rd.error(elem, f"<{elem.tag}> has a negative coefficient {part} in {attr} "
                           "(expected >= 0)")
        d[at:at + 3] = part
    out[key] = tuple(d)


def _parse_compensation(rd: _Reader, elem) -> float:
    c = rd.elem_float(elem)
    if c < 0.0:
        raise rd.error(elem, f"compensation {c} is negative (expected >= 0: buoyancy / weight)")
    return c


def _parse_added_mass(rd: _Reader, elem) -> tuple[float, ...]:
    return rd.floats(text_of(elem), elem, "<added_mass>", 36)


def _parse_hydro_block(rd: _Reader, elem, out: dict) -> None:
    """Update `out` (Hydro field values) from one <buoyancy> (legacy) or <fluid> element."""
    legacy = elem.tag == "buoyancy"
    o = find_child(elem, "origin")
    if o is not None:
        out["cob"] = rd.vec3_attr(o, "xyz", (0.0, 0.0, 0.0))
    buoy = elem if legacy else find_child(elem, "buoyancy")
    dens = find_child(elem, "density")    # <buoyancy><density> (legacy) or <fluid><density>
    if dens is not None:
        out["density"] = rd.elem_float(dens)
        if out["density"] < 0.0:
            raise rd.error(dens, f"density {out['density']} is negative (expected >= 0: a "
                           "multiplier of buoyancy, drag and added mass)")
    if buoy is not None:
        comp = find_child(buoy, "compensation")
        if comp is not None:
            out["compensation"] = _parse_compensation(rd, comp)
        lim = find_child(buoy, "limit")
        if lim is not None:
            r = rd.float_attr(lim, "radius", 0.0)
            if r < 0.0:  # type: ignore[operator]
                raise rd.error(lim, f"limit radius {r} is negative (expected >= 0 m)")
            out["limit_radius"] = r
    hyd = elem if legacy else find_child(elem, "hydrodynamics")
    containers = [c for c in (hyd, elem) if c is not None]
    for c in dict.fromkeys(containers):
        for de in c:                      # every element, in document order, as freefloating
            if de.tag in ("damping", "drag"):
                _parse_damping(rd, de, out)
        am = find_child(c, "added_mass")
        if am is not None:
            out["added_mass"] = _parse_added_mass(rd, am)


def _parse_hydro(rd: _Reader, link_e) -> Hydro | None:
    """Both tag forms: legacy <buoyancy> is read first, then <fluid> overrides every value it
    states itself (a value given only by one form is kept); source says which were present."""
    b, f = find_child(link_e, "buoyancy"), find_child(link_e, "fluid")
    if b is None and f is None:
        return None
    vals: dict = {}
    for e in (b, f):
        if e is not None:
            _parse_hydro_block(rd, e, vals)
    first = b if b is not None else f
    source = "both" if (b is not None and f is not None) else first.tag
    return Hydro(source=source, line=rd.where(first)[1], **vals)


def _parse_link(rd: _Reader, elem, materials: dict[str, Material]) -> LinkSpec:
    name = rd.name_attr(elem)
    ine = find_child(elem, "inertial")
    return LinkSpec(
        name=name,
        inertial=_parse_inertial(rd, ine) if ine is not None else None,
        visuals=tuple(_parse_geometry(rd, v, materials, True) for v in elem if v.tag == "visual"),
        collisions=tuple(_parse_geometry(rd, c, materials, False) for c in elem if c.tag == "collision"),
        hydro=_parse_hydro(rd, elem),
        line=rd.where(elem)[1])


def _parse_joint(rd: _Reader, elem) -> JointSpec:
    name = rd.name_attr(elem)
    jtype = (elem.get("type") or "").strip()
    if jtype not in VALID_JOINT_TYPES:
        raise rd.error(elem, f"joint '{name}' has type '{jtype}' (expected one of "
                       f"{', '.join(VALID_JOINT_TYPES)})")
    ends = {}
    for tag in ("parent", "child"):
        e = rd.require(elem, tag)
        ends[tag] = (e.get("link") or "").strip()
        if not ends[tag]:
            raise rd.error(e, f"<{tag}> of joint '{name}' has no link attribute (expected link=\"...\")")
    kw: dict = {"name": name, "type": jtype, "parent": ends["parent"], "child": ends["child"],
                "origin": _parse_origin(rd, find_child(elem, "origin")), "line": rd.where(elem)[1]}
    ax = find_child(elem, "axis")
    if ax is not None:
        axis = rd.vec3_attr(ax, "xyz", (1.0, 0.0, 0.0))
        if jtype in MOVABLE_JOINT_TYPES and not any(axis):
            raise rd.error(ax, f"joint '{name}' has a zero axis (expected a non-zero xyz)")
        kw["axis"] = axis
    lim = find_child(elem, "limit")
    if lim is not None:
        for k in ("lower", "upper", "effort", "velocity"):
            kw[k] = rd.float_attr(lim, k, None)
        if kw["effort"] is not None and kw["effort"] <= 0.0 and jtype in MOVABLE_JOINT_TYPES:
            raise rd.error(lim, f"joint '{name}' effort limit {kw['effort']} is not positive "
                           "(expected effort > 0)")
        if kw["velocity"] is not None and kw["velocity"] < 0.0:
            raise rd.error(lim, f"joint '{name}' velocity limit {kw['velocity']} is negative "
                           "(expected velocity >= 0)")
        if kw["lower"] is not None and kw["upper"] is not None and kw["lower"] > kw["upper"]:
            raise rd.error(lim, f"joint '{name}' limits lower={kw['lower']} > upper={kw['upper']} "
                           "(expected lower <= upper)")
    dyn = find_child(elem, "dynamics")
    if dyn is not None:
        kw["damping"] = rd.float_attr(dyn, "damping", 0.0)
        kw["friction"] = rd.float_attr(dyn, "friction", 0.0)
    mim = find_child(elem, "mimic")
    if mim is not None:
        master = (mim.get("joint") or "").strip()
        if not master:
            raise rd.error(mim, f"<mimic> of joint '{name}' has no joint attribute")
        kw["mimic"] = Mimic(master, rd.float_attr(mim, "multiplier", 1.0),
                            rd.float_attr(mim, "offset", 0.0))  # type: ignore[arg-type]
    return JointSpec(**kw)


def _find_control_plugin(root):
    for g in root:
        if g.tag != "gazebo":
            continue
        for p in g:
            if p.tag == "plugin" and (CONTROL_PLUGIN in (p.get("name") or "")
                                      or CONTROL_PLUGIN in (p.get("filename") or "")):
                return p
    return None


def _parse_thrusters(rd: _Reader, plugin, spec: RobotSpec) -> tuple[ThrusterSpec, ...]:
    """Thrusters in file order: a <map> makes a fixed thruster (auto-named thr<i>, i its index
    among all thrusters, unless it has a <name>); a <name> of a link without <map> is fixed when
    the link reaches the base link through fixed joints only (map [d; t x d], d = R (0,0,-1)),
    otherwise steering."""
    out = []
    for i, th in enumerate(e for e in plugin if e.tag == "thruster"):
        line = rd.where(th)[1]
        eff_e = find_child(th, "effort")
        effort = rd.elem_float(eff_e) if eff_e is not None else DEFAULT_THRUSTER_EFFORT
        if effort <= 0.0:
            raise rd.error(eff_e, f"thruster effort {effort} N is not positive (expected > 0)")
        map_e, name_e = find_child(th, "map"), find_child(th, "name")
        tname = text_of(name_e).strip() if name_e is not None else ""
        if map_e is not None:
            col = rd.floats(text_of(map_e), map_e, "<map>", 6)
            out.append(ThrusterSpec(tname or f"thr{i}", "fixed", effort, col, None, line))
            continue
        if not tname:
            raise rd.error(th, "<thruster> has neither <map> nor <name> (expected a <map> of 6 "
                           "numbers or the <name> of a link)")
        if tname not in spec.link_names:
            raise rd.error(name_e, f"thruster names link '{tname}', which does not exist (valid "
                           f"links: {', '.join(sorted(spec.link_names))})")
        T = fixed_chain_transform(spec, tname)
        if T is None:
            out.append(ThrusterSpec(tname, "steering", effort, None, tname, line))
            continue
        d = T[:3, :3] @ np.array(_THRUSTER_AXIS)
        col = tuple(float(v) for v in np.concatenate([d, np.cross(T[:3, 3], d)]))
        out.append(ThrusterSpec(tname, "fixed", effort, col, tname, line))
    return tuple(out)


def _check_tree(rd: _Reader, root_e, links: list[LinkSpec], joints: list[JointSpec],
                link_elems: dict, joint_elems: dict) -> str:
    """Validate names and the tree; returns the root link's name."""
    if not links:
        raise rd.error(root_e, "the robot has no <link> (expected at least one)")
    names = set(lk.name for lk in links)
    parent_of: dict[str, JointSpec] = {}
    for j in joints:
        for end in ("parent", "child"):
            ln = getattr(j, end)
            if ln not in names:
                raise rd.error(joint_elems[j.name], f"joint '{j.name}' names {end} link '{ln}', "
                               f"which does not exist (valid links: {', '.join(sorted(names))})")
        if j.child in parent_of:
            raise rd.error(joint_elems[j.name], f"link '{j.child}' is the child of two joints, "
                           f"'{parent_of[j.child].name}' and '{j.name}' (expected a tree)")
        if j.child == j.parent:
            raise rd.error(joint_elems[j.name], f"joint '{j.name}' connects link '{j.child}' to "
                           "itself (expected a tree)")
        parent_of[j.child] = j
    jnames = set(j.name for j in joints)
    for j in joints:
        if j.mimic is not None and j.mimic.joint not in jnames:
            raise rd.error(joint_elems[j.name], f"joint '{j.name}' mimics '{j.mimic.joint}', which "
                           f"does not exist (valid joints: {', '.join(sorted(jnames))})")
    roots = [lk.name for lk in links if lk.name not in parent_of]
    if len(roots) > 1:
        raise rd.error(link_elems[roots[1]], f"the robot has {len(roots)} root links "
                       f"({', '.join(roots)}; expected one: connect them with joints)")
    if not roots:
        j = joints[0]
        raise rd.error(joint_elems[j.name], "the joints form a cycle: every link has a parent "
                       "(expected a tree with one root link)")
    # with one parent per link and one root, unreachable links can only sit on a cycle
    reach, todo = {roots[0]}, [roots[0]]
    kids: dict[str, list[str]] = {}
    for j in joints:
        kids.setdefault(j.parent, []).append(j.child)
    while todo:
        for c in kids.get(todo.pop(), []):
            if c not in reach:
                reach.add(c)
                todo.append(c)
    lost = [lk.name for lk in links if lk.name not in reach]
    if lost:
        j = parent_of[lost[0]]
        raise rd.error(joint_elems[j.name], f"joint '{j.name}' closes a cycle through links "
                       f"{', '.join(lost)} (expected a tree)")
    return roots[0]


def parse_robot_xml(root_e, path: Path, resolver=None, diag=None, *, xacro: bool = False,
                    urdf_xml: str = "") -> RobotSpec:
    """RobotSpec from a parsed <robot> element; `path` is the file it came from (for errors,
    relative mesh names and, with `xacro=True`, the source lines)."""
    rd = _Reader(Path(path), resolver, diag, _xacro_sources(Path(path)) if xacro else None)
    if root_e.tag != "robot":
        raise rd.error(root_e, f"root element is <{root_e.tag}> (expected <robot>)")
    materials: dict[str, Material] = {}
    for m in root_e:
        if m.tag == "material":
            mat = _parse_material(rd, m, materials)
            materials[mat.name] = mat
    links: list[LinkSpec] = []
    joints: list[JointSpec] = []
    link_elems: dict = {}
    joint_elems: dict = {}
    for e in root_e:
        if e.tag == "link":
            lk = _parse_link(rd, e, materials)
            if lk.name in link_elems:
                raise rd.error(e, f"duplicate link name '{lk.name}' (first at line "
                               f"{rd.where(link_elems[lk.name])[1]}; expected unique names)")
            link_elems[lk.name] = e
            links.append(lk)
        elif e.tag == "joint":
            j = _parse_joint(rd, e)
            if j.name in joint_elems:
                raise rd.error(e, f"duplicate joint name '{j.name}' (first at line "
                               f"{rd.where(joint_elems[j.name])[1]}; expected unique names)")
            joint_elems[j.name] = e
            joints.append(j)
    root = _check_tree(rd, root_e, links, joints, link_elems, joint_elems)
    spec = RobotSpec(name=(root_e.get("name") or "").strip() or Path(path).stem,
                     links=tuple(links), joints=tuple(joints), root=root, base_link=root,
                     source=str(path), urdf_xml=urdf_xml)
    for name, fill in mass_fills(spec).items():
        rd.warn(link_elems[name], _FILL_WARNING[fill].format(link=name))
    plugin = _find_control_plugin(root_e)
    if plugin is None:
        return spec
    base = spec.root
    link_e = find_child(plugin, "link")
    if link_e is not None and text_of(link_e).strip():
        base = text_of(link_e).strip()
        if base not in spec.link_names:
            raise rd.error(link_e, f"plugin <link> '{base}' does not exist (valid links: "
                           f"{', '.join(sorted(spec.link_names))})")
    topics = {}
    for tag in ("bodyCommandTopic", "jointCommandTopic"):
        e = find_child(plugin, tag)
        topics[tag] = text_of(e).strip() if e is not None else None
    spec = dataclasses.replace(spec, base_link=base, body_command_topic=topics["bodyCommandTopic"],
                               joint_command_topic=topics["jointCommandTopic"])
    return dataclasses.replace(spec, thrusters=_parse_thrusters(rd, plugin, spec))


def load_robot(path: str | Path, resolver=None, diag=None) -> RobotSpec:
    """Read a URDF or xacro file (`.xacro`, `.urdf.xacro`, or a <robot> using xacro: tags) into
    a RobotSpec. Mesh and texture names resolve through `resolver` (package://, file://,
    relative to the file, then the data paths); a missing one is a warning and stays as written.
    Raises SceneError(file, line, ...) for every validation failure (see module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(path, 0, "robot file not found (expected an existing URDF or xacro file)")
    if resolver is None:
        from .resolve import Resolver
        resolver = Resolver(path.parent)
    text = None
    is_xacro = path.suffix == ".xacro"
    if not is_xacro:
        raw = path.read_text(encoding="utf-8", errors="replace")
        is_xacro = re.search(r"<xacro:(macro|property|include|if|unless|arg)\b", raw) is not None
        text = raw
    if is_xacro:
        from .resolve import expand_xacro
        text = expand_xacro(path, resolver)
        root_e = parse_xml_string(text, path)
    else:
        root_e = parse_xml_file(path)
    return parse_robot_xml(root_e, path, resolver, diag, xacro=is_xacro, urdf_xml=text or "")


# -- writing (the _write_x twins of the _parse_x functions above) -----------------------------
def _fmt(v: float) -> str:
    return fmt_float(0.0 if v == 0.0 else float(v))   # no "-0"


def _fmts(vs) -> str:
    return " ".join(_fmt(v) for v in vs)


def _write_origin(parent, o: Origin, tag: str = "origin") -> None:
    if o != Origin():
        etree.SubElement(parent, tag, xyz=_fmts(o.xyz), rpy=_fmts(o.rpy))


def _write_inertial(parent, ine: Inertial) -> None:
    e = etree.SubElement(parent, "inertial")
    _write_origin(e, ine.origin)
    etree.SubElement(e, "mass", value=_fmt(ine.mass))
    etree.SubElement(e, "inertia", {k: _fmt(getattr(ine, k))
                                    for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")})


def _asset_name(resolved: str | None, as_written: str | None, absolute: bool) -> str:
    if absolute and resolved and Path(resolved).is_absolute():
        return "file://" + resolved
    return as_written or resolved or ""


def _write_material(parent, m: Material) -> None:
    e = etree.SubElement(parent, "material", name=m.name)
    if m.rgba is not None:
        etree.SubElement(e, "color", rgba=_fmts(m.rgba))
    if m.texture is not None:   # stored resolved (absolute) or as written: either re-resolves
        etree.SubElement(e, "texture", filename=m.texture)


def _write_geometry(parent, tag: str, g: Geometry, absolute: bool) -> None:
    e = etree.SubElement(parent, tag)
    if g.name:
        e.set("name", g.name)
    _write_origin(e, g.origin)
    geo = etree.SubElement(e, "geometry")
    if g.kind == "box":
        etree.SubElement(geo, "box", size=_fmts(g.size))
    elif g.kind == "sphere":
        etree.SubElement(geo, "sphere", radius=_fmt(g.radius))
    elif g.kind == "cylinder":
        etree.SubElement(geo, "cylinder", radius=_fmt(g.radius), length=_fmt(g.length))
    else:
        m = etree.SubElement(geo, "mesh", filename=_asset_name(g.filename, g.filename_as_written, absolute))
        if g.scale != (1.0, 1.0, 1.0):
            m.set("scale", _fmts(g.scale))
    if g.material is not None:
        _write_material(e, g.material)


def _write_hydro(parent, h: Hydro) -> None:
    """Legacy <buoyancy> when the link used it alone and has no added mass (the legacy form
    written here carries no added mass); else <fluid>. One element per damping kind."""
    legacy = h.source == "buoyancy" and h.added_mass is None
    e = etree.SubElement(parent, "buoyancy" if legacy else "fluid")
    if not legacy or h.density != 1.0:
        etree.SubElement(e, "density").text = _fmt(h.density)
    if h.cob != (0.0, 0.0, 0.0):
        etree.SubElement(e, "origin", xyz=_fmts(h.cob))
    b = e if legacy else etree.SubElement(e, "buoyancy")
    etree.SubElement(b, "compensation").text = _fmt(h.compensation)
    if h.limit_radius:
        etree.SubElement(b, "limit", radius=_fmt(h.limit_radius))
    d = e if legacy else etree.SubElement(e, "hydrodynamics")
    for linear, drag in ((True, h.linear), (False, h.quadratic)):
        if any(drag):
            de = etree.SubElement(d, "damping" if legacy else "drag", xyz=_fmts(drag[:3]),
                                  rpy=_fmts(drag[3:]))
            if linear:     # no type is quadratic, in freefloating as here
                de.set("type", "linear")
    if h.added_mass is not None:
        etree.SubElement(d, "added_mass").text = _fmts(h.added_mass)


def _write_link(parent, lk: LinkSpec, lean: bool, absolute: bool) -> None:
    e = etree.SubElement(parent, "link", name=lk.name)
    for v in lk.visuals:
        _write_geometry(e, "visual", v, absolute)
    if lean:
        return
    if lk.inertial is not None:
        _write_inertial(e, lk.inertial)
    for c in lk.collisions:
        _write_geometry(e, "collision", c, absolute)
    if lk.hydro is not None:
        _write_hydro(e, lk.hydro)


def _write_joint(parent, j: JointSpec) -> None:
    e = etree.SubElement(parent, "joint", name=j.name, type=j.type)
    etree.SubElement(e, "parent", link=j.parent)
    etree.SubElement(e, "child", link=j.child)
    _write_origin(e, j.origin)
    if j.axis != (1.0, 0.0, 0.0):
        etree.SubElement(e, "axis", xyz=_fmts(j.axis))
    lim = {k: _fmt(getattr(j, k)) for k in ("lower", "upper", "effort", "velocity")
           if getattr(j, k) is not None}
    if lim:
        etree.SubElement(e, "limit", lim)
    if j.damping or j.friction:
        etree.SubElement(e, "dynamics", damping=_fmt(j.damping), friction=_fmt(j.friction))
    if j.mimic is not None:
        etree.SubElement(e, "mimic", joint=j.mimic.joint, multiplier=_fmt(j.mimic.multiplier),
                         offset=_fmt(j.mimic.offset))


def _write_plugin(parent, spec: RobotSpec) -> None:
    p = etree.SubElement(etree.SubElement(parent, "gazebo"), "plugin", name=CONTROL_PLUGIN,
                         filename=f"lib{CONTROL_PLUGIN}.so")
    etree.SubElement(p, "link").text = spec.base_link
    for tag, v in (("bodyCommandTopic", spec.body_command_topic),
                   ("jointCommandTopic", spec.joint_command_topic)):
        if v is not None:
            etree.SubElement(p, tag).text = v
    for i, t in enumerate(spec.thrusters):
        e = etree.SubElement(p, "thruster")
        if t.link is None:           # a map thruster: its map, and its name unless automatic
            etree.SubElement(e, "map").text = _fmts(t.map)
            if t.name != f"thr{i}":
                etree.SubElement(e, "name").text = t.name
        else:                        # named by a link: the map (if fixed) follows from the tree
            etree.SubElement(e, "name").text = t.link
        etree.SubElement(e, "effort").text = _fmt(t.effort)


def write_urdf(spec: RobotSpec, *, lean: bool = False, absolute_paths: bool = False) -> str:
    """URDF text of a RobotSpec that parses back (same folder) to an equal spec.

    lean=True: links with their visuals and the joints only (what UWSim reads: no inertial,
    collision, hydro or plugin tags). absolute_paths=True: resolved meshes as `file://` paths.
    Materials are written inline per visual (resolved by name when the spec was read).
    """
    root = etree.Element("robot", name=spec.name)
    if not lean and (spec.thrusters or spec.body_command_topic or spec.joint_command_topic
                     or spec.base_link != spec.root):
        _write_plugin(root, spec)
    for lk in spec.links:
        _write_link(root, lk, lean, absolute_paths)
    for j in spec.joints:
        _write_joint(root, j)
    return etree.tostring(root, pretty_print=True, encoding="unicode")


# -- mass rules -------------------------------------------------------------------------------
_FILL_WARNING = {
    "floor": ("link '{link}' has no <inertial>, nor any link fixed to it, and is on a moving "
              f"joint: the simulator gives it {MASS_FLOOR_KG:g} kg and {INERTIA_FLOOR_KGM2:g} "
              "kg m^2 (nearly massless; docs/hydro.md, section 1)"),
    "placeholder": ("root link '{link}' has no <inertial>, nor any link fixed to it: the "
                    f"simulator gives it a placeholder {PLACEHOLDER_MASS_KG:g} kg and "
                    f"{PLACEHOLDER_INERTIA_KGM2:g} kg m^2, so the robot's dynamics are not "
                    "meaningful (docs/hydro.md, section 1)"),
}


def mass_fills(spec: RobotSpec) -> dict[str, str]:
    """{link: "floor" | "placeholder"}: the links the simulator gives a mass the URDF does not.

    A link without <inertial> has no mass. That is all on a fixed joint (it adds nothing), and
    on a moving joint or at the root too when a link fixed to it (directly or through fixed
    joints) carries the mass. Otherwise its rigid group would have no inertia at all: on a
    moving joint it gets the floor (conventions.MASS_FLOOR_KG, INERTIA_FLOOR_KGM2), at the root
    the placeholder (PLACEHOLDER_MASS_KG, PLACEHOLDER_INERTIA_KGM2). docs/hydro.md, section 1.
    """
    fixed_kids: dict[str, list[str]] = {}
    for j in spec.joints:
        if j.type == "fixed":
            fixed_kids.setdefault(j.parent, []).append(j.child)
    has_inertial = {lk.name: lk.inertial is not None for lk in spec.links}

    def group_has_mass(link: str) -> bool:
        stack = [link]
        while stack:
            lk = stack.pop()
            if has_inertial[lk]:
                return True
            stack += fixed_kids.get(lk, [])
        return False

    parent = spec.parent_joints
    out = {}
    for lk in spec.links:
        head = lk.name == spec.root or parent[lk.name].type != "fixed"
        if head and not group_has_mass(lk.name):
            out[lk.name] = "placeholder" if lk.name == spec.root else "floor"
    return out


# -- kinematics -------------------------------------------------------------------------------
# frames' plain-numpy rotations: `uwscene sync` must start fast, and importing scipy.spatial
# costs 0.3 s unloaded (0.9 s on a busy machine), most of sync's 1 s budget.
@functools.lru_cache(maxsize=4096)
def origin_matrix(origin: Origin) -> np.ndarray:
    """(4,4) homogeneous transform of a URDF origin (R = Rz(y) Ry(p) Rx(r)); read-only array."""
    T = homogeneous(rpy_rotation(origin.rpy), origin.xyz)
    T.setflags(write=False)
    return T


def joint_motion(joint: JointSpec, q: float) -> np.ndarray:
    """(4,4) motion of the child frame in the joint frame at position q (rad or m)."""
    T = np.eye(4)
    if joint.type in ("revolute", "continuous"):
        a = np.asarray(joint.axis, dtype=float)
        a = a / np.linalg.norm(a)
        axis_angle_into(float(a[0]), float(a[1]), float(a[2]), float(q), T[:3, :3])
    elif joint.type == "prismatic":
        a = np.asarray(joint.axis, dtype=float)
        T[:3, 3] = q * a / np.linalg.norm(a)
    return T


def resolve_joint_positions(spec: RobotSpec, joint_positions: dict[str, float] | None) -> dict[str, float]:
    """Positions of every joint: given movable ones, 0 for the rest, mimic joints from their
    master (q = multiplier * q_master + offset). Unknown names raise KeyError naming valid ones."""
    q = {j.name: 0.0 for j in spec.joints}
    for name, v in (joint_positions or {}).items():
        if name not in q:
            raise KeyError(f"unknown joint '{name}' (valid joints: {', '.join(sorted(q))})")
        q[name] = float(v)
    for j in spec.joints:
        if j.mimic is not None:
            m = j.mimic
            q[j.name] = m.multiplier * q[m.joint] + m.offset
    return q


def link_transforms(spec: RobotSpec,
                    joint_positions: dict[str, float] | None = None) -> dict[str, np.ndarray]:
    """Each link frame in the robot root frame: {link: (4,4)} at the given joint positions
    (rad or m; absent joints 0; mimic joints follow their master)."""
    q = resolve_joint_positions(spec, joint_positions)
    out = {spec.root: np.eye(4)}
    for j in spec.tree_joints:
        out[j.child] = out[j.parent] @ origin_matrix(j.origin) @ joint_motion(j, q[j.name])
    return out


def fixed_chain_transform(spec: RobotSpec, link: str, base: str | None = None) -> np.ndarray | None:
    """(4,4) pose of `link` in `base` (default the base link) when the two are connected through
    fixed joints only (either may be the ancestor), else None."""
    base = spec.base_link if base is None else base
    parent = spec.parent_joints

    def chain(lk: str) -> list[JointSpec]:
        out = []
        while lk in parent:
            out.append(parent[lk])
            lk = parent[lk].parent
        return out

    def up_to(lk: str, anc: str) -> np.ndarray | None:
        T = np.eye(4)
        while lk != anc:
            j = parent.get(lk)
            if j is None or j.type != "fixed":
                return None
            T = origin_matrix(j.origin) @ T
            lk = j.parent
        return T

    if link not in spec.link_names or base not in spec.link_names:
        raise KeyError(f"unknown link (valid links: {', '.join(sorted(spec.link_names))})")
    if base == link or base in {j.parent for j in chain(link)}:
        return up_to(link, base)
    if link in {j.parent for j in chain(base)}:
        T = up_to(base, link)
        return None if T is None else np.linalg.inv(T)
    return None


def thruster_matrix(spec: RobotSpec) -> np.ndarray:
    """(6, n_fixed) T of the fixed thrusters in file order (base-link frame, torques about its origin)."""
    cols = [t.map for t in spec.thrusters if t.kind == "fixed"]
    return np.array(cols, dtype=float).T if cols else np.zeros((6, 0))
