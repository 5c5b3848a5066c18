#!/usr/bin/env python3
"""The paper's `main_control` node as a Python loop over uwscene's Simulation API.

A small mission executive: it reads the vehicle's true state every control tick, sends body
position setpoints one waypoint at a time (the next one when the vehicle is within REACHED_M of
the current one and nearly still), stows the arm, and halfway through turns the constant current
into a seeded Gauss-Markov one. The low-level PIDs and thruster allocation are uwscene's.

    .venv/bin/python examples/main_control.py [OUTDIR [SECONDS]]   # records in OUTDIR (default none)
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from uwscene.simulation import Simulation

HERE = Path(__file__).resolve().parent
# (x, y, z, yaw) in the scene frame: around the black box at (5, 7, -13.3), 2 m above it
WAYPOINTS = [(3.0, 6.5, -11.0, 0.0), (5.0, 5.5, -11.0, 1.57), (6.5, 7.0, -11.0, 3.14),
             (5.0, 8.5, -11.0, -1.57), (3.0, 7.0, -10.0, 0.0)]
REACHED_M = 0.15
STILL_MPS = 0.05
STOWED = {"Slew": 0.0, "Shoulder": 0.3, "Elbow": -1.0}


def main(outdir: str | None = None, duration: float | None = None) -> int:
    """Run the mission; returns how many waypoints were reached."""
    with Simulation.from_file(HERE / "waypoints.scenario.xml", outdir, duration=duration) as sim:
        sim.set_joint_setpoint("g500", "position", STOWED)
        goal = 0
        x, y, z, yaw = WAYPOINTS[goal]
        sim.set_body_setpoint("g500", "position", x=x, y=y, z=z, pitch=0.0, yaw=yaw)
        turbulent = False
        while sim.step():
            st = sim.state("g500")
            if not turbulent and sim.time >= 30.0:
                sim.set_current(0.05, 0.1, 0.0, tau=20.0, sigma=0.03)   # Gauss-Markov around the mean
                turbulent = True
            dist = float(np.linalg.norm(st.position - np.array(WAYPOINTS[goal][:3])))
            if dist < REACHED_M and float(np.linalg.norm(st.v_body)) < STILL_MPS:
                print(f"t={sim.time:6.2f} s  waypoint {goal} reached ({dist:.3f} m)")
                goal += 1
                if goal == len(WAYPOINTS):
                    break
                x, y, z, yaw = WAYPOINTS[goal]
                sim.set_body_setpoint("g500", "position", x=x, y=y, z=z, pitch=0.0, yaw=yaw)
        print(f"stopped at t={sim.time:.2f} s after {goal} of {len(WAYPOINTS)} waypoints; "
              f"{sim.wall_time:.1f} s of wall time ({sim.time / max(sim.wall_time, 1e-9):.1f}x real time)")
    return goal


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else None
    reached = main(out, float(sys.argv[2]) if len(sys.argv) > 2 else None)
    sys.exit(0 if reached == len(WAYPOINTS) else 1)
