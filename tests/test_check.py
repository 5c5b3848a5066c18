"""uwscene.check: a scene against its robots (jointValues, links, cameras, rosInterfaces)."""
from __future__ import annotations

import pytest

from test_scene import DATA, FULL, data_resolver, scene_text, write_file
from uwscene.check import check_scene
from uwscene.errors import Diagnostics, SceneError
from uwscene.resolve import Resolver


def test_check_scene_full():
    d = Diagnostics()
    s, robots = check_scene(FULL, data_resolver(), d)
    assert set(robots) == {"rov", "buoy"} and d.warnings == []
    assert robots["rov"].name == "rov" and robots["buoy"].name == "buoy"


def test_check_scene_reference_warnings(tmp_path):
    text = FULL.read_text()
    text = text.replace("<relativeTo>turret</relativeTo>", "<relativeTo>tower</relativeTo>")
    text = text.replace("rov/base_link", "rov/nolink").replace(
        "<vehicleName>buoy</vehicleName></ROSTwistToPAT>", "<vehicleName>ghost</vehicleName></ROSTwistToPAT>")
    text = text.replace("<joint>0.2</joint>", "<joint>9</joint>")
    f = write_file(tmp_path, text)          # robots/, objects/ found through the data path
    d = Diagnostics()
    check_scene(f, Resolver(tmp_path, data_paths=[DATA], env={"HOME": str(tmp_path)}), d)
    w = "\n".join(d.warnings)
    assert "relative to unknown link 'tower', UWSim drops it" in w
    assert "objectToTrack 'rov/nolink'" in w
    assert "ROSTwistToPAT: unknown vehicleName 'ghost'" in w
    assert "joint 'arm_slide' value 9 is outside its limits" in w and len(d.warnings) == 4


def test_check_scene_robot_error_names_robot_and_scene_line(tmp_path):
    bad = write_file(tmp_path, '<?xml version="1.0"?>\n<robot xmlns:xacro="http://www.ros.org/wiki/xacro" '
                 'name="b">\n<link name="${nope}"/>\n</robot>', "bad.xacro")
    f = write_file(tmp_path, scene_text(f"<vehicle><name>b</name>\n<file>{bad}</file></vehicle>"))
    with pytest.raises(SceneError) as ei:
        check_scene(f, Resolver(tmp_path), Diagnostics())
    assert ei.value.file == str(bad) and "xacro failed" in ei.value.message
    assert f"named at {f}:4" in ei.value.message