"""Shared pytest options (keep minimal)."""


def pytest_addoption(parser):
    # render tests: `make golden` rewrites tests/golden/*.png instead of comparing with them
    parser.addoption("--regen-golden", action="store_true", default=False,
                     help="rewrite the golden images in tests/golden/ (make golden)")
