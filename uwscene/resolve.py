"""File resolution as UWSim does it, plus ROS-style package lookup and xacro expansion.

Search order (docs/scene_format.md, section 3): the scene's folder; each --data-path DIR
(with UWSim's root-path semantics: DIR, DIR/data, DIR/data/scenes, DIR/data/shaders);
~/.uwsim/data (and its objects/terrain/robot/textures folders, which UWSim adds for meshes);
the package roots (--package-path, then ROS_PACKAGE_PATH); then osgDB's bare-filename
fallback: the basename alone in the same folders.
"""
from __future__ import annotations

import contextlib
import io
import os
import re
import sys
from pathlib import Path
from typing import Iterator, Sequence

from .errors import SceneError

_SUBST = re.compile(r"\$\((env|optenv|find)\s+([^)\s]+)(?:\s+([^)]*))?\)")
_UWSIM_DATA_SUBDIRS = ("objects", "terrain", "robot", "textures")


def _package_name(pkg_dir: Path) -> str | None:
    """<name> of pkg_dir/package.xml, or None (read with the safe parser)."""
    manifest = pkg_dir / "package.xml"
    if not manifest.is_file():
        return None
    from .xmlutil import parse_xml_file
    try:
        name = parse_xml_file(manifest).find("name")
    except SceneError:
        return None
    return (name.text or "").strip() if name is not None else None


class Resolver:
    """Resolves file names of scenes, URDFs and meshes to existing paths.

    scene_dir: the folder of the scene (or of the file being read); data_paths: --data-path
    folders in order; package_paths: --package-path folders, searched before ROS_PACKAGE_PATH.
    """

    def __init__(self, scene_dir: str | Path | None = None, data_paths: Sequence = (),
                 package_paths: Sequence = (), home: str | Path | None = None,
                 env: dict[str, str] | None = None):
        self.scene_dir = Path(scene_dir).resolve() if scene_dir else None
        self.data_paths = tuple(Path(p).expanduser().resolve() for p in data_paths)
        self._env = dict(os.environ) if env is None else dict(env)
        ros = [p for p in self._env.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
        self.package_paths = tuple(Path(p).expanduser().resolve()
                                   for p in (*package_paths, *ros))
        self.home = Path(home) if home is not None else Path(self._env.get("HOME", "~")).expanduser()
        self._pkg_cache: dict[str, Path | None] = {}

    def with_scene_dir(self, scene_dir: str | Path) -> "Resolver":
        """The same resolver with another scene folder (e.g. for a scenario's scene)."""
        r = Resolver.__new__(Resolver)
        r.__dict__.update(self.__dict__)
        r.scene_dir = Path(scene_dir).resolve()
        return r

    def search_dirs(self) -> list[Path]:
        """Folders in search order (only those that exist), without duplicates."""
        dirs: list[Path] = []
        if self.scene_dir:
            dirs.append(self.scene_dir)
        for d in self.data_paths:
            dirs += [d, d / "data", d / "data" / "scenes", d / "data" / "shaders"]
        uw = self.home / ".uwsim" / "data"
        dirs += [uw] + [uw / s for s in _UWSIM_DATA_SUBDIRS]
        dirs += list(self.package_paths)
        seen, out = set(), []
        for d in dirs:
            if d not in seen and d.is_dir():
                seen.add(d)
                out.append(d)
        return out

    def find_package(self, pkg: str) -> Path | None:
        """The folder of ROS package `pkg` under the package roots, or None.

        A package is a folder with package.xml naming it (or named `pkg` when its manifest has
        no name), found as a root itself, ROOT/pkg, or anywhere up to 3 levels below a root.
        """
        if pkg in self._pkg_cache:
            return self._pkg_cache[pkg]
        found = None
        for root in self.package_paths:
            for cand in (root, root / pkg):
                if cand.is_dir() and (_package_name(cand) == pkg or
                                      (cand.name == pkg and cand != root)):
                    found = cand
                    break
            if found is None and root.is_dir():
                found = self._walk_for_package(root, pkg, depth=3)
            if found is not None:
                break
        self._pkg_cache[pkg] = found
        return found

    def _walk_for_package(self, root: Path, pkg: str, depth: int) -> Path | None:
        if depth == 0:
            return None
        try:
            subdirs = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
        except OSError:
            return None
        for d in subdirs:
            if _package_name(d) == pkg:
                return d
        for d in subdirs:
            if not (d / "package.xml").exists():   # catkin does not descend into packages
                hit = self._walk_for_package(d, pkg, depth - 1)
                if hit is not None:
                    return hit
        return None

    def substitute(self, text: str, file: str | Path | None = None, line: int = 0) -> str:
        """Replace $(env X), $(optenv X [default]) and $(find pkg) in `text`.

        Raises SceneError for an unset variable or an unknown package.
        """
        def repl(m: re.Match) -> str:
            kind, arg, rest = m.group(1), m.group(2), m.group(3)
            if kind == "find":
                p = self.find_package(arg)
                if p is None:
                    raise SceneError(file, line, f"$(find {arg}): package '{arg}' not found "
                                     f"(searched --package-path and ROS_PACKAGE_PATH: "
                                     f"{[str(x) for x in self.package_paths] or 'none given'})")
                return str(p)
            if arg in self._env:
                return self._env[arg]
            if kind == "optenv":
                return rest or ""
            raise SceneError(file, line, f"$(env {arg}): environment variable '{arg}' is not set")
        return _SUBST.sub(repl, text)

    def resolve(self, name: str, base_dir: str | Path | None = None, file: str | Path | None = None,
                line: int = 0) -> Path | None:
        """An existing file for `name`, or None when nothing matches (folders never match).

        `name` may be absolute, relative, `package://pkg/rel`, `file://abs` and contain
        $(env X) / $(find pkg). Relative names are tried in `base_dir` first (the folder of the
        file that names them), then in search_dirs(); then the basename alone in the same folders.
        An unknown package or unset variable in `name` is a SceneError at file:line.
        """
        name = self.substitute(name.strip(), file, line)
        if not name:
            return None
        if name.startswith("package://"):
            pkg, _, rel = name[len("package://"):].partition("/")
            root = self.find_package(pkg)
            if root is not None and (root / rel).is_file():
                return (root / rel).resolve()
            name = rel   # resource_retriever failed: UWSim falls back to its search list
        elif name.startswith("file://"):
            name = name[len("file://"):]
        p = Path(name).expanduser()
        if p.is_absolute():
            if p.is_file():
                return p
            rel_parts = None
        else:
            rel_parts = p
        dirs = ([Path(base_dir).resolve()] if base_dir else []) + self.search_dirs()
        if rel_parts is not None:
            for d in dirs:
                c = d / rel_parts
                if c.is_file():
                    return c
        base = p.name
        for d in dirs:
            c = d / base
            if base and c.is_file():
                return c
        return None


@contextlib.contextmanager
def _xacro_with_resolver(resolver: Resolver, top: Path) -> Iterator:
    """Patch xacro (module globals) so $(find pkg) uses `resolver` and every parsed file is
    first checked by the safe XML rules (no entity declarations)."""
    import xacro
    import xacro.substitution_args as sa
    from .xmlutil import parse_xml_file

    def find(pkg: str) -> str:
        p = resolver.find_package(pkg)
        if p is None:
            raise sa.SubstitutionException(
                f"package '{pkg}' not found (searched --package-path and ROS_PACKAGE_PATH: "
                f"{[str(x) for x in resolver.package_paths] or 'none given'})")
        return str(p)

    orig_parse, orig_find, orig_dict = xacro.parse, sa._eval_find, sa._eval_dict.get("find")

    def safe_parse(inp, filename=None):
        if inp is None and filename is not None:
            f = Path(xacro.root_dir) / filename
            if f.is_file():   # a missing include stays xacro's own error (or optional skip)
                parse_xml_file(f)
        return orig_parse(inp, filename)

    xacro.parse, sa._eval_find, sa._eval_dict["find"] = safe_parse, find, find
    try:
        yield xacro
    finally:
        xacro.parse, sa._eval_find, sa._eval_dict["find"] = orig_parse, orig_find, orig_dict


# xacro warns when a macro library defines `pi`, which xacro already provides; UWSim's own
# common.xacro does so on purpose, so this one warning is dropped
_HARMLESS_XACRO_WARNINGS = ("redefining global symbol: pi",)


def _xacro_warnings(text: str, path: Path, diag) -> None:
    """Route xacro's stderr chatter: each `warning: ...` block (with its 'when processing file'
    lines) becomes one diag warning on `path`; without diag the text goes to stderr unchanged."""
    if not text.strip():
        return
    if diag is None:
        sys.stderr.write(text)
        return
    blocks: list[list[str]] = []
    for line in text.splitlines():
        if line.startswith("warning: ") or not blocks:
            blocks.append([line.removeprefix("warning: ")])
        elif line.strip():
            blocks[-1].append(line.strip())
    for head, *where in blocks:
        if head.strip() and not head.startswith(_HARMLESS_XACRO_WARNINGS):
            diag.warn(path, 0, f"xacro: {head}" + (f" ({'; '.join(where)})" if where else ""))


def expand_xacro(path: str | Path, resolver: Resolver, mappings: dict[str, str] | None = None,
                 diag=None) -> str:
    """Expand a xacro file to XML text; $(find pkg) goes through `resolver`.

    Raises SceneError(path, line, xacro's own message) on any xacro failure; the line is the
    failing element's line when xacro's message names one, else 0. xacro's warnings go to
    `diag` (a uwscene.errors.Diagnostics) when given, else to stderr.
    """
    path = Path(path)
    from .xmlutil import parse_xml_file
    parse_xml_file(path)   # refuse hostile input before xacro (minidom/expat) sees it
    chatter = io.StringIO()
    with _xacro_with_resolver(resolver, path) as xacro, contextlib.redirect_stderr(chatter):
        try:
            doc = xacro.process_file(str(path), mappings=dict(mappings or {}))
            text = doc.toprettyxml(indent="  ")   # the same text (and lines) as the xacro CLI
        except SceneError:
            raise
        except Exception as exc:   # xacro raises XacroException, NameError, ExpatError, ...
            msg = re.sub(r"<class '[\w.]+'>: ", "", str(exc) or repr(exc)).strip()
            half = msg[: len(msg) // 2].strip()
            if msg == f"{half} {half}":   # XacroException repeats its wrapped exception's text
                msg = half
            where = [f for f in (xacro.filestack or []) if f]
            if where and Path(where[-1]).resolve() != path.resolve():
                msg += f" (in included file {where[-1]})"
            m = re.search(r"line (\d+)", msg)
            raise SceneError(path, int(m.group(1)) if m else 0, f"xacro failed: {msg}") from None
        finally:
            xacro.filestack = []
            xacro.macrostack = []
    _xacro_warnings(chatter.getvalue(), path, diag)
    return text
