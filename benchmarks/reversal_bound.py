"""What does the slip-reversal bound cost where a state flows? Continue a checkpoint both ways.

The bound (``integrator.reversal_floor``, PHYSICS.md §8.9) shortens only the steps at
which a sliding contact reverses its slip by more than its stretch. This script
continues a run's checkpoint (no observers) over ``--strain`` strain units once for
each ``--floor`` (``none``: no bound) and prints, per floor, the steps, the CPU
seconds, the steps per strain unit, the mean viscosity over the continuation
(sigma~ / (strain / time), the imposed stress over the mean rate), the median step
and what set the steps. A continuation that does not reach the strain within
``--max-steps`` (a still state) is reported as such.

Run::

    python -m benchmarks.reversal_bound runs/jamming-line/points/POINT --strain 0.1 \
        --floor none 1e-4
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.common import POINT_HELP, checkpointed_point
from framework.checkpoint import checkpointed_scene
from workflows.build import build_simulation


def floor_value(text: str) -> float | None:
    """A ``--floor`` argument: ``none`` or a stretch [a]."""
    return None if text.lower() == "none" else float(text)


def main() -> None:
    """Continue the checkpoint under each floor and print the cost table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("point", help=POINT_HELP)
    parser.add_argument("--strain", type=float, default=0.1, help="strain to continue by")
    parser.add_argument("--floor", type=floor_value, nargs="+", default=[None, 1e-4])
    parser.add_argument("--max-steps", type=int, default=100_000)
    args = parser.parse_args()
    _, _, checkpoint = checkpointed_point(args.point)
    print("| floor [a] | steps | CPU s | steps per strain | eta_r | median dt | set by |")
    print("|---|---|---|---|---|---|---|")
    for floor in args.floor:
        overrides = {"observers": [], "run.checkpoints": False, "integrator.reversal_floor": floor}
        scene = checkpointed_scene(checkpoint, overrides)
        sim = build_simulation(scene)
        sim.load_state_dict(checkpoint.arrays)
        strain0, time0 = sim.state.strain, sim.state.time
        steps: list[float] = []
        started = time.process_time()
        while sim.state.strain - strain0 < args.strain and len(steps) < args.max_steps:
            sim.step()
            steps.append(sim.last_dt)
        cpu = time.process_time() - started
        strain = sim.state.strain - strain0
        eta = scene.control.stress * (sim.state.time - time0) / strain if strain > 0 else np.inf
        reached = "" if strain >= args.strain else f" (strain +{strain:.3g} only)"
        per_strain = len(steps) / max(strain, 1e-300)
        print(
            f"| {floor} | {len(steps)}{reached} | {cpu:.1f} | {per_strain:.4g}"
            f" | {eta:.4g} | {np.median(steps):.3g} | {sim.integrator.counters.set_by} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
