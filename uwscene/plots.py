"""plots/*.png: the paper's figures 6 to 8 drawn from a run's log.csv (matplotlib, Agg).

The only module that imports matplotlib (tests/test_layers.py holds it), and only when
`write_plots` runs.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from uwscene.errors import writing
from uwscene.record import EntityLayout, read_log


def write_plots(csv_path: str | Path, plots_dir: str | Path, layouts: Sequence[EntityLayout],
                key_iterations: Sequence[int] = ()) -> list[Path]:
    """Per controlled vehicle: E_position.png (fig. 6a), E_orientation_error.png (fig. 6b, deg),
    E_thruster_load.png (fig. 7, %), E_joints.png (fig. 8); with servoing columns,
    servo_error.png (`servo_error`); x axis in log iterations, key iterations as vertical dotted
    lines. Returns the files written."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = read_log(csv_path)
    it = log["iteration"]
    out = Path(plots_dir)
    with writing(out):
        out.mkdir(parents=True, exist_ok=True)
    written = []

    def finish(fig, ax, name, ylabel, title):
        for k in key_iterations:
            ax.axvline(k, color="0.4", linestyle=":", linewidth=1)
        ax.set_xlabel("iteration (log rate)")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        path = out / name
        try:
            with writing(path):
                fig.savefig(path, dpi=100)
        finally:
            plt.close(fig)
        written.append(path)

    for lay in layouts:
        if not lay.controlled and not lay.joints:
            continue
        n = lay.name
        if lay.controlled:
            fig, ax = plt.subplots(figsize=(8, 4))
            for a, c in zip(("x", "y", "z"), ("tab:blue", "tab:green", "tab:red")):
                ax.plot(it, log[f"{n}.{a}"], color=c, label=a)
                ax.plot(it, log[f"{n}.sp.{a}"], color=c, linestyle=":", label=f"{a} setpoint")
            finish(fig, ax, f"{n}_position.png", "position (m, scene frame)",
                   f"{n}: body position (plain) and setpoint (dotted)")
            fig, ax = plt.subplots(figsize=(8, 4))
            for a, c in zip(("roll", "pitch", "yaw"), ("magenta", "cyan", "gold")):
                err = log[f"{n}.err.{a}"]
                if np.isnan(err).all() and a == "roll":
                    # an uncontrollable roll has no error: show its angle from upright (the keel's work)
                    ax.plot(it, np.degrees(log[f"{n}.roll"]), color=c, linestyle="--",
                            label="roll (uncontrolled, measured)")
                else:
                    ax.plot(it, np.degrees(err), color=c, label=a)
            finish(fig, ax, f"{n}_orientation_error.png", "orientation error (deg)",
                   f"{n}: body orientation error")
            if lay.thrusters:
                fig, ax = plt.subplots(figsize=(8, 4))
                for tname in lay.thrusters:
                    ax.plot(it, log[f"{n}.thruster.{tname}.load"], label=tname)
                finish(fig, ax, f"{n}_thruster_load.png", "thruster load (%)", f"{n}: thruster load")
        if lay.joints:
            fig, ax = plt.subplots(figsize=(8, 4))
            colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
            for i, j in enumerate(lay.joints):
                c = colors[i % len(colors)]
                ax.plot(it, log[f"{n}.joint.{j}.pos"], color=c, label=j)
                ax.plot(it, log[f"{n}.joint.{j}.sp"], color=c, linestyle=":")
            finish(fig, ax, f"{n}_joints.png", "joint position (rad)",
                   f"{n}: joint positions (plain) and setpoints (dotted)")
    if "servo.error_px" in log:
        fig, ax = plt.subplots(figsize=(8, 4))
        servo_error(ax, it, log)
        finish(fig, ax, "servo_error.png", "mean corner error (px)", "visual servoing: feature error")
    return written


def servo_error(ax, it: np.ndarray, log: dict) -> None:
    """The servoing curve on `ax`: servo.error_px against iterations (gaps where the marker was
    not detected, those rows marked under the axis), the 5 px and 20 px levels of issue 13."""
    err = log["servo.error_px"]
    ax.plot(it, err, color="tab:blue", label="feature error")
    for level, style in ((5.0, "--"), (20.0, ":")):
        ax.axhline(level, color="tab:red", linestyle=style, linewidth=1, label=f"{level:g} px")
    lost = log["servo.detected"] == 0
    if lost.any():
        ax.plot(it[lost], np.zeros(int(lost.sum())), "|", color="black", label="marker not detected")
    ax.set_ylim(bottom=-1.0)
