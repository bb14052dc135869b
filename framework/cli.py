"""The ``loopdem`` command line.

``loopdem run SCENE.yaml [--strain X] [--out DIR] [--overwrite] [--set key=value ...]``
runs a scene; ``loopdem validate SCENE.yaml`` checks it; ``loopdem schema``
prints the JSON schema of scene files. Exit codes: 0 success, 2 bad input,
3 numerical failure, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from framework.config import SceneConfig, dump_scene, load_scene
from framework.errors import ConfigError, LoopdemError

EXIT_BAD_INPUT = 2
EXIT_NUMERICAL = 3
EXIT_INTERRUPTED = 130


def _overrides(pairs: list[str], strain: float | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in pairs:
        key, sep, value = item.partition("=")
        if not sep:
            raise ConfigError(f"--set expects key=value, got {item!r}")
        out[key] = yaml.safe_load(value)
    if strain is not None:
        out["run.strain"] = strain
    return out


def _prepare_output(directory: Path, overwrite: bool) -> None:
    if directory.exists() and any(directory.iterdir()) and not overwrite:
        raise ConfigError(
            f"output folder {str(directory)!r} exists and is not empty; choose another --out "
            "or pass --overwrite"
        )
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(f"cannot create output folder {str(directory)!r}: {error}") from None


def _summary_lines(sim: Any, wall: float, steps: int) -> list[str]:
    scalars = sim.snapshot().scalars
    lines = [
        f"steps {steps}  wall {wall:.1f} s  ({steps / max(wall, 1e-9):.0f} steps/s)",
        f"strain {sim.state.strain:.4f}  time {sim.state.time:.4f}  final shear rate "
        f"{scalars['shear_rate']:.5g}",
    ]
    rheology = [o for o in sim.observers if getattr(o, "name", "") == "rheology"]
    if rheology and rheology[0].records:
        columns = rheology[0].columns()
        for key in ("eta_r", "Z", "Z_mu", "max_overlap"):
            if key in columns:
                values = columns[key]
                lines.append(
                    f"{key:<12} mean {np.mean(values):.5g}  min {np.min(values):.5g}  "
                    f"max {np.max(values):.5g}  ({len(values)} samples)"
                )
    else:
        lines.append(
            f"eta_r {scalars['eta_r']:.5g}  Z {scalars['Z']:.4g}  Z_mu {scalars['Z_mu']:.4g}"
        )
    return lines


def command_run(args: argparse.Namespace) -> int:
    """Run a scene."""
    from framework.build import build_simulation

    scene = load_scene(args.scene, _overrides(args.set or [], args.strain))
    out = Path(args.out) if args.out else Path("runs") / scene.name
    _prepare_output(out, args.overwrite)
    (out / "scene.resolved.yaml").write_text(dump_scene(scene))
    sim = build_simulation(scene, out)
    started = time.perf_counter()
    print(f"loopdem: running {scene.name!r} ({sim.state.n_particles} particles) -> {out}")
    summary = sim.run(strain=scene.run.strain, time=scene.run.time, progress=not args.no_progress)
    for line in _summary_lines(sim, time.perf_counter() - started, summary.steps):
        print(line)
    written = sorted(p.name for p in out.iterdir())
    print("wrote: " + ", ".join(written))
    return 0


def command_validate(args: argparse.Namespace) -> int:
    """Validate a scene and print it resolved."""
    scene = load_scene(args.scene)
    print(dump_scene(scene), end="")
    print(f"# {args.scene}: valid")
    return 0


def command_schema(args: argparse.Namespace) -> int:
    """Print the JSON schema of scene files."""
    print(json.dumps(SceneConfig.model_json_schema(), indent=2))
    return 0


def make_parser() -> argparse.ArgumentParser:
    """The argument parser of ``loopdem``."""
    parser = argparse.ArgumentParser(prog="loopdem", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scene")
    run.add_argument("scene", help="scene YAML file")
    run.add_argument("--strain", type=float, help="override run.strain")
    run.add_argument("--out", help="output folder (default runs/<scene name>)")
    run.add_argument("--overwrite", action="store_true", help="reuse a non-empty output folder")
    run.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scene key")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.set_defaults(func=command_run)
    validate = sub.add_parser("validate", help="check a scene file")
    validate.add_argument("scene")
    validate.set_defaults(func=command_validate)
    schema = sub.add_parser("schema", help="print the scene JSON schema")
    schema.set_defaults(func=command_schema)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``loopdem`` console script."""
    args = make_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ConfigError as error:
        print(f"loopdem: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except LoopdemError as error:
        print(f"loopdem: run stopped: {error}", file=sys.stderr)
        return EXIT_NUMERICAL
    except KeyboardInterrupt:
        print("loopdem: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
