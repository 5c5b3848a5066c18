"""The Python API as a user first meets it: the README's tour step 5 run exactly as written, and
Simulation.set_current's contract (a repeated identical call keeps the Gauss-Markov process
running; new parameters restart it at the new mean)."""
from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np

from uwscene.record import read_log
from uwscene.scenario import CurrentModel, CurrentSpec
from uwscene.simulation import Simulation, load_run_inputs

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SCENARIO = ROOT / "examples" / "waypoints.scenario.xml"
# The README's scenario runs 60 s at 1 kHz (about 90 s of wall time here). The copy the test runs
# ends just after the example's 20 s switch, at a physics rate the hovering g500 tolerates, so the
# example's code is run unchanged in about a second.
README_DURATION_S = 20.5
README_PHYSICS_RATE = 200
CONTROL_RATE = 100                    # the scenario's controlRate (Hz)
SWITCH_S = 20.0                       # the example switches the current on after this time
SETPOINT = (4.0, 6.5, -11.0)          # the example's position setpoint (x y z)
APPROACH_MIN_FRAC = 0.5               # of the initial distance to SETPOINT covered by 20 s

# set_current: the current is advanced once per control tick, so the physics rate does not
# matter to it; 100 Hz makes each tick about 0.2 ms.
API_PHYSICS_RATE = 100.0
GM_MEAN = (0.1, -0.05, 0.0)
GM_TAU_S = 1.0
GM_SIGMA = 0.03
GM_TICKS = 10_000                     # 100 s = 100 tau: std estimate within about 7 % (1 sd)
GM_STD_TOL_REL = 0.2                  # a restart on every call leaves std ~ 0.14 sigma here


def readme_step5_code() -> str:
    """The python block of README.md's tour step 5, verbatim."""
    text = README.read_text()
    start = text.index("**5. Drive it from Python**")
    block = re.search(r"```python\n(.*?)```", text[start:], re.S)
    assert block is not None, "README step 5 has no ```python block"
    return block.group(1)


def test_readme_step5_example_runs_as_written(tmp_path, monkeypatch):
    """The example's own text, against a shortened copy of its scenario, from a folder laid
    out like the repository (the example names paths relative to the repository root)."""
    scenario = SCENARIO.read_text()
    short = scenario.replace('duration="60"', f'duration="{README_DURATION_S}"') \
                    .replace('physicsRate="1000"', f'physicsRate="{README_PHYSICS_RATE}"')
    assert short.count(f'duration="{README_DURATION_S}"') == 1 and \
        short.count(f'physicsRate="{README_PHYSICS_RATE}"') == 1, "waypoints.scenario.xml changed: update this test"
    (tmp_path / "examples").mkdir()
    (tmp_path / "examples" / SCENARIO.name).write_text(short)
    for d in ("scenes", "robots"):     # what the scenario names with ../
        (tmp_path / d).symlink_to(ROOT / d, target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    code = readme_step5_code()
    ns: dict = {}
    exec(compile(code, f"{README} (tour step 5)", "exec"), ns)

    sim = ns["sim"]
    assert abs(sim.time - README_DURATION_S) < 1.0 / README_PHYSICS_RATE
    # the current was switched once, at 20 s, and has been running since
    spec = sim.current.spec
    assert (spec.mean, spec.tau, spec.sigma) == ((0.1, 0.0, 0.0), 20.0, 0.03)
    # ...so its value is that of a process started then and advanced once per later tick (a
    # restart on every tick would leave one tick's worth of noise around the mean instead)
    ticks = round(README_DURATION_S * CONTROL_RATE)          # the last one ends the loop
    switch = round(SWITCH_S * CONTROL_RATE) + 1               # the first tick with time > 20 s
    ref = CurrentModel(spec, seed=sim.scenario.seed)
    for _ in range(ticks - switch):
        ref.advance(1.0 / CONTROL_RATE)
    np.testing.assert_array_equal(sim.current.value, ref.value)
    log = read_log(tmp_path / "out" / "mine" / "log.csv")
    assert len(log["t"]) == round(README_DURATION_S * 30) + 1        # logRate 30, row 0 included
    for axis, v in zip("xyz", SETPOINT):
        assert np.all(log[f"g500.sp.{axis}"] == v), axis
    pos = np.column_stack([log[f"g500.{a}"] for a in "xyz"])
    d = np.linalg.norm(pos - SETPOINT, axis=1)
    assert d[-1] < (1 - APPROACH_MIN_FRAC) * d[0], f"distance to the setpoint {d[0]:.2f} -> {d[-1]:.2f} m"


def _api_sim(duration_s: float) -> Simulation:
    scenario, scene, robots, res = load_run_inputs(SCENARIO, duration=duration_s)
    assert scenario.current.tau is None      # constant: the generator has drawn nothing yet
    return Simulation(replace(scenario, physics_rate=API_PHYSICS_RATE), scene, robots, resolver=res)


def test_repeated_set_current_keeps_the_gauss_markov_process_running():
    """Calling set_current with the same parameters on every tick is the process itself: the
    exact sequence of a CurrentModel left alone, with std sigma; new parameters restart it."""
    dt = 1.0 / 100                           # the scenario's controlRate
    with _api_sim(GM_TICKS * dt + 1.0) as sim:
        ref = CurrentModel(CurrentSpec(GM_MEAN, GM_TAU_S, GM_SIGMA), seed=sim.scenario.seed)
        got, want = [], []
        for _ in range(GM_TICKS):
            before = sim.current.value.copy()
            sim.set_current(*GM_MEAN, tau=GM_TAU_S, sigma=GM_SIGMA)
            if got:                          # a repeat leaves the running value alone
                assert np.array_equal(sim.current.value, before)
            sim.step()
            got.append(sim.current.value.copy())
            want.append(ref.advance(dt).copy())
        got = np.array(got)
        np.testing.assert_array_equal(got, np.array(want))
        std = got.std(axis=0) / GM_SIGMA
        assert np.all(np.abs(std - 1.0) < GM_STD_TOL_REL), f"std / sigma per axis: {std}"

        # new parameters (here only sigma) restart the process at its mean
        sim.set_current(*GM_MEAN, tau=GM_TAU_S, sigma=2 * GM_SIGMA)
        assert sim.current.value.tolist() == list(GM_MEAN)
        # a constant current is the mean, tick after tick
        sim.set_current(0.0, 0.2, 0.0)
        for _ in range(3):
            sim.step()
            sim.set_current(0.0, 0.2, 0.0)
            assert sim.current.value.tolist() == [0.0, 0.2, 0.0]
