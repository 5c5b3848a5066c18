"""Resolver search order, package lookup, substitutions and xacro expansion (uwscene.resolve)."""
from __future__ import annotations

from pathlib import Path

import pytest

from uwscene.errors import SceneError
from uwscene.resolve import Resolver, expand_xacro
from uwscene.xmlutil import parse_xml_string


def _touch(p: Path, text: str = "x") -> Path:
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)
    return p


@pytest.fixture
def tree(tmp_path):
    """scene/ (scene folder), root/ (a UWSim root: data/scenes/r.urdf), home/.uwsim/data,
    pk1/ (package root: pkgA by package.xml name, pkgB by folder name), pk2/ (ROS_PACKAGE_PATH)."""
    t = tmp_path
    _touch(t / "scene" / "local.urdf")
    _touch(t / "scene" / "both.txt", "scene")
    _touch(t / "root" / "data" / "scenes" / "r.urdf")
    _touch(t / "root" / "both.txt", "root")
    _touch(t / "root" / "data" / "scenes" / "deep.osg")
    _touch(t / "home" / ".uwsim" / "data" / "objects" / "box.osg")
    _touch(t / "home" / ".uwsim" / "data" / "terrain" / "t" / "terrain.ive")
    _touch(t / "pk1" / "a_dir" / "package.xml", "<package><name>pkgA</name></package>")
    _touch(t / "pk1" / "a_dir" / "urdf" / "a.urdf")
    _touch(t / "pk1" / "pkgB" / "meshes" / "b.stl")
    _touch(t / "pk2" / "ws" / "src" / "c_dir" / "package.xml", "<package><name>pkgC</name></package>")
    _touch(t / "pk2" / "ws" / "src" / "c_dir" / "c.xacro")
    env = {"HOME": str(t / "home"), "ROS_PACKAGE_PATH": str(t / "pk2"), "MYDIR": str(t / "root")}
    r = Resolver(t / "scene", data_paths=[t / "root"], package_paths=[t / "pk1"], env=env)
    return t, r


def test_search_order(tree):
    t, r = tree
    assert r.resolve("local.urdf") == t / "scene" / "local.urdf"
    assert (r.resolve("both.txt")).read_text() == "scene"          # scene folder first
    assert r.resolve("data/scenes/r.urdf") == t / "root" / "data" / "scenes" / "r.urdf"
    assert r.resolve("r.urdf") == t / "root" / "data" / "scenes" / "r.urdf"   # root/data/scenes
    assert r.resolve("objects/box.osg") == t / "home" / ".uwsim" / "data" / "objects" / "box.osg"
    assert r.resolve("box.osg") == t / "home" / ".uwsim" / "data" / "objects" / "box.osg"
    assert r.resolve("t/terrain.ive").name == "terrain.ive"
    assert r.resolve("missing.osg") is None
    assert r.resolve("") is None and r.resolve("  ") is None
    assert r.resolve("data/scenes") is None          # folders never match, only files
    dirs = r.search_dirs()
    assert dirs.index(t / "scene") < dirs.index(t / "root") < dirs.index(t / "home" / ".uwsim" / "data")
    assert dirs.index(t / "home" / ".uwsim" / "data") < dirs.index(t / "pk1")


def test_bare_filename_fallback(tree):
    t, r = tree
    # UWSim's osgDB rule: a relative path that matches nowhere falls back to its basename
    assert r.resolve("some/where/else/deep.osg") == t / "root" / "data" / "scenes" / "deep.osg"
    assert r.resolve("/no/such/abs/local.urdf") == t / "scene" / "local.urdf"


def test_base_dir_first(tree, tmp_path):
    t, r = tree
    _touch(tmp_path / "robotdir" / "both.txt", "robot")
    assert r.resolve("both.txt", base_dir=tmp_path / "robotdir").read_text() == "robot"


def test_packages(tree):
    t, r = tree
    assert r.find_package("pkgA") == t / "pk1" / "a_dir"
    assert r.find_package("pkgB") == t / "pk1" / "pkgB"
    assert r.find_package("pkgC") == t / "pk2" / "ws" / "src" / "c_dir"   # via ROS_PACKAGE_PATH
    assert r.find_package("nope") is None
    assert r.resolve("package://pkgA/urdf/a.urdf") == t / "pk1" / "a_dir" / "urdf" / "a.urdf"
    assert r.resolve("package://pkgB/meshes/b.stl") == t / "pk1" / "pkgB" / "meshes" / "b.stl"
    assert r.resolve("$(find pkgC)/c.xacro") == t / "pk2" / "ws" / "src" / "c_dir" / "c.xacro"
    # unknown package: UWSim's resource_retriever fails, then the search list is tried
    assert r.resolve("package://unknown/data/scenes/r.urdf") == t / "root" / "data" / "scenes" / "r.urdf"


def test_file_url_and_env(tree):
    t, r = tree
    f = t / "scene" / "local.urdf"
    assert r.resolve(f"file://{f}") == f
    assert r.resolve("$(env MYDIR)/data/scenes/r.urdf") == t / "root" / "data" / "scenes" / "r.urdf"
    with pytest.raises(SceneError) as ei:
        r.resolve("$(env NOT_SET_ANYWHERE)/x", file="s.xml", line=4)
    assert ei.value.line == 4 and "NOT_SET_ANYWHERE" in ei.value.message
    with pytest.raises(SceneError) as ei:
        r.resolve("$(find ghost)/x", file="s.xml", line=5)
    assert "ghost" in ei.value.message and "--package-path" in ei.value.message
    assert r.substitute("$(optenv NOT_SET dflt)/y") == "dflt/y"


def test_default_home_and_ros_package_path(tmp_path, monkeypatch):
    _touch(tmp_path / "p" / "pkgZ" / "package.xml", "<package><name>pkgZ</name></package>")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "p"))
    assert Resolver(tmp_path).find_package("pkgZ") == tmp_path / "p" / "pkgZ"


MACROS = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="box_link" params="name size">
    <link name="${name}"><visual><geometry><box size="${size} ${size} ${size}"/></geometry></visual></link>
  </xacro:macro>
</robot>
"""


def test_expand_xacro_with_find(tmp_path):
    _touch(tmp_path / "pk" / "mymacros" / "package.xml", "<package><name>mymacros</name></package>")
    _touch(tmp_path / "pk" / "mymacros" / "m.xacro", MACROS)
    top = _touch(tmp_path / "r.xacro", """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="t">
  <xacro:include filename="$(find mymacros)/m.xacro"/>
  <xacro:property name="s" value="0.5"/>
  <xacro:box_link name="hull" size="${2*s}"/>
</robot>""")
    r = Resolver(tmp_path, package_paths=[tmp_path / "pk"], env={"HOME": str(tmp_path)})
    root = parse_xml_string(expand_xacro(top, r), top)
    assert root.find("link").get("name") == "hull"
    assert root.find("link/visual/geometry/box").get("size") == "1.0 1.0 1.0"
    # the patch is undone: plain xacro without a resolver still lacks the package
    import xacro.substitution_args as sa
    assert sa._eval_find.__module__ == "xacro.substitution_args"


@pytest.mark.parametrize("body,word", [
    ('<link name="${undefined_value}"/>', "undefined_value"),
    ('<xacro:include filename="$(find nowhere)/m.xacro"/>', "nowhere"),
    ('<xacro:include filename="missing.xacro"/>', "missing.xacro"),
    ('<xacro:no_such_macro/>', "no_such_macro"),
])
def test_expand_xacro_failures(tmp_path, body, word):
    f = _touch(tmp_path / "bad.xacro", '<?xml version="1.0"?>\n<robot '
               f'xmlns:xacro="http://www.ros.org/wiki/xacro" name="b">\n{body}\n</robot>')
    with pytest.raises(SceneError) as ei:
        expand_xacro(f, Resolver(tmp_path, env={"HOME": str(tmp_path)}))
    assert ei.value.file == str(f) and "xacro failed" in ei.value.message and word in ei.value.message


def test_expand_xacro_refuses_entities_in_includes(tmp_path):
    _touch(tmp_path / "evil.xacro", '<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY a "b">]>\n'
           '<robot xmlns:xacro="http://www.ros.org/wiki/xacro">&a;</robot>')
    top = _touch(tmp_path / "top.xacro", '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" '
                 'name="t"><xacro:include filename="evil.xacro"/></robot>')
    with pytest.raises(SceneError) as ei:
        expand_xacro(top, Resolver(tmp_path, env={"HOME": str(tmp_path)}))
    assert ei.value.file.endswith("evil.xacro") and ei.value.line == 2


REF = Path(__file__).parents[2] / "shared" / "reference"


def test_reference_robot_xacro_expands():
    src = REF / "freefloating" / "urdf" / "g500arm5e.xacro"
    if not src.exists():
        pytest.skip("../shared/reference absent")
    root = parse_xml_string(expand_xacro(src, Resolver(src.parent)), src)
    assert root.get("name") == "g500arm5e"
    assert len(root.findall("link")) == 9 and len(root.findall("joint")) == 8


def test_expand_xacro_warnings_go_to_diag(tmp_path, capsys):
    from uwscene.errors import Diagnostics
    f = _touch(tmp_path / "w.xacro", '<?xml version="1.0"?>\n<robot xmlns:xacro='
               '"http://www.ros.org/wiki/xacro" name="w">\n<xacro:property name="sin" value="1"/>\n'
               '<xacro:property name="pi" value="3.14159"/>\n<link name="l${sin}"/>\n</robot>')
    r = Resolver(tmp_path, env={"HOME": str(tmp_path)})
    d = Diagnostics()
    assert 'name="l1"' in expand_xacro(f, r, diag=d)
    assert len(d.warnings) == 1     # redefining `pi` (UWSim's common.xacro does) is dropped
    assert d.warnings[0].startswith(f"{f}:0: warning: xacro: redefining global symbol: sin")
    assert capsys.readouterr().err == ""
    expand_xacro(f, r)               # without diag: xacro's own text on stderr, as xacro prints it
    assert "redefining global symbol: sin" in capsys.readouterr().err


def test_with_scene_dir_keeps_the_rest(tree, tmp_path):
    t, r = tree
    other = tmp_path / "elsewhere"
    _touch(other / "only_here.txt")
    r2 = r.with_scene_dir(other)
    assert r2.resolve("only_here.txt") == other / "only_here.txt"
    assert r2.resolve("r.urdf") == t / "root" / "data" / "scenes" / "r.urdf"   # data path kept
    assert r2.find_package("pkgA") == t / "pk1" / "a_dir" and r.scene_dir == t / "scene"
