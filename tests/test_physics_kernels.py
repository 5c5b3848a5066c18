"""The compiled step's kernels without DART: a one-joint chain built in the packed buffers by hand,
its buoyancy projected onto generalized forces, against the closed form; in a fresh interpreter
that must not import dartpy."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
TOL = 1e-12            # N, N m: closed form vs the compiled projection (a few roundings)

B = 100.0              # N, buoyancy of the child link (the root has none)
L = 0.5                # m, child CoB along its x axis
A = 1.0                # m, the joint 1 m along the root's x axis
THETA = 0.3            # rad, about the joint axis y
ROOT_Z = -5.0          # m, deep under the surface (z = 0): no fall-off

SCRIPT = f"""
import json, sys
import numpy as np
from uwscene.physics_kernels import FREE, REVOLUTE, world_buffers, world_step
fbuf, ibuf, v = world_buffers(2, 7, 1, 0)           # 2 bodies, 6 + 1 dofs, 1 entity
v.par[:], v.jtype[:], v.dof[:] = (-1, 0), (FREE, REVOLUTE), (0, 6)
v.Ro[:] = np.eye(3)
v.po[1] = ({A}, 0.0, 0.0)
v.ax[1] = (0.0, 1.0, 0.0)
v.cob[1] = ({L}, 0.0, 0.0)
v.buoy[1] = {B}
v.bounds[:] = 0.0, 1e4, 1e3                          # surface z, |p| and |v| limits
v.q[3:6] = (0.0, 0.0, {ROOT_Z})                      # FreeJoint: [rotation vector; position]
v.q[6] = {THETA}
bad = world_step(fbuf, ibuf, np.zeros(0), np.zeros(1, np.int64))   # no added mass
print(json.dumps({{"bad": int(bad), "gen0": v.gen0.tolist(), "gen": v.gen.tolist(),
                  "R1": v.R[1].tolist(), "p1": v.p[1].tolist(), "dartpy": "dartpy" in sys.modules}}))
"""


def test_buoyancy_projects_onto_a_one_joint_chain_without_dartpy():
    env = dict(os.environ, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env,
                         cwd=REPO, timeout=300)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.splitlines()[-1])
    assert got["dartpy"] is False and got["bad"] == -1
    c, s = math.cos(THETA), math.sin(THETA)
    # FK: the child is rotated by Ry(theta) about the joint at (A, 0, ROOT_Z)
    np.testing.assert_allclose(got["R1"], [[c, 0, s], [0, 1, 0], [-s, 0, c]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(got["p1"], [A, 0, ROOT_Z], rtol=0, atol=1e-15)
    # F = (0, 0, B) at the CoB (A + L cos, 0, ROOT_Z - L sin): about the joint's y axis
    # (r x F)_y = -r_x F_z = -L cos(theta) B; about the root origin -(A + L cos) B; force B up
    expect = [0.0, -(A + L * c) * B, 0.0, 0.0, 0.0, B, -L * c * B]
    np.testing.assert_allclose(got["gen0"], expect, rtol=0, atol=TOL)
    np.testing.assert_allclose(got["gen"], expect, rtol=0, atol=TOL)   # no inputs: gen = gen0
