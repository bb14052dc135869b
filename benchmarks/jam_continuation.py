"""Is a jam physical? Continue a jammed run's checkpoint with other settings and watch the strain.

A run that stopped with status ``jammed`` (framework.jamming) leaves a checkpoint.
This script loads it into the same scene with ``integrator.springs`` set as asked
(explicit by default) and the jam test off, takes ``--steps`` steps and prints, every
tenth of them, the strain advanced, the mean viscosity sigma~ Δt / Δγ since the start,
the instantaneous shear rate and the step. A state that flows again under explicit
springs would mean the implicit scheme froze it (docs/reproduction.md).

Run::

    python -m benchmarks.jam_continuation runs/point_folder --springs explicit --steps 150000
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.common import POINT_HELP, checkpointed_point
from workflows.build import build_simulation


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("point", help=POINT_HELP)
    parser.add_argument("--springs", choices=["explicit", "implicit"], default="explicit")
    parser.add_argument("--steps", type=int, default=100_000)
    args = parser.parse_args()
    overrides = {
        "integrator.springs": args.springs, "observers": [], "run.jam_viscosity": None,
        "run.checkpoints": False,
    }  # fmt: skip
    _, scene, checkpoint = checkpointed_point(args.point, overrides)
    sim = build_simulation(scene)
    sim.load_state_dict(checkpoint.arrays)
    if args.springs == "explicit":
        sim.set_spring_step(0.0)  # the checkpoint planned an implicit step
    stress = scene.control.stress
    time0, strain0, started = sim.state.time, sim.state.strain, time.perf_counter()
    print(f"from strain {strain0:.5g}, time {time0:.6g}, springs {args.springs}")
    for k in range(1, args.steps + 1):
        sim.step()
        if k % max(args.steps // 10, 1) == 0:
            elapsed, advanced = sim.state.time - time0, sim.state.strain - strain0
            eta = stress * elapsed / advanced if advanced > 0 else float("inf")
            frictional = np.count_nonzero(sim.state.contacts.friction_state >= 2)
            print(
                f"steps {k:8d}  time +{elapsed:.4g}  strain +{advanced:.4g}  mean eta_r "
                f"{eta:.4g}  gd {sim.motion().shear_rate:.3g}  dt {sim.last_dt:.3g}  "
                f"Z_mu {2 * frictional / sim.state.n_particles:.3f}  "
                f"wall {time.perf_counter() - started:.0f} s",
                flush=True,
            )


if __name__ == "__main__":
    main()
