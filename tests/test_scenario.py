"""Scenario XML parsing (file:line errors) and the Gauss-Markov current."""
from __future__ import annotations

import math

import numpy as np
import pytest

from uwscene.errors import Diagnostics, SceneError
from uwscene.scenario import (BodyCommand, CurrentCommand, CurrentModel, CurrentSpec, GainsCommand,
                              JointsCommand, ThrustersCommand, parse_scenario)

# Gauss-Markov statistics: 200k samples of a process with correlation time tau/dt = 100 steps
# have about 200k/(2*100) = 1000 independent samples: standard error of the mean sigma/31,
# of the variance ~ 4.5 % of sigma^2. The tolerances are 4 standard errors.
GM_SAMPLES = 200_000
TOL_GM_MEAN_SIGMAS = 0.15
TOL_GM_VAR_REL = 0.18
TOL_AUTOCORR = 0.03

GOOD = """<?xml version="1.0"?>
<scenario scene="s.xml" duration="40" physicsRate="1000" controlRate="100" logRate="30" seed="7">
  <vehicle name="g500" controller="cascaded" allocation="saturate" wrench_clamp="axis"/>
  <current x="0" y="0.1" z="0"/>
  <at iteration="0">
    <joints vehicle="g500" mode="position"><joint name="Slew" value="0"/><joint name="Elbow" value="M_PI_4"/></joints>
  </at>
  <at iteration="70">
    <body vehicle="g500" mode="position" x="5" y="7" z="-12" pitch="0" yaw="0"/>
  </at>
  <at time="20.0"><current x="0.2" y="0" z="0" tau="30" sigma="0.02"/></at>
  <at time="25.0"><gains vehicle="g500" axis="z" loop="position" p="120" i="5" d="100"/></at>
  <at time="1.0"><thrusters vehicle="g500"><thruster name="thr0" value="10"/></thrusters></at>
  <at iteration="820"><body vehicle="g500" mode="velocity" w="0.3"/></at>
  <at time="30"><body vehicle="g500" mode="depth" depth="-3"/></at>
  <at time="31"><body vehicle="g500" mode="position" axes="x y yaw" x="1"/></at>
</scenario>
"""


def write(tmp_path, text, name="sc.xml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_parse_full_scenario(tmp_path):
    sc = parse_scenario(write(tmp_path, GOOD))
    assert sc.scene == tmp_path / "s.xml"
    assert (sc.duration, sc.physics_rate, sc.control_rate, sc.log_rate, sc.seed) == (40, 1000, 100, 30, 7)
    assert sc.vehicles[0].controller == "cascaded" and sc.vehicles[0].allocation == "saturate"
    assert sc.vehicles[0].wrench_clamp == "axis"
    assert sc.current == CurrentSpec((0.0, 0.1, 0.0), None, None, 4)
    times = [a.time for a in sc.timeline]
    assert times == sorted(times)
    by_line = {c.line: c for a in sc.timeline for c in a.commands}
    j = next(c for c in by_line.values() if isinstance(c, JointsCommand))
    assert j.values == {"Slew": 0.0, "Elbow": math.pi / 4}
    b70 = next(a for a in sc.timeline if a.iteration == 70).commands[0]
    assert isinstance(b70, BodyCommand) and b70.values == {"x": 5, "y": 7, "z": -12, "pitch": 0, "yaw": 0}
    assert next(a for a in sc.timeline if a.iteration == 70).time == pytest.approx(70 / 30)
    v = next(a for a in sc.timeline if a.iteration == 820).commands[0]
    assert v.mode == "velocity" and v.values == {"z": 0.3}
    cur = next(c for a in sc.timeline for c in a.commands if isinstance(c, CurrentCommand))
    assert cur.current.tau == 30 and cur.current.sigma == 0.02
    g = next(c for a in sc.timeline for c in a.commands if isinstance(c, GainsCommand))
    assert (g.target, g.loop, g.p, g.i, g.d) == ("z", "position", 120, 5, 100)
    t = next(c for a in sc.timeline for c in a.commands if isinstance(c, ThrustersCommand))
    assert t.values == {"thr0": 10}
    d = next(a for a in sc.timeline if a.time == 30).commands[0]
    assert d.mode == "depth" and d.values == {"z": -3}
    h = next(a for a in sc.timeline if a.time == 31).commands[0]
    assert h.values == {"x": 1} and h.hold == ("y", "yaw")
    assert sc.key_iterations[:2] == (0, 30)


def test_vehicle_defaults_to_freefloatings_allocation_law(tmp_path):
    sc = parse_scenario(write(tmp_path, '<scenario scene="s.xml"><vehicle name="g"/></scenario>'))
    assert (sc.vehicles[0].allocation, sc.vehicles[0].wrench_clamp) == ("scale", "none")


BAD = [
    ('<scenario scene="s.xml" physicsRate="-1"/>', 1, "physicsRate=-1 must be a positive"),
    ('<scenario scene="s.xml" logRate="2000"/>', 1, "exceeds physicsRate"),
    ('<scenario scene="s.xml" speed="2"/>', 1, "valid: scene, duration"),
    ('<scenario/>', 1, "needs the attribute scene="),
    ('<scene/>', 1, "expected <scenario>"),
    ('<scenario scene="s.xml">\n<at>\n<current/></at></scenario>', 2, "exactly one of iteration= or time="),
    ('<scenario scene="s.xml">\n<at iteration="1" time="2"/></scenario>', 2, "exactly one of iteration= or time="),
    ('<scenario scene="s.xml">\n<at iteration="-3"/></scenario>', 2, "iteration=-3 must be >= 0"),
    ('<scenario scene="s.xml">\n<at time="1">\n<fly/></at></scenario>', 3, "valid: body, joints, thrusters"),
    ('<scenario scene="s.xml">\n<at time="1">\n<body vehicle="g" mode="hover" x="1"/></at></scenario>', 3,
     "valid: position, velocity, effort, depth"),
    # the controller's "thruster" mode is a <thrusters> command, not a <body mode=>
    ('<scenario scene="s.xml">\n<at time="1">\n<body vehicle="g" mode="thruster"/></at></scenario>', 3,
     "valid: position, velocity, effort, depth"),
    ('<scenario scene="s.xml">\n<at time="1">\n<body vehicle="g" mode="velocity" x="1"/></at></scenario>', 3,
     "no attribute 'x'"),
    ('<scenario scene="s.xml">\n<at time="1">\n<body vehicle="g" mode="position" axes="x q" x="1"/></at></scenario>',
     3, "axes= names 'q'"),
    ('<scenario scene="s.xml">\n<at time="1">\n<joints vehicle="g" mode="position"/></at></scenario>', 3,
     "at least one <joint"),
    ('<scenario scene="s.xml">\n<at time="1">\n<joints vehicle="g" mode="position">\n<joint name="a"/>'
     '</joints></at></scenario>', 4, "needs value="),
    ('<scenario scene="s.xml">\n<current x="0" tau="3"/></scenario>', 2, "both tau= and sigma="),
    ('<scenario scene="s.xml">\n<current x="nan"/></scenario>', 2, ""),
    ('<scenario scene="s.xml">\n<vehicle name="g" controller="fuzzy"/></scenario>', 2, "valid: parallel, cascaded"),
    ('<scenario scene="s.xml">\n<vehicle name="g" gains="missing.yaml"/></scenario>', 2, "does not exist"),
    ('<scenario scene="s.xml">\n<vehicle name="g" wrench_clamp="soft"/></scenario>', 2, "valid: none, axis"),
    ('<scenario scene="s.xml">\n<at time="1">\n<gains vehicle="g" axis="z" p="-1"/></at></scenario>', 3,
     "gains must be >= 0"),
    ('<scenario scene="s.xml">\n<at time="1">\n<gains vehicle="g" axis="w" p="1"/></at></scenario>', 3,
     "valid: x, y, z, roll, pitch, yaw"),
]


@pytest.mark.parametrize("text,line,msg", BAD)
def test_bad_scenarios_name_file_and_line(tmp_path, text, line, msg):
    p = write(tmp_path, text)
    with pytest.raises(SceneError) as ei:
        parse_scenario(p)
    assert ei.value.file == str(p) and ei.value.line == line
    assert msg in ei.value.message
    assert str(ei.value).startswith(f"{p}:{line}: error: ")


def test_at_after_the_end_warns(tmp_path):
    diag = Diagnostics()
    parse_scenario(write(tmp_path, '<scenario scene="s.xml" duration="5">\n<at time="9"/></scenario>'), diag)
    assert len(diag.warnings) == 1 and ":2: warning:" in diag.warnings[0]


def test_constant_current_stays_constant():
    m = CurrentModel(CurrentSpec((0.1, -0.2, 0.0)), seed=3)
    for _ in range(10):
        v = m.advance(0.01)
    assert v.tolist() == [0.1, -0.2, 0.0]


def test_gauss_markov_keeps_its_mean_and_variance():
    """Unlike uuv_simulator's recursion (which decays to 0), the exact discretisation is
    stationary: mean mu, standard deviation sigma, autocorrelation exp(-lag dt / tau)."""
    mu, tau, sigma, dt = np.array([0.3, -0.1, 0.05]), 1.0, 0.02, 0.01
    m = CurrentModel(CurrentSpec(tuple(mu), tau, sigma), seed=11)
    x = np.array([m.advance(dt) for _ in range(GM_SAMPLES)])
    assert np.all(np.abs(x.mean(axis=0) - mu) < TOL_GM_MEAN_SIGMAS * sigma)
    assert np.all(np.abs(x.var(axis=0) / sigma ** 2 - 1.0) < TOL_GM_VAR_REL)
    lag = int(tau / dt)
    d = x - mu
    rho = (d[:-lag] * d[lag:]).mean(axis=0) / d.var(axis=0)
    assert np.all(np.abs(rho - math.exp(-1.0)) < TOL_AUTOCORR * 3)
    # the second half has the same statistics as the first: no decay
    half = GM_SAMPLES // 2
    assert np.all(np.abs(x[half:].mean(axis=0) - mu) < TOL_GM_MEAN_SIGMAS * sigma * 1.5)


def test_gauss_markov_is_seeded_and_exact_at_coarse_steps():
    spec = CurrentSpec((0.0, 0.1, 0.0), 5.0, 0.03)
    assert np.array_equal(CurrentModel(spec, seed=4).advance(0.01), CurrentModel(spec, seed=4).advance(0.01))
    assert not np.array_equal(CurrentModel(spec, seed=5).advance(0.01), CurrentModel(spec, seed=4).advance(0.01))
    # a step of tau/50 or of 2 tau: the same stationary standard deviation (exact discretisation;
    # an Euler step x += -x dt/tau + ... would be off by sqrt(dt/tau)-order terms at coarse dt)
    for dt in (0.1, 10.0):
        m = CurrentModel(spec, seed=1)
        x = np.array([m.advance(dt) for _ in range(40_000)])
        assert abs(x[:, 1].std() / 0.03 - 1.0) < TOL_GM_VAR_REL / 2
        assert abs(x[:, 1].mean() - 0.1) < TOL_GM_MEAN_SIGMAS * 0.03
