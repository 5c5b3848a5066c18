"""Shared pytest options (keep minimal)."""


def pytest_addoption(parser):
    # render tests: `make golden` rewrites tests/golden/*.png instead of comparing with them
    parser.addoption("--regen-golden", action="store_true", default=False,
                     help="rewrite the golden images in tests/golden/ (make golden)")


def pytest_configure(config):
    # osgconv conversions go to a per-session cache, not the user's ~/.cache/uwscene/meshes
    import os
    import tempfile
    os.environ.setdefault("UWSCENE_MESH_CACHE", tempfile.mkdtemp(prefix="uwscene-mesh-cache-"))
