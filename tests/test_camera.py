"""uwscene.camera without OpenGL: intrinsics and CameraInfo from UWSim's camera elements, poses,
and the cameras a scene yields (the rendered checks of the same numbers are in test_render)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from uwscene.camera import (MAIN_FAR, MAIN_NEAR, VCAM_FAR, VCAM_NEAR, look_at, parameters_projection,
                            perspective, scene_cameras)
from uwscene.errors import Diagnostics
from uwscene.frames import rpy_rotation
from uwscene.robot import LinkSpec, RobotSpec
from uwscene.scene import CameraParameters, MainCamera, Scene, SimParams, Vehicle, VirtualCamera

TOL = 1e-12
PARAMS = CameraParameters(fx=200.0, fy=210.0, x0=70.0, y0=50.0, f=100.0, n=0.1, k=0.0)


def _scene(*cams, camera=None) -> tuple[Scene, dict]:
    rov = RobotSpec("rov", (LinkSpec("base"),), (), root="base", base_link="base")
    sc = Scene(path=Path("c.xml"), sim=SimParams(resw=320, resh=240), camera=camera,
               vehicles=(Vehicle("rov", "rov.urdf", virtual_cameras=cams),))
    return sc, {"rov": rov}


def test_parameters_intrinsics_count_y0_from_the_bottom():
    sc, robots = _scene(VirtualCamera("par", "base", resw=160, resh=120, parameters=PARAMS, baseline=0.1))
    cam = scene_cameras(sc, robots)["par"]
    info = cam.info()
    assert np.array_equal(info.K, [[200.0, 0.0, 70.0], [0.0, 210.0, 120.0 - 50.0], [0.0, 0.0, 1.0]])
    assert info.P[0, 3] == -200.0 * 0.1 and np.array_equal(info.P[:, :3], info.K)
    assert np.array_equal(cam.projection, parameters_projection(PARAMS, 160, 120))
    # an override of the size keeps the field of view: every intrinsic scales with it
    big = scene_cameras(sc, robots, width=320, height=240)["par"].info()
    assert np.allclose(big.K[:2], 2.0 * info.K[:2], atol=TOL) and big.width == 320


def test_fovy_intrinsics_and_clip_planes():
    sc, robots = _scene(VirtualCamera("fov", "base", resw=160, resh=120, fovy=50.0))
    cam = scene_cameras(sc, robots)["fov"]
    f = 60.0 / math.tan(math.radians(25.0))
    assert np.allclose(cam.info().K, [[f, 0, 80], [0, f, 60], [0, 0, 1]], atol=TOL)
    assert np.array_equal(cam.projection, perspective(50.0, 160 / 120, VCAM_NEAR, VCAM_FAR))
    # the projection's near and far planes are UWSim's: z_ndc = -1 at -near, +1 at -far
    for z, ndc in ((-VCAM_NEAR, -1.0), (-VCAM_FAR, 1.0)):
        clip = cam.projection @ [0.0, 0.0, z, 1.0]
        assert clip[2] / clip[3] == pytest.approx(ndc, abs=1e-9)


def test_virtual_camera_pose_is_link_times_its_offset():
    cam0 = VirtualCamera("c", "base", position=(0.1, 0.2, 0.3), orientation=(0.0, math.pi / 2, 0.0))
    sc, robots = _scene(cam0)
    cam = scene_cameras(sc, robots)["c"]
    link = np.eye(4)
    link[:3, 3] = (1.0, 2.0, 3.0)
    expected = np.eye(4)
    expected[:3, :3] = rpy_rotation((0.0, math.pi / 2, 0.0))
    expected[:3, 3] = (1.1, 2.2, 3.3)
    assert np.allclose(cam.pose({"base": link}), expected, atol=TOL)


def test_main_camera_tracks_or_stays_and_bad_links_are_dropped():
    home = MainCamera(position=(0.0, -5.0, 2.0), look_at=(0.0, 0.0, 0.0), free_motion=0,
                      object_to_track="rov/base")
    diag = Diagnostics()
    sc, robots = _scene(VirtualCamera("ghost", "no_such_link"), camera=home)
    cams = scene_cameras(sc, robots, diag=diag)
    assert list(cams) == ["main"]
    assert any("camera 'ghost': vehicle 'rov' has no link 'no_such_link'" in w for w in diag.warnings)
    main = cams["main"]
    assert (main.entity, main.link, main.width, main.height) == ("rov", "base", 320, 240)
    assert np.array_equal(main.projection, perspective(home.fov, home.aspect_ratio, MAIN_NEAR, MAIN_FAR))
    link = np.eye(4)
    link[:3, 3] = (4.0, 1.0, -3.0)
    pose = main.pose({"base": link})
    assert np.allclose(pose[:3, 3], (4.0, -4.0, -1.0), atol=TOL)       # origin + (position - lookAt)
    assert np.array_equal(pose[:3, :3], look_at(home.position, home.look_at)[:3, :3])
    free = scene_cameras(_scene(camera=MainCamera(position=(0.0, -5.0, 2.0), look_at=(0.0, 0.0, 0.0)))[0], robots)
    assert free["main"].entity is None
    assert np.array_equal(free["main"].pose(), look_at((0.0, -5.0, 2.0), (0.0, 0.0, 0.0)))
