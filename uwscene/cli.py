"""The `uwscene` command line: check, sync, run, render, sweep (docs/cli.md).

Exit codes: 0 ok; 2 bad input (usage, scene, scenario, URDF, gains) or an output that cannot be
written (`uwscene CMD: error: cannot write PATH: REASON`); 3 simulation failure; 130 interrupted.
Errors are ONE stderr line; warnings `FILE:LINE: warning: ...` as they come.
All argument handling is here: each `*_command(args, resolver, diag)` turns the parsed arguments
into a call of a typed domain function (sync.sync, simulation.run, render_osmesa.render_image,
sweep.sweep), whose module is imported only when that command runs, so `uwscene check` and
`uwscene sync` stay light (no dartpy, OpenGL, yourdfpy or trimesh).
"""
from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path
from typing import Sequence

from .conventions import ExitCode
from .errors import Diagnostics, OutputError, RendererUnavailable, SceneError, SimulationError

# subcommand -> (module, function) called as function(args, resolver, diag) -> int
DISPATCH = {name: ("uwscene.cli", f"{name}_command") for name in ("check", "sync", "run", "render", "sweep")}


class _UsageError(Exception):
    pass


class _Unavailable(Exception):
    """A command's module cannot be imported (an optional dependency is missing)."""


def _domain(module: str):
    """Import a command's domain module when the command runs (RendererUnavailable passes through:
    its message names the apt package)."""
    try:
        return importlib.import_module(module)
    except RendererUnavailable:
        raise
    except ImportError as e:
        raise _Unavailable(str(e)) from None


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line (exit 2) instead of usage + message."""

    def error(self, message: str):
        raise _UsageError(f"{self.prog}: error: {message} (see '{self.prog} --help')")


def _vec3(text: str) -> tuple[float, float, float]:
    import math
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        v = ()
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise argparse.ArgumentTypeError(f"'{text}' is not X,Y,Z (three finite numbers, m/s)")
    return v  # type: ignore[return-value]


def _positive(kind):
    def conv(text: str):
        try:
            v = kind(text)
        except ValueError:
            v = None
        if v is None or not 0 < v < float("inf"):
            raise argparse.ArgumentTypeError(f"'{text}' is not a positive {kind.__name__}")
        return v
    conv.__name__ = kind.__name__
    return conv


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = -1
    if v < 0:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer >= 0")
    return v


def _sweep_arg(name: str):
    """argparse type from one of uwscene.sweep's parsers (its ValueError -> a usage error)."""
    def conv(text: str):
        from . import sweep
        try:
            return getattr(sweep, name)(text)
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e)) from None
    conv.__name__ = name
    return conv


def _address(text: str) -> tuple[str, int]:
    from .live import parse_address
    try:
        return parse_address(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _factor(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = -1.0
    if not 0.0 <= v < float("inf"):
        raise argparse.ArgumentTypeError(f"'{text}' is not a factor >= 0 (0: unpaced)")
    return v


def _add_live_arguments(r) -> None:
    """`run`'s live view (uwscene.live) and pacing options."""
    g = r.add_argument_group("live view (Foxglove WebSocket, foxglove.sdk.v1)")
    g.add_argument("--live", action="store_true", help="serve the run's topics to Foxglove while it runs")
    g.add_argument("--live-address", type=_address, default=None, metavar="HOST:PORT",
                   help="where to listen (default 127.0.0.1:8765; port 0: a free port; a host other "
                        "than loopback exposes the run to the network)")
    g.add_argument("--live-wait", action="store_true", help="hold the run until a viewer subscribes")
    g.add_argument("--live-hold", action="store_true", help="keep serving the last state after the run, until Ctrl-C")
    g.add_argument("--live-control", action="store_true",
                   help="accept setpoints, gains and current from the viewer (README: the channels)")
    r.add_argument("--realtime", type=_factor, default=None, metavar="FACTOR",
                   help="pace to FACTOR x the wall clock (default 1 with --live, else 0: unpaced)")


def _run_live(args, simulation, options, resolver, diag):
    """`run --live ...`: uwscene.live.run_live (LiveError: one line, exit 2)."""
    live = _domain("uwscene.live")
    host, port = args.live_address or (live.DEFAULT_HOST, live.DEFAULT_PORT)
    try:
        return live.run_live(args.file, args.output, options, resolver, diag, host=host, port=port,
                             wait=args.live_wait, hold=args.live_hold, control=args.live_control)
    except live.LiveError as e:
        raise _LiveFailed(str(e)) from None


class _LiveFailed(Exception):
    pass


def build_parser() -> argparse.ArgumentParser:
    common = _Parser(add_help=False)
    common.add_argument("--data-path", action="append", default=[], metavar="DIR", type=Path,
                        help="extra data folder (repeatable); a UWSim root resolves data/scenes/...")
    common.add_argument("--package-path", action="append", default=[], metavar="DIR", type=Path,
                        help="ROS package root for package:// and $(find) (repeatable; "
                             "ROS_PACKAGE_PATH is searched after these)")
    common.add_argument("--strict", action="store_true", help="warnings become errors")

    p = _Parser(prog="uwscene", description="Dynamic simulation of underwater "
                "vehicle-manipulators from UWSim scene files.")
    from . import __version__
    p.add_argument("--version", action="version", version=f"uwscene {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    c = sub.add_parser("check", parents=[common], help="validate a scene and the robots it names")
    c.add_argument("scene", type=Path, metavar="SCENE")

    s = sub.add_parser("sync", parents=[common], help="write URDFs, spawn list, launch and world files")
    s.add_argument("scene", type=Path, metavar="SCENE|LAUNCH")
    s.add_argument("-o", "--output", type=Path, required=True, metavar="OUTDIR")

    r = sub.add_parser("run", parents=[common], help="simulate a scenario (or a scene, passively)")
    r.add_argument("file", type=Path, metavar="FILE")
    r.add_argument("-o", "--output", type=Path, default=Path("out"), metavar="OUTDIR")
    r.add_argument("--duration", type=_positive(float), default=None, metavar="S",
                   help="seconds (default: the scenario's duration, 10 s for a scene)")
    r.add_argument("--current", type=_vec3, default=None, metavar="X,Y,Z",
                   help="water current, world frame, m/s")
    r.add_argument("--frames", action="store_true", help="render camera frames (PNG + MP4; their "
                   "images also go to log.mcap unless --no-mcap-images)")
    r.add_argument("--mcap-images", action=argparse.BooleanOptionalAction, default=None,
                   help="camera images and camera_info in log.mcap (default: with --frames)")
    r.add_argument("--seed", type=_seed, default=None, metavar="N")
    _add_live_arguments(r)

    d = sub.add_parser("render", parents=[common], help="render one camera image")
    d.add_argument("scene", type=Path, metavar="SCENE")
    d.add_argument("--camera", required=True, metavar="NAME",
                   help="a virtualCamera name, or 'main' for the scene's <camera>")
    d.add_argument("-o", "--output", type=Path, required=True, metavar="IMAGE.png")
    d.add_argument("--depth", type=Path, default=None, metavar="DEPTH.npy")
    d.add_argument("--width", type=_positive(int), default=None, metavar="W")
    d.add_argument("--height", type=_positive(int), default=None, metavar="H")
    w = sub.add_parser("sweep", parents=[common], help="run a scenario over a grid of seeds, currents "
                       "and gains (Ray tasks or one after the other)")
    w.add_argument("file", type=Path, metavar="SCENARIO")
    w.add_argument("-o", "--output", type=Path, required=True, metavar="OUTDIR")
    w.add_argument("--seeds", type=_sweep_arg("parse_seeds"), default=None, metavar="LIST",
                   help="seeds: 0,1,2 or A:B (A <= seed < B)")
    w.add_argument("--current", type=_vec3, nargs="+", default=None,
                   metavar="X,Y,Z", help="water currents to sweep, world frame, m/s")
    w.add_argument("--set", type=_sweep_arg("parse_setting"), action="append", default=None,
                   metavar="KEY=V1,V2",
                   help="grid values of a gain (VEHICLE.AXIS.LOOP.GAIN, from t=0) or a physical "
                        "parameter (VEHICLE.LINK.compensation, VEHICLE.LINK.damping.linear.x, "
                        "VEHICLE.LINK.added_mass.R.C, VEHICLE.thruster.T.effort, VEHICLE.JOINT.effort_limit), "
                        "e.g. g500.z.position.p=80,120 (repeatable)")
    w.add_argument("--sample", type=_sweep_arg("parse_sample"), action="append", default=None,
                   metavar="KEY=normal:MEAN:STD|uniform:A:B",
                   help="Monte-Carlo values of a key, drawn --samples times (repeatable; positive "
                        "quantities truncated at zero)")
    w.add_argument("--samples", type=_positive(int), default=None, metavar="N",
                   help="Monte-Carlo samples: runs = grid x N (default 1)")
    w.add_argument("--sample-seed", type=_seed, default=0, metavar="S",
                   help="seed of the draws (default 0): the same seed gives the same draws")
    w.add_argument("--duration", type=_positive(float), default=None, metavar="S",
                   help="seconds of every run (default: the scenario's duration)")
    w.add_argument("--workers", type=_positive(int), default=None, metavar="N",
                   help="runs at a time on Ray (default: the cluster's CPUs; local runs one at a time)")
    w.add_argument("--backend", choices=("ray", "local"), default="ray",
                   help="ray tasks (default; local cluster, or RAY_ADDRESS) or local: one after the other")
    return p


def make_resolver(args: argparse.Namespace):
    """The Resolver for the command's input file (its folder first, then the flags)."""
    from .resolve import Resolver
    target = getattr(args, "scene", None) or getattr(args, "file", None)
    scene_dir = Path(target).resolve().parent if target is not None else Path.cwd()
    return Resolver(scene_dir, data_paths=args.data_path, package_paths=args.package_path)


def check_command(args: argparse.Namespace, resolver, diag: Diagnostics) -> int:
    """`uwscene check SCENE`: parse, load the robots, check joints and references."""
    from .check import check_scene
    scene, robots = check_scene(args.scene, resolver, diag)
    skipped = [v.name for v in scene.vehicles if v.name not in robots]
    note = f", robots not checked: {skipped}" if skipped else ""
    print(f"{args.scene}: ok ({len(scene.vehicles)} vehicles, {len(scene.objects)} objects, "
          f"{len(scene.ros_interfaces)} ROS interfaces, {len(diag.warnings)} warnings{note})")
    return ExitCode.OK


def sync_command(args: argparse.Namespace, resolver, diag: Diagnostics) -> int:
    """`uwscene sync SCENE|LAUNCH -o OUTDIR`; prints one summary line."""
    res = _domain("uwscene.sync").sync(args.scene, args.output, resolver, diag)
    print(f"uwscene sync: wrote {len(res.files)} files to {res.outdir}")
    return ExitCode.OK


def run_command(args: argparse.Namespace, resolver, diag: Diagnostics) -> int:
    """`uwscene run FILE [-o OUTDIR] [--duration S] [--current X,Y,Z] [--frames]
    [--[no-]mcap-images] [--seed N]`.

    A run that stopped early says so in one stderr line: interrupted (records in OUTDIR, exit
    130), diverged (the SimulationError, log up to that step in OUTDIR, exit 3), or an output
    that failed mid-run (the rows written kept in the staging folder it names, exit 2)."""
    simulation = _domain("uwscene.simulation")
    live_only = [f for f in ("live_address", "live_wait", "live_hold", "live_control")
                 if getattr(args, f) not in (None, False)]
    if live_only and not args.live:
        raise _UsageError(f"uwscene run: error: --{live_only[0].replace('_', '-')} needs --live "
                          "(see 'uwscene run --help')")
    realtime = args.realtime if args.realtime is not None else (1.0 if args.live else 0.0)
    options = simulation.RunOptions(duration=args.duration, current=args.current, seed=args.seed,
                                    frames=args.frames, mcap_images=args.mcap_images, realtime=realtime)
    try:
        s = _run_live(args, simulation, options, resolver, diag) if args.live else \
            simulation.run(args.file, args.output, options, resolver, diag)
    except _LiveFailed as e:
        print(_error_line(args.command, e), file=sys.stderr)
        return ExitCode.BAD_INPUT
    if s.exit_code == ExitCode.INTERRUPTED:
        print(f"uwscene run: interrupted at t={s.sim_time:.3f} s; records in {s.outdir}", file=sys.stderr)
    elif s.exit_code == ExitCode.BAD_INPUT:
        print(_error_line(args.command, s.error), file=sys.stderr)
    elif s.error is not None:
        print(s.error, file=sys.stderr)
    return s.exit_code


def render_command(args: argparse.Namespace, resolver, diag: Diagnostics) -> int:
    """`uwscene render SCENE --camera NAME -o IMAGE.png [--depth D.npy] [--width W --height H]`."""
    _domain("uwscene.render_osmesa").render_image(args.scene, args.camera, args.output, depth=args.depth,
                                                  width=args.width, height=args.height,
                                                  resolver=resolver, diag=diag)
    return ExitCode.OK


def sweep_command(args: argparse.Namespace, resolver, diag: Diagnostics) -> int:
    """`uwscene sweep SCENARIO -o OUTDIR [--seeds ...] [--current X,Y,Z ...] [--set K=v1,v2 ...]
    [--sample K=DIST ... --samples N --sample-seed S] [--duration S] [--workers N]
    [--backend ray|local]`. Exit 0 when every run succeeded, 3 when
    some failed (all runs still recorded and installed), 2 on bad arguments or an output that
    cannot be written (nothing written), 130 on Ctrl-C (finished runs installed)."""
    sweep = _domain("uwscene.sweep")
    grid: dict = {}
    if args.seeds is not None:
        grid[sweep.SEED_KEY] = args.seeds
    if args.current:
        grid[sweep.CURRENT_KEY] = args.current
    for key, values in args.set or ():
        if key in grid:
            raise SceneError(None, 0, f"sweep: --set {key} given twice (give all its values at once: "
                             f"{key}=v1,v2)")
        grid[key] = values
    samples: dict = {}
    for key, dist in args.sample or ():
        if key in samples or key in grid:
            raise SceneError(None, 0, f"sweep: {key} given twice (--set or --sample, once)")
        samples[key] = dist
    results = sweep.sweep(args.file, grid, args.output, workers=args.workers, backend=args.backend,
                          duration=args.duration, strict=args.strict, resolver=resolver, diag=diag,
                          samples=samples, n_samples=args.samples, sample_seed=args.sample_seed)
    failed = [r for r in results if r.status == "failed"]
    cancelled = [r for r in results if r.status in ("cancelled", "interrupted")]
    if failed:
        first = failed[0]
        print(f"uwscene sweep: {len(failed)} of {len(results)} runs failed, first {first.name}: "
              f"{first.error}; see {Path(args.output) / 'sweep.json'}", file=sys.stderr)
    if cancelled:
        print(f"uwscene sweep: interrupted: {len(results) - len(cancelled)} of {len(results)} runs finished; "
              f"records in {args.output}", file=sys.stderr)
        return ExitCode.INTERRUPTED
    return ExitCode.SIMULATION if failed else ExitCode.OK


def _error_line(command: str, message) -> str:
    """`uwscene CMD: error: MESSAGE` (an output that cannot be written, a renderer that cannot start)."""
    return f"uwscene {command}: error: {message}"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (the console script and `python -m uwscene` exit with it)."""
    try:
        args = build_parser().parse_args(argv)
    except _UsageError as e:
        print(str(e), file=sys.stderr)
        return ExitCode.BAD_INPUT
    diag = Diagnostics(strict=args.strict, echo=True)
    try:
        module, func = DISPATCH[args.command]
        command = getattr(importlib.import_module(module), func)
        return int(command(args, make_resolver(args), diag) or ExitCode.OK)
    except _UsageError as e:
        print(str(e), file=sys.stderr)
        return ExitCode.BAD_INPUT
    except _Unavailable as e:
        print(f"uwscene: error: '{args.command}' is not available in this build ({e})", file=sys.stderr)
        return ExitCode.BAD_INPUT
    except SceneError as e:
        print(str(e), file=sys.stderr)
        return ExitCode.BAD_INPUT
    except OutputError as e:
        print(_error_line(args.command, e), file=sys.stderr)
        return ExitCode.BAD_INPUT
    except SimulationError as e:
        print(str(e), file=sys.stderr)
        return ExitCode.SIMULATION
    except RendererUnavailable as e:  # e.g. libOSMesa missing: one line naming the apt package
        print(_error_line(args.command, " ".join(str(e).split())), file=sys.stderr)
        return ExitCode.BAD_INPUT
    except KeyboardInterrupt:
        print("uwscene: interrupted", file=sys.stderr)
        return ExitCode.INTERRUPTED


def console_main() -> None:
    """Console-script wrapper: exits the process with main()'s code."""
    sys.exit(main())


if __name__ == "__main__":
    console_main()
