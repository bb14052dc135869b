"""Steps per second of the contact-only scene, with and without the implicit dashpot.

Scene (issue 2): drag + linear springs + CLM (mu = 1), stress control at
sigma~ = 10, phi = 0.78, no lubrication; once without dashpot (diagonal solve,
no sparse matrix) and once with the implicit dashpot (sparse solve). Prints the
steps per second, strain units per hour and the split of a step's time.

Run: ``python -m benchmarks.step_rate [--sizes 250 1000 4000 16000] [--steps 400]``.
"""

from __future__ import annotations

import argparse

from benchmarks.common import print_table, seed_scene, time_steps
from models.contact import ContactDashpot

SECTIONS = ["neighbours", "contacts", "model:contact", "model:stokes_drag", "assembly",
            "factorization", "solve", "stress", "integrate", "observers"]  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[250, 1000, 4000, 16000])
    parser.add_argument("--steps", type=int, default=400)
    args = parser.parse_args()
    rows, splits = [], []
    for dashpot in (None, ContactDashpot(relaxation_time=1e-3)):
        for n in args.sizes:
            sim = seed_scene(n, stress=10.0, kn=2000.0, lubrication=False, dashpot=dashpot)
            seconds, steps = time_steps(sim, max(50, args.steps * 1000 // max(n, 1000)))
            strain_per_hour = 3600.0 / seconds * sim.strain_per_step
            label = "dashpot" if dashpot else "springs only"
            counters = sim.solver.counters
            rows.append([label, n, 1e3 * seconds, 1.0 / seconds, strain_per_hour,
                         counters.factorizations, counters.diagonal_solves])  # fmt: skip
            share = {k: 1e3 * v / steps for k, v in sim.timers.seconds.items()}
            splits.append([label, n] + [share.get(k, 0.0) for k in SECTIONS])
    print("Contact-only scene, phi = 0.78, sigma~ = 10, kn = 2000, kt = 1000, CLM mu = 1")
    print_table(["model", "N", "ms/step", "steps/s", "strain/h", "factorizations",
                 "diagonal solves"], rows)  # fmt: skip
    print("\nTime per step by section [ms]")
    print_table(["model", "N"] + SECTIONS, splits)


if __name__ == "__main__":
    main()
