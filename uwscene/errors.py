"""The only exceptions users see, and the warning collector.

Every user-facing message is one line, `FILE:LINE: error: what is wrong (what was expected)`,
or `FILE:LINE: warning: ...`. The CLI prints `str(exc)` and exits 2 (SceneError, OutputError as
`uwscene CMD: error: cannot write PATH: REASON`) or 3 (SimulationError); it never shows a
traceback for bad input nor for an output that cannot be written.
"""
from __future__ import annotations

import sys
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path


def _loc(file: str | Path | None, line: int | None) -> str:
    f = str(file) if file else "<input>"
    return f"{f}:{line if line else 0}"


def _restore(cls, args: tuple, state: dict) -> BaseException:
    exc = cls.__new__(cls)
    exc.args = args
    exc.__dict__.update(state)
    return exc


class _PicklableError(Exception):
    """Pickles by state, not by re-calling __init__ (whose signature differs per subclass), so
    errors cross process boundaries (Ray workers) unchanged."""

    def __reduce__(self):
        return _restore, (type(self), self.args, dict(self.__dict__))


class SceneError(_PicklableError):
    """Bad input: scene, scenario, URDF/xacro, gains YAML or command line (exit code 2).

    `file` is the file that holds the fault, `line` its 1-based line (0 when unknown).
    """

    def __init__(self, file: str | Path | None, line: int | None, message: str):
        self.file = str(file) if file else None
        self.line = int(line) if line else 0
        self.message = " ".join(str(message).split())  # one line, always
        super().__init__(self.__str__())

    def __str__(self) -> str:
        return f"{_loc(self.file, self.line)}: error: {self.message}"


def input_error(file: str | Path | None, line: int | None, message: str,
                kind: type[Exception] = ValueError) -> Exception:
    """The error for a bad command: SceneError at (file, line) when it was read from a file,
    else `kind(message)` for a Python caller (ValueError: a bad value, KeyError: an unknown name)."""
    return SceneError(file, line, message) if file is not None else kind(message)


class SimulationError(_PicklableError):
    """The simulation diverged (non-finite state, |p| > 1e4 m or |v| > 1e3 m/s): exit code 3."""

    def __init__(self, message: str, entity: str | None = None, link: str | None = None,
                 time: float | None = None):
        self.entity, self.link, self.time = entity, link, time
        where = []
        if entity is not None:
            where.append(f"entity '{entity}'")
        if link is not None:
            where.append(f"link '{link}'")
        if time is not None:
            where.append(f"t={time:.6g} s")
        self.message = " ".join(str(message).split())
        super().__init__(self.__str__())
        self._where = ", ".join(where)

    def __str__(self) -> str:
        where = getattr(self, "_where", "")
        return f"simulation error: {self.message}" + (f" ({where})" if where else "")


class RendererUnavailable(ImportError, RuntimeError):
    """The off-screen GL renderer cannot start (e.g. libOSMesa missing); the message names the fix.

    An ImportError too, so callers that import the renderer lazily can treat it as one."""


class OutputError(_PicklableError):
    """An output that cannot be created or written (read-only file system, a path through a
    regular file, no permission, disk full): exit code 2. `str()` is `cannot write PATH: REASON`;
    the CLI puts `uwscene CMD: error: ` in front."""

    def __init__(self, path: str | Path, reason: str):
        self.path = str(path)
        self.reason = " ".join(str(reason).split())  # one line, always
        super().__init__(self.__str__())

    def __str__(self) -> str:
        return f"cannot write {self.path}: {self.reason}"


def os_reason(exc: OSError) -> str:
    """The OS's words for a failed file operation ('No space left on device'), without the path."""
    return exc.strerror or str(exc) or type(exc).__name__


@contextmanager
def writing(path: str | Path):
    """Turn an OSError raised inside the block into OutputError(path, the OS's reason).

    Wrap only the calls that create or write `path`, so a failure to READ an input is never
    reported as an output error."""
    try:
        yield
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError(path, os_reason(exc)) from exc


def mesh_load_errors() -> tuple[type[BaseException], ...]:
    """What trimesh (+ pycollada) raise for a missing, empty, truncated or corrupt mesh file:
    ValueError (no such file, bad header or length, JSON of a .glb), LookupError (indices past
    the data in .obj/.ply/.glb), OSError (unreadable, missing .gltf buffer), collada's DaeError
    (malformed .dae). Catch these, not Exception, so programming errors still surface. Called
    in an `except` clause, i.e. only after trimesh has been imported."""
    try:
        from collada.common import DaeError
    except ImportError:          # no pycollada: trimesh then refuses .dae with a ValueError
        return ValueError, LookupError, OSError
    return ValueError, LookupError, OSError, DaeError


@dataclass
class Diagnostics:
    """Collects warnings; with `strict=True` the first warning raises SceneError instead.

    Pass one instance through parsing, sync and simulation set-up. `echo=True` prints each
    warning to stderr as it comes (the CLI's choice); tests keep `echo=False` and read `.warnings`.
    """

    strict: bool = False
    echo: bool = False
    warnings: list[str] = field(default_factory=list)

    def warn(self, file: str | Path | None, line: int | None, message: str) -> None:
        if self.strict:
            raise SceneError(file, line, message + " (a warning made an error by --strict)")
        text = f"{_loc(file, line)}: warning: {' '.join(str(message).split())}"
        if text in self.warnings:
            return
        self.warnings.append(text)
        if self.echo:
            print(text, file=sys.stderr)
