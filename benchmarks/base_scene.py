"""Time per step of the seed's base scene with lubrication, its split, and peak memory.

Scene (issue 3): phi = 0.78, sigma~ = 3, mu = 1 (CLM), Euler, disp_max = 1e-3,
kn = 500, kt = 250, lubrication at contact as the dashpot, tangential lubrication.
Each size runs in its own process so the peak resident memory is its own.
Prints a table and draws ``docs/figures/base_scene_step_time.png``.

Run: ``python -m benchmarks.base_scene [--sizes 500 1000 4000 16000] [--steps 200]``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys

from benchmarks.common import FIGURES, print_table, seed_scene, time_steps
from models.contact import ContactDashpot

SECTIONS = ["neighbours", "model:lubrication", "model:contact", "assembly", "factorization",
            "solve", "stress", "contacts", "integrate", "observers"]  # fmt: skip


def measure(n: int, steps: int, backend: str) -> dict:
    """Run one size in this process and return its numbers."""
    sim = seed_scene(
        n, stress=3.0, kn=500.0, dashpot=ContactDashpot(relaxation_time=-1.0),
        solver_backend=backend,
    )  # fmt: skip
    seconds, taken = time_steps(sim, steps)
    steps_per_strain = 1.0 / sim.strain_per_step if sim.strain_per_step > 0 else float("nan")
    split = {k: 1e3 * v / taken for k, v in sim.timers.seconds.items()}
    return {
        "n": n,
        "backend": sim.solver.backend,
        "ms_per_step": 1e3 * seconds,
        "steps_per_strain": steps_per_strain,
        "seconds_per_strain": seconds * steps_per_strain,
        "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "pattern_builds": sim.solver.counters.pattern_builds,
        "split": split,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[500, 1000, 4000, 16000])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--backend", default="auto")
    parser.add_argument("--one", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(args.one, args.steps, args.backend)))
        return
    results = []
    for n in args.sizes:
        steps = max(30, args.steps * 1000 // max(n, 1000))
        out = subprocess.run(
            [sys.executable, "-m", "benchmarks.base_scene", "--one", str(n), "--steps",
             str(steps), "--backend", args.backend],
            check=True, capture_output=True, text=True,
        )  # fmt: skip
        results.append(json.loads(out.stdout.strip().splitlines()[-1]))
    print("Base scene: phi 0.78, sigma~ 3, mu 1 CLM, kn 500, kt 250, lubrication at contact")
    print_table(
        ["N", "backend", "ms/step", "steps/strain", "s/strain", "peak MiB", "pattern builds"],
        [[r["n"], r["backend"], r["ms_per_step"], r["steps_per_strain"], r["seconds_per_strain"],
          r["peak_mib"], r["pattern_builds"]] for r in results],
    )  # fmt: skip
    print("\nSplit of a step [ms]")
    print_table(["N"] + SECTIONS, [[r["n"]] + [r["split"].get(k, 0.0) for k in SECTIONS]
                                   for r in results])  # fmt: skip
    plot(results)


def plot(results: list[dict]) -> None:
    """Time per step of each section and in total against N (log-log)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    sizes = [r["n"] for r in results]
    ax.plot(sizes, [r["ms_per_step"] for r in results], "k-o", lw=2, label="total")
    for section in SECTIONS:
        values = [r["split"].get(section, 0.0) for r in results]
        if max(values) > 0.01:
            ax.plot(sizes, values, "-", marker=".", label=section)
    ax.axhline(15.0, color="grey", ls=":", lw=1)
    ax.annotate("target at N = 1000", (sizes[0], 15.0), va="bottom", fontsize=8, color="grey")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("N")
    ax.set_ylabel("ms per step")
    ax.set_title("Base scene (phi 0.78, sigma~ 3): time per step by section")
    ax.legend(fontsize=7, ncol=2)
    FIGURES.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(FIGURES / "base_scene_step_time.png", dpi=120)
    (FIGURES / "base_scene_step_time.json").write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
