"""`uwscene sync SCENE|LAUNCH -o OUTDIR`: the paper's synchronizer (section 4.1).

One scene file is the source of truth; sync writes the lesser-information files from it
(docs/scene_format.md, section 5):

- `V.urdf` per vehicle V: the full robot (xacro expanded; inertial, collision, hydro and
  thruster tags kept; mesh and texture paths absolute `file://` when they resolve);
- `V_uwsim.urdf`: the lean robot UWSim loads, regenerated from `V.urdf` (links with their
  visuals and inline materials, joints; a mesh with an `.osg` twin beside it names the twin);
- `O.sdf` per object O with a loadable mesh (a `.dae/.stl/.obj/.ply` file, or one with the
  same stem beside the scene's mesh): static unless `<physics>` has mass > 0, friction mu 100,
  mu2 50 as freefloating writes;
- `spawn.json` (poses in the scene frame), `spawner.launch` (ROS1, gazebo_ros spawn_model with
  Gazebo's R P Y, poses mapped into the world by simParams offsetp/offsetr), `underwater.world`
  (freefloating's fluid world plugin tags) and `scene.xml` (the scene naming the lean URDFs;
  the `UWSimScene.dtd` beside the source scene, when there is one, is copied beside it because
  UWSim refuses a scene without its DTD).

Every output is byte-identical on re-run: no timestamps, sorted JSON keys, floats as repr.
Everything is built in memory, written to a temporary folder beside OUTDIR and swapped into
place, so a failed sync leaves OUTDIR as it was. No DART, OpenGL, yourdfpy or trimesh here.
"""
from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lxml import etree

from .conventions import gravity_vector
from .errors import Diagnostics, SceneError, writing
from .frames import matrix_quaternion, matrix_rpy
from .meshes import TWIN_SUFFIXES, loadable_twin, unloadable_reason
from .outdir import install, make_staging
from .check import check_scene
from .placement import entity_rotation, joint_values, object_mesh_pose, scene_pose, world_from_scene
from .robot import RobotSpec, parse_robot_xml, resolve_asset, write_urdf
from .scene import write_scene
from .xmlutil import fmt_float, parse_xml_file, parse_xml_string

SDF_FRICTION_MU = 100.0      # freefloating's uwsim_scene_to_gazebo_spawner.py values
SDF_FRICTION_MU2 = 50.0
_SUBST_ARG = re.compile(r"\$\(arg\s+([^)\s]+)\s*\)")


@dataclass(frozen=True)
class SyncResult:
    """What a sync wrote: OUTDIR and the file names in it (sorted)."""
    outdir: Path
    files: tuple[str, ...]
    scene: Path


# -- launch files -----------------------------------------------------------------------------
def _truthy(value: str, file, line) -> bool:
    v = value.strip().lower()
    if v in ("true", "1"):
        return True
    if v in ("false", "0"):
        return False
    raise SceneError(file, line, f"if/unless value '{value}' is not a boolean (expected true, "
                     "false, 1 or 0)")


def _launch_subst(text: str, launch_args: dict[str, str], resolver, file, line) -> str:
    def arg(m: re.Match) -> str:
        if m.group(1) not in launch_args:
            raise SceneError(file, line, f"$(arg {m.group(1)}) is not declared (declared args: "
                             f"{', '.join(sorted(launch_args)) or 'none'})")
        return launch_args[m.group(1)]
    return resolver.substitute(_SUBST_ARG.sub(arg, text), file, line)


def _active(elem, launch_args, resolver, file) -> bool:
    for attr, want in (("if", True), ("unless", False)):
        v = elem.get(attr)
        if v is not None and _truthy(_launch_subst(v, launch_args, resolver, file, elem.sourceline),
                                     file, elem.sourceline) != want:
            return False
    return True


def launch_scene(path: Path, resolver) -> tuple[Path, tuple[Path, ...]]:
    """(scene file, --dataPath folders) of the uwsim node of a ROS1 launch file.

    Like freefloating's script: the `node` with type="uwsim" (also inside `<group>`; groups and
    args honour if/unless), its `--configfile` and `--dataPath` arguments with `$(arg x)`
    (defaults from `<arg>`) and `$(find pkg)` resolved; the scene is looked up in each data
    path, beside the launch file, then through the resolver.
    """
    root = parse_xml_file(path)
    launch_args: dict[str, str] = {}
    node = None

    def walk(elem) -> None:
        nonlocal node
        for e in elem:
            if not isinstance(e.tag, str) or not _active(e, launch_args, resolver, path):
                continue
            if e.tag == "arg":
                val = e.get("value", e.get("default"))
                if val is not None:
                    launch_args[e.get("name", "")] = _launch_subst(val, launch_args, resolver, path,
                                                                   e.sourceline)
                else:
                    launch_args.setdefault(e.get("name", ""), "")
            elif e.tag == "group":
                walk(e)
            elif e.tag == "node" and e.get("type") == "uwsim" and node is None:
                node = e

    walk(root)
    if node is None:
        raise SceneError(path, root.sourceline, "no active <node type=\"uwsim\"> in the launch file "
                         "(expected one, possibly inside a <group>)")
    tokens = _launch_subst(node.get("args", ""), launch_args, resolver, path, node.sourceline).split()
    config, data = None, []
    for i, t in enumerate(tokens):
        if t in ("--configfile", "--dataPath") and i + 1 < len(tokens):
            if t == "--configfile":
                config = tokens[i + 1]
            else:
                data.append(Path(tokens[i + 1]).expanduser())
    if config is None:
        raise SceneError(path, node.sourceline, "the uwsim node has no --configfile argument "
                         "(expected --configfile SCENE in its args)")
    cfg = Path(config).expanduser()
    cands = [cfg] if cfg.is_absolute() else [d / cfg for d in data] + [path.parent / cfg]
    for c in cands:
        if c.is_file():
            return c.resolve(), tuple(d.resolve() for d in data)
    found = resolver.resolve(config, base_dir=path.parent, file=path, line=node.sourceline)
    if found is None or not Path(found).is_file():
        raise SceneError(path, node.sourceline, f"--configfile {config} not found (searched the "
                         f"--dataPath folders {[str(d) for d in data]}, beside the launch file and "
                         "the data paths)")
    return Path(found).resolve(), tuple(d.resolve() for d in data)


# -- helpers ----------------------------------------------------------------------------------
def _num(v: float) -> float:
    v = float(v)
    return 0.0 if v == 0.0 else v      # no "-0.0" in outputs


def _nums(vs) -> list[float]:
    return [_num(v) for v in vs]


def _fmt3(vs) -> str:
    return " ".join(fmt_float(_num(v)) for v in vs)


def quaternion_xyzw(R: np.ndarray) -> list[float]:
    """(4,) unit quaternion x y z w of a (3,3) rotation, w >= 0."""
    return _nums(matrix_quaternion(R))


def gazebo_rpy(R: np.ndarray) -> list[float]:
    """(3,) roll pitch yaw with R = Rz(y) Ry(p) Rx(r), the order of Gazebo's -R -P -Y."""
    return _nums(matrix_rpy(R))


def _xml_bytes(root, header: str) -> bytes:
    for e in root.iter():
        if e.text is not None and not e.text.strip():
            e.text = None
        if e.tail is not None and not e.tail.strip():
            e.tail = None
    return _with_header(etree.tostring(root, pretty_print=True, encoding="unicode"), header)


def _with_header(body: str, header: str) -> bytes:
    return (f'<?xml version="1.0"?>\n<!-- {header} -->\n' + body).encode("utf-8")


def _check_file_name(name: str, file, line) -> None:
    if not name or name in (".", "..") or "/" in name or "\\" in name or name.startswith("."):
        raise SceneError(file, line, f"entity name '{name}' cannot name an output file (expected "
                         "a name without '/', '\\' or a leading '.')")


# -- vehicles ---------------------------------------------------------------------------------
def _uri(path: str | Path) -> str:
    return "file://" + str(path)


def full_urdf(spec: RobotSpec, src: Path, resolver) -> bytes:
    """V.urdf: the expanded robot with every tag kept, comments dropped, mesh and texture
    filenames absolute `file://` when they resolve (else as written)."""
    root = parse_xml_string(spec.urdf_xml or src.read_text(encoding="utf-8"), src)
    etree.strip_tags(root, etree.Comment)
    for e in root.iter("mesh", "texture"):
        fn = e.get("filename")
        if fn:
            p = resolve_asset(fn.strip(), resolver, src.parent)
            if p is not None:
                e.set("filename", _uri(p))
    return _xml_bytes(root, f"generated by uwscene sync from {src}; do not edit")


def lean_urdf(full: bytes, src: Path, resolver, name: str) -> bytes:
    """V_uwsim.urdf regenerated from the bytes of V.urdf: links with their visuals and the joints
    (robot.write_urdf lean mode). A mesh with an `.osg` twin beside it names the twin (UWSim's
    native format, as freefloating's script prefers)."""
    spec = parse_robot_xml(parse_xml_string(full, src), src, resolver, Diagnostics())  # warned once
    links = []
    for lk in spec.links:
        vis = []
        for g in lk.visuals:
            osg = Path(g.filename).with_suffix(".osg") if g.filename else None
            if osg is not None and osg.is_absolute() and osg.is_file() and g.kind == "mesh":
                g = dataclasses.replace(g, filename=str(osg))
            vis.append(g)
        links.append(dataclasses.replace(lk, visuals=tuple(vis)))
    text = write_urdf(dataclasses.replace(spec, links=tuple(links)), lean=True, absolute_paths=True)
    return _with_header(text, f"generated by uwscene sync from {name}.urdf (links, joints, "
                        "visuals); do not edit")


# -- objects ----------------------------------------------------------------------------------
def loadable_mesh(obj, resolver, scene_file) -> Path | None:
    """A mesh file Gazebo can load for a scene object (meshes.loadable_twin, the twin rule):
    its own file when it has a TWIN_SUFFIXES extension, else its twin beside it or one the
    resolver finds for the written name with a twin's extension."""
    written = Path(obj.file.strip())
    found = loadable_twin(Path(obj.path) if obj.path is not None else None, TWIN_SUFFIXES,
                          lambda ext: resolver.resolve(str(written.with_suffix(ext)), file=scene_file,
                                                       line=obj.file_line))
    return None if found is None else found.resolve()


def _sub(parent, tag: str, text: str | None = None, **attrs):
    e = etree.SubElement(parent, tag, {k: v for k, v in attrs.items()})
    if text is not None:
        e.text = text
    return e


def object_sdf(obj, mesh: Path, diag, scene_file) -> bytes:
    """O.sdf: one link whose visual and collision are the mesh placed as UWSim places it
    (placement.object_mesh_pose: scale, offsets, an .obj's OSG read turn); static unless
    mass > 0. The collision uses `<physics><collisionShape>` instead when that names a loadable
    mesh."""
    sdf = etree.Element("sdf", version="1.6")
    model = _sub(sdf, "model", name=obj.name)
    phys = obj.physics
    dynamic = phys is not None and phys.mass > 0.0
    _sub(model, "static", "false" if dynamic else "true")
    link = _sub(model, "link", name="link")
    if dynamic:
        ine = _sub(link, "inertial")
        _sub(ine, "mass", fmt_float(phys.mass))
        it = _sub(ine, "inertia")
        ixx, iyy, izz = phys.inertia
        for tag, v in (("ixx", ixx), ("ixy", 0), ("ixz", 0), ("iyy", iyy), ("iyz", 0), ("izz", izz)):
            _sub(it, tag, fmt_float(_num(v)))
        if phys.is_kinematic:
            _sub(link, "kinematic", "true")
    pose, scale, exact = object_mesh_pose(obj)
    if not exact:
        diag.warn(scene_file, obj.line, f"object '{obj.name}': a non-uniform scaleFactor with "
                  "offsetr cannot be written exactly in SDF (the scale is applied after the offset)")
    shape = getattr(phys, "collision_shape_path", None) if phys is not None else None
    coll = loadable_twin(Path(shape), TWIN_SUFFIXES) if shape is not None else None
    # each file is placed as UWSim's OSG loader turns the file the scene names (an .obj turns)
    placed = (("collision", coll, object_mesh_pose(obj, shape)[:2]) if coll is not None else
              ("collision", mesh, (pose, scale)), ("visual", mesh, (pose, scale)))
    for tag, m, (T, k) in placed:
        g = _sub(link, tag, name=tag)
        _sub(g, "pose", _fmt3(T[:3, 3]) + " " + _fmt3(gazebo_rpy(T[:3, :3])))
        mesh_e = _sub(_sub(g, "geometry"), "mesh")
        _sub(mesh_e, "uri", _uri(Path(m).resolve()))
        _sub(mesh_e, "scale", _fmt3(k))
        if tag == "collision":
            ode = _sub(_sub(_sub(g, "surface"), "friction"), "ode")
            _sub(ode, "mu", fmt_float(SDF_FRICTION_MU))
            _sub(ode, "mu2", fmt_float(SDF_FRICTION_MU2))
    return _xml_bytes(sdf, f"generated by uwscene sync from object '{obj.name}'; do not edit")


# -- the whole scene --------------------------------------------------------------------------
def _pose_world(T_sw: np.ndarray, entity) -> tuple[list[float], list[float]]:
    Tw = T_sw @ scene_pose(entity)
    return _nums(Tw[:3, 3]), gazebo_rpy(Tw[:3, :3])


def _spawner_group(launch, name: str, kind: str, model_file: Path, xyz, rpy) -> None:
    g = _sub(launch, "group")
    param = f"{name}/robot_description" if kind == "urdf" else f"{name}_description"
    _sub(g, "param", name=param, textfile=str(model_file))
    args = (f"-{kind} -model {name} -param {param} "
            + " ".join(f"-{k} {fmt_float(v)}" for k, v in zip("xyz", xyz))
            + " " + " ".join(f"-{k} {fmt_float(v)}" for k, v in zip("RPY", rpy)))
    _sub(g, "node", name=f"{name}_spawner", pkg="gazebo_ros", type="spawn_model",
         respawn="false", output="screen", args=args)


def _world(scene) -> bytes:
    sim, ocean = scene.sim, scene.ocean
    g = gravity_vector(sim.gravity)
    sdf = etree.Element("sdf", version="1.6")
    w = _sub(sdf, "world", name="underwater")
    _sub(w, "gravity", _fmt3(g))
    _sub(_sub(w, "include"), "uri", "model://sun")
    p = _sub(w, "plugin", name="freefloating_gazebo_fluid", filename="libfreefloating_gazebo_fluid.so")
    _sub(p, "descriptionParam", "robot_description")
    _sub(p, "fluidTopic", "current")
    _sub(p, "surface", _fmt3((0.0, 0.0, ocean.ocean_surface_height)))
    return _xml_bytes(sdf, f"generated by uwscene sync from {Path(scene.path).resolve()}: water "
                      "surface at z = oceanSurfaceHeight, current on /gazebo/current; do not edit")


def build_outputs(scene_path: Path, outdir: Path, resolver, diag) -> tuple[dict[str, bytes], list[Path]]:
    """Every output file of a sync of `scene_path` into `outdir` (final, absolute), in memory,
    and the input files it read (scene, robot sources, object files that resolved)."""
    scene, robots = check_scene(scene_path, resolver, diag)   # robots loaded and checked
    seen: dict[str, int] = {}
    for ent in (*scene.vehicles, *scene.objects):
        _check_file_name(ent.name, scene_path, ent.line)
        if ent.name in seen:
            raise SceneError(scene_path, ent.line, f"duplicate entity name '{ent.name}' (first at "
                             f"line {seen[ent.name]}; expected unique vehicle and object names)")
        seen[ent.name] = ent.line
    files: dict[str, bytes] = {}
    T_sw = world_from_scene(scene.sim)
    entities, vehicles_out, objects_out = [], [], []
    launch = etree.Element("launch")
    for v in scene.vehicles:
        spec, src = robots[v.name], Path(v.source)
        full = full_urdf(spec, src, resolver)
        files[f"{v.name}.urdf"] = full
        files[f"{v.name}_uwsim.urdf"] = lean_urdf(full, src, resolver, v.name)
        entities.append({
            "name": v.name, "kind": "vehicle", "urdf": f"{v.name}.urdf",
            "position": _nums(v.position), "rpy": _nums(v.orientation),
            "quaternion_xyzw": quaternion_xyzw(entity_rotation(v)), "scale": _nums(v.scale),
            "joints": dict(zip((j.name for j in spec.movable_joints),
                               joint_values(v, spec, diag, scene_path))),
        })
        xyz, rpy = _pose_world(T_sw, v)
        _spawner_group(launch, v.name, "urdf", outdir / f"{v.name}.urdf", xyz, rpy)
        lean = outdir / f"{v.name}_uwsim.urdf"
        vehicles_out.append(dataclasses.replace(v, file=str(lean), path=lean))
    for o in scene.objects:
        ent = {"name": o.name, "kind": "object", "position": _nums(o.position),
               "rpy": _nums(o.orientation), "quaternion_xyzw": quaternion_xyzw(entity_rotation(o)),
               "scale": _nums(o.scale), "offsetp": _nums(o.offsetp), "offsetr": _nums(o.offsetr)}
        mesh = loadable_mesh(o, resolver, scene_path)
        if mesh is None:
            diag.warn(scene_path, o.file_line or o.line, f"object '{o.name}': no loadable mesh "
                      f"for '{o.file.strip()}' ({unloadable_reason(o.path)}); no SDF written, "
                      "not spawned")
            ent["mesh"] = str(o.path) if o.path is not None else o.file.strip()
        else:
            files[f"{o.name}.sdf"] = object_sdf(o, mesh, diag, scene_path)
            ent["sdf"] = f"{o.name}.sdf"
            xyz, rpy = _pose_world(T_sw, o)
            _spawner_group(launch, o.name, "sdf", outdir / f"{o.name}.sdf", xyz, rpy)
        entities.append(ent)
        objects_out.append(dataclasses.replace(o, file=str(o.path), path=o.path)
                           if o.path is not None else o)
    spawn = {"scene": str(Path(scene_path).resolve()), "entities": entities,
             "offsetp": _nums(scene.sim.offsetp), "offsetr": _nums(scene.sim.offsetr)}
    files["spawn.json"] = (json.dumps(spawn, indent=2, sort_keys=True) + "\n").encode("utf-8")
    files["spawner.launch"] = _xml_bytes(
        launch, f"generated by uwscene sync from {Path(scene.path).resolve()}; poses in the world "
        "frame (simParams offsets applied), Gazebo R P Y; do not edit")
    files["underwater.world"] = _world(scene)
    with tempfile.TemporaryDirectory() as td:
        out = Path(td) / "scene.xml"
        write_scene(dataclasses.replace(scene, vehicles=tuple(vehicles_out),
                                        objects=tuple(objects_out)), out)
        files["scene.xml"] = out.read_bytes()
    # UWSim validates a scene against the DTD beside it: bring the user's copy along when the
    # source scene has one (the project cannot ship UWSim's GPL DTD itself)
    dtd = Path(scene_path).parent / "UWSimScene.dtd"
    if dtd.is_file():
        files[dtd.name] = dtd.read_bytes()
    inputs = [Path(scene_path), *(Path(v.source) for v in scene.vehicles),
              *(Path(o.path) for o in scene.objects if o.path is not None)]
    return files, inputs


def _refuse_input_inside(outdir: Path, inputs: list[Path]) -> None:
    """OUTDIR is replaced as a whole: refuse one that holds (or is) an input file's folder."""
    for p in inputs:
        rp = Path(os.path.abspath(p))
        if rp == outdir or outdir in rp.parents:
            raise SceneError(outdir, 0, f"output folder contains the input {rp}, which sync would "
                             "delete when it replaces the folder (expected a separate output folder)")


def _replace_dir(files: dict[str, bytes], outdir: Path) -> None:
    """Write `files` into a staging folder beside `outdir`, then swap it into place (OutputError
    naming the final path of a file that cannot be written; the staging folder is removed)."""
    tmp = make_staging(outdir, "sync")
    try:
        for name in sorted(files):
            with writing(outdir / name):
                (tmp / name).write_bytes(files[name])
        install(tmp, outdir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def sync(input_path: str | Path, outdir: str | Path, resolver=None,
         diag: Diagnostics | None = None) -> SyncResult:
    """Sync a UWSim scene (or a ROS1 launch file running uwsim) into `outdir` (replaced whole)."""
    from .resolve import Resolver
    path = Path(input_path)
    diag = diag if diag is not None else Diagnostics()
    resolver = resolver if resolver is not None else Resolver(path.parent)
    root = parse_xml_file(path)
    if root.tag == "launch":
        scene_path, data = launch_scene(path, resolver)
        resolver = resolver.with_scene_dir(scene_path.parent)
        resolver.data_paths = tuple(dict.fromkeys((*data, *resolver.data_paths)))
    else:
        scene_path = path
        resolver = resolver.with_scene_dir(path.parent)
    out = Path(os.path.abspath(outdir))
    files, inputs = build_outputs(scene_path, out, resolver, diag)
    _refuse_input_inside(out, [path, *inputs])
    _replace_dir(files, out)
    return SyncResult(out, tuple(sorted(files)), scene_path)
