"""Outputs that cannot be written: one stderr line `uwscene CMD: error: cannot write PATH: REASON`,
exit 2, OUTDIR left as it was (uwscene.errors.OutputError, the writers in outdir/record/
mcap_ros2/sync/sweep/render_osmesa). Also the GL size limits of `uwscene render`."""
from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import pytest
from mcap.reader import make_reader

from uwscene import cli, mcap_ros2, record

ROOT = Path(__file__).parents[1]
SCENE = ROOT / "scenes" / "blackbox_recovery.xml"
SCENARIO = ROOT / "scenes" / "blackbox_recovery.scenario.xml"
CAMERA = "eye_in_hand"
NOBODY = 65534
SMALL_CHUNK = 16 << 10      # MCAP chunk size for the disk-full runs: several chunks in 1 s


def _argv(cmd: str, out: Path) -> list[str]:
    """The shortest invocation of each command that writes `out`."""
    return {"sync": ["sync", str(SCENE), "-o", str(out)],
            "run": ["run", str(SCENARIO), "--duration", "0.05", "-o", str(out)],
            "sweep": ["sweep", str(SCENARIO), "--duration", "0.05", "--backend", "local", "-o", str(out)],
            "render": ["render", str(SCENE), "--camera", CAMERA, "-o", str(out)]}[cmd]


def _os_reason(fn) -> str:
    """What the OS answers for `fn()` (the reference the message must quote)."""
    try:
        fn()
    except OSError as e:
        return e.strerror
    raise AssertionError("expected the OS to refuse")


def _one_error_line(capsys, cmd: str) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    prefix = f"uwscene {cmd}: error: cannot write "
    assert err.startswith(prefix), err
    return err[len(prefix):-1]


@pytest.mark.parametrize("cmd", ["sync", "run", "sweep", "render"])
def test_read_only_file_system(cmd, capsys):
    """/proc refuses new entries: every writing command says so in one line."""
    out = Path("/proc/uwscene-nope") / ("x.png" if cmd == "render" else "out")
    reason = _os_reason(lambda: os.mkdir("/proc/uwscene-probe"))    # what a new entry gets
    assert cli.main(_argv(cmd, out)) == 2
    assert _one_error_line(capsys, cmd) == f"{out}: {reason}"


@pytest.mark.parametrize("cmd", ["sync", "run", "sweep", "render"])
def test_path_through_a_regular_file(cmd, tmp_path, capsys):
    blocker = tmp_path / "afile"
    blocker.write_text("not a folder")
    out = blocker / "sub" / ("x.png" if cmd == "render" else "out")
    assert cli.main(_argv(cmd, out)) == 2
    assert _one_error_line(capsys, cmd) == f"{out}: {blocker} is a file, not a folder"
    assert [p.name for p in tmp_path.iterdir()] == ["afile"] and blocker.read_text() == "not a folder"


def test_outdir_that_is_a_regular_file(tmp_path, capsys):
    out = tmp_path / "out"
    out.write_text("keep")
    assert cli.main(_argv("run", out)) == 2
    assert _one_error_line(capsys, "run") == f"{out}: it exists and is not a folder (expected a " \
                                             "folder or a new name)"
    assert [p.name for p in tmp_path.iterdir()] == ["out"] and out.read_text() == "keep"


_UNPRIVILEGED = textwrap.dedent("""
    import os, sys
    from uwscene import cli
    scene, warm, out = sys.argv[1:4]
    # import everything sync needs while this user can still read the interpreter's files
    assert cli.main(["sync", scene, "-o", warm]) == 0
    if os.geteuid() == 0:           # root ignores file modes: become nobody
        os.setgid({uid})
        os.setuid({uid})
    sys.stderr.write("--- unprivileged\\n")
    sys.exit(cli.main(["sync", scene, "-o", out]))
""").format(uid=NOBODY)


def test_no_permission(tmp_path):
    """A folder the user may not write in (as an unprivileged user: root ignores modes)."""
    locked = Path(tempfile.mkdtemp(prefix="uwscene-locked-"))   # /tmp: pytest's tmp is 0700
    try:
        os.chmod(locked, 0o555)             # r-x for everyone, owned by the test's user
        out = locked / "out"
        r = subprocess.run([sys.executable, "-c", _UNPRIVILEGED, str(SCENE), str(tmp_path / "warm"),
                            str(out)], capture_output=True, text=True, timeout=120,
                           # HOME: root's ~/.uwsim is not readable by nobody (an input error)
                           env=dict(os.environ, PYTHONPATH=str(ROOT), HOME=str(locked)))
        assert r.returncode == 2, r.stderr
        after = r.stderr.split("--- unprivileged\n", 1)[1]
        assert after == f"uwscene sync: error: cannot write {out}: {os.strerror(errno.EACCES)}\n"
        assert os.listdir(locked) == []
    finally:
        os.chmod(locked, 0o755)
        shutil.rmtree(locked)


# ---------------------------------------------------------------------------- disk full mid-run
class _FullAfterRows:
    """log.csv on a disk that fills up at row `n`: half of that row reaches the file, then ENOSPC."""

    def __init__(self, f, n: int):
        self.f, self.n, self.calls = f, n, 0

    def write(self, text: str) -> int:
        if self.calls == self.n + 1:                  # call 0 is the header
            self.f.write(text[: len(text) // 2])
            self.f.flush()
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.calls += 1
        return self.f.write(text)

    def close(self) -> None:
        self.f.close()


class _FullAfterBytes:
    """log.mcap on a disk with `free` bytes: short writes, then ENOSPC; truncating frees space."""

    def __init__(self, f, free: int):
        self.f, self.free = f, free

    def write(self, data) -> int:
        if self.free <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = self.f.write(bytes(data[: self.free]))
        self.free -= n
        return n

    def truncate(self, size: int) -> int:
        self.free += self.f.seek(0, os.SEEK_END) - size
        return self.f.truncate(size)

    def seek(self, *args) -> int:
        return self.f.seek(*args)

    def close(self) -> None:
        self.f.close()


@pytest.mark.parametrize("full", ["csv", "mcap"])
def test_disk_full_mid_run_keeps_staging(full, tmp_path, monkeypatch, capsys):
    # the demo's range image puts 77 KB (160x120 32FC1) in log.mcap every 0.1 s from t = 0: the
    # disk holds a few of them before it is full
    rows_before_full, mcap_free = 20, 300_000
    if full == "csv":
        real_csv = record.open_csv
        monkeypatch.setattr(record, "open_csv", lambda path: _FullAfterRows(real_csv(path), rows_before_full))
    else:
        real_mcap = mcap_ros2.open_mcap
        monkeypatch.setattr(mcap_ros2, "open_mcap", lambda path: _FullAfterBytes(real_mcap(path), mcap_free))
    monkeypatch.setattr(mcap_ros2, "MCAP_CHUNK_SIZE", SMALL_CHUNK)
    out = tmp_path / "out"
    out.mkdir()
    (out / "marker.txt").write_text("old run")
    assert cli.main(["run", str(SCENARIO), "--duration", "1", "-o", str(out)]) == 2
    line = _one_error_line(capsys, "run")
    [staging] = tmp_path.glob(".out.tmp-*")
    failed = staging / ("log.csv" if full == "csv" else "log.mcap")
    assert line.startswith(f"{failed}: {os.strerror(errno.ENOSPC)}; the run stopped at t=")
    assert line.endswith(f"what it wrote is kept in {staging} ({out} is left as it was)")
    assert sorted(p.name for p in out.iterdir()) == ["marker.txt"]
    assert (out / "marker.txt").read_text() == "old run"
    assert sorted(p.name for p in staging.iterdir()) == ["log.csv", "log.mcap"]   # no run.json

    text = (staging / "log.csv").read_text()
    lines = text.splitlines()
    assert text.endswith("\n") and all(len(x.split(",")) == len(lines[0].split(",")) for x in lines)
    t_csv = [float(x.split(",")[0]) for x in lines[1:]]
    if full == "csv":
        assert len(t_csv) == rows_before_full
    with open(staging / "log.mcap", "rb") as f:                # valid: magic, chunks, footer
        clock = [m.log_time for _, ch, m in make_reader(f).iter_messages(topics=["/clock"])]
    # the complete chunks hold the first rows; the chunk being filled (or written) is lost
    assert 4 <= len(clock) <= len(t_csv)
    assert clock == [int(round(t * 1e9)) for t in t_csv[: len(clock)]]
    if full == "mcap":
        assert (staging / "log.mcap").stat().st_size <= mcap_free


def test_disk_full_mid_run_summary_names_the_staging_folder(tmp_path, monkeypatch):
    """simulation.run, under `uwscene run` above: the disk-full outcome is a RunSummary whose
    `kept` is the staging folder and whose `error` is the line the CLI prints."""
    from uwscene.conventions import ExitCode
    from uwscene.errors import Diagnostics
    from uwscene.simulation import RunOptions, run
    rows_before_full = 20
    real_open = record.open_csv

    def open_on_full_disk(path):
        return _FullAfterRows(real_open(path), rows_before_full)

    monkeypatch.setattr(record, "open_csv", open_on_full_disk)
    out = tmp_path / "out"
    s = run(SCENARIO, out, RunOptions(duration=1.0, progress=False), diag=Diagnostics())
    [staging] = tmp_path.glob(".out.tmp-*")
    assert (s.exit_code, s.outdir, s.kept) == (ExitCode.BAD_INPUT, None, staging)
    assert s.error.startswith(f"cannot write {staging / 'log.csv'}: {os.strerror(errno.ENOSPC)}; "
                              f"the run stopped at t={s.sim_time:.3f} s")
    assert s.error.endswith(f"what it wrote is kept in {staging} ({out} is left as it was)")
    assert not out.exists() and 0 < s.steps < 1000
    assert len((staging / "log.csv").read_text().splitlines()) == rows_before_full + 1   # + the header


# ---------------------------------------------------------------------------- render sizes
def _scene():
    from uwscene.errors import Diagnostics
    from uwscene.resolve import Resolver
    from uwscene.check import check_scene
    res = Resolver(SCENE.parent)
    return (*check_scene(SCENE, res, Diagnostics()), res)


def _renderer(**kw):
    from uwscene.render_osmesa import Renderer
    scene, robots, res = _scene()
    return Renderer(scene, robots, resolver=res, **kw)


def _camera_line() -> int:
    """The scene line of CAMERA's element, which the size errors point at."""
    scene, _, _ = _scene()
    [line] = [c.line for v in scene.vehicles for c in v.virtual_cameras if c.name == CAMERA]
    assert line > 0
    return line


def test_render_size_beyond_gl_limits(tmp_path, capsys):
    """One past the smallest GL limit is one line naming it, before anything is allocated; the
    limit itself renders."""
    from uwscene.errors import SceneError
    from uwscene.render_osmesa import gl_size_limits
    out = tmp_path / "x.png"
    assert cli.main([*_argv("render", out), "--width", "100000", "--height", "100000"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and not out.exists() and list(tmp_path.iterdir()) == []
    with _renderer(width=16, height=16) as r:
        limits = gl_size_limits()
    name, (mw, _) = min(limits.items(), key=lambda kv: kv[1][0])
    assert err == (f"{SCENE}:{_camera_line()}: error: camera '{CAMERA}' is 100000x100000 pixels (--width/--height), "
                   f"beyond this OpenGL's {name} = {mw}x{limits[name][1]} (expected a width of at "
                   f"most {mw} and a height of at most {limits[name][1]})\n")
    with _renderer(width=mw + 1, height=8) as r:
        with pytest.raises(SceneError, match=f"{mw + 1}x8 pixels .* beyond this OpenGL's {name}"):
            r.render(CAMERA)
        assert r.resource_counts()["targets"] == 0              # checked before allocating
    with _renderer(width=mw, height=8) as r:
        assert r.render(CAMERA).shape == (8, mw, 3)


_OOM = textwrap.dedent("""
    import resource, sys
    sys.path.insert(0, sys.argv[1])
    from test_outputs import _renderer
    with _renderer(width=8192, height=8192) as r:      # 1 GiB of framebuffers, within GL's limits
        vm = next(int(x.split()[1]) for x in open("/proc/self/status") if x.startswith("VmSize"))
        resource.setrlimit(resource.RLIMIT_AS, (vm * 1024 + (64 << 20), resource.RLIM_INFINITY))
        try:
            r.render("{cam}")
        except Exception as e:
            print(type(e).__name__, e, r._targets)
""").format(cam=CAMERA)


def test_render_gl_out_of_memory():
    """GL cannot allocate the framebuffers (address space capped 64 MiB above the process's):
    a SceneError naming GL_OUT_OF_MEMORY, nothing left allocated."""
    r = subprocess.run([sys.executable, "-c", _OOM, str(ROOT / "tests")], capture_output=True, text=True,
                       timeout=120, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert r.returncode == 0, r.stderr
    assert r.stdout == (f"SceneError {SCENE}:{_camera_line()}: error: camera '{CAMERA}' is 8192x8192 pixels "
                        "(--width/--height): OpenGL cannot allocate its 1024 MiB of framebuffers "
                        "(GL_OUT_OF_MEMORY; expected a smaller size) {}\n")
