"""uwscene.render_osmesa: a real OSMesa context, analytic checks, golden images, camera poses."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from uwscene.camera import look_at
from uwscene.errors import SceneError
from uwscene.render_osmesa import Renderer, render_image
from uwscene.robot import Geometry, LinkSpec, Material, Origin, RobotSpec
from uwscene.scene import (CameraParameters, Fog, OceanState, Scene, SceneObject, SimParams, Vehicle,
                           VirtualCamera, VirtualRangeImage)
from uwscene.water import clip_z, shade, to_uint8

from golden.scenes import CLEAR, TURBID, golden_world
from handcalc import rx as _rx, ry as _ry, rz as _rz
from meshfaults import BAD_MESHES, write_bad_meshes

GOLDEN = Path(__file__).parent / "golden"
REFERENCE = Path(__file__).parents[2] / "shared" / "reference"
TOL_SHADER_LEVELS = 2          # shader vs water.py, uint8 levels per channel
TOL_DEPTH_M = 0.001
TOL_POSE = 1e-9
TOL_PROJECT_PX = 0.75          # centroid of a rendered sphere vs K-projection of its centre
# Goldens: this machine type reproduces every golden bit for bit (max diff 0 levels, in one
# process twice and in separate processes with LP_NUM_THREADS 1, 2 and 4, under load). The budget
# is tied to the smallest object a golden asserts: in project_eye_in_hand the black box's handle
# covers 117 pixels and the hook 5795, all of them more than 8 levels off when not drawn.
GOLDEN_OFF_LEVELS = 8          # a pixel is "off" when a channel differs by more than this...
GOLDEN_MAX_OFF_PX = 5          # ...and at most this many pixels may be off
GOLDEN_MEAN_ABS = 0.1          # mean abs diff over all channel values (a faint global shift)
GOLDEN_GL = GOLDEN / "gl_versions.json"   # the GL_VERSION / GL_RENDERER each golden was made with
GREY = (0.5, 0.5, 0.5, 1.0)

# sha256 of each program's (vertex, fragment) text as compiled, made from the GLSL that lived in
# render_osmesa.py before it moved to uwscene/shaders/: a shader edit changes these on purpose
PROGRAM_SHA256 = {
    "surface": ("436407ba367cfebdc4d35af7635b68f890f8933d4a2f8653888bed301019f1a8",
                "23560dde87a2aba32d2f86a25ffca406799a855779347ef7ee7d7d4830428739"),
    "particle": ("7e4ec1ac095bcb2f142dc5dd371897bc74c0274b66aecae6640cf36b64d22bcb",
                 "741c1cfe28ad1472c5c6b04a8fbe9da7a9bf0f39763b99dbe8c50877aa740521"),
    "background": ("ff565a2a0fef2d8ca68616f1363aac96cef2e072102e54ae617ce07608493955",
                   "995706457f36a15b4c5ab6098fd40865abf29420a50f7c1b428641bc95d63244"),
    "depth": ("436407ba367cfebdc4d35af7635b68f890f8933d4a2f8653888bed301019f1a8",
              "e90d37588a028550550a2782c709cf026d5bf95c43e3c3def0e5d7bef5e13203"),
    "depth_particle": ("7e4ec1ac095bcb2f142dc5dd371897bc74c0274b66aecae6640cf36b64d22bcb",
                       "15d5164df609b166e5d8a0ae3b0165454721c12fe5497eab77b25551a73e632d"),
}
EYE_Z = -10.0


PLATE_CELL_M = 0.25   # the renderer interpolates the water terms between vertices, as osgOcean
_PLATES: dict = {}    # does: a finely tessellated target keeps that within a fraction of a level


def _plate(size=30.0, rgba=GREY) -> RobotSpec:
    """A square plate of side `size` m, its top face at z = 0 of its link (a grid mesh, or a thin
    box for sizes under 2 m)."""
    if size < 2.0:
        g = Geometry("box", origin=Origin((0.0, 0.0, -0.005)), size=(size, size, 0.01), material=Material("m", rgba))
    else:
        if size not in _PLATES:
            import tempfile
            import trimesh
            n = int(round(size / PLATE_CELL_M)) + 1
            x, y = np.meshgrid(np.linspace(-size / 2, size / 2, n), np.linspace(-size / 2, size / 2, n))
            v = np.column_stack([x.ravel(), y.ravel(), np.zeros(n * n)])
            i = np.arange(n - 1)
            a = (i[:, None] * n + i[None, :]).ravel()
            f = np.vstack([np.column_stack([a, a + 1, a + n]), np.column_stack([a + 1, a + n + 1, a + n])])
            path = Path(tempfile.mkdtemp(prefix="uwscene-plate-")) / f"plate{size:g}.ply"
            trimesh.Trimesh(v, f, process=False).export(path)
            _PLATES[size] = path
        g = Geometry("mesh", filename=str(_PLATES[size]), material=Material("m", rgba))
    return RobotSpec("plate", (LinkSpec("plate", visuals=(g,)),), (), root="plate", base_link="plate")


def _carrier() -> RobotSpec:
    return RobotSpec("carrier", (LinkSpec("base"),), (), root="base", base_link="base")


def _flat_world(distance: float, ocean=OceanState(), std=0.0, res=(160, 120), cams=None,
                ranges=(), plate_size=30.0, sim=SimParams()):
    """A camera 10 m deep looking straight down (-Z) at a grey plate `distance` m below it."""
    cams = cams or (VirtualCamera("cam", "base", resw=res[0], resh=res[1], std=std),)
    plate_top = EYE_Z - distance
    sc = Scene(path=Path("flat.xml"), ocean=ocean, sim=sim, vehicles=(
        Vehicle("target", "t.urdf", position=(0.0, 0.0, plate_top)),
        Vehicle("rov", "r.urdf", position=(0.0, 0.0, EYE_Z), virtual_cameras=tuple(cams),
                range_images=tuple(ranges))))
    return sc, {"target": _plate(plate_size), "rov": _carrier()}


def _expected_flat(r: Renderer, cam: str, distance: float, albedo=GREY[:3]) -> np.ndarray:
    """water.py's colour at every pixel centre of a down-looking camera over the flat plate."""
    info = r.camera_info(cam)
    P, pose = r.projection(cam), r.camera_pose(cam)
    w, h = info.width, info.height
    jj, ii = np.meshgrid(np.arange(w), np.arange(h))
    xn = (jj + 0.5) / w * 2 - 1
    yn = 1 - (ii + 0.5) / h * 2          # row 0 is the top of the image
    d_eye = np.stack([xn / P[0, 0], yn / P[1, 1], -np.ones_like(xn)], -1).reshape(-1, 3)
    d_world = d_eye @ pose[:3, :3].T
    eye = pose[:3, 3]
    t = (EYE_Z - distance - eye[2]) / d_world[:, 2]
    pts = eye + t[:, None] * d_world
    zc = clip_z(-t, P)                   # eye-space z of the hit is -t (the ray has z_eye = -1)
    normals = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    return to_uint8(shade(np.array(albedo), normals, pts, eye, zc, r.water)).reshape(h, w, 3)


# ----------------------------------------------------------------------------- analytic
@pytest.mark.parametrize("model,disable", [("uwsim", 0), ("jerlov", 0), ("uwsim", 1)])
def test_shader_matches_water_py(model, disable):
    sc, robots = _flat_world(4.0, sim=SimParams(disable_shaders=disable, light_rate=0.9))
    with Renderer(sc, robots, particles=True, water_model=model) as r:
        assert r.water.kind == ("none" if disable else model)
        r.particles = False
        img = r.render("cam").astype(int)
        ref = _expected_flat(r, "cam", 4.0).astype(int)
    diff = np.abs(img - ref)
    assert diff.max() <= TOL_SHADER_LEVELS, f"max diff {diff.max()} levels"
    if disable:   # no water at all: the plain lit grey, identical across the image but for specular
        assert np.abs(img[60, 80] - ref[60, 80]).max() <= 1


def test_grey_target_2m_vs_10m():
    water = np.array(OceanState().fog.color) * 255
    centre = {}
    for d in (2.0, 10.0):
        sc, robots = _flat_world(d)
        with Renderer(sc, robots, particles=False) as r:
            centre[d] = r.render("cam")[60, 80].astype(float)
    assert np.linalg.norm(centre[10.0] - water) < np.linalg.norm(centre[2.0] - water)
    # without fog, which is grey, the per-channel extinction shows: red fades faster than blue
    ocean = OceanState(fog=Fog(0.0, OceanState().fog.color))
    for d in (2.0, 10.0):
        sc, robots = _flat_world(d, ocean=ocean)
        with Renderer(sc, robots, particles=False) as r:
            centre[d] = r.render("cam")[60, 80].astype(float)
    assert centre[10.0][0] / centre[2.0][0] < centre[10.0][2] / centre[2.0][2]


def test_depth_exact_and_inf():
    d = 3.7
    sc, robots = _flat_world(d, plate_size=1.0)   # a 1 m plate: the image corners see nothing
    with Renderer(sc, robots) as r:
        depth = r.render_depth("cam")
        assert depth.dtype == np.float32 and depth.shape == (120, 160)
        assert abs(float(depth[60, 80]) - d) <= TOL_DEPTH_M
        assert abs(float(depth[59, 79]) - d) <= TOL_DEPTH_M
        assert np.isinf(depth[0, 0]) and np.isinf(depth[-1, -1])


def test_noise_in_shader_seeded():
    sc, robots = _flat_world(4.0, std=0.05)
    with Renderer(sc, robots, particles=False, seed=3) as r:
        a = r.render("cam", time=0.0).astype(float)
        a2 = r.render("cam", time=0.0).astype(float)
        b = r.render("cam", time=0.1).astype(float)
    sc0, _ = _flat_world(4.0, std=0.0)
    with Renderer(sc0, robots, particles=False) as r0:
        clean = r0.render("cam").astype(float)
    n = a - clean
    assert np.array_equal(a, a2)                       # same seed and time: same image
    assert np.abs(a - b).mean() > 1.0                  # the next frame gets fresh noise
    assert abs(n.mean()) < 0.3
    assert abs(n.std() / (0.05 * 255) - 1.0) < 0.1     # std in [0,1] units, 8-bit quantised


def test_grayscale_camera():
    cams = (VirtualCamera("rgb", "base", std=0.0), VirtualCamera("mono", "base", std=0.0, grayscale=1))
    sc, robots = _flat_world(4.0, cams=cams)
    with Renderer(sc, robots, particles=False) as r:
        rgb = r.render("rgb").astype(float)
        mono = r.render("mono")
    assert mono.shape == (120, 160) and mono.dtype == np.uint8
    lum = rgb @ np.array([0.299, 0.587, 0.114])
    assert np.abs(mono - lum).max() <= 1.5


def test_particles_drift_and_depth_exclusion():
    ranges = (VirtualRangeImage("with", "base", underwater_particles=True),
              VirtualRangeImage("without", "base"))
    sc, robots = _flat_world(50.0, ranges=ranges, plate_size=0.1)   # open water
    with Renderer(sc, robots, particles=True, seed=1) as r:
        a = r.render("cam", time=0.0, current=(0.2, 0.0, 0.0)).copy()
        b = r.render("cam", time=5.0, current=(0.2, 0.0, 0.0)).copy()
        assert np.abs(a.astype(int) - b.astype(int)).sum() > 0
        assert np.isfinite(r.render_depth("with")).sum() > 0
        assert np.isfinite(r.render_depth("without")).sum() == 0
        assert np.isfinite(r.render_depth("cam")).sum() == 0   # colour cameras' depth: no silt
    with Renderer(sc, robots, particles=False) as r:
        off = r.render("cam")
        bg = np.round(np.array(OceanState().fog.color) * 255)
        assert np.abs(off.astype(float) - bg).max() <= 1   # background = fog colour
        assert np.abs(a.astype(float) - bg).max() > 20     # silt is visible


def test_camera_info_and_projection():
    p = CameraParameters(fx=200.0, fy=210.0, x0=70.0, y0=50.0, f=100.0, n=0.1, k=0.0)
    cams = (VirtualCamera("fov", "base", resw=160, resh=120, fovy=50.0, baseline=0.12, frame_id="cf", std=0.0),
            VirtualCamera("par", "base", resw=160, resh=120, parameters=p, std=0.0))
    sc, robots = _flat_world(4.0, cams=cams)
    with Renderer(sc, robots, particles=False) as r:
        ci = r.camera_info("fov")
        f = 60.0 / math.tan(math.radians(25.0))
        assert np.allclose(ci.K, [[f, 0, 80], [0, f, 60], [0, 0, 1]])
        assert np.allclose(ci.P[:, 3], [-f * 0.12, 0, 0]) and ci.frame_id == "cf"
        assert np.allclose(ci.D, 0) and ci.D.shape == (4,)
        cp = r.camera_info("par")
        assert np.allclose(cp.K, [[200, 0, 70], [0, 210, 120 - 50], [0, 0, 1]])
        assert cp.frame_id == "par"
        with pytest.raises(SceneError, match="valid: fov, par"):
            r.camera_info("nope")


def test_pixel_projection_matches_camera_info():
    """A small sphere rendered off-axis lands where K projects its centre in the optical frame."""
    p = CameraParameters(fx=150.0, fy=150.0, x0=90.0, y0=50.0, f=100.0, n=0.1, k=0.0)
    cams = (VirtualCamera("par", "base", resw=160, resh=120, parameters=p, std=0.0,
                          orientation=(0.2, -0.1, 0.4)),
            VirtualCamera("fov", "base", resw=160, resh=120, std=0.0))
    ball = RobotSpec("ball", (LinkSpec("b", visuals=(Geometry("sphere", radius=0.05,
                     material=Material("w", (1, 1, 1, 1))),)),), (), root="b", base_link="b")
    sc = Scene(path=Path("p.xml"), ocean=OceanState(fog=Fog(0.0, (0, 0, 0)), color=(0, 0, 0)),
               vehicles=(Vehicle("ball", "b.urdf"), Vehicle("rov", "r.urdf", virtual_cameras=cams)))
    with Renderer(sc, {"ball": ball, "rov": _carrier()}, particles=False) as r:
        for name in ("par", "fov"):
            cam_world = r.camera_pose(name, {"rov": {"base": np.eye(4)}, "ball": {"b": np.eye(4)}})
            optical = cam_world @ np.diag([1.0, -1.0, -1.0, 1.0])         # Rx(pi)
            centre_world = cam_world[:3, 3] + cam_world[:3, :3] @ np.array([0.3, -0.2, -3.0])
            pose = np.eye(4)
            pose[:3, 3] = centre_world
            img = r.render(name, {"rov": {"base": np.eye(4)}, "ball": {"b": pose}}).astype(float)
            pc = np.linalg.inv(optical) @ np.append(centre_world, 1.0)
            uvw = r.camera_info(name).K @ pc[:3]
            u, v = uvw[:2] / uvw[2]
            mask = img.sum(-1) > 30
            ys, xs = np.nonzero(mask)
            assert mask.sum() > 5
            assert abs(xs.mean() + 0.5 - u) < TOL_PROJECT_PX and abs(ys.mean() + 0.5 - v) < TOL_PROJECT_PX


def test_mesh_formats_and_buffer_cache(tmp_path):
    import trimesh
    box = trimesh.creation.box(extents=(1.0, 0.6, 0.4))
    paths = []
    for ext in ("obj", "stl", "ply", "glb", "dae"):
        pth = tmp_path / f"box.{ext}"
        box.export(pth)
        paths.append(pth)
    imgs = []
    for pth in paths:
        g = Geometry("mesh", filename=str(pth), scale=(1.0, 1.0, 2.0), material=Material("r", (0.9, 0.2, 0.1, 1)))
        # the same mesh on two links: one GPU buffer (cache keyed by mesh content)
        spec = RobotSpec("m", (LinkSpec("a", visuals=(g,)), LinkSpec("b", visuals=(g,))), (),
                         root="a", base_link="a")
        sc, robots = _flat_world(50.0, plate_size=0.01)
        sc = Scene(path=sc.path, vehicles=sc.vehicles + (Vehicle("m", "m.urdf"),))
        robots["m"] = spec
        poses = {"rov": {"base": np.eye(4)}, "m": {"a": _at(0.0, 0.0, -4.0), "b": _at(1.5, 0.0, -4.0)},
                 "target": {"plate": _at(0, 0, -100.0)}}
        poses["rov"]["base"][2, 3] = 0.0
        with Renderer(sc, robots, particles=False) as r:
            assert not r.diag.warnings, r.diag.warnings
            n_meshes = r.resource_counts()["meshes"]
            imgs.append(r.render("cam", poses).astype(float))
        assert n_meshes == 2   # plate + box (shared by both links), whatever the file format
    covered = [(im[..., 0] - im[..., 2] > 40).sum() for im in imgs]
    assert min(covered) > 300
    for im in imgs[1:]:
        assert np.abs(im - imgs[0]).mean() < 1.0


def _at(x, y, z) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def test_texture_orientation(tmp_path):
    import trimesh
    from PIL import Image
    tex = np.zeros((64, 64, 3), np.uint8)
    tex[:32, :, 0] = 255          # top rows red
    tex[32:, :, 2] = 255          # bottom rows blue
    plane = trimesh.Trimesh(vertices=[[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]],
                            faces=[[0, 1, 2], [0, 2, 3]], process=False)
    plane.visual = trimesh.visual.TextureVisuals(uv=[[0, 0], [1, 0], [1, 1], [0, 1]],
                                                 image=Image.fromarray(tex))
    pth = tmp_path / "tex.glb"
    plane.export(pth)
    spec = RobotSpec("t", (LinkSpec("t", visuals=(Geometry("mesh", filename=str(pth)),)),), (), root="t", base_link="t")
    sc = Scene(path=Path("t.xml"), ocean=OceanState(fog=Fog(0.0, (0, 0, 0)), color=(0, 0, 0)),
               vehicles=(Vehicle("t", "t.urdf", position=(0, 0, -2.0)),
                         Vehicle("rov", "r.urdf", virtual_cameras=(VirtualCamera("cam", "base", std=0.0),))))
    with Renderer(sc, {"t": spec, "rov": _carrier()}, particles=False) as r:
        img = r.render("cam").astype(float)
    top, bottom = img[50, 80], img[70, 80]
    assert top[0] > 3 * top[2] and bottom[2] > 3 * bottom[0]


def test_program_sources_are_the_shaders_bytes():
    """The programs built from shaders/*.glsl (includes expanded, constants filled) are, byte
    for byte, the text the goldens were made with."""
    import hashlib
    from uwscene.render_osmesa import PROGRAMS, program_sources
    sources = program_sources()
    assert set(sources) == set(PROGRAMS) == set(PROGRAM_SHA256)
    for name, texts in sources.items():
        assert "#include" not in texts[0] and "%(" not in texts[1], name
        got = tuple(hashlib.sha256(t.encode()).hexdigest() for t in texts)
        assert got == PROGRAM_SHA256[name], name


def test_close_twice_and_errors():
    sc, robots = _flat_world(4.0)
    r = Renderer(sc, robots)
    assert r.camera_names == ("cam",)
    r.close()
    r.close()
    with pytest.raises(RuntimeError, match="closed"):
        r.render("cam")
    with pytest.raises(SceneError, match="water model"):
        Renderer(sc, robots, water_model="murky")


def test_missing_camera_link_and_mesh_warn():
    cams = (VirtualCamera("ghost", "no_such_link"),)
    sc, robots = _flat_world(4.0, cams=cams)
    robots["target"] = RobotSpec("plate", (LinkSpec("plate", visuals=(Geometry("mesh", filename="/nope/x.osg"),)),),
                                 (), root="plate", base_link="plate")
    with Renderer(sc, robots) as r:
        assert r.camera_names == ()
        text = " ".join(r.diag.warnings)
        assert "no_such_link" in text and "x.osg" in text


def test_unreadable_meshes_warn_and_are_not_drawn(tmp_path):
    """Missing, empty and corrupt mesh files, as link visuals and as objects: one warning each
    naming the file, nothing drawn for them, the rest of the scene rendered as without them."""
    sc, robots = _flat_world(4.0)
    with Renderer(sc, robots, particles=False) as r:
        clean = r.render("cam")
    visuals = write_bad_meshes(tmp_path / "links").values()      # one set each: meshes are
    links = tuple(LinkSpec(f"l{k}", visuals=(Geometry("mesh", filename=str(p)),)) for k, p in enumerate(visuals))
    robots["junk"] = RobotSpec("junk", links, (), root="l0", base_link="l0")
    objects = tuple(SceneObject(f"o{k}", p.name, path=p, position=(0.0, 0.0, EYE_Z - 2.0))   # cached by path
                    for k, p in enumerate(write_bad_meshes(tmp_path / "objects").values()))
    sc = Scene(path=sc.path, vehicles=sc.vehicles + (Vehicle("junk", "j.urdf", position=(0.0, 0.0, EYE_Z - 2.0)),),
               objects=objects)
    with Renderer(sc, robots, particles=False) as r:
        img = r.render("cam")
        warnings = r.diag.warnings
    for name in BAD_MESHES:
        for where in ("links", "objects"):
            assert sum(f"{where}/{name}" in w and "not drawn" in w for w in warnings) == 1, (name, warnings)
    assert np.array_equal(img, clean)


# ----------------------------------------------------------------------------- camera pose
def test_reference_eye_in_hand_pose():
    scene_path = REFERENCE / "freefloating" / "scenes" / "g500arm5e_bbox.xml"
    if not scene_path.is_file():
        pytest.skip("../shared/reference is absent")
    from uwscene.errors import Diagnostics
    from uwscene.resolve import Resolver
    from uwscene.check import check_scene
    diag = Diagnostics()
    resolver = Resolver(scene_path.parent, data_paths=(REFERENCE / "freefloating",))
    scene, robots = check_scene(scene_path, resolver, diag)
    with Renderer(scene, robots, particles=False, diag=diag) as r:
        pose = r.camera_pose("eye_in_hand")
    # by hand, UWSim's conventions: base_link = vehicle frame, R = Rx(r) Ry(p) Rz(y) = Rx(3.1415),
    # camera at (-0.5, 1, -0.2) in base_link with identity orientation; no simParams offsets
    c, s = math.cos(3.1415), math.sin(3.1415)
    rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    pos = np.array([3.0, 6.5, -10.0]) + rx @ np.array([-0.5, 1.0, -0.2])
    assert np.allclose(pose[:3, 3], pos, atol=TOL_POSE)
    assert np.allclose(pose[:3, :3], rx, atol=TOL_POSE)
    assert np.allclose(pos, [2.5, 6.5 + c + 0.2 * s, -10.0 + s - 0.2 * c], atol=TOL_POSE)



def test_camera_pose_with_scene_offsets_by_hand():
    """simParams offsets (vehicle order), vehicle Rx*Ry*Rz, camera URDF order Rz*Ry*Rx."""
    cam = VirtualCamera("c", "base", position=(0.5, 0.0, 0.2), orientation=(0.3, 0.0, 0.1))
    sim = SimParams(offsetp=(1.0, 2.0, 3.0), offsetr=(math.pi, 0.0, -math.pi / 2))
    sc = Scene(path=Path("o.xml"), sim=sim, vehicles=(
        Vehicle("rov", "r.urdf", position=(3.0, 4.0, 5.0), orientation=(0.1, 0.2, 0.3), virtual_cameras=(cam,)),))
    with Renderer(sc, {"rov": _carrier()}, particles=False) as r:
        pose = r.camera_pose("c")
    r_w = _rx(math.pi) @ _ry(0.0) @ _rz(-math.pi / 2)
    r_v = _rx(0.1) @ _ry(0.2) @ _rz(0.3)
    r_c = _rz(0.1) @ _ry(0.0) @ _rx(0.3)
    pos = r_w @ (np.array([3.0, 4.0, 5.0]) + r_v @ np.array([0.5, 0.0, 0.2])) + np.array([1.0, 2.0, 3.0])
    assert np.allclose(pose[:3, 3], pos, atol=TOL_POSE)
    assert np.allclose(pose[:3, :3], r_w @ r_v @ r_c, atol=TOL_POSE)


def test_silt_is_world_fixed_and_drifts_with_the_current():
    """Open water, no noise: the silt seen after the current drifted it by 1 m equals the silt
    seen from a camera 1 m upstream; a camera moved by the lattice period sees the same silt."""
    from uwscene.render_osmesa import SILT_BOX_M
    sc, robots = _flat_world(50.0, plate_size=0.01)
    base = _at(0.0, 0.0, EYE_Z)
    with Renderer(sc, robots, particles=True, seed=2) as r:
        poses = {"rov": {"base": base}, "target": {"plate": _at(0, 0, -200.0)}}
        drifted = r.render("cam", poses, time=10.0, current=(0.1, 0.0, 0.0)).astype(float)
        poses_up = {"rov": {"base": _at(-1.0, 0.0, EYE_Z)}, "target": {"plate": _at(0, 0, -200.0)}}
        upstream = r.render("cam", poses_up, time=0.0).astype(float)
        poses_p = {"rov": {"base": _at(SILT_BOX_M, 0.0, EYE_Z)}, "target": {"plate": _at(0, 0, -200.0)}}
        period = r.render("cam", poses_p, time=0.0).astype(float)
        still = r.render("cam", poses, time=0.0).astype(float)
        poses_near = {"rov": {"base": _at(0.3, 0.0, EYE_Z)}, "target": {"plate": _at(0, 0, -200.0)}}
        moved = r.render("cam", poses_near, time=0.0).astype(float)
    assert np.abs(still - drifted).mean() > 0.2            # the silt moved (measured 0.59)
    assert np.abs(upstream - drifted).mean() < 0.02        # ... exactly as the current says (0.0)
    assert np.abs(period - still).mean() < 0.02            # world-fixed periodic lattice (0.0)
    assert np.abs(moved - still).mean() > 0.2              # parallax when the camera moves (0.57)


def test_main_camera_tracks_object_node_center():
    """freeMotion 0 + objectToTrack: the eye keeps (position - lookAt) from the link origin."""
    from uwscene.scene import MainCamera
    sc, robots = _flat_world(4.0)
    track = MainCamera(free_motion=0, object_to_track="rov/base", position=(-3.0, 1.0, -8.0),
                       look_at=(0.0, 0.0, -10.0))
    free = MainCamera(free_motion=1, object_to_track="rov/base", position=(-3.0, 1.0, -8.0),
                      look_at=(0.0, 0.0, -10.0))
    moved = _at(5.0, -2.0, -11.0) @ np.block([[_rz(0.7), np.zeros((3, 1))], [np.zeros((1, 3)), 1]])
    for cam, follows in ((track, True), (free, False)):
        scene = Scene(path=sc.path, camera=cam, vehicles=sc.vehicles)
        with Renderer(scene, robots, particles=False) as r:
            home = r.camera_pose("main")
            after = r.camera_pose("main", {"rov": {"base": moved}})
        assert np.allclose(home[:3, 3], (-3.0, 1.0, -8.0))           # initial: rov base at (0,0,-10)
        assert np.allclose(after[:3, :3], home[:3, :3])              # NODE_CENTER: no rotation
        expect = np.array([5.0 - 3.0, -2.0 + 1.0, -11.0 + 2.0]) if follows else home[:3, 3]
        assert np.allclose(after[:3, 3], expect)


def test_main_camera_look_at():
    sc, robots = golden_world_cached()
    m = look_at(sc.camera.position, sc.camera.look_at)
    fwd = np.asarray(sc.camera.look_at) - np.asarray(sc.camera.position)
    assert np.allclose(-m[:3, 2], fwd / np.linalg.norm(fwd))
    assert m[2, 1] > 0           # image up has a world +Z component
    assert np.allclose(m[:3, :3].T @ m[:3, :3], np.eye(3))


_GOLDEN_WORLD = {}


def golden_world_cached(ocean=OceanState()):
    import tempfile
    key = repr(ocean)
    if key not in _GOLDEN_WORLD:
        _GOLDEN_WORLD[key] = golden_world(Path(tempfile.mkdtemp(prefix="uwscene-golden-")), ocean)
    return _GOLDEN_WORLD[key]


# ----------------------------------------------------------------------------- golden images
GOLDEN_CASES = {
    "eye_in_hand_box": (OceanState(), "eye_in_hand"),
    "main_vehicle": (OceanState(), "main"),
    "clear_eye_in_hand": (CLEAR, "eye_in_hand"),
    "turbid_eye_in_hand": (TURBID, "eye_in_hand"),
}


def _gl_identity() -> dict:
    """GL_VERSION and GL_RENDERER of the current context (call while a Renderer's is current)."""
    from uwscene.render_osmesa import GL
    return {k: GL.glGetString(getattr(GL, k)).decode() for k in ("GL_VERSION", "GL_RENDERER")}


def _as_bgr(img: np.ndarray) -> np.ndarray:
    import cv2
    return img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_RGB2BGR)


def golden_mismatch(gold: np.ndarray, img: np.ndarray) -> str | None:
    """Why `img` does not match `gold` (same layout, uint8), or None when it is within tolerance."""
    if gold.shape != img.shape:
        return f"shape {img.shape} (golden {gold.shape})"
    diff = np.abs(gold.astype(int) - img.astype(int))
    off = int(((diff.max(axis=-1) if diff.ndim == 3 else diff) > GOLDEN_OFF_LEVELS).sum())
    mean = float(diff.mean())
    if off <= GOLDEN_MAX_OFF_PX and mean <= GOLDEN_MEAN_ABS:
        return None
    return (f"{off} pixels more than {GOLDEN_OFF_LEVELS} levels off (<= {GOLDEN_MAX_OFF_PX}), "
            f"mean abs diff {mean:.3f} (<= {GOLDEN_MEAN_ABS})")


def _golden_gl_record() -> dict:
    return json.loads(GOLDEN_GL.read_text()) if GOLDEN_GL.is_file() else {}


def _record_golden_gl(png: str, gl: dict) -> None:
    """Note which GL made `png` in GOLDEN_GL (read-modify-write under a lock on the folder, as
    regen may run in parallel)."""
    import fcntl
    import os
    fd = os.open(GOLDEN, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        record = _golden_gl_record()
        record[png] = gl
        tmp = GOLDEN_GL.with_suffix(".tmp")
        tmp.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
        tmp.replace(GOLDEN_GL)
    finally:
        os.close(fd)


def _compare_golden(name: str, img: np.ndarray, regen: bool) -> None:
    """Compare with (or, with --regen-golden, rewrite) tests/golden/NAME.png; call while the
    Renderer that drew `img` is still open (its GL context names the Mesa in use)."""
    import cv2
    path = GOLDEN / f"{name}.png"
    bgr = _as_bgr(img)
    running = _gl_identity()
    if regen:
        cv2.imwrite(str(path), bgr)
        _record_golden_gl(path.name, running)
        return
    if not path.is_file():
        pytest.fail(f"golden image {path.name} missing: run 'make golden'")
    gold = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    why = golden_mismatch(gold, bgr)
    if why is not None:
        if gold.shape == bgr.shape:
            diff = np.abs(gold.astype(int) - bgr.astype(int))
            cv2.imwrite(str(path.with_name(f"{name}.diff.png")), np.clip(diff * 8, 0, 255).astype(np.uint8))
        cv2.imwrite(str(path.with_name(f"{name}.actual.png")), bgr)
        made = _golden_gl_record().get(path.name)
        made = f"{made['GL_VERSION']} on {made['GL_RENDERER']}" if made else f"unknown (not in {GOLDEN_GL.name})"
        pytest.fail(f"{name}: {why}; golden made with {made}, running {running['GL_VERSION']} on "
                    f"{running['GL_RENDERER']}; diff image written next to the golden")


PROJECT_SCENE = Path(__file__).parents[1] / "scenes" / "blackbox_recovery.xml"
PROJECT_CASES = {"project_eye_in_hand": ("eye_in_hand", None), "project_main": ("main", (400, 300))}


def _render_project(case: str, hide: dict | None = None, regen: bool | None = None) -> np.ndarray:
    """Render a PROJECT_CASES view; `hide` {entity: link names} drops those links' visuals.
    With `regen` given, also compare with (or rewrite) the golden while the context is current."""
    from dataclasses import replace
    from uwscene.errors import Diagnostics
    from uwscene.resolve import Resolver
    from uwscene.check import check_scene
    camera, size = PROJECT_CASES[case]
    scene, robots = check_scene(PROJECT_SCENE, Resolver(PROJECT_SCENE.parent), Diagnostics())
    for entity, links in (hide or {}).items():
        rb = robots[entity]
        assert set(links) <= {lk.name for lk in rb.links}, links
        robots[entity] = replace(rb, links=tuple(replace(lk, visuals=()) if lk.name in links else lk
                                                 for lk in rb.links))
    w, h = size if size else (None, None)
    with Renderer(scene, robots, width=w, height=h, seed=0) as r:
        assert not r.diag.warnings, r.diag.warnings
        img = r.render(camera, time=0.5, current=(0.05, 0.02, 0.0))
        if regen is not None:
            _compare_golden(case, img, regen)
    return img


@pytest.mark.parametrize("case", list(PROJECT_CASES))
def test_golden_project_scene(case, request):
    """The project's black-box scene: the eye-in-hand view of the box on the seabed, the vehicle
    from the main camera (rendered at 400x300)."""
    _render_project(case, regen=request.config.getoption("--regen-golden"))


# parts of project_eye_in_hand left undrawn: (entity, links, pixels they cover in the golden)
UNDRAWN = {"hook": ("g500", ("hook",), 5795), "handle": ("blackbox", ("handle",), 117)}


@pytest.mark.parametrize("part", list(UNDRAWN))
def test_golden_rejects_a_part_not_drawn(part):
    """The tolerance catches the smallest object the eye-in-hand golden shows going missing (the
    old mean <= 2 / p99 <= 10 accepted a missing black box: mean 0.52, p99 0)."""
    import cv2
    entity, links, px = UNDRAWN[part]
    img = _as_bgr(_render_project("project_eye_in_hand", hide={entity: links}))
    gold = cv2.imread(str(GOLDEN / "project_eye_in_hand.png"), cv2.IMREAD_UNCHANGED)
    off = int((np.abs(gold.astype(int) - img.astype(int)).max(axis=-1) > GOLDEN_OFF_LEVELS).sum())
    assert abs(off - px) <= GOLDEN_MAX_OFF_PX, f"{part} covers {off} pixels (expected {px}): regenerated goldens?"
    why = golden_mismatch(gold, img)
    assert why is not None and why.startswith(f"{off} pixels more than {GOLDEN_OFF_LEVELS} levels off")


@pytest.mark.parametrize("case", list(GOLDEN_CASES))
def test_golden(case, request):
    ocean, camera = GOLDEN_CASES[case]
    sc, robots = golden_world_cached(ocean)
    with Renderer(sc, robots, seed=0) as r:
        assert not r.diag.warnings, r.diag.warnings
        img = r.render(camera, time=1.0, current=(0.05, 0.0, 0.0))
        _compare_golden(case, img, request.config.getoption("--regen-golden"))


def test_clear_vs_turbid_contrast():
    """Turbid water: less contrast between the black box and the seabed than clear water."""
    out = {}
    for name, ocean in (("clear", CLEAR), ("turbid", TURBID)):
        sc, robots = golden_world_cached(ocean)
        with Renderer(sc, robots, particles=False) as r:
            out[name] = r.render("eye_in_hand").astype(float)
    assert out["clear"].std() > 1.5 * out["turbid"].std()


# ----------------------------------------------------------------------------- render_image
def test_render_image_writes_what_it_rendered(tmp_path):
    """render_image (what `uwscene render` calls): an unknown camera fails before anything is
    written; the PNG holds exactly the returned pixels and the .npy the camera's depth."""
    import cv2
    from uwscene.errors import Diagnostics
    from uwscene.resolve import Resolver
    from uwscene.check import check_scene
    out, dpath = tmp_path / "o.png", tmp_path / "d.npy"
    with pytest.raises(SceneError, match="valid: main"):
        render_image(PROJECT_SCENE, "nope", out, depth=dpath)
    assert list(tmp_path.iterdir()) == []
    img = render_image(PROJECT_SCENE, "main", out, depth=dpath, width=160, height=120)
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8
    np.testing.assert_array_equal(cv2.imread(str(out))[..., ::-1], img)    # PNG is lossless
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.npy", "o.png"]   # no temp files left
    scene, robots = check_scene(PROJECT_SCENE, Resolver(PROJECT_SCENE.parent), Diagnostics())
    with Renderer(scene, robots, width=160, height=120) as r:
        np.testing.assert_array_equal(r.render("main"), img)
        depth = r.render_depth("main")
    saved = np.load(dpath)
    assert saved.dtype == np.float32 and np.isfinite(saved).any()
    np.testing.assert_array_equal(saved, depth)


def _run_py(code: str, env_extra: dict):
    import os
    import subprocess
    import sys
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    env.update(env_extra)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          cwd=Path(__file__).parents[1], timeout=120)


def test_refuses_opengl_imported_for_another_platform():
    code = ("import OpenGL.GL\n"
            "try:\n    import uwscene.render_osmesa\nexcept RuntimeError as e:\n    print('REFUSED', e)\n")
    res = _run_py(code, {"PYOPENGL_PLATFORM": "egl"})
    if "REFUSED" not in res.stdout and "Error" in res.stderr:
        pytest.skip(f"PyOpenGL's EGL platform does not load here: {res.stderr.strip()[-200:]}")
    assert "REFUSED" in res.stdout and "OSMesa" in res.stdout


# Refuses libOSMesa at the ctypes level, as on a machine without the apt package. PyOpenGL 3.1
# then fails at import, PyOpenGL 4 imports with null entry points: the product must catch both.
_NO_OSMESA = ("import ctypes\n"
              "_init = ctypes.CDLL.__init__\n"
              "def _refuse(self, name, *a, **k):\n"
              "    if name is not None and 'OSMesa' in str(name):\n"
              "        raise OSError(f'{name}: cannot open shared object file: No such file')\n"
              "    _init(self, name, *a, **k)\n"
              "ctypes.CDLL.__init__ = _refuse\n")


def test_missing_libosmesa_names_the_apt_package():
    code = _NO_OSMESA + ("try:\n    import uwscene.render_osmesa\nexcept ImportError as e:\n"
                         "    print('MISSING', isinstance(e, RuntimeError), e)\n"
                         "else:\n    print('IMPORTED')\n")
    res = _run_py(code, {"PYOPENGL_PLATFORM": "osmesa"})
    assert "MISSING True" in res.stdout, res.stdout + res.stderr
    assert "apt-get install libosmesa6" in res.stdout


def test_missing_libosmesa_cli_is_one_line(tmp_path):
    """`uwscene render` and `uwscene run --frames` without libOSMesa: one line, exit 2, no output."""
    cases = {"render": ["render", str(PROJECT_SCENE), "--camera", "eye_in_hand", "-o", str(tmp_path / "r.png")],
             "run": ["run", str(PROJECT_SCENE), "--duration", "0.2", "--frames", "-o", str(tmp_path / "run")]}
    for cmd, argv in cases.items():
        code = _NO_OSMESA + f"import sys\nfrom uwscene.cli import main\nsys.exit(main({argv!r}))\n"
        res = _run_py(code, {"PYOPENGL_PLATFORM": "osmesa"})
        lines = res.stderr.strip().splitlines()
        assert res.returncode == 2, (cmd, res.returncode, res.stderr[-800:])
        assert len(lines) >= 1 and "Traceback" not in res.stderr, (cmd, res.stderr[-800:])
        assert lines[-1].startswith(f"uwscene {cmd}: error:") and "apt-get install libosmesa6" in lines[-1], lines
        assert not [ln for ln in lines[:-1] if ": error:" in ln]
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_cli_render_bad_camera_one_line(tmp_path):
    import subprocess
    import sys
    out = tmp_path / "o.png"
    res = subprocess.run([sys.executable, "-m", "uwscene", "render", str(PROJECT_SCENE), "--camera", "nope",
                          "-o", str(out)], capture_output=True, text=True, timeout=120,
                         cwd=Path(__file__).parents[1])
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "unknown camera 'nope'" in lines[0] and "eye_in_hand" in lines[0]
    assert not out.exists() and not list(tmp_path.iterdir())


# ----------------------------------------------------------------------------- performance paths
def _moved_poses(r: Renderer, k: int) -> dict:
    """The initial link poses with every entity turned and shifted (parts enter and leave the view)."""
    from scipy.spatial.transform import Rotation
    t = np.eye(4)
    t[:3, :3] = Rotation.from_euler("zyx", [0.7 * k, 0.15 * k, -0.1 * k]).as_matrix()
    t[:3, 3] = (0.8 * k - 2.0, -0.5 * k, 0.3 * k)
    return {e: {lk: t @ m for lk, m in lp.items()} for e, lp in r.initial_link_poses().items()}


def test_frustum_culling_leaves_the_image_unchanged():
    """Draws and terrain tiles outside the view are skipped: the images and depths are bit-identical
    to drawing everything, and something was actually skipped."""
    from uwscene.errors import Diagnostics
    from uwscene.resolve import Resolver
    from uwscene.check import check_scene
    scene, robots = check_scene(PROJECT_SCENE, Resolver(PROJECT_SCENE.parent), Diagnostics())

    def render_all(culling: bool) -> tuple[dict, list[int], int]:
        """(images and depths by (pose k, camera), draws kept per render, draws in all)."""
        out, kept = {}, []
        with Renderer(scene, robots, width=160, height=120, seed=0, culling=culling) as r:
            for k in range(3):
                poses = None if k == 0 else _moved_poses(r, k)
                for cam in r.camera_names:
                    out[k, cam] = (r.render(cam, poses, time=0.5, current=(0.1, 0.0, 0.0)),
                                   r.render_depth(cam, poses))
                    kept.append(r.resource_counts()["drawn_last"])
            return out, kept, r.resource_counts()["draws"]

    culled, n_drawn, n_draws = render_all(culling=True)
    full, n_full, _ = render_all(culling=False)
    assert set(n_full) == {n_draws}          # with culling off nothing is skipped
    assert min(n_drawn) < n_draws
    for key, (img, depth) in culled.items():
        assert np.array_equal(img, full[key][0]), key
        assert np.array_equal(depth, full[key][1]), key


def test_draw_plan_follows_the_poses():
    """The reused draw plan is rebuilt when a link moves: A, B, A gives A's image twice and B's once."""
    from uwscene.errors import Diagnostics
    from uwscene.resolve import Resolver
    from uwscene.check import check_scene
    scene, robots = check_scene(PROJECT_SCENE, Resolver(PROJECT_SCENE.parent), Diagnostics())
    with Renderer(scene, robots, width=160, height=120, particles=False, seed=0) as r:
        a = r.initial_link_poses()
        shift = _at(0.2, 0.0, 0.0)
        b = {e: {lk: shift @ m for lk, m in lp.items()} for e, lp in a.items()}
        img_a = r.render("main", a).copy()
        img_b = r.render("main", b).copy()
        again = r.render("main", a)
    assert not np.array_equal(img_a, img_b)
    assert np.array_equal(img_a, again)
