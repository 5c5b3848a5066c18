"""The package's import graph against the layer order of docs/architecture.md, section 1: arrows point down (or sideways
within a layer, without a cycle); only physics_dart imports dartpy; only the renderer's modules
import OpenGL. A module the order does not name fails until it is placed."""
from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "uwscene"

# docs/architecture.md, section 1: top to bottom (8 = cli ... 0 = errors)
LAYERS = {
    8: {"cli", "__main__"},
    7: {"sweep", "live"},
    6: {"simulation"},
    5: {"scenario", "servo", "overrides"},
    4: {"physics_dart", "physics_kernels", "render_osmesa", "render_backend_osmesa", "pid", "sensors",
        "record", "mcap_ros2", "plots", "video", "sync", "encoder"},
    3: {"placement", "hydro", "allocation", "water", "camera", "gains", "check"},
    2: {"scene", "robot", "meshes"},
    1: {"resolve", "xmlutil"},
    0: {"errors", "conventions", "frames", "kernels", "outdir", "layouts", "__init__"},
}
LAYERS[4] |= {"raycast", "ray_sensors"}   # issue 14: ray casts and the ray/GL sensor models
LAYER_OF = {m: k for k, ms in LAYERS.items() for m in ms}
RENDERER = {"render_osmesa", "render_backend_osmesa"}


def _imports(path: Path) -> tuple[set[str], set[str]]:
    """(package modules, third-party top-level names) that `path` imports, at any depth."""
    own, ext = set(), set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for a in node.names:
                top, _, rest = a.name.partition(".")
                (own.add(rest.split(".")[0]) if top == "uwscene" and rest else ext.add(top))
        elif isinstance(node, ast.ImportFrom):
            if node.level or (node.module or "").split(".")[0] == "uwscene":
                mod = (node.module or "")
                if not node.level:
                    mod = mod.partition(".")[2]
                if mod:
                    own.add(mod.split(".")[0])
                else:  # `from . import x` / `from uwscene import x`
                    own.update(a.name for a in node.names)
            else:
                ext.add((node.module or "").split(".")[0])
    own.discard("__init__")
    return own, ext


def _graph():
    return {p.stem: _imports(p) for p in sorted(PKG.glob("*.py"))}


def test_every_module_is_placed():
    unplaced = sorted(set(_graph()) - set(LAYER_OF))
    assert not unplaced, f"modules not in docs/architecture.md's layer order: {unplaced}"


def test_imports_point_down():
    graph = _graph()
    bad = [f"{m} (layer {LAYER_OF[m]}) imports {d} (layer {LAYER_OF.get(d)})"
           for m, (own, _) in graph.items() if m in LAYER_OF and m != "__init__"
           for d in sorted(own) if d in LAYER_OF and LAYER_OF[d] > LAYER_OF[m]]
    assert not bad, "\n".join(bad)


def test_no_cycles_within_a_layer():
    full = _graph()
    graph = {m: {d for d in own if d in full and d != m} for m, (own, _) in full.items()}
    done: set[str] = set()

    def cycle_from(m: str, path: list[str]) -> list[str] | None:
        for d in sorted(graph[m]):
            if d in path:
                return path[path.index(d):] + [d]
            if d not in done:
                found = cycle_from(d, path + [d])
                if found:
                    return found
        done.add(m)
        return None

    for m in sorted(graph):
        found = None if m in done else cycle_from(m, [m])
        assert not found, f"import cycle: {' -> '.join(found)}"


def test_pure_modules_import_no_engine_gui_or_cli():
    """Layers 0-3 are pure numpy: no dartpy, OpenGL, argparse or matplotlib; only cli parses args."""
    heavy = {"dartpy", "OpenGL", "argparse", "matplotlib"}
    bad = {m: sorted(ext & heavy) for m, (_, ext) in _graph().items()
           if LAYER_OF.get(m, 99) <= 3 and ext & heavy}
    assert not bad, bad
    argparse_users = sorted(m for m, (_, ext) in _graph().items() if "argparse" in ext)
    assert argparse_users == ["cli"], argparse_users


def test_only_plots_imports_matplotlib():
    users = sorted(m for m, (_, ext) in _graph().items() if "matplotlib" in ext)
    assert users == ["plots"], users


def test_only_physics_dart_imports_dartpy_and_only_the_renderer_imports_opengl():
    graph = _graph()
    dart = sorted(m for m, (_, ext) in graph.items() if "dartpy" in ext)
    gl = sorted(m for m, (_, ext) in graph.items() if "OpenGL" in ext)
    assert dart == ["physics_dart"]
    assert set(gl) <= RENDERER and gl, gl


def _namespace_reads(path: Path) -> list[str]:
    """`args.X` reads and `getattr(args, ...)` calls in `path` (argparse's Namespace by its usual
    name), and parameters annotated `Namespace`, as 'line: code'."""
    tree = ast.parse(path.read_text(), str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "args":
            found.append(node)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("getattr", "hasattr") \
                and node.args and isinstance(node.args[0], ast.Name) and node.args[0].id == "args":
            found.append(node)
        elif isinstance(node, ast.arg) and node.annotation is not None and "Namespace" in ast.unparse(node.annotation):
            found.append(node)
    return [f"{path.name}:{n.lineno}: {ast.unparse(n)}" for n in found]


def test_only_cli_reads_argparse_namespaces():
    """Domain modules expose typed functions; the argument names live in cli.py alone."""
    bad = [hit for p in sorted(PKG.glob("*.py")) if p.stem != "cli" for hit in _namespace_reads(p)]
    assert not bad, "\n".join(bad)
    assert _namespace_reads(PKG / "cli.py"), "the check no longer sees cli.py's own argument reads"
