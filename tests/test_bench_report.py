"""benchmarks/report.py, the generator behind `make bench`: fed canned benchmark outputs, it must
parse their last lines, render the README's Speed table and RESULTS.md's block from them (every
figure from a last line, goals judged), and replace only what lies between the markers.
No benchmark runs here."""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("bench_report", ROOT / "benchmarks" / "report.py")
report = importlib.util.module_from_spec(spec)
sys.modules[spec.name] = report          # dataclasses look their module up while the class is made
spec.loader.exec_module(report)

LAST_LINES = {
    "bench_sync": "bench_sync: sync_s=0.252 xacro_cli_s=0.176 ratio=1.43",
    "bench_physics": "bench_physics: full_over_bare=1.35 control_over_bare=1.34 control_minus_full=-0.01 "
                     "rtf=24.5 control_rtf=24.7 bare_us=30.3 full_us=40.9 control_us=40.4",
    "bench_control": "bench_control: tick_us=4.7 baseline_us=97.2 speedup=20.68 per_physics_step_us=0.47",
    "bench_run": "bench_run: rtf=15.03 rtf_cpu=15.04 rtf_no_records=17.75 rtf_visual_mesh=13.41 dart_rtf=21.93 "
                 "loop_over_dart=1.46 record_ms_per_row=0.339 process_rtf=7.61 process_s=5.26",
    "bench_render": "bench_render: fps_640=129.1 fps_160=423.0 pyrender_fps=20.3 ratio_vs_pyrender=6.36 "
                    "fps_640_moving=58.2 fps_160_moving=251.0",
    "bench_sweep": "bench_sweep: sequential_s=5.33 ray_s=3.25 speedup=1.64 ray_cold_s=4.59 ray_init_s=4.55 "
                   "runs=4 workers=2 duration_s=5 local_cli_s=31.40 ray_cli_s=22.10 cli_speedup=1.42 "
                   "cli_runs=4 cli_duration_s=40",
    "bench_live": "bench_live: plain_rtf=3.5 live_rtf=3.43 live_cost=0.02 client_rtf=2.9 client_rtf_cpu=3.1 "
                  "stalled_rtf=3.4 stalled_slowdown=0.0087 stalled_rss_mb=6.2 live_rss_mb=1.9 client_msgs=3000 "
                  "repeats=7 duration_s=8",
}
ENV = {"cpu": "AMD EPYC", "cores": 2, "os": "Debian GNU/Linux 12 (bookworm)", "python": "3.11.2",
       "gl": "4.5 (Core Profile) Mesa 22.3.6 / llvmpipe", "versions": {"numpy": "2.4.6", "dartpy": "6.20.0"}}


def canned_results(busy_bench: str | None = None) -> dict:
    benches = {}
    for k, (name, line) in enumerate(LAST_LINES.items()):
        output = f"some progress line\nfps 123 of something\n{line}\n\n"
        last, values = report.parse_last_line(name, output)
        load = [1.7, 1.0, 0.5] if name == busy_bench else [0.2, 0.3, 0.4]
        benches[name] = {"started": f"2026-12-18 10:0{k} UTC", "load_before": load, "load_after": [0.6, 0.5, 0.4],
                         "wall_s": 30.0 + k, "line": last, "values": values}
    return {"environment": ENV, "commit": "abc1234", "benchmarks": benches}


def _table_rows(table: str) -> dict[str, list[str]]:
    rows = [ln for ln in table.splitlines() if ln.startswith("| ") and not ln.startswith("| benchmark")]
    return {cells[0]: cells[1:] for cells in ([c.strip() for c in ln.strip("|").split("|")] for ln in rows)}


def test_last_line_parses_to_numbers():
    line, values = report.parse_last_line("bench_render", "x\n" + LAST_LINES["bench_render"] + "\n")
    assert line == LAST_LINES["bench_render"]
    assert values == {"fps_640": 129.1, "fps_160": 423.0, "pyrender_fps": 20.3, "ratio_vs_pyrender": 6.36,
                      "fps_640_moving": 58.2, "fps_160_moving": 251.0}


@pytest.mark.parametrize("output", ["", "no figures here\n", "bench_run: rtf=1.0\n",
                                    "bench_render: fps_640=1 trailing words\n"])
def test_a_malformed_last_line_is_refused(output):
    with pytest.raises(report.ReportError, match="bench_render: the last line is not"):
        report.parse_last_line("bench_render", output)


def test_speed_table_figures_come_from_the_last_lines():
    rows = _table_rows(report.render_table(canned_results()))
    assert len(rows) == len(report.ROWS)
    render_640 = rows["`bench_render`: 640x480 eye-in-hand frames (fog, attenuation, shader noise, silt, read back), "
                      "poses held"]
    assert render_640 == ["129 FPS", "pyrender OffscreenRenderer (OSMesa), same meshes and camera: 20.3 FPS",
                          "6.4x", ">= 60 FPS: met; >= 3x pyrender: met"]
    moving = rows["640x480 as `run --frames` renders: link poses and camera move every frame"]
    assert moving == ["58 FPS", "poses held: 129 FPS", "-", ">= 60 FPS: **not met**"]
    assert rows["160x120, poses and camera moving every frame"][-1] == ">= 250 FPS: met"
    process = rows["the whole `uwscene run` process of that demo (imports, world build, numba cache, close, plots)"]
    assert process[:2] == ["7.6x real time", "its stepping loop: 15.0x"]
    cli = rows["`uwscene sweep` as a user runs it: 4 runs of the full 40 s demo, whole process (Ray start-up, "
               "cold workers)"]
    assert cli == ["`--workers 2`: 22.1 s", "`--backend local`: 31.4 s", "speedup 1.42", "-"]
    assert rows["`bench_sync`: `uwscene sync` of a 10-entity scene, whole process"][-1] == "< 1 s: met"
    live = rows["a viewer that subscribes to every topic, then stops reading"]
    assert live == ["3.40x, peak RSS +6 MB", "no viewer: 3.43x", "slowdown 0.9%", "<= 5 %: met"]
    assert rows["a viewer receiving every topic, images included"][-1] == ">= 8x real time: **not met**"


def test_table_header_names_machine_date_and_load():
    table = report.render_table(canned_results())
    head = table.splitlines()[0]
    for part in ("AMD EPYC (2 cores)", "Debian GNU/Linux 12 (bookworm)", "Python 3.11.2",
                 "2026-12-18 10:00 UTC to 2026-12-18 10:06 UTC", "load average 0.20 before, 0.60 after",
                 "commit abc1234"):
        assert part in head
    assert "under load" not in head
    busy = report.render_table(canned_results(busy_bench="bench_render")).splitlines()[0]
    assert "**Measured under load** (bench_render: 1-minute load above 0.5 per core" in busy


def test_missing_key_shows_na_not_a_guess():
    res = canned_results()
    res["benchmarks"]["bench_render"]["values"].pop("fps_160_moving")
    rows = _table_rows(report.render_table(res))
    assert rows["160x120, poses and camera moving every frame"] == ["n/a", "poses held: 423 FPS", "-",
                                                                     ">= 250 FPS: n/a"]


def test_results_block_quotes_every_last_line_and_the_environment():
    block = report.render_block(canned_results())
    code = block.split("```")[1].strip().splitlines()
    assert code == list(LAST_LINES.values())
    assert "- Machine: AMD EPYC, 2 cores, Debian GNU/Linux 12 (bookworm); GL: 4.5 (Core Profile) Mesa 22.3.6 / " \
           "llvmpipe." in block
    assert "- Python 3.11.2; numpy 2.4.6, dartpy 6.20.0." in block
    assert "| bench_render | 2026-12-18 10:04 UTC | 0.20 / 0.30 / 0.40 | 0.60 / 0.50 / 0.40 | 34 |" in block


def test_replace_block_keeps_the_text_around_the_markers():
    text = f"intro\n{report.BEGIN}\nold table\n{report.END}\noutro\n"
    assert report.replace_block(text, "new\n", "R") == f"intro\n{report.BEGIN}\nnew\n{report.END}\noutro\n"
    for bad in ("no markers", f"{report.END}\n{report.BEGIN}", f"{report.BEGIN}{report.END}{report.BEGIN}{report.END}"):
        with pytest.raises(report.ReportError, match="R: needs exactly one"):
            report.replace_block(bad, "x", "R")


def test_project_files_carry_the_markers():
    for path in (report.README, report.RESULTS_MD):
        text = path.read_text()
        assert text.count(report.BEGIN) == 1 and text.count(report.END) == 1, path
    assert "## Speed" in report.README.read_text().split(report.BEGIN)[0]


def _files(tmp_path: Path) -> tuple[Path, Path, Path]:
    readme, results_md, results_json = tmp_path / "README.md", tmp_path / "RESULTS.md", tmp_path / "results.json"
    readme.write_text(f"# x\n## Speed\n\nprose\n\n{report.BEGIN}\nstale\n{report.END}\n\n## Citing\n")
    results_md.write_text(f"# R\n{report.BEGIN}\n{report.END}\nanalysis quoting `fps_640_moving`\n")
    results_json.write_text(json.dumps(canned_results()))
    return readme, results_md, results_json


def _write(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "benchmarks" / "report.py"), "write", *map(str, args)],
                          capture_output=True, text=True, timeout=60)


def test_write_regenerates_the_speed_table(tmp_path):
    readme, results_md, results_json = _files(tmp_path)
    r = _write("--results-json", results_json, "--results-md", results_md, "--readme", readme)
    assert r.returncode == 0, r.stderr
    res = canned_results()
    assert readme.read_text() == (f"# x\n## Speed\n\nprose\n\n{report.BEGIN}\n{report.render_table(res)}\n"
                                  f"{report.END}\n\n## Citing\n")
    assert results_md.read_text() == (f"# R\n{report.BEGIN}\n{report.render_block(res)}\n{report.END}\n"
                                      "analysis quoting `fps_640_moving`\n")


def test_write_with_a_marker_missing_writes_nothing(tmp_path):
    readme, results_md, results_json = _files(tmp_path)
    readme.write_text("# no markers\n")
    before = results_md.read_text()
    r = _write("--results-json", results_json, "--results-md", results_md, "--readme", readme)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("report.py: error: ") and "Traceback" not in r.stderr
    assert results_md.read_text() == before and readme.read_text() == "# no markers\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["README.md", "RESULTS.md", "results.json"]


def test_write_from_a_broken_results_file_is_one_line(tmp_path):
    readme, results_md, results_json = _files(tmp_path)
    results_json.write_text("{not json")
    r = _write("--results-json", results_json, "--results-md", results_md, "--readme", readme)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not a results file" in r.stderr
