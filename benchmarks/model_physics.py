"""How much each modelling choice changes the seed's observables (issue 6, part 4b).

Scene: phi = 0.78, sigma~ = 5 (stress control), mu = 1, kn = 2000, kt = 1000,
N = 200, every variant started from the same packing; the first ``--transient``
strain units are discarded and eta_r, Z_mu and n_3 (loops of order 3 of the
frictional network, method ``"paper"``) are strain-averaged over the rest, with
block standard errors (8 blocks). eta_r is averaged exactly over each sampling
interval (sigma~ dt / dgamma, so its mean is sigma~ / <gd~>_t); the average of
the instantaneous sigma~ / gd~ at the samples is printed too (they differ when
gd~ comes close to zero, as without any dashpot). The variants change one choice each against
the baseline (the seed's defaults: tangential lubrication, contact dashpot
tau = 1e-3, CLM bound ``mu (F_n - F0)``, Jeffrey rotation stresslet):

- normal-only lubrication (XA, XG, XM);
- lubrication at contact instead of the dashpot (``relaxation_time <= 0``);
- the paper's Coulomb bound ``mu F_n`` (PHYSICS.md §6.4);
- LF_DEM's rotation stresslet (YM, PHYSICS.md §4.4);
- no lubrication (drag + springs + CLM + dashpot);
- no lubrication and no dashpot (drag + springs + CLM: diagonal solve).

Integration: Euler with disp_max = 1e-3 and dt_max = min(tau_n, tau_t), half
the Euler stability limit of PHYSICS.md §8.4 (``--no-dt-cap`` drops the cap;
``benchmarks/accuracy.py`` shows why it is there). Prints the table (each
difference to the baseline with its combined error and its size in those
errors), writes ``docs/figures/model_physics.csv`` and ``model_physics.png``.

Run: ``python -m benchmarks.model_physics`` (about 30 minutes on 2 shared
cores); tighter: ``--n 1000 --strain 20`` (errors shrink about as
1/sqrt(N x averaged strain), i.e. by about 5 from the default).
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass, field

import numpy as np

from benchmarks.common import (
    FIGURES,
    SEED_DASHPOT,
    machine_note,
    packed_state,
    print_table,
    relaxation_times,
    save_figure,
    seed_models,
    strain_averaged_viscosity,
    write_csv,
)
from framework.control import StressControl
from framework.errors import LoopdemError
from framework.integrators import StepRule
from framework.simulation import Simulation
from framework.statistics import Average, strain_average
from models.contact import ContactDashpot
from observers.loops import Loops
from observers.rheology import Rheology

STRESS = 5.0
KN = 2000.0


@dataclass(frozen=True)
class Variant:
    """One modelling choice against the baseline."""

    name: str
    options: dict = field(default_factory=dict)

    @property
    def dashpot_time(self) -> float:
        dashpot = self.options.get("dashpot", SEED_DASHPOT)
        return dashpot.relaxation_time if dashpot is not None else 0.0


VARIANTS = [
    Variant("baseline (seed defaults)"),
    Variant("normal-only lubrication", {"lubrication": "normal"}),
    Variant("lubrication at contact", {"dashpot": ContactDashpot(relaxation_time=-1.0)}),
    Variant("CLM bound mu F_n", {"bound": "mu_Fn"}),
    Variant("LF_DEM rotation stresslet", {"rotation_stresslet": "lfdem"}),
    Variant("no lubrication (dashpot)", {"lubrication": None}),
    Variant("no lubrication, no dashpot", {"lubrication": None, "dashpot": None}),
]


def dt_cap(variant: Variant) -> float:
    """min(tau_n, tau_t) of the variant's contacts (no dashpot: drag only in the normal mode)."""
    kt = KN / 2
    if variant.options.get("dashpot", SEED_DASHPOT) is None:
        return min(1.0 / (2.0 * KN), 1.0 / (3.5 * kt))  # drag alone (PHYSICS.md §8.4)
    return min(relaxation_times(KN, kt, variant.dashpot_time))


def run_variant(variant: Variant, args: argparse.Namespace) -> dict:
    rheology = Rheology(every=args.every)
    loops = Loops(every=args.loops_every)
    cap = None if args.no_dt_cap else dt_cap(variant)
    sim = Simulation(
        packed_state(args.n, 0.78), seed_models(kn=KN, **variant.options), StressControl(STRESS),
        step_rule=StepRule(disp_max=args.disp_max, dt_max=cap), observers=[rheology, loops],
    )  # fmt: skip
    started = time.perf_counter()
    status = "ok"
    try:
        sim.run(strain=args.strain)
    except LoopdemError as error:
        status = f"failed at strain {sim.state.strain:.3g}: {error}"
    seconds = time.perf_counter() - started
    columns = rheology.columns()
    arrays = loops.as_arrays()
    out = {
        "variant": variant.name, "status": status, "dt_max": cap or math.nan,
        "strain": sim.state.strain, "steps": sim.state.step, "seconds": seconds,
        "seconds_per_strain": seconds / max(sim.state.strain, 1e-12),
        "steps_per_strain": sim.state.step / max(sim.state.strain, 1e-12),
        "max_overlap": float(np.max(columns["max_overlap"])),
        # exact strain average over each interval, sigma~ dt / dgamma (= sigma~ / <gd~>_t)
        "eta_r": strain_averaged_viscosity(columns, STRESS, args.transient),
        "Z_mu": strain_average(columns["strain"], columns["Z_mu"], args.transient),
        "n_3": strain_average(arrays["strain"], arrays["n_3"], args.transient),
        # the average of the instantaneous sigma~ / gd~ at the samples (PHYSICS.md §9)
        "eta_samples": strain_average(columns["strain"], columns["eta_r"], args.transient),
    }  # fmt: skip
    return out


OBSERVABLES = ["eta_r", "Z_mu", "n_3"]


def differences(results: list[dict]) -> None:
    base = results[0]
    for r in results:
        for key in OBSERVABLES:
            mine, ref = r[key], base[key]
            r[f"d_{key}"] = mine.mean - ref.mean
            r[f"d_{key}_error"] = math.hypot(mine.error, ref.error)
            r[f"d_{key}_sigmas"] = (
                abs(r[f"d_{key}"]) / r[f"d_{key}_error"] if r[f"d_{key}_error"] > 0 else math.nan
            )


def plot(results: list[dict], n: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 5), sharey=True)
    y = np.arange(len(results))
    labels = [r["variant"] for r in results]
    titles = {"eta_r": "eta_r (strain average, = sigma~ / <gd~>_t)", "Z_mu": "Z_mu",
              "n_3": f"n_3 (loops of order 3 per snapshot, N = {n})"}  # fmt: skip
    for ax, key in zip(axes, OBSERVABLES, strict=True):
        means = [r[key].mean for r in results]
        errors = [r[key].error for r in results]
        base, base_error = means[0], errors[0]
        ax.axvspan(base - base_error, base + base_error, color="grey", alpha=0.25,
                   label="baseline +- 1 sigma")  # fmt: skip
        ax.errorbar(means, y, xerr=errors, fmt="o", color="tab:blue", capsize=3)
        for k, r in enumerate(results[1:], start=1):
            ax.annotate(f"{r[f'd_{key}_sigmas']:.1f} sigma", (means[k], k), xytext=(0, 7),
                        textcoords="offset points", fontsize=7, ha="center")  # fmt: skip
        ax.set_title(titles[key], fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].set_yticks(y, labels)
    axes[0].invert_yaxis()
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Modelling choices at phi 0.78, sigma~ {STRESS:g}, N = {n} (error bars: block "
                 "standard errors; labels: |difference to baseline| in combined errors)",
                 fontsize=10)  # fmt: skip
    fig.tight_layout()
    save_figure(fig, "model_physics.png")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200)
    parser.add_argument("--strain", type=float, default=4.0)
    parser.add_argument("--transient", type=float, default=1.0)
    parser.add_argument("--every", type=float, default=0.02)
    parser.add_argument("--loops-every", type=float, default=0.05)
    parser.add_argument("--disp-max", type=float, default=1e-3)
    parser.add_argument("--no-dt-cap", action="store_true")
    parser.add_argument(
        "--variants",
        type=int,
        nargs="+",
        default=list(range(len(VARIANTS))),
        help="indices into the variant list (0 = baseline, always run)",
    )
    args = parser.parse_args()  # fmt: skip
    print(machine_note())
    started = time.perf_counter()
    chosen = [VARIANTS[0]] + [VARIANTS[k] for k in args.variants if k != 0]
    results = []
    for variant in chosen:
        r = run_variant(variant, args)
        results.append(r)
        print(f"  {variant.name:>28}: {r['steps']} steps, {r['seconds']:.0f} s, "
              f"eta_r {r['eta_r'].mean:.1f} +- {r['eta_r'].error:.1f}  {r['status'][:80]}",
              flush=True)  # fmt: skip
    differences(results)

    def cell(a: Average) -> str:
        return f"{a.mean:.3g} +- {a.error:.2g}"

    print(f"\nN = {args.n}, strain {args.strain} (first {args.transient} discarded), "
          f"sigma~ {STRESS:g}, phi 0.78")  # fmt: skip
    print_table(
        ["variant", "eta_r", "d eta_r [sigma]", "Z_mu", "d Z_mu [sigma]", "n_3", "d n_3 [sigma]",
         "eta (samples)", "s/strain", "steps/strain", "max overlap", "status"],
        [[r["variant"], cell(r["eta_r"]), f"{r['d_eta_r']:+.3g} ({r['d_eta_r_sigmas']:.1f})",
          cell(r["Z_mu"]), f"{r['d_Z_mu']:+.3g} ({r['d_Z_mu_sigmas']:.1f})", cell(r["n_3"]),
          f"{r['d_n_3']:+.3g} ({r['d_n_3_sigmas']:.1f})", cell(r["eta_samples"]),
          r["seconds_per_strain"], r["steps_per_strain"], r["max_overlap"], r["status"][:40]]
         for r in results],
    )  # fmt: skip
    headers = ["variant", "status", "n", "strain", "transient", "dt_max", "steps_per_strain",
               "seconds_per_strain", "max_overlap", "eta_samples_mean",
               "eta_samples_error"]  # fmt: skip
    rows = []
    for r in results:
        row = [r["variant"], r["status"], args.n, r["strain"], args.transient, r["dt_max"],
               r["steps_per_strain"], r["seconds_per_strain"], r["max_overlap"],
               r["eta_samples"].mean, r["eta_samples"].error]  # fmt: skip
        for key in OBSERVABLES:
            row += [r[key].mean, r[key].error, r[key].samples, r[f"d_{key}"],
                    r[f"d_{key}_error"], r[f"d_{key}_sigmas"]]  # fmt: skip
        rows.append(row)
    for key in OBSERVABLES:
        headers += [f"{key}_mean", f"{key}_error", f"{key}_samples", f"d_{key}",
                    f"d_{key}_error", f"d_{key}_sigmas"]  # fmt: skip
    write_csv(FIGURES / "model_physics.csv", headers, rows)
    plot(results, args.n)
    print(f"\ntotal {time.perf_counter() - started:.0f} s; {machine_note()}")


if __name__ == "__main__":
    main()
