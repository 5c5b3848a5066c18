"""Shared pytest options (keep minimal)."""

# Compiles the step's kernels into numba's cache once, in one process, before xdist's workers
# start: on a fresh clone world_step takes about a minute to compile, and without this each
# worker, and each subprocess a test starts before the cache is written, compiles it again
# (a sweep test's 120 s timeout was hit that way).
WARM_KERNELS = """
from pathlib import Path
from uwscene.errors import Diagnostics
from uwscene.physics_dart import PhysicsWorld
from uwscene.resolve import Resolver
from uwscene.robot import load_robot
from uwscene.scene import OceanState, Scene, SimParams, Vehicle
data = Path("tests/data/robots")
spec = load_robot(data / "added_mass_sphere.urdf", Resolver(data), Diagnostics())
scene = Scene(path=Path("/nonexistent/warm.xml"), ocean=OceanState(ocean_surface_height=0.0),
              sim=SimParams(), vehicles=(Vehicle(spec.name, "x.urdf", position=(0, 0, -5)),))
pw = PhysicsWorld(scene, {spec.name: spec}, diag=Diagnostics())
pw.apply_control(spec.name, [1.0, 0, 0, 0, 0, 0], [])
pw.step(2)
pw.read_state(spec.name)
"""


def _warm_kernels(root) -> None:
    """Run WARM_KERNELS in a subprocess when numba's cache has no world_step yet."""
    import os
    import subprocess
    import sys
    from pathlib import Path
    sys.path.insert(0, str(root))
    from uwscene import kernels
    if any(Path(kernels._cache_dir()).rglob("physics_kernels.world_step-*.nbi")):
        return
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]))
    subprocess.run([sys.executable, "-c", WARM_KERNELS], cwd=root, env=env, check=True)


def pytest_addoption(parser):
    # render tests: `make golden` rewrites tests/golden/*.png instead of comparing with them
    parser.addoption("--regen-golden", action="store_true", default=False,
                     help="rewrite the golden images in tests/golden/ (make golden)")


def pytest_configure(config):
    # osgconv conversions go to a per-session cache, not the user's ~/.cache/uwscene/meshes
    import os
    import tempfile
    os.environ.setdefault("UWSCENE_MESH_CACHE", tempfile.mkdtemp(prefix="uwscene-mesh-cache-"))
    if not hasattr(config, "workerinput"):      # xdist's controller (or a plain run), once
        from pathlib import Path
        _warm_kernels(Path(__file__).resolve().parents[1])
