"""The pinned set-up: constraints.txt pins what CI tested, make setup installs with it, and run.json
names the installed version of every runtime dependency."""
from __future__ import annotations

import re
import tomllib
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# transitive packages whose versions move the results (the hardening issue's list)
TRANSITIVE = {"llvmlite", "pyopengl", "numba", "numpy", "dartpy", "av", "ray", "trimesh", "pycollada",
              "lxml", "mcap", "mcap-ros2-support", "matplotlib"}


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _req_name(req: str) -> str:
    return _norm(re.match(r"[A-Za-z0-9_.-]+", req).group(0))


def _pins() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            name, sep, version = line.partition("==")
            assert sep and version, f"constraints.txt: '{line}' is not NAME==VERSION"
            pins[_norm(name)] = version
    return pins


def _project() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def test_constraints_pin_every_dependency():
    pins = _pins()
    project = _project()
    wanted = {_req_name(r) for r in project["dependencies"]}
    for group in project["optional-dependencies"].values():
        wanted |= {_req_name(r) for r in group}
    missing = sorted((wanted | TRANSITIVE) - set(pins))
    assert not missing, f"constraints.txt does not pin {missing}: run make lock"
    assert "uwscene" not in pins


def test_installed_versions_are_the_pinned_ones():
    """The venv the tests run in was installed from constraints.txt (make setup)."""
    pins = _pins()
    wrong = {}
    for name in sorted(TRANSITIVE):
        try:
            got = metadata.version(name)
        except metadata.PackageNotFoundError:
            got = None
        if got != pins[name]:
            wrong[name] = (got, pins[name])
    assert not wrong, f"installed vs pinned: {wrong} (make setup reinstalls when constraints.txt changes)"


def test_upper_bounds_only_on_known_majors():
    bounded = {_req_name(r): r for r in _project()["dependencies"] if "<" in r}
    assert bounded == {"numpy": "numpy>=1.24,<3", "dartpy": "dartpy>=6.14,<7",
                       "pyopengl": "PyOpenGL>=3.1.7,<5",
                       # foxglove-sdk is 0.x: its Python API changes between minor releases
                       "foxglove-sdk": "foxglove-sdk>=0.30,<0.31"}


def test_setup_installs_with_the_lock_and_reinstalls_when_it_changes():
    mk = (ROOT / "Makefile").read_text()
    stamp_rule = re.search(r"^\$\(STAMP\):(.*)$", mk, re.M).group(1).split()
    assert "constraints.txt" in stamp_rule and "pyproject.toml" in stamp_rule
    assert re.search(r"pip install .*-c constraints\.txt", mk)
    assert re.search(r"^lock:", mk, re.M)
    assert (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1] == "make test"


def test_run_json_versions_name_every_runtime_dependency():
    from uwscene.record import versions
    v = {_norm(k): val for k, val in versions(("ray",)).items()}
    runtime = {_req_name(r) for r in _project()["dependencies"]}
    assert runtime | {"uwscene", "llvmlite", "ray"} <= set(v)
    for name in runtime | {"llvmlite", "ray"}:
        assert v[name] == metadata.version(name), name
