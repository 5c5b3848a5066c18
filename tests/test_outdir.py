"""Output folders replaced as a whole (uwscene.outdir): staging permissions, the swap and its
rollback, and no staging folder left behind by a failed command."""
from __future__ import annotations

import errno
import os
import shutil
import stat
import tempfile
from pathlib import Path

import pytest

from uwscene import cli
from uwscene.errors import OutputError
from uwscene.outdir import install, make_staging

ROOT = Path(__file__).parents[1]
OTHER_FS = Path("/dev/shm")     # tmpfs: a rename from it into tmp_path crosses file systems


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002, 0o000])
def test_staging_gets_mkdirs_permissions(umask, tmp_path):
    old = os.umask(umask)
    try:
        plain = tmp_path / "plain"
        plain.mkdir()
        tmp = make_staging(tmp_path / "out", "tmp")
    finally:
        os.umask(old)
    assert _mode(tmp) == _mode(plain) == 0o777 & ~umask
    assert tmp.parent == tmp_path and tmp.name.startswith(".out.tmp-") and list(tmp.iterdir()) == []


def test_install_replaces_the_whole_folder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "stale.txt").write_text("old")
    tmp = make_staging(out, "tmp")
    (tmp / "new.txt").write_text("new")
    install(tmp, out)
    assert [p.name for p in out.iterdir()] == ["new.txt"] and (out / "new.txt").read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["out"]          # no staging, no .old- folder


def test_rollback_when_the_final_rename_fails(tmp_path):
    """Staging on another file system: the rename into place fails (EXDEV) after the old OUTDIR
    was moved aside; the old OUTDIR is put back, the staging folder removed."""
    assert OTHER_FS.is_dir() and OTHER_FS.stat().st_dev != tmp_path.stat().st_dev, \
        f"{OTHER_FS} must be a separate file system (tmpfs) for this test"
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("old run")
    tmp = Path(tempfile.mkdtemp(prefix=".out.tmp-", dir=OTHER_FS))
    try:
        (tmp / "log.csv").write_text("new")
        with pytest.raises(OutputError) as e:
            install(tmp, out)
        assert str(e.value) == f"cannot write {out}: {os.strerror(errno.EXDEV)}"
        assert not tmp.exists()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    assert [p.name for p in out.iterdir()] == ["keep.txt"] and (out / "keep.txt").read_text() == "old run"
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_staging_refuses_a_file_in_the_way(tmp_path):
    f = tmp_path / "f"
    f.write_text("x")
    with pytest.raises(OutputError, match=f"cannot write {f}: it exists and is not a folder"):
        make_staging(f, "tmp")
    with pytest.raises(OutputError, match=f"cannot write {f / 'a' / 'out'}: {f} is a file, not a folder"):
        make_staging(f / "a" / "out", "tmp")
    assert [p.name for p in tmp_path.iterdir()] == ["f"]


def test_failed_command_leaves_no_staging_folder(tmp_path, capsys):
    """sync fails while filling its staging folder (a vehicle name too long for a file name: a
    real OS error on V_uwsim.urdf, after V.urdf was written): one line naming the file's place in OUTDIR, OUTDIR as it was, and
    no staging folder left."""
    long_name = "b" * 250          # V.urdf: 255 bytes = NAME_MAX, written; V_uwsim.urdf: 261, refused
    text = (ROOT / "scenes" / "blackbox_recovery.xml").read_text()
    assert text.count(">blackbox<") == 2                  # its <name> and a <vehicleName>
    text = (text.replace(">blackbox<", f">{long_name}<")
                .replace("../robots/", f"{ROOT / 'robots'}/")
                .replace("seabed/", f"{ROOT / 'scenes' / 'seabed'}/"))
    scene = tmp_path / "scene.xml"
    scene.write_text(text)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("old sync")
    assert cli.main(["sync", str(scene), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"uwscene sync: error: cannot write {out / long_name}_uwsim.urdf: " \
                  f"{os.strerror(errno.ENAMETOOLONG)}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "scene.xml"]
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
