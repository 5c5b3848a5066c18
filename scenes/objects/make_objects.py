"""Generate the small clutter meshes of the project's scenes: scenes/objects/rock.obj, pipe.obj.

rock.obj: an icosphere (2 subdivisions, 320 triangles, radius about 0.5 m) with seeded radial
noise and a flattened base, so it sits on the seabed. pipe.obj: a 2 m length of 0.3 m pipe
(outer radius 0.15 m, wall 0.02 m) along x, 32 segments. Both in metres, z up, centred on the
origin (the rock's base at z = -0.25): z up as placed; the files store them y up (the OBJ
convention that OSG, so UWSim, reads them in, turning them back: docs/scene_format.md, section 7).
Vertex colours: speckled grey rock, rusty pipe. Deterministic: same seed, same bytes.

Run from anywhere:  .venv/bin/python scenes/objects/make_objects.py
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from uwscene.placement import OSG_OBJ_ROTATION

SEED = 11
HERE = Path(__file__).parent
Y_UP = np.eye(4)
Y_UP[:3, :3] = OSG_OBJ_ROTATION.T    # z-up geometry -> the y-up file OSG's OBJ reader turns back


def make_rock(seed: int = SEED) -> trimesh.Trimesh:
    """A lumpy boulder: vertices (N, 3) m, base flattened at z = -0.25."""
    rng = np.random.default_rng(seed)
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.5)
    v = sphere.vertices * rng.uniform(0.8, 1.15, size=(len(sphere.vertices), 1))
    v[:, 2] = np.maximum(v[:, 2] * 0.7, -0.25)
    grey = rng.uniform(0.30, 0.45, size=len(v))
    rgba = np.column_stack([grey * 255, grey * 240, grey * 215, np.full(len(v), 255)])
    return trimesh.Trimesh(vertices=v, faces=sphere.faces, vertex_colors=rgba.astype(np.uint8),
                           process=False)


def make_pipe() -> trimesh.Trimesh:
    """A straight pipe section along x: outer radius 0.15 m, inner 0.13 m, length 2 m."""
    pipe = trimesh.creation.annulus(r_min=0.13, r_max=0.15, height=2.0, sections=32)
    pipe.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    pipe.visual.vertex_colors = np.tile(np.array([150, 120, 70, 255], np.uint8), (len(pipe.vertices), 1))
    return pipe


def _write(mesh: trimesh.Trimesh, name: str) -> None:
    text = trimesh.exchange.obj.export_obj(mesh.copy().apply_transform(Y_UP), include_normals=True, include_color=True,
                                           include_texture=False, digits=4,
                                           header=f"uwscene {name}: scenes/objects/make_objects.py")
    (HERE / name).write_text(text)
    print(f"{HERE / name}: {len(mesh.faces)} triangles")


def main() -> None:
    _write(make_rock(), "rock.obj")
    _write(make_pipe(), "pipe.obj")


if __name__ == "__main__":
    main()
