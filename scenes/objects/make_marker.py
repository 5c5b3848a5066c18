"""Generate the visual-servoing target: scenes/objects/aruco_plate.obj (+ .mtl) and aruco_0.png.

The texture is ArUco marker MARKER_ID of DICT_4X4_50 drawn by cv2.aruco (6 x 6 cells: the 4 x 4
code and a one-cell black border) inside a one-cell white quiet zone, so 8 x 8 cells of
CELL_PX pixels. The plate is a thin box whose top face carries the whole texture: the marker's
black square is MARKER_SIZE = 0.25 m wide (what uwscene.servo.MARKER_SIZE assumes), the plate
0.25 * 8 / 6 = 0.333 m, THICKNESS thick. The other faces map to a white texel of the quiet zone.

Frame (z up, as placed): origin at the centre of the top face, +z its normal, +x the marker's
right, +y the marker's top (image row 0 of the PNG). The file stores it y up, the OBJ convention
that OSG (so UWSim and uwscene) reads back to z up (docs/scene_format.md, section 7). Deterministic:
the same bytes on every run (tests/test_servo.py checks the committed files against this script).

Run from anywhere:  .venv/bin/python scenes/objects/make_marker.py
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from uwscene.placement import OSG_OBJ_ROTATION

HERE = Path(__file__).parent
MARKER_ID = 0
MARKER_SIZE = 0.25        # m, the black square
CELLS = 6                 # 4 x 4 code + 1-cell border on each side
QUIET = 1                 # white cells around it
CELL_PX = 32
THICKNESS = 0.02          # m
PNG, OBJ, MTL = "aruco_0.png", "aruco_plate.obj", "aruco_plate.mtl"


def marker_texture() -> np.ndarray:
    """(256, 256) uint8: the marker with its white quiet zone (row 0 = the marker's top)."""
    side = (CELLS + 2 * QUIET) * CELL_PX
    img = np.full((side, side), 255, np.uint8)
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    m = CELLS * CELL_PX
    img[QUIET * CELL_PX:QUIET * CELL_PX + m, QUIET * CELL_PX:QUIET * CELL_PX + m] = \
        cv2.aruco.generateImageMarker(d, MARKER_ID, m, borderBits=1)
    return img


def plate_obj() -> str:
    """The OBJ text: 6 faces (12 triangles), top face UV-mapped to the whole texture."""
    h = MARKER_SIZE * (CELLS + 2 * QUIET) / CELLS / 2.0
    white = 0.5 / (CELLS + 2 * QUIET)   # the middle of the first quiet-zone cell
    corners = np.array([[x, y, z] for z in (-THICKNESS, 0.0) for y in (-h, h) for x in (-h, h)])
    # vertex index (1-based) of corner (x>0, y>0, top): 1 + x + 2y + 4top
    quads = {"top": ((4, 5, 7, 6), (0, 0, 1, 0, 1, 1, 0, 1)), "bottom": ((0, 2, 3, 1), None),
             "-y": ((0, 1, 5, 4), None), "+y": ((2, 6, 7, 3), None),
             "-x": ((0, 4, 6, 2), None), "+x": ((1, 3, 7, 5), None)}
    lines = [f"# uwscene {OBJ}: scenes/objects/make_marker.py (DICT_4X4_50 id {MARKER_ID}, "
             f"{MARKER_SIZE} m)", f"mtllib {MTL}", "o aruco_plate"]
    for v in corners @ OSG_OBJ_ROTATION:   # z-up geometry -> the y-up file OSG turns back
        lines.append("v " + " ".join(f"{c:.6f}" for c in v))
    lines += ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1", f"vt {white:.6f} {white:.6f}", "usemtl marker"]
    for idx, uv in quads.values():
        t = (1, 2, 3, 4) if uv is not None else (5, 5, 5, 5)
        a, b, c, d = (f"{i + 1}/{k}" for i, k in zip(idx, t))
        lines += [f"f {a} {b} {c}", f"f {a} {c} {d}"]
    return "\n".join(lines) + "\n"


def main() -> None:
    cv2.imwrite(str(HERE / PNG), marker_texture())
    (HERE / MTL).write_text(f"# uwscene {MTL}: scenes/objects/make_marker.py\nnewmtl marker\n"
                            f"Ka 1 1 1\nKd 1 1 1\nKs 0 0 0\nmap_Kd {PNG}\n")
    (HERE / OBJ).write_text(plate_obj())
    print(f"{HERE / OBJ}: 12 triangles, texture {HERE / PNG}")


if __name__ == "__main__":
    main()
