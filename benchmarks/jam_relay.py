"""Is a swinging particle of a still state physics or the step? Continue it at fixed steps.

A state whose strain is frozen can still have a particle that swings back and forth
at every step with an amplitude of the step rule's ``disp_max``, holding the step at
``disp_max / speed`` (docs/reproduction.md, "The jamming line at N = 1000 and 2000":
N = 500, phi 0.79, sigma~ 30, seed 2). A mode of the dynamics would keep swinging
whatever the step; an instability of an explicit term of the step decays at steps
below its stability limit and persists above it. This script continues the point's
last checkpoint (no observers) at each ``--dt`` as a fixed step for ``--steps`` steps
and prints, at a few steps, the speed [a gd0] of the particle that was fastest at the
start and the fastest speed overall.

Run::

    python -m benchmarks.jam_relay runs/jamming-line/points/POINT --dt 4e-4 1e-3 3e-3
"""

from __future__ import annotations

import argparse

import numpy as np

from benchmarks.common import POINT_HELP, checkpointed_point
from framework.checkpoint import checkpointed_scene
from framework.simulation import Simulation
from workflows.build import build_simulation

#: the steps at which the speeds are printed (and the last)
SHOWN = (0, 10, 50, 100)


def speeds(sim: Simulation) -> np.ndarray:
    """(N,) non-affine translational speed of every particle [a gd0]."""
    velocity = sim.motion().velocity
    return np.hypot(velocity[:, 0], velocity[:, 1])


def main() -> None:
    """Continue the checkpoint at each fixed step and print how the swing develops."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("point", help=POINT_HELP)
    parser.add_argument("--dt", type=float, nargs="+", required=True, help="fixed steps [1/gd0]")
    parser.add_argument("--steps", type=int, default=300)
    args = parser.parse_args()
    _, _, checkpoint = checkpointed_point(args.point)
    for dt in args.dt:
        overrides = {"observers": [], "run.checkpoints": False, "integrator.fixed_dt": dt}
        sim = build_simulation(checkpointed_scene(checkpoint, overrides))
        sim.load_state_dict(checkpoint.arrays)
        first = speeds(sim)
        swinging = int(np.argmax(first))
        shown = []
        for k in range(args.steps + 1):
            if k in SHOWN or k == args.steps:
                now = first if k == 0 else speeds(sim)
                shown.append(f"step {k}: {now[swinging]:.3g} (max {now.max():.3g})")
            if k < args.steps:
                sim.step()
        print(f"dt {dt:g}, particle {swinging}: " + "; ".join(shown), flush=True)


if __name__ == "__main__":
    main()
