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



def _save(fig, path: Path, mkdir: bool = False) -> None:
    """Write `fig` to `path` (PNG, 100 dpi) and close it; an OSError is OutputError (writing)."""
    import matplotlib.pyplot as plt
    try:
        with writing(path):
            if mkdir:
                path.parent.mkdir(parents=True, exist_ok=True)
            fig.savefig(path, dpi=100)
    finally:
        plt.close(fig)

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
        _save(fig, path)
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


def _sensor_points(log: dict, entity: str, mount: np.ndarray):
    """Per log row, the true scene-frame (R (rows,3,3), p (rows,3)) of a sensor mounted on the
    entity's root link, from the logged pose."""
    from uwscene.frames import quaternion_matrix
    q = np.column_stack([log[f"{entity}.q{a}"] for a in "xyzw"])
    R = np.array([quaternion_matrix(r) @ mount[:3, :3] for r in q])
    p = np.column_stack([log[f"{entity}.{a}"] for a in "xyz"])
    p = p + np.einsum("nij,j->ni", R @ mount[:3, :3].T, mount[:3, 3])
    return R, p


def sensor_series(log: dict, s, world_from_scene: np.ndarray, surface_z: float, gravity: float):
    """(measured, true) of a pressure sensor (depth, m: (rows,) each) or a DVL (bottom track in its
    frame, m/s: (rows, 3) each) from log.csv columns, for a sensor on its entity's root link
    (`s` a uwscene.sensors.Sensor). UWSim's 'pressure' is the sensor's scene-frame z: with its true
    x, y, world_from_scene (4,4) and the surface it becomes a depth; the realistic model's Pa
    through its datasheet's atmosphere and density. The DVL's truth is R^T (v + w x r), all from the
    logged scene-frame pose and velocities (a rotation of both frames leaves it unchanged)."""
    col = f"{s.vehicle}.sensor.{s.name}"
    R, p = _sensor_points(log, s.vehicle, s.mount)
    if s.kind == "pressure":
        world_z = p @ world_from_scene[2, :3] + world_from_scene[2, 3]
        if s.model == "realistic":
            depth = (log[f"{col}.pressure"] - s.ds.atmosphere_pa) / (s.ds.water_density * gravity)
        else:
            ps = np.column_stack((p[:, :2], log[f"{col}.pressure"]))
            depth = surface_z - (ps @ world_from_scene[2, :3] + world_from_scene[2, 3])
        return depth, surface_z - world_z
    v = np.column_stack([log[f"{s.vehicle}.v{a}"] for a in "xyz"])
    w = np.column_stack([log[f"{s.vehicle}.w{a}"] for a in "xyz"])
    origin = np.column_stack([log[f"{s.vehicle}.{a}"] for a in "xyz"])
    true = np.einsum("nji,nj->ni", R, v + np.cross(w, p - origin))
    return np.column_stack([log[f"{col}.v{a}"] for a in "xyz"]), true


def write_sensor_plots(csv_path: str | Path, plots_dir: str | Path, sensors: Sequence, layouts: Sequence[EntityLayout],
                       world_from_scene: np.ndarray, surface_z: float, gravity: float) -> list[Path]:
    """E_S_depth.png (depth from each pressure sensor and the sensor's true depth) and
    E_S_velocity.png (each DVL's bottom track and the true velocity of its point, its frame), for
    the sensors on an entity's root link (sensor_series). Returns the files written."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = read_log(csv_path)
    t = log["t"]
    roots = {lay.name: lay.root_link for lay in layouts}
    out = Path(plots_dir)
    written = []
    for s in sensors:
        if s.kind not in ("pressure", "dvl") or roots.get(s.vehicle) != s.link:
            continue
        measured, true = sensor_series(log, s, world_from_scene, surface_z, gravity)
        fig, ax = plt.subplots(figsize=(8, 4))
        if s.kind == "pressure":
            ax.plot(t, true, color="0.3", linewidth=3, alpha=0.5, label="true depth")
            ax.plot(t, measured, color="tab:blue", label=f"from {s.name} ({s.model})")
            name, ylabel, title = f"{s.vehicle}_{s.name}_depth.png", "depth (m)", \
                f"{s.vehicle}: depth from pressure sensor '{s.name}' and true depth"
        else:
            for k, (a, c) in enumerate(zip("xyz", ("tab:blue", "tab:green", "tab:red"))):
                ax.plot(t, true[:, k], color=c, linewidth=3, alpha=0.35, label=f"true v{a}")
                ax.plot(t, measured[:, k], color=c, linewidth=1, label=f"{s.name} v{a}")
            name, ylabel, title = f"{s.vehicle}_{s.name}_velocity.png", "velocity (m/s, sensor frame)", \
                f"{s.vehicle}: DVL '{s.name}' bottom track and true velocity of its point"
        ax.set_xlabel("t (s)")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        path = out / name
        _save(fig, path, mkdir=True)
        written.append(path)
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


# --------------------------------------------------------------------------------------------
# A sweep's success rate against each swept parameter (OUTDIR/plots/success_vs_KEY.png)
# --------------------------------------------------------------------------------------------
WILSON_Z = 1.959963984540054      # the standard normal's 97.5 % quantile: a 95 % interval
MAX_DISCRETE = 10                 # more distinct values than this: deciles


def wilson_interval(successes: int, n: int, z: float = WILSON_Z) -> tuple[float, float]:
    """Wilson score interval (lo, hi) of a binomial proportion successes / n; (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return float(max(0.0, centre - half)), float(min(1.0, centre + half))


def success_bins(values: Sequence, successes: Sequence[bool]) -> list[dict]:
    """Success rate per value of a parameter (at most MAX_DISCRETE distinct values, in sorted
    order) or per decile of it (continuous values): [{label, lo, hi (the bin's value range),
    n, successes, rate, ci_lo, ci_hi}] with the Wilson 95 % interval."""
    ok = np.asarray(successes, dtype=bool)
    labels = [",".join(f"{x:g}" for x in v) if isinstance(v, (tuple, list)) else v for v in values]
    distinct = sorted(set(labels), key=lambda x: (isinstance(x, str), x))
    if len(distinct) <= MAX_DISCRETE or any(isinstance(x, str) for x in distinct):
        groups = [(f"{d:g}" if not isinstance(d, str) else d, d, d,
                   np.array([lab == d for lab in labels])) for d in distinct]
    else:
        x = np.asarray(values, dtype=float)
        edges = np.quantile(x, np.linspace(0.0, 1.0, 11))
        idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, 9)
        groups = [(f"{edges[b]:.4g}-{edges[b + 1]:.4g}", float(edges[b]), float(edges[b + 1]), idx == b)
                  for b in range(10) if (idx == b).any()]
    out = []
    for label, lo, hi, mask in groups:
        n, k = int(mask.sum()), int(ok[mask].sum())
        ci = wilson_interval(k, n)
        out.append({"label": label, "lo": lo, "hi": hi, "n": n, "successes": k, "rate": k / n,
                    "ci_lo": ci[0], "ci_hi": ci[1]})
    return out


def write_success_plots(rows: Sequence[tuple[dict, bool]], keys: Sequence[str],
                        plots_dir: str | Path) -> list[Path]:
    """For each swept key, success_vs_KEY.png: the success rate of `rows` ((params, success)
    per run) per value or decile of that key, with Wilson 95 % intervals. Returns the files."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(plots_dir)
    with writing(out):
        out.mkdir(parents=True, exist_ok=True)
    written = []
    ok = [bool(s) for _, s in rows]
    for key in keys:
        bins = success_bins([p[key] for p, _ in rows], ok)
        rate = np.array([b["rate"] for b in bins])
        err = np.array([[b["rate"] - b["ci_lo"] for b in bins], [b["ci_hi"] - b["rate"] for b in bins]])
        fig, ax = plt.subplots(figsize=(8, 4))
        pos = np.arange(len(bins))
        ax.errorbar(pos, rate, yerr=err, fmt="o", capsize=4, color="tab:blue")
        ax.set_xticks(pos, [f"{b['label']}\n(n={b['n']})" for b in bins], fontsize=7)
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel(key)
        ax.set_ylabel("success rate")
        ax.set_title(f"success rate vs {key} (Wilson 95 % interval)")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        path = out / f"success_vs_{key.replace('/', '_')}.png"
        _save(fig, path)
        written.append(path)
    return written
