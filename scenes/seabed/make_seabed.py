"""Generate the seabed mesh of the black-box recovery scene: scenes/seabed/seabed.obj.

A 99 x 99 cell height field (100 x 100 vertices, 19,602 triangles) over x in [-10, 20] m and
y in [-8, 22] m, in the scene frame (z up, surface at z = 0): a mean depth of -13.45 m with
smooth seeded relief (a few metres-long swells plus small ripples), flattened to exactly
-13.45 m within FLAT_RADIUS of the recovery site so that the black box and the hook rest on a
level floor. Vertex colours: sand, darker in the troughs, speckled. Deterministic: same seed,
same bytes. The files store the mesh y up (the OBJ convention that OSG, so UWSim, reads them in,
turning them back to z up; uwscene places them the same way: docs/scene_format.md, section 7).

Also writes the terrain's COLLISION mesh, scenes/seabed/seabed_collision.obj (the scene's
`<physics><collisionShape>`): the same vertices on a subset of the grid lines, every line
within PATCH_HALF of the site (so on that square the triangles are the visual mesh's own, exactly
level) and every COARSE_STRIDE-th line elsewhere: about 1,000 triangles instead of 19,602.
Contacts with a mesh cost DART/FCL per triangle pair near the touching shapes and per
bounding-volume level for every shape inside the mesh's box (benchmarks/RESULTS.md, bench_run);
away from the site the collision surface only has to be close to the visual one (max_deviation
prints how close).

Run from anywhere:  .venv/bin/python scenes/seabed/make_seabed.py
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from uwscene.placement import OSG_OBJ_ROTATION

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
PATCH_HALF = 1.4                  # m: the full-resolution square around SITE_XY (inside FLAT_RADIUS)
COARSE_STRIDE = 7                 # collision mesh: every 7th grid line (2.1 m) away from the patch
OUT = Path(__file__).with_name("seabed.obj")
COLLISION_NAME = "seabed_collision.obj"
Y_UP = np.eye(4)
Y_UP[:3, :3] = OSG_OBJ_ROTATION.T    # z-up geometry -> the y-up file OSG's OBJ reader turns back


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
    return trimesh.Trimesh(vertices=vertices, faces=_grid_faces(CELLS + 1, CELLS + 1),
                           vertex_colors=sand_colors(vertices[:, 2], rng), process=False)


def _grid_faces(n: int, m: int) -> np.ndarray:
    """Faces (2 (n-1)(m-1), 3) of an n x m vertex grid (vertex (i, j) at i * m + j): two triangles
    a b c and a c d per cell, counter-clockwise seen from above (+z), normals up."""
    idx = np.arange(n * m).reshape(n, m)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def collision_lines(coords: np.ndarray, site: float) -> np.ndarray:
    """Indices of the grid lines (coords (n,) ascending) the collision mesh keeps: both ends,
    every line within PATCH_HALF of `site`, and every COARSE_STRIDE-th line elsewhere."""
    keep = np.zeros(len(coords), bool)
    keep[::COARSE_STRIDE] = True
    keep[[0, -1]] = True
    keep |= np.abs(coords - site) <= PATCH_HALF
    return np.flatnonzero(keep)


def make_collision_mesh(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The coarse collision mesh of `make_mesh()`'s seabed: its vertices on the grid lines
    `collision_lines` keeps (same coordinates, so on the patch the same triangles)."""
    n = CELLS + 1
    xs = np.linspace(*X_RANGE, n)
    ys = np.linspace(*Y_RANGE, n)
    ix, iy = collision_lines(xs, SITE_XY[0]), collision_lines(ys, SITE_XY[1])
    grid = mesh.vertices.reshape(n, n, 3)[np.ix_(ix, iy)]
    return trimesh.Trimesh(vertices=grid.reshape(-1, 3), faces=_grid_faces(len(ix), len(iy)), process=False)


def max_deviation(visual: trimesh.Trimesh, coarse: trimesh.Trimesh) -> float:
    """Largest vertical distance (m) between the visual mesh's vertices and the coarse mesh
    (a height field on a rectilinear grid, triangulated as `_grid_faces`)."""
    gx, gy = np.unique(coarse.vertices[:, 0]), np.unique(coarse.vertices[:, 1])
    z = coarse.vertices[:, 2].reshape(len(gx), len(gy))
    x, y = visual.vertices[:, 0], visual.vertices[:, 1]
    i = np.clip(np.searchsorted(gx, x, side="right") - 1, 0, len(gx) - 2)
    j = np.clip(np.searchsorted(gy, y, side="right") - 1, 0, len(gy) - 2)
    u = (x - gx[i]) / (gx[i + 1] - gx[i])
    v = (y - gy[j]) / (gy[j + 1] - gy[j])
    za, zb, zc, zd = z[i, j], z[i + 1, j], z[i + 1, j + 1], z[i, j + 1]
    # triangle a b c below the diagonal a-c (u >= v), a c d above it
    zi = np.where(u >= v, za + u * (zb - za) + v * (zc - zb), za + u * (zc - zd) + v * (zd - za))
    return float(np.abs(zi - visual.vertices[:, 2]).max())


def _export(mesh: trimesh.Trimesh, path: Path, what: str, **kw) -> None:
    text = trimesh.exchange.obj.export_obj(mesh.copy().apply_transform(Y_UP), include_normals=True,
                                           include_texture=False, digits=4,
                                           header=f"uwscene {what}: scenes/seabed/make_seabed.py", **kw)
    path.write_text(text)
    print(f"{path}: {len(mesh.vertices)} vertices, {len(mesh.faces)} triangles, "
          f"z in [{mesh.vertices[:, 2].min():.2f}, {mesh.vertices[:, 2].max():.2f}] m")


def main() -> None:
    mesh = make_mesh()
    _export(mesh, OUT, "seabed", include_color=True)
    coarse = make_collision_mesh(mesh)
    _export(coarse, OUT.with_name(COLLISION_NAME), "seabed collision mesh", include_color=False)
    print(f"collision mesh: within {max_deviation(mesh, coarse):.3f} m of the visual mesh")


if __name__ == "__main__":
    main()
