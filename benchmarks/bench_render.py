#!/usr/bin/env python
"""bench_render: our OSMesa underwater renderer vs pyrender's OffscreenRenderer, side by side.

Ours: 640x480 and 160x120 frames of the black-box scene (scenes/blackbox_recovery.xml; the
render tests' own world when that scene is absent) from its eye-in-hand camera, with UWSim's
attenuation, fog, shader noise and particles, read back into numpy, in two ways:
- poses held (`fps_640`, `fps_160`): the scene's initial state, so the draw plan is reused;
- moving (`fps_640_moving`, `fps_160_moving`): what `uwscene run --frames` renders, the link poses
  of the demo scenario (scenes/blackbox_recovery.scenario.xml, simulated here first) at the
  camera's 10 Hz, a new set every frame, so the camera moves and the plan is rebuilt each frame.
Baseline: pyrender 0.1.45 (OSMesa) on the same meshes, poses and camera intrinsics, with one
directional light (it has no water model). pyrender pins an old PyOpenGL, so it is installed with
--no-deps (with its import-time dependencies freetype-py, imageio, pyglet) into a directory of its
own (PYRENDER_DIR), not into the environment; guarded: pyrender_fps=nan if impossible.
Goals: fps_640 and fps_640_moving >= 60, fps_160 >= 300, fps_160_moving >= 250, ratio >= 3.
Figures are medians of several runs; on a shared machine they are only as good as the load allows.
Last line: `bench_render: fps_640=... fps_160=... pyrender_fps=... ratio_vs_pyrender=...
fps_640_moving=... fps_160_moving=...`.
"""
from __future__ import annotations

import importlib
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ["PYOPENGL_PLATFORM"] = "osmesa"
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import numpy as np  # noqa: E402
from common import PYRENDER_DIR  # noqa: E402  (puts this checkout on the path)

from uwscene.render_osmesa import Renderer  # noqa: E402

FRAMES = 40
REPEATS = 5
PYRENDER_PACKAGES = ["pyrender==0.1.45", "freetype-py", "imageio", "pyglet"]
SCENARIO = ROOT / "scenes" / "blackbox_recovery.scenario.xml"
CAMERA_RATE = 10.0     # Hz: the scene's VirtualCameraToROSImage rate, which `run --frames` follows


def load_world():
    """(scene, robots, camera name, label)."""
    scene_file = ROOT / "scenes" / "blackbox_recovery.xml"
    if scene_file.is_file():
        from uwscene.errors import Diagnostics
        from uwscene.resolve import Resolver
        from uwscene.check import check_scene
        scene, robots = check_scene(scene_file, Resolver(scene_file.parent), Diagnostics())
        cams = [c.name for v in scene.vehicles for c in v.virtual_cameras]
        cam = "eye_in_hand" if "eye_in_hand" in cams else (cams[0] if cams else "main")
        return scene, robots, cam, "scenes/blackbox_recovery.xml"
    sys.path.insert(0, str(ROOT / "tests"))
    from golden.scenes import golden_world
    scene, robots = golden_world(Path(tempfile.mkdtemp(prefix="bench-render-")))
    return scene, robots, "eye_in_hand", "tests/golden world (scenes/blackbox_recovery.xml absent)"


def bench_ours(scene, robots, cam: str, w: int, h: int) -> tuple[float, int]:
    with Renderer(scene, robots, width=w, height=h, particles=True, seed=0) as r:
        n_tris = sum(len(d[2]) for d in r.draw_list())
        for i in range(5):                       # warm-up: shader JIT, buffers, targets
            r.render(cam, time=i * 0.1)
        fps = []
        for rep in range(REPEATS):
            t0 = time.perf_counter()
            for i in range(FRAMES):
                img = r.render(cam, time=(rep * FRAMES + i) / 30.0, current=(0.1, 0.0, 0.0))
            fps.append(FRAMES / (time.perf_counter() - t0))
        assert img.shape[:2] == (h, w)
    return statistics.median(fps), n_tris


def demo_poses() -> list[dict]:
    """entity -> link -> (4,4) world poses of the demo scenario at CAMERA_RATE: what `run --frames`
    hands the renderer (simulated here, no records)."""
    from uwscene.simulation import Simulation
    sim = Simulation.from_file(SCENARIO)
    out, k = [], 0
    try:
        while True:
            if sim.time >= k / CAMERA_RATE - 1e-9:
                out.append({e: {lk: np.array(m, float) for lk, m in lp.items()}
                            for e, lp in sim.world.link_poses().items()})
                k += 1
            if not sim.step():
                break
    finally:
        sim.close()
    return out


def bench_moving(scene, robots, cam: str, w: int, h: int, poses: list[dict]) -> tuple[float, int]:
    """Median FPS over REPEATS consecutive stretches of the demo, a new pose set every frame;
    also how many frames kept the previous frame's camera pose (0 expected: the plan is rebuilt)."""
    with Renderer(scene, robots, width=w, height=h, particles=True, seed=0) as r:
        for i in range(5):
            r.render(cam, poses[i], time=i / CAMERA_RATE)
        fps, still, prev = [], 0, None
        n = len(poses)
        for rep in range(REPEATS):
            stretch = range(rep * n // REPEATS, (rep + 1) * n // REPEATS)
            t0 = time.perf_counter()
            for i in stretch:
                img = r.render(cam, poses[i], time=i / CAMERA_RATE, current=(0.1, 0.0, 0.0))
            fps.append(len(stretch) / (time.perf_counter() - t0))
        for p in poses:           # outside the timing: did the camera really move every frame?
            pose = r.camera_pose(cam, p)
            still += prev is not None and np.array_equal(pose, prev)
            prev = pose
        assert img.shape[:2] == (h, w)
    return statistics.median(fps), still


def ensure_pyrender():
    if str(PYRENDER_DIR) not in sys.path:
        sys.path.append(str(PYRENDER_DIR))
    try:
        return importlib.import_module("pyrender")
    except Exception:
        pass
    try:
        subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(PYRENDER_DIR),
                        *PYRENDER_PACKAGES],
                       check=True, timeout=600, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        importlib.invalidate_caches()
        return importlib.import_module("pyrender")
    except Exception as exc:
        print(f"pyrender unavailable: {exc}")
        return None


def bench_pyrender(scene, robots, cam: str, w: int, h: int) -> float:
    pyrender = ensure_pyrender()
    if pyrender is None:
        return float("nan")
    import trimesh
    from uwscene.water import SUN_DIRECTION
    with Renderer(scene, robots, width=w, height=h, particles=False) as r:
        draws = r.draw_list()
        info = r.camera_info(cam)
        pose = r.camera_pose(cam)
        P = r.projection(cam)
        near = P[2, 3] / (P[2, 2] - 1.0)          # P22 = (f+n)/(n-f), P23 = 2fn/(n-f)
    ps = pyrender.Scene(bg_color=[0.0, 0.05, 0.3, 1.0], ambient_light=[0.3, 0.3, 0.3])
    for pos, nrm, idx, world, rgba in draws:
        tm = trimesh.Trimesh(pos, idx, vertex_normals=nrm, process=False)
        mat = pyrender.MetallicRoughnessMaterial(baseColorFactor=list(rgba), metallicFactor=0.0)
        ps.add(pyrender.Mesh.from_trimesh(tm, material=mat, smooth=True), pose=world)
    K = info.K
    camera = pyrender.IntrinsicsCamera(K[0, 0], K[1, 1], K[0, 2], K[1, 2], znear=max(near, 0.05), zfar=2000.0)
    ps.add(camera, pose=pose)
    light_pose = np.eye(4)
    z = SUN_DIRECTION                       # pyrender lights shine along -Z of their node
    x = np.cross([0.0, 0.0, 1.0], z) if abs(z[2]) < 0.99 else np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    light_pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    ps.add(pyrender.DirectionalLight(intensity=3.0), pose=light_pose)
    ren = pyrender.OffscreenRenderer(w, h)
    try:
        for _ in range(3):
            ren.render(ps)
        fps = []
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            for _ in range(FRAMES // 4):     # it is slow: fewer frames per repeat
                color, _depth = ren.render(ps)
            fps.append((FRAMES // 4) / (time.perf_counter() - t0))
        assert color.shape[:2] == (h, w)
    finally:
        ren.delete()
    return statistics.median(fps)


def main() -> None:
    scene, robots, cam, label = load_world()
    fps_640, n_tris = bench_ours(scene, robots, cam, 640, 480)
    fps_160, _ = bench_ours(scene, robots, cam, 160, 120)
    poses = demo_poses()
    mov_640, still = bench_moving(scene, robots, cam, 640, 480, poses)
    mov_160, _ = bench_moving(scene, robots, cam, 160, 120, poses)
    try:
        py_fps = bench_pyrender(scene, robots, cam, 640, 480)
    except Exception as exc:  # the baseline failing must not hide our figures
        print(f"pyrender run failed: {exc!r}")
        py_fps = float("nan")
    ratio = fps_640 / py_fps if py_fps == py_fps and py_fps > 0 else float("nan")
    print(f"world: {label}, camera {cam}, {n_tris} triangles, particles on, noise std from the scene, "
          f"{REPEATS} runs x {FRAMES} frames (pyrender {FRAMES // 4}), medians; "
          f"cpu count {os.cpu_count()}, load average {os.getloadavg()[0]:.2f}")
    print(f"ours 640x480: {fps_640:.1f} FPS (goal >= 60); ours 160x120: {fps_160:.1f} FPS (goal >= 300); "
          f"pyrender 640x480: {py_fps:.1f} FPS; ratio {ratio:.2f} (goal >= 3)")
    print(f"moving ({len(poses)} pose sets of {SCENARIO.name} at {CAMERA_RATE:g} Hz, {still} frames with "
          f"the camera still): 640x480 {mov_640:.1f} FPS (goal >= 60); 160x120 {mov_160:.1f} FPS (goal >= 250)")
    print(f"bench_render: fps_640={fps_640:.1f} fps_160={fps_160:.1f} pyrender_fps={py_fps:.1f} "
          f"ratio_vs_pyrender={ratio:.2f} fps_640_moving={mov_640:.1f} fps_160_moving={mov_160:.1f}")


if __name__ == "__main__":
    main()
