"""The ``loopdem`` command line.

``loopdem run SCENE.yaml [--strain X] [--out DIR] [--overwrite] [--set k=v] [--walltime T]``
runs a scene; ``loopdem validate SCENE.yaml`` checks it; ``loopdem schema``
prints the JSON schema of scene files; ``loopdem info RUN`` summarises a run log
(``RUN.mcap`` or the run folder); ``loopdem replay RUN [-o RUN.rrd]`` rebuilds a
rerun recording from it; ``loopdem export RUN --format gsd|extxyz [--out FILE]`` writes it
as a trajectory for OVITO, freud, ASE and HOOMD; ``loopdem plot RUN`` draws its time
series; ``loopdem movie RUN --out movie.mp4`` renders its samples into a movie (or .gif).
``loopdem sweep SWEEP.yaml --out DIR`` runs a parameter sweep on Dask;
``loopdem figures DIR`` draws the seed's figures from its results table;
``loopdem plot RUN`` draws a run's time series (a sweep's flow curve) as a PNG.
``loopdem run --resume DIR`` continues an interrupted run (``workflows.runner``).
Every failure ends in one line on stderr and an exit code of
:mod:`workflows.exit_codes` (``--debug`` adds the traceback).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import traceback
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from framework.config import SceneConfig, dump_scene, load_scene
from framework.dotted_keys import check_key
from framework.errors import ConfigError, LoopdemError, ObserverError, WriteError
from framework.safe_yaml import parse_yaml_text
from workflows.exit_codes import (
    EXIT_BAD_INPUT,
    EXIT_BROKEN_PIPE,
    EXIT_INTERNAL,
    EXIT_IO,
    EXIT_NUMERICAL,
    EXIT_OBSERVER,
    EXIT_SIGINT,
    EXIT_SIGTERM,
)


def _overrides(pairs: list[str], strain: float | None) -> dict[str, Any]:
    """``--set KEY=VALUE`` options as dotted keys and YAML values (``--strain`` too)."""
    out: dict[str, Any] = {}
    for item in pairs:
        key, sep, value = item.partition("=")
        if not sep:
            raise ConfigError(f"--set expects KEY=VALUE, got {item!r}")
        try:
            check_key(key.strip())
        except ValueError as error:
            raise ConfigError(f"--set {item!r}: {error}") from None
        out[key.strip()] = parse_yaml_text(value, f"--set {key.strip()}")
    if strain is not None:
        out["run.strain"] = strain
    return out


def command_run(args: argparse.Namespace) -> int:
    """Run a scene, or continue one (``--resume DIR``)."""
    from workflows.runner import parse_walltime, resume_run, run_scene

    walltime = parse_walltime(args.walltime) if args.walltime else None
    if args.resume:
        if args.scene or args.set or args.live:
            raise ConfigError(
                "--resume DIR continues the run in DIR with its own scene; give no scene "
                "file, --set or --live with it (--strain S extends it to strain S)"
            )
        return resume_run(
            Path(args.resume),
            not args.no_progress,
            walltime,
            args.force,
            args.break_lock,
            args.strain,
        )
    if not args.scene:
        raise ConfigError("loopdem run needs a scene file (or --resume DIR)")
    scene = load_scene(
        args.scene, _overrides(args.set or [], args.strain), {"run.strain": "--strain"}
    )
    if args.live:
        scene = _streaming(scene)
    out = Path(args.out) if args.out else Path("runs") / scene.name
    return run_scene(
        scene, out, args.overwrite, not args.no_progress, walltime, args.force, args.break_lock
    )


def _streaming(scene: SceneConfig) -> SceneConfig:
    """The scene with every rerun observer switched to streaming (``--live``)."""
    if not any(o.type == "rerun" for o in scene.observers):
        raise ConfigError("--live: the scene has no rerun observer; add '- {type: rerun}'")
    observers = [
        o.model_copy(update={"live": True}) if o.type == "rerun" else o for o in scene.observers
    ]
    return scene.model_copy(update={"observers": observers})


def command_info(args: argparse.Namespace) -> int:
    """Summarise an MCAP run log (scene, samples, strain range, completeness) or its columns."""
    from observers.log_reader import read_run, run_segments

    path = _run_log(args.log)
    try:
        run = read_run(path)
    except ValueError as error:
        raise ConfigError(str(error)) from None
    if args.columns:
        from workflows.columns import run_columns

        for line in run_columns(run):
            print(line)
        return 0
    header = run.header
    size = sum(p.stat().st_size for p in (run_segments(path) if path.is_dir() else [path]))
    print(f"file      {path} ({size / 1e6:.3g} MB)")
    if run.complete:
        ended = run.status or "status unknown"
        if run.status == "failed" and run.error:  # "failed at strain X in observer NAME: ..."
            ended = run.error if run.error.startswith("failed") else f"failed: {run.error}"
        print(f"state     complete (run {ended})")
    else:
        print(f"state     recovered: the writer did not finish the file ({run.problem})")
        if run.dropped_samples:
            print(f"          {run.dropped_samples} incomplete sample(s) dropped")
    if header is not None:
        print(f"particles {header.n_particles} in a {header.box_lx:.6g} x {header.box_ly:.6g} box")
    strain = run.strain
    if run.n_samples:
        print(f"samples   {run.n_samples}, strain {strain[0]:.6g} .. {strain[-1]:.6g}")
    else:
        print("samples   0")
    with_loops = sum(c is not None for c in run.cycles)
    print(f"loops     in {with_loops} sample(s); fine scalars: {len(run.fine.get('strain', []))}")
    if header is not None and header.scene is not None:
        print(f"scene     {header.scene.name!r} (resolved):")
        for line in dump_scene(header.scene).splitlines():
            print(f"  {line}")
    return 0


def _run_log(text: str) -> Path:
    """An existing run log: an ``.mcap`` file or a run folder (its segments are joined)."""
    path = Path(text)
    if not path.exists():
        raise ConfigError(f"run log {text!r} does not exist (give RUN.mcap or the run folder)")
    if not path.is_dir() and not path.is_file():
        raise ConfigError(f"run log {text!r} is not a regular file")
    return path


def command_replay(args: argparse.Namespace) -> int:
    """Rebuild a rerun recording from an MCAP run log (or a run folder)."""
    from workflows.replay import replay

    path = _run_log(args.log)
    default = path / "replay.rrd" if path.is_dir() else path.with_suffix(".rrd")
    target = Path(args.output) if args.output else default
    if target.exists() and not args.overwrite:
        raise ConfigError(f"{str(target)!r} exists; choose another -o or pass --overwrite")
    try:
        written = replay(path, target)
    except ValueError as error:
        raise ConfigError(str(error)) from None
    print(f"loopdem: wrote {written} (open it with: rerun {written})")
    return 0


def command_export(args: argparse.Namespace) -> int:
    """Export a run log as a GSD or extended-XYZ trajectory (workflows.export)."""
    from workflows.export import default_destination, export_run

    path = _run_log(args.run)
    target = Path(args.out) if args.out else default_destination(path, args.format)
    if target.exists() and not args.overwrite:
        raise ConfigError(f"{str(target)!r} exists; choose another --out or pass --overwrite")
    try:
        written = export_run(path, target, args.format)
    except ValueError as error:
        raise ConfigError(str(error)) from None
    print(f"loopdem: wrote {written}")
    return 0


def command_movie(args: argparse.Namespace) -> int:
    """Render a run log into a movie (workflows.movie)."""
    from workflows.movie import render_movie

    source = Path(args.run)
    if not source.exists():
        raise ConfigError(f"run log {str(source)!r} does not exist")
    target = Path(args.out)
    if target.exists() and not args.overwrite:
        raise ConfigError(f"{str(target)!r} exists; choose another --out or pass --overwrite")
    layers = [layer.strip() for layer in args.layers.split(",") if layer.strip()]
    try:
        written = render_movie(
            source,
            target,
            strain_min=args.strain_min,
            strain_max=args.strain_max,
            fps=args.fps,
            width=args.width,
            layers=layers,
            progress=not args.no_progress,
        )
    except ValueError as error:
        raise ConfigError(str(error)) from None
    print(f"loopdem: wrote {written}")
    return 0


def command_plot(args: argparse.Namespace) -> int:
    """Draw a run's time series (or a sweep's flow curve) into a PNG (workflows.plot)."""
    from workflows.plot import plot

    written = plot(_run_log(args.run), args.output, args.transient, args.show)
    print(f"loopdem: wrote {written}")
    return 0


def command_validate(args: argparse.Namespace) -> int:
    """Make every check ``run`` makes before its first step; print the scene resolved."""
    from workflows.runner import prepare_run

    scene = load_scene(args.scene, _overrides(args.set or [], None))
    prepare_run(scene, None, args.force)
    print(dump_scene(scene), end="")
    print(f"# {args.scene}: valid")
    return 0


def command_schema(args: argparse.Namespace) -> int:
    """Print the JSON schema of scene files."""
    print(json.dumps(SceneConfig.model_json_schema(), indent=2))
    return 0


def command_sweep(args: argparse.Namespace) -> int:
    """Run a sweep (workflows.sweep); exit 3 when a point failed."""
    from workflows.sweep.driver import run_sweep
    from workflows.sweep.points import expand
    from workflows.sweep.spec import load_sweep

    sweep = load_sweep(args.sweep)
    if args.dry_run:
        points = expand(sweep, Path(args.sweep).parent)
        for point in points:
            derived = " ".join(
                f"{k.split('.')[-1]}={v:g}" if isinstance(v, float) else f"{k.split('.')[-1]}={v}"
                for k, v in point.derived.items()
            )
            print(f"{point.id}  {point.label}  {derived}".rstrip())
        print(f"# {len(points)} point(s)")
        return 0
    out = Path(args.out) if args.out else Path("runs") / sweep.name
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        result = run_sweep(
            Path(args.sweep),
            out,
            client=args.scheduler,
            workers=args.workers,
            progress=not args.no_progress,
            progress_interval=args.progress_interval,
            point_walltime=_point_walltime(args.point_walltime),
            break_lock=args.break_lock,
            dashboard=args.dashboard,
        )
    except SweepTerminated:
        print(
            f"loopdem: sweep terminated (SIGTERM); the points are cancelled and resume from "
            f"their checkpoints: run the same command again to continue {out}",
            file=sys.stderr,
        )
        return EXIT_SIGTERM
    finally:
        signal.signal(signal.SIGTERM, previous)
    return EXIT_NUMERICAL if result.failed else 0


class SweepTerminated(KeyboardInterrupt):
    """SIGTERM during a sweep: it takes the cancel path of Ctrl-C (what batch systems send)."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise SweepTerminated


def _point_walltime(text: str | None) -> float | None:
    from workflows.runner import parse_walltime

    return None if text is None else parse_walltime(text)


def command_figures(args: argparse.Namespace) -> int:
    """Draw the seed's figures from one or more sweep results tables (workflows.figures.plots)."""
    from workflows.figures.plots import draw_figures

    written = draw_figures(args.dirs, out_dir=args.out)
    for path in written:
        print(f"wrote {path}")
    return 0


def make_parser() -> argparse.ArgumentParser:
    """The argument parser of ``loopdem``."""
    title = __doc__.splitlines()[0].replace("``", "")  # plain text: no reST markup in --help
    parser = argparse.ArgumentParser(prog="loopdem", description=title)
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an error (also after a command)"
    )
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="traceback")
    sub = parser.add_subparsers(dest="command", required=True)
    force_help = "run even when the memory estimate exceeds this machine's memory"
    break_help = "take over the folder's lock left by a process on another host"
    run = sub.add_parser("run", help="run a scene, or resume one", parents=[common])
    run.add_argument("--force", action="store_true", help=force_help)
    run.add_argument("scene", nargs="?", help="scene YAML file")
    run.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its checkpoint")
    run.add_argument(
        "--walltime", metavar="HH:MM:SS", help="stop, checkpoint and exit 75 after this long"
    )
    run.add_argument(
        "--strain", type=float, help="override run.strain (with --resume: extend the run to it)"
    )
    run.add_argument("--break-lock", action="store_true", help=break_help)
    run.add_argument("--out", help="output folder (default runs/<scene name>)")
    run.add_argument("--overwrite", action="store_true", help="reuse a non-empty output folder")
    run.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scene key")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument(
        "--live", action="store_true", help="rerun observers stream to a running viewer"
    )
    run.set_defaults(func=command_run)
    validate = sub.add_parser(
        "validate", help="make every check a run makes before stepping", parents=[common]
    )
    validate.add_argument("scene")
    validate.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key")
    validate.add_argument("--force", action="store_true", help=force_help)
    validate.set_defaults(func=command_validate)
    schema = sub.add_parser("schema", help="print the scene JSON schema", parents=[common])
    schema.set_defaults(func=command_schema)
    info = sub.add_parser("info", help="summarise an MCAP run log", parents=[common])
    info.add_argument("log", help="RUN.mcap or the run folder")
    info.add_argument(
        "--columns",
        action="store_true",
        help="list the run's columns with units and meanings (docs/output-columns.md)",
    )
    info.set_defaults(func=command_info)
    replay = sub.add_parser(
        "replay", help="rebuild a rerun recording from an MCAP run log", parents=[common]
    )
    replay.add_argument("log", help="RUN.mcap, or the run folder (its segments are joined)")
    replay.add_argument(
        "-o", "--output", help="RUN.rrd to write (default: next to RUN.mcap, or DIR/replay.rrd)"
    )
    replay.add_argument("--overwrite", action="store_true", help="replace an existing RUN.rrd")
    replay.set_defaults(func=command_replay)
    export = sub.add_parser(
        "export",
        help="write a run log as a GSD or extended-XYZ trajectory (OVITO, freud, ASE, HOOMD)",
        parents=[common],
    )
    export.add_argument("run", help="RUN.mcap, or the run folder (its segments are joined)")
    export.add_argument(
        "--format", choices=("gsd", "extxyz"), default="gsd", help="trajectory format (default gsd)"
    )
    export.add_argument("--out", help="file to write (default: RUN.gsd / RUN.xyz next to the log)")
    export.add_argument("--overwrite", action="store_true", help="replace an existing file")
    export.set_defaults(func=command_export)
    movie = sub.add_parser(
        "movie", help="render a run log into a movie (.mp4 or .gif)", parents=[common]
    )
    movie.add_argument("run", help="RUN.mcap or a run folder")
    movie.add_argument("--out", required=True, help="movie file, .mp4 or .gif")
    movie.add_argument("--strain-min", type=float, help="first strain drawn")
    movie.add_argument("--strain-max", type=float, help="last strain drawn")
    movie.add_argument("--fps", type=float, default=10.0, help="frames per second (default 10)")
    movie.add_argument("--width", type=int, default=800, help="frame width in px (default 800)")
    movie.add_argument(
        "--layers",
        default="particles,loops,contacts,box,caption",
        help="comma-separated layers: particles, clusters, loops, contacts, box, caption",
    )
    movie.add_argument("--overwrite", action="store_true", help="replace an existing movie")
    movie.add_argument("--no-progress", action="store_true", help="no progress bar")
    movie.set_defaults(func=command_movie)
    plot = sub.add_parser(
        "plot",
        help="a run's time series (or a sweep's flow curve) as a PNG; works on a live run",
        parents=[common],
    )
    plot.add_argument("run", help="RUN.mcap, a run or sweep-point folder, or a sweep folder")
    plot.add_argument("-o", "--output", help="PNG to write (default: DIR/timeseries.png)")
    plot.add_argument(
        "--transient",
        type=float,
        metavar="STRAIN",
        help="strain to shade as the transient (default: the sweep's, for a sweep point)",
    )
    plot.add_argument("--show", action="store_true", help="also open an interactive window")
    plot.set_defaults(func=command_plot)
    sweep = sub.add_parser(
        "sweep", help="run a parameter sweep on Dask (resumable)", parents=[common]
    )
    sweep.add_argument("sweep", help="sweep YAML file")
    sweep.add_argument("--out", help="output folder (default runs/<sweep name>)")
    sweep.add_argument(
        "--scheduler", metavar="ADDR", help="Dask scheduler, e.g. tcp://host:8786 (default: local)"
    )
    sweep.add_argument("--workers", type=int, help="worker processes of the local cluster")
    sweep.add_argument("--dry-run", action="store_true", help="list the points, run nothing")
    sweep.add_argument("--no-progress", action="store_true", help="no progress lines")
    sweep.add_argument(
        "--progress-interval",
        type=float,
        default=30.0,
        metavar="S",
        help="seconds between progress blocks (default 30)",
    )
    sweep.add_argument(
        "--point-walltime",
        metavar="HH:MM:SS",
        help="wall-clock limit per point; a point that reaches it is averaged over the strain "
        "it reached and marked truncated",
    )
    sweep.add_argument("--break-lock", action="store_true", help=break_help)
    sweep.add_argument(
        "--dashboard", action="store_true", help="serve the local Dask cluster's dashboard"
    )
    sweep.set_defaults(func=command_sweep)
    figures = sub.add_parser(
        "figures", help="draw the seed's figures from sweep results", parents=[common]
    )
    figures.add_argument("dirs", nargs="+", metavar="DIR", help="sweep output folder(s)")
    figures.add_argument("--out", help="figure folder (default: DIR/figures of the first DIR)")
    figures.set_defaults(func=command_figures)
    return parser


@contextlib.contextmanager
def _warnings_as_lines() -> Iterator[None]:
    """Show warnings as ``loopdem: warning: ...`` lines on stderr."""

    def show(
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        file: Any = None,
        line: str | None = None,
    ) -> None:
        print(f"loopdem: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's last flush raises nothing."""
    try:
        descriptor = os.open(os.devnull, os.O_WRONLY)
        os.dup2(descriptor, sys.stdout.fileno())
        os.close(descriptor)
    except (OSError, ValueError, AttributeError):  # stdout without a descriptor (captured)
        pass


def _caused_by_interrupt(error: BaseException) -> bool:
    """Whether a Ctrl-C is in the chain of ``error`` (a compiled kernel reports it so)."""
    seen: set[int] = set()
    cause: BaseException | None = error
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, KeyboardInterrupt):
            return True
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return False


def _say(prefix: str, error: BaseException, debug: bool, suffix: str = "") -> None:
    if debug:
        traceback.print_exception(error, file=sys.stderr)
    text = " ".join(str(error).split()) or type(error).__name__
    print(f"loopdem: {prefix}{text}{suffix}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``loopdem`` console script: the one error boundary of the command.

    Every failure becomes one line on stderr and an exit code of
    :mod:`workflows.exit_codes` (``--debug`` prints the traceback first).
    """
    args = make_parser().parse_args(argv)
    debug = bool(getattr(args, "debug", False))
    with _warnings_as_lines():
        try:
            return int(args.func(args))
        except BrokenPipeError:
            _silence_stdout()
            return EXIT_BROKEN_PIPE
        except KeyboardInterrupt:
            print("loopdem: interrupted", file=sys.stderr)
            return EXIT_SIGINT
        except ConfigError as error:
            _say("error: ", error, debug)
            return EXIT_BAD_INPUT
        except WriteError as error:
            _say("error: ", error, debug, f"; {error.fix}")
            return EXIT_IO
        except ObserverError as error:
            _say("run stopped: ", error, debug)
            return EXIT_OBSERVER
        except LoopdemError as error:
            _say("run stopped: ", error, debug)
            return EXIT_NUMERICAL
        except (FileNotFoundError, PermissionError, IsADirectoryError, NotADirectoryError) as error:
            _say("error: ", error, debug)
            return EXIT_BAD_INPUT
        except (OSError, MemoryError) as error:
            _say("input/output or resource error: ", error, debug)
            return EXIT_IO
        except Exception as error:  # noqa: BLE001 - the boundary: a bug gets one line, not a trace
            if _caused_by_interrupt(error):
                print("loopdem: interrupted", file=sys.stderr)
                return EXIT_SIGINT
            if debug:
                traceback.print_exception(error, file=sys.stderr)
            print(
                f"loopdem: internal error: {type(error).__name__}: {' '.join(str(error).split())}"
                " (a bug in loopdem: rerun with --debug for the traceback and report it)",
                file=sys.stderr,
            )
            return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
