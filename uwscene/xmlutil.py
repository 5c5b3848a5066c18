"""Safe XML loading and UWSim's value rules.

Every XML file the project reads (scenes, URDFs, scenarios, macro libraries) goes through
`parse_xml_file` / `parse_xml_string`: lxml with entity resolution, DTD loading and network
access all off, and any document that declares an entity refused before anything is expanded.
Numbers follow UWSim's parser (docs/scene_format.md, section 2): floats are
`boost::lexical_cast` plus the constants `M_PI`, `M_PI_2`, `M_PI_4` (optionally negated); only
spaces and tabs are trimmed; nan and inf are refused here (they would only poison the physics).
"""
from __future__ import annotations

import math
import re
from pathlib import Path

from lxml import etree

from .errors import SceneError

# A document that declares any entity (internal or external, general or parameter) is refused:
# the project's inputs never need one, and refusing them closes both the billion-laughs and the
# external-entity (file/network disclosure) attacks without relying on parser limits.
_ENTITY_DECL = re.compile(rb"<!ENTITY", re.IGNORECASE)
_CONSTANTS = {"M_PI": math.pi, "M_PI_2": math.pi / 2.0, "M_PI_4": math.pi / 4.0}
# boost::lexical_cast<double> grammar (C strtod without hex/inf/nan, whole string consumed).
_FLOAT_RE = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_INT_RE = re.compile(r"[+-]?\d+")


def _parser() -> etree.XMLParser:
    return etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                           dtd_validation=False, huge_tree=False, remove_comments=False)


def _line_of(data: bytes, pos: int) -> int:
    return data.count(b"\n", 0, pos) + 1


def _check_entities(data: bytes, file: str | Path | None) -> None:
    m = _ENTITY_DECL.search(data)
    if m:
        raise SceneError(file, _line_of(data, m.start()),
                         "entity declarations are refused (the document declares <!ENTITY; "
                         "expected plain XML without entities)")


def _parse_bytes(data: bytes, file: str | Path | None) -> etree._Element:
    _check_entities(data, file)
    try:
        root = etree.fromstring(data, _parser(), base_url=str(file) if file else None)
    except etree.XMLSyntaxError as exc:
        line = exc.lineno or (exc.position[0] if exc.position else 0)
        msg = exc.msg or str(exc)
        # libxml2 appends ", line N, column M"; the line is already in the prefix
        msg = re.sub(r",? line \d+, column \d+$", "", msg)
        raise SceneError(file, line, f"malformed XML: {msg} (expected well-formed XML)") from None
    if root is None:
        raise SceneError(file, 1, "empty document (expected an XML root element)")
    # with resolve_entities=False an undeclared reference (e.g. one from an external DTD that we
    # never load) survives as an entity node: refuse it instead of silently dropping text
    for ent in root.iter(etree.Entity):
        raise SceneError(file, ent.sourceline, f"entity reference {ent.text} is refused "
                         "(expected plain XML without entities)")
    return root


def parse_xml_file(path: str | Path) -> etree._Element:
    """Read and parse an XML file from disk safely; returns the root element.

    Raises SceneError(path, line, ...) for a missing/unreadable file, malformed or truncated
    XML, and any entity declaration or reference. Never touches the network.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise SceneError(p, 0, f"cannot read file: {exc.strerror or exc}") from None
    return _parse_bytes(data, p)


def parse_xml_string(text: str | bytes, file: str | Path | None = None) -> etree._Element:
    """Parse XML text safely (same rules as parse_xml_file); `file` names it in errors."""
    data = text.encode("utf-8") if isinstance(text, str) else bytes(text)
    if isinstance(text, str):
        # an encoding declaration is wrong once the text is re-encoded as UTF-8
        data = re.sub(rb"^(\s*<\?xml[^>]*?)\s+encoding=['\"][^'\"]*['\"]", rb"\1", data, count=1)
    return _parse_bytes(data, file)


def children(elem: etree._Element) -> list[etree._Element]:
    """Element children only (comments and processing instructions skipped)."""
    return [c for c in elem if isinstance(c.tag, str)]


def find_child(elem: etree._Element, tag: str) -> etree._Element | None:
    for c in elem:
        if c.tag == tag:
            return c
    return None


def require(elem: etree._Element, tag: str, file: str | Path | None) -> etree._Element:
    """The first child `tag` of `elem`, or SceneError at `elem`'s line naming what is missing."""
    c = find_child(elem, tag)
    if c is None:
        raise SceneError(file, elem.sourceline,
                         f"<{elem.tag}> lacks its required child <{tag}>")
    return c


def text_of(elem: etree._Element) -> str:
    """The element's text (comments inside are skipped), '' when empty."""
    return "".join(elem.itertext()) if len(elem) else (elem.text or "")


def _trim(text: str) -> str:
    # UWSim trims spaces and tabs only; we also accept surrounding newlines (pretty-printers and
    # xacro put them there) but not whitespace inside the value
    return text.strip(" \t\r\n")


def parse_float(text: str | None, file: str | Path | None, line: int | None,
                what: str = "value") -> float:
    """A finite float by UWSim's rules: decimal/exponent notation or +-M_PI, M_PI_2, M_PI_4."""
    t = _trim(text or "")
    neg = t.startswith("-")
    bare = t[1:] if neg or t.startswith("+") else t
    if bare in _CONSTANTS:
        v = _CONSTANTS[bare]
        return -v if neg else v
    if bare.lower() in ("nan", "inf", "infinity"):
        raise SceneError(file, line, f"{what}: '{t}' is not finite (expected a finite number)")
    if not _FLOAT_RE.fullmatch(t):
        raise SceneError(file, line, f"{what}: '{t}' is not a number (expected a finite "
                         "decimal number, or M_PI, M_PI_2, M_PI_4 with an optional '-')")
    v = float(t)
    if not math.isfinite(v):
        raise SceneError(file, line, f"{what}: '{t}' is not finite (expected a finite number)")
    return v


def parse_int(text: str | None, file: str | Path | None, line: int | None,
              what: str = "value") -> int:
    """An integer (atoi-style digits, optional sign); anything else is a SceneError."""
    t = _trim(text or "")
    if not _INT_RE.fullmatch(t):
        raise SceneError(file, line, f"{what}: '{t}' is not an integer (expected e.g. 0, 1, 42)")
    return int(t)


def parse_flag(text: str | None, file: str | Path | None, line: int | None, default: int,
               diag=None, what: str = "flag") -> int:
    """A 0/1 flag: UWSim falls back to `default` for other integers (warned through `diag`)."""
    v = parse_int(text, file, line, what)
    if v not in (0, 1):
        if diag is not None:
            diag.warn(file, line, f"{what}: {v} is not 0 or 1, using the default {default}")
        return default
    return v


def parse_bool_attr(value: str | None, file: str | Path | None, line: int | None,
                    default: bool, what: str = "attribute") -> bool:
    """A DTD `(true|false)` attribute; absent -> default."""
    if value is None:
        return default
    v = value.strip()
    if v not in ("true", "false"):
        raise SceneError(file, line, f"{what}='{value}' (expected true or false)")
    return v == "true"


def elem_float(elem: etree._Element, file: str | Path | None) -> float:
    """parse_float of an element's text, errors at its line naming its tag."""
    return parse_float(text_of(elem), file, elem.sourceline, f"<{elem.tag}>")


def elem_int(elem: etree._Element, file: str | Path | None) -> int:
    return parse_int(text_of(elem), file, elem.sourceline, f"<{elem.tag}>")


def parse_floats(elem: etree._Element, tags: tuple[str, ...],
                 file: str | Path | None) -> tuple[float, ...]:
    """Floats of the children `tags` of `elem` in that order, e.g. ("x", "y", "z")."""
    return tuple(elem_float(require(elem, t, file), file) for t in tags)


def fmt_float(v: float) -> str:
    """Shortest text that parses back to exactly `v` (repr), without a trailing '.0'."""
    s = repr(float(v))
    return s[:-2] if s.endswith(".0") else s
