"""uwscene: dynamic simulation of underwater vehicle-manipulators from UWSim scenes.

The public API, loaded lazily (PEP 562): `import uwscene` imports none of dartpy, OpenGL,
trimesh or yourdfpy; each name imports its module on first use. `sync` and `sweep` are
submodules, so their functions are exported as `sync_scene` and `run_sweep`.
"""
import importlib

__version__ = "0.1.0"

#: public name -> (module, attribute). The one place that says where each name lives.
_EXPORTS: dict[str, tuple[str, str]] = {
    "Simulation": ("uwscene.simulation", "Simulation"),
    "run": ("uwscene.simulation", "run"),
    "RunOptions": ("uwscene.simulation", "RunOptions"),
    "RunSummary": ("uwscene.simulation", "RunSummary"),
    "parse_scenario": ("uwscene.scenario", "parse_scenario"),
    "parse_scene": ("uwscene.scene", "parse_scene"),
    "write_scene": ("uwscene.scene", "write_scene"),
    "load_robot": ("uwscene.robot", "load_robot"),
    "sync_scene": ("uwscene.sync", "sync"),
    "run_sweep": ("uwscene.sweep", "sweep"),
    "Renderer": ("uwscene.render_osmesa", "Renderer"),
    "render_image": ("uwscene.render_osmesa", "render_image"),
    "SceneError": ("uwscene.errors", "SceneError"),
    "SimulationError": ("uwscene.errors", "SimulationError"),
    "Diagnostics": ("uwscene.errors", "Diagnostics"),
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    target = _EXPORTS.get(name)
    if target is None:
        raise AttributeError(f"module 'uwscene' has no attribute '{name}' "
                             f"(public names: {', '.join(__all__)})")
    value = getattr(importlib.import_module(target[0]), target[1])
    globals()[name] = value       # later look-ups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
