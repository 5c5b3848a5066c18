"""Mesh files the loaders cannot read, for the tests of the warnings that replace them."""
from __future__ import annotations

from pathlib import Path

#: name -> bytes (None: the file does not exist). Random-looking bytes are fixed, not random.
BAD_MESHES = {
    "missing.stl": None,
    "empty.stl": b"",
    "garbage.stl": bytes(range(7, 250, 3)) * 4,    # neither ASCII nor a valid binary STL
    "empty.dae": b"",
    "garbage.dae": b"\x8f\x01 not XML at all \xfe" * 8,
    "bad_index.obj": b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n",    # a face past the vertices
}


def write_bad_meshes(folder: Path) -> dict[str, Path]:
    """Write BAD_MESHES into `folder` (created); name -> path (the missing one is not created)."""
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, data in BAD_MESHES.items():
        out[name] = folder / name
        if data is not None:
            out[name].write_bytes(data)
    return out
