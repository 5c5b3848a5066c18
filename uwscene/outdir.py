"""Output folders replaced as a whole: build in a staging folder beside OUTDIR, then swap it in.

A command that fails leaves OUTDIR as it was; one that succeeds replaces it whole (docs/cli.md,
section 3). sync, run and sweep share this; render uses `make_parent`. A failure to create
or replace an output raises OutputError (exit 2, one line). Standard library only (sync starts
fast).
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from .errors import OutputError, writing


def _file_in_the_way(path: Path) -> Path | None:
    """The nearest existing ancestor of `path` (or `path`'s parent itself) when it is not a folder."""
    for p in (path.parent, *path.parent.parents):
        if os.path.lexists(p):
            return None if p.is_dir() else p
    return None


def make_parent(path: Path) -> None:
    """Create the folder that will hold `path` (and its parents); OutputError(path) when it
    cannot be (a regular file in the way is named, where mkdir would only say 'File exists')."""
    blocker = _file_in_the_way(path)
    if blocker is not None:
        raise OutputError(path, f"{blocker} is a file, not a folder")
    with writing(path):
        path.parent.mkdir(parents=True, exist_ok=True)


def make_staging(outdir: Path, tag: str) -> Path:
    """A new empty folder `.NAME.TAG-*` beside `outdir` (same file system, so the swap is a rename),
    with the permissions a plain mkdir would give (mkdtemp's are 0700)."""
    if os.path.lexists(outdir) and not outdir.is_dir():
        raise OutputError(outdir, "it exists and is not a folder (expected a folder or a new name)")
    make_parent(outdir)
    with writing(outdir):
        tmp = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.{tag}-", dir=outdir.parent))
    mask = os.umask(0)
    os.umask(mask)
    try:
        with writing(outdir):
            os.chmod(tmp, 0o777 & ~mask)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return tmp


def install(tmp: Path, outdir: Path) -> None:
    """Replace `outdir` (if any) by the finished staging folder `tmp`. On failure the old OUTDIR is
    put back, `tmp` is removed and OutputError(outdir) raised."""
    old = None
    try:
        with writing(outdir):
            if outdir.exists() or outdir.is_symlink():
                old = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.old-", dir=outdir.parent))
                os.rename(outdir, old / "d")
            os.rename(tmp, outdir)
    except BaseException:
        if old is not None and (old / "d").exists() and not outdir.exists():
            os.rename(old / "d", outdir)
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


def discard(tmp: Path, outdir: Path, exc: OutputError) -> OutputError:
    """Remove the staging folder `tmp` of a command that failed on an output; returns `exc`
    naming the file's place in `outdir` (its staging path no longer exists)."""
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        return OutputError(outdir / Path(exc.path).relative_to(tmp), exc.reason)
    except ValueError:        # not a path inside the staging folder
        return exc
