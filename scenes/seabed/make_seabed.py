"""Generate the seabed mesh of the black-box recovery scene: scenes/seabed/seabed.obj.

A 99 x 99 cell height field (100 x 100 vertices, 19,602 triangles) over x in [-10, 20] m and
y in [-8, 22] m, in the scene frame (z up, surface at z = 0): a mean depth of -13.45 m with
smooth seeded relief (a few metres-long swells plus small ripples), flattened to exactly
-13.45 m within FLAT_RADIUS of the recovery site so that the black box and the hook rest on a
level floor. Vertex colours: sand, darker in the troughs, speckled. Deterministic: same seed,
same bytes.

Run from anywhere:  .venv/bin/python scenes/seabed/make_seabed.py
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

SEED = 3
CELLS = 99
X_RANGE = (-10.0, 20.0)
Y_RANGE = (-8.0, 22.0)
FLOOR_Z = -13.45                  # level floor at the recovery site (m)
SITE_XY = (4.6, 7.0)              # between the hook's touch-down point and the box
FLAT_RADIUS = 2.0                 # exactly level inside (m)
BLEND_RADIUS = 4.5                # relief fully back beyond (m)
SWELL_AMPLITUDE = 0.9             # m, long-wave relief
SAND_RGB = np.array([0.62, 0.56, 0.42])   # base sand colour (linear 0..1)
RIPPLE_AMPLITUDE = 0.05           # m, sand ripples
OUT = Path(__file__).with_name("seabed.obj")


def height_field(x: np.ndarray, y: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Seabed z (m) at grid points x, y (any equal shapes), scene frame."""
    z = np.zeros_like(x)
    # swells: random plane waves of 6-20 m wavelength
    for _ in range(6):
        k = 2 * np.pi / rng.uniform(6.0, 20.0)
        theta = rng.uniform(0, 2 * np.pi)
        phase = rng.uniform(0, 2 * np.pi)
        z += np.cos(k * (x * np.cos(theta) + y * np.sin(theta)) + phase)
    z *= SWELL_AMPLITUDE / 6 ** 0.5
    # ripples: short crests across the (arbitrary) current direction
    z += RIPPLE_AMPLITUDE * np.sin(2 * np.pi * (0.9 * x + 0.4 * y) / 0.8)
    r = np.hypot(x - SITE_XY[0], y - SITE_XY[1])
    t = np.clip((r - FLAT_RADIUS) / (BLEND_RADIUS - FLAT_RADIUS), 0.0, 1.0)
    weight = t * t * (3 - 2 * t)   # smoothstep: C1 join between the flat site and the relief
    return FLOOR_Z + weight * z


def sand_colors(z: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Per-vertex RGBA uint8 (N, 4): sand, darker in the troughs, with seeded speckle (texture for
    the cameras, so a visual servo has something to track)."""
    shade = 0.85 + 0.25 * np.clip((z - FLOOR_Z) / (2 * SWELL_AMPLITUDE), -0.6, 0.6)
    speckle = rng.uniform(0.85, 1.1, size=z.shape)
    rgb = np.clip(SAND_RGB[None, :] * (shade * speckle)[:, None], 0.0, 1.0)
    return np.column_stack([np.round(rgb * 255), np.full(len(z), 255)]).astype(np.uint8)


def make_mesh(seed: int = SEED) -> trimesh.Trimesh:
    """The seabed as a trimesh (vertices (N, 3) in metres, faces (M, 3), normals pointing up,
    vertex colours (N, 4) uint8)."""
    rng = np.random.default_rng(seed)
    xs = np.linspace(*X_RANGE, CELLS + 1)
    ys = np.linspace(*Y_RANGE, CELLS + 1)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    gz = height_field(gx, gy, rng)
    vertices = np.column_stack([gx.ravel(), gy.ravel(), gz.ravel()])
    idx = np.arange((CELLS + 1) ** 2).reshape(CELLS + 1, CELLS + 1)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    # counter-clockwise seen from above (+z), so face normals point up into the water
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return trimesh.Trimesh(vertices=vertices, faces=faces, vertex_colors=sand_colors(vertices[:, 2], rng),
                           process=False)


def main() -> None:
    mesh = make_mesh()
    text = trimesh.exchange.obj.export_obj(mesh, include_normals=True, include_color=True,
                                           include_texture=False, digits=4,
                                           header="uwscene seabed: scenes/seabed/make_seabed.py")
    OUT.write_text(text)
    print(f"{OUT}: {len(mesh.vertices)} vertices, {len(mesh.faces)} triangles, "
          f"z in [{mesh.vertices[:, 2].min():.2f}, {mesh.vertices[:, 2].max():.2f}] m")


if __name__ == "__main__":
    main()
