"""The wheel carries every file of the package that is not Python (the shaders): built offline
with the venv's own setuptools (pip --no-build-isolation), from a copy of the sources so that
the build leaves nothing in the work tree."""
from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "uwscene"


def _data_files() -> dict[str, bytes]:
    """wheel path -> bytes of every non-Python file under uwscene/ (caches aside)."""
    return {f"uwscene/{p.relative_to(PKG).as_posix()}": p.read_bytes() for p in sorted(PKG.rglob("*"))
            if p.is_file() and p.suffix not in (".py", ".pyc") and "__pycache__" not in p.parts}


def test_wheel_has_the_package_data(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    shutil.copytree(PKG, src / "uwscene", ignore=shutil.ignore_patterns("__pycache__"))
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                          "--no-index", "-q", "-w", str(tmp_path / "dist"), str(src)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    (wheel,) = (tmp_path / "dist").glob("uwscene-*.whl")
    data = _data_files()
    assert {n for n in data if n.startswith("uwscene/shaders/")} >= {
        "uwscene/shaders/mesh_vertex.glsl", "uwscene/shaders/particle_vertex.glsl",
        "uwscene/shaders/background_vertex.glsl", "uwscene/shaders/fragment.glsl",
        "uwscene/shaders/depth_particle_fragment.glsl", "uwscene/shaders/water_vertex.glsl"}
    with zipfile.ZipFile(wheel) as z:
        inside = {n: z.read(n) for n in z.namelist() if n in data}
    missing = sorted(set(data) - set(inside))
    assert not missing, f"not in the wheel (declare them in pyproject's package-data): {missing}"
    assert inside == data
