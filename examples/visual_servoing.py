#!/usr/bin/env python3
"""Image-based visual servoing closed through the Python API: `sim.on_image` + uwscene.servo.

What scenes/visual_servoing.scenario.xml's `<servo>` does, written out as a user would: the
scenario is loaded with its `<servo>` taken out, and a callback on the down-looking camera
(10 Hz) detects the ArUco marker, runs the IBVS law and sets the body velocity setpoints of the
g500's controllable axes (x y z pitch yaw; roll is not one). A frame without the marker sets
the zero twist (hold). With --turbid the fog is 10 times denser.

    .venv/bin/python examples/visual_servoing.py [OUTDIR [SECONDS]] [--turbid]
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from uwscene.camera import scene_cameras
from uwscene.conventions import AXES, VELOCITY_KEYS
from uwscene.servo import OPTICAL_FROM_CAMERA, IBVSController
from uwscene.simulation import Simulation, load_run_inputs

SCENARIO = Path(__file__).resolve().parents[1] / "scenes" / "visual_servoing.scenario.xml"


def main(outdir: str | None = None, duration: float | None = None, turbid: bool = False) -> list:
    """Run the servoing; returns [(t, error_px or NaN)] per camera frame."""
    scenario, scene, robots, res = load_run_inputs(SCENARIO, duration=duration)
    spec = scenario.servo                                  # its gain, goal depth, marker ...
    scenario = dataclasses.replace(scenario, servo=None)   # ... but this script closes the loop
    if turbid:
        oc = scene.ocean
        scene = dataclasses.replace(scene, ocean=dataclasses.replace(
            oc, fog=dataclasses.replace(oc.fog, density=10 * oc.fog.density)))
    history = []
    with Simulation(scenario, scene, robots, outdir=outdir, resolver=res) as sim:
        axes = sim.controller(spec.vehicle).body_axes
        ibvs = IBVSController(sim.camera_info(spec.vehicle, spec.camera).K, axes, spec)
        # down_cam hangs from base_link, the root: its optical frame is fixed in the body
        mount = scene_cameras(scene, robots)[spec.camera].local @ OPTICAL_FROM_CAMERA
        keys = {VELOCITY_KEYS[AXES.index(a)]: AXES.index(a) for a in axes}

        def on_image(sim, t, image):
            step = ibvs.step(image, mount)
            sim.set_body_setpoint(spec.vehicle, "velocity", **{k: float(step.twist[i]) for k, i in keys.items()})
            history.append((t, step.error_px))
            if len(history) % 20 == 1:
                p = sim.state(spec.vehicle).position
                print(f"t={t:5.1f} s  error {step.error_px:6.2f} px  detected {int(step.detected)}  "
                      f"g500 at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f})")

        sim.on_image(spec.vehicle, spec.camera, on_image)
        sim.run()
        print(f"{ibvs.frames} frames, {ibvs.lost} without the marker; "
              f"{sim.time / max(sim.wall_time, 1e-9):.1f}x real time")
    return history


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--turbid"]
    hist = main(args[0] if args and args[0] else None, float(args[1]) if len(args) > 1 else None, "--turbid" in sys.argv)
    sys.exit(0 if hist and hist[-1][1] < 5.0 else 1)
