"""Output folders replaced as a whole: build in a staging folder beside OUTDIR, then swap it in.

A command that fails leaves OUTDIR as it was; one that succeeds replaces it whole (docs/cli.md,
section 3). sync, run and sweep share this. Standard library only (sync starts fast).
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path


def make_staging(outdir: Path, tag: str) -> Path:
    """A new empty folder `.NAME.TAG-*` beside `outdir` (same file system, so the swap is a rename),
    with the permissions a plain mkdir would give (mkdtemp's are 0700)."""
    outdir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.{tag}-", dir=outdir.parent))
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o777 & ~mask)
    return tmp


def install(tmp: Path, outdir: Path) -> None:
    """Replace `outdir` (if any) by the finished staging folder `tmp`; on failure the old OUTDIR is
    put back."""
    old = None
    try:
        if outdir.exists() or outdir.is_symlink():
            old = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.old-", dir=outdir.parent))
            os.rename(outdir, old / "d")
        os.rename(tmp, outdir)
    except BaseException:
        if old is not None and (old / "d").exists() and not outdir.exists():
            os.rename(old / "d", outdir)
        raise
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
