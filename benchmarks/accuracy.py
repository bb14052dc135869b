"""Accuracy against cost of the integrators and step rules (issue 6, part 1).

Two scenes, both started from the same pre-sheared state for every setting:

- ``smooth``: frictionless, rate-controlled (gd = 1), phi = 0.70, N = 200;
  drag, tangential lubrication, normal springs kn = 2000 with the normal
  dashpot (tau = 1e-3), no tangential springs.
- ``seed``: the seed's scene, CLM mu = 1, stress control sigma~ = 5,
  phi = 0.78, N = 200; drag, tangential lubrication, kn = 2000, kt = 1000,
  contact dashpot tau = 1e-3.

Methods: Euler and predictor–corrector (PC), each with the adaptive step
(disp_max ladder) and with a fixed-dt ladder. Error measures:

(a) trajectory error: RMS particle displacement (Lees–Edwards aware) after a
    short strain against a reference run of PC with a step half the smallest
    of the ladder (deterministic; its slope is the convergence order);
(b) error of the strain-averaged eta_r and Z_mu (Z in the frictionless scene)
    over a longer strain against PC with the smallest step of the statistics
    ladder, with the combined block standard error of both runs drawn. Under
    stress control eta_r is averaged exactly over each sampling interval,
    sigma~ dt / dgamma (:func:`benchmarks.common.strain_averaged_viscosity`).

Cost: wall seconds per strain unit and steps per strain of each run. The first
stretch of every statistics run is its trajectory-error run (same trajectory).
Prints tables, writes ``docs/figures/accuracy.csv`` and ``docs/figures/accuracy.png``.

Run: ``python -m benchmarks.accuracy`` (about 15 CPU minutes; it took an hour of
wall time on the 2 shared cores at load 6-9); bigger: ``--n 500 --stat-strain 10
--stat-disp-min 1e-4``. ``--scenes smooth --merge`` redoes one scene and keeps the
other's rows; ``--plot-only`` redraws from the CSV; the chart's cost axis is CPU
seconds (``--wall`` for wall seconds).
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from benchmarks.common import (
    FIGURES,
    machine_note,
    packed_state,
    print_table,
    read_csv,
    relaxation_times,
    rms_difference,
    save_figure,
    seed_models,
    strain_averaged_viscosity,
    write_csv,
)
from framework.box import LeesEdwardsBox
from framework.control import Control, RateControl, StressControl
from framework.errors import LoopdemError
from framework.integrators import Euler, Integrator, PredictorCorrector, StepRule
from framework.simulation import Simulation
from framework.state import State
from framework.statistics import strain_average
from models.contact import ContactDashpot
from observers.rheology import Rheology

DISP_LADDER = [1e-2, 3e-3, 1e-3, 3e-4, 1e-4]
#: the settings a user gets without choosing (loopdem's Euler, LF_DEM's PC)
DEFAULT_DISP = 1e-3


@dataclass
class Scene:
    """One scene of the study and its step ladders."""

    name: str
    area_fraction: float
    control: Callable[[], Control]
    models: Callable[[], list]
    kn: float
    kt: float
    traj_strain: float
    stat_strain: float
    fixed: list[float]
    stat_fixed: list[float]
    every: float
    coordination: str  # "Z_mu" or "Z"
    label: str
    stress: float | None = None  # sigma~ under stress control

    @property
    def dt_cap(self) -> float:
        """The smaller relaxation time, half the analytic Euler limit (PHYSICS.md §8.4)."""
        return min(relaxation_times(self.kn, self.kt, 1e-3))


def scenes(stat_strain: float | None) -> dict[str, Scene]:
    smooth = Scene(
        "smooth", 0.70, lambda: RateControl(1.0),
        lambda: seed_models(kn=2000.0, mu=None,
                            dashpot=ContactDashpot(relaxation_time=1e-3, tangential=False)),
        kn=2000.0, kt=0.0, traj_strain=0.1, stat_strain=stat_strain or 3.0,
        fixed=[1e-3, 5e-4, 2e-4, 1e-4, 5e-5], stat_fixed=[1e-3, 5e-4], every=0.01,
        coordination="Z", label="smooth: frictionless, rate control, phi 0.70",
    )  # fmt: skip
    seed = Scene(
        "seed", 0.78, lambda: StressControl(5.0), lambda: seed_models(kn=2000.0),
        kn=2000.0, kt=1000.0, traj_strain=0.05, stat_strain=stat_strain or 1.0,
        fixed=[2e-3, 1e-3, 5e-4, 2e-4], stat_fixed=[1e-3], every=0.005,
        coordination="Z_mu", label="seed: CLM mu 1, stress control sigma~ 5, phi 0.78",
        stress=5.0,
    )  # fmt: skip
    return {"smooth": smooth, "seed": seed}


@dataclass
class Result:
    """What one run measured."""

    scene: str
    integrator: str
    rule: str  # "adaptive", "capped" (adaptive with dt_max) or "fixed"
    value: float  # disp_max or dt
    dt_max: float | None = None
    role: str = ""  # "traj reference", "stat reference" or ""
    status: str = "ok"
    seconds: float = math.nan
    cpu_seconds: float = math.nan
    strain: float = math.nan
    steps: int = 0
    traj_seconds: float = math.nan
    traj_steps: int = 0
    traj_positions: np.ndarray | None = None
    traj_box: LeesEdwardsBox | None = None
    traj_eta: np.ndarray | None = None
    stat: dict = field(default_factory=dict)
    dt_median: float = math.nan
    max_overlap: float = math.nan

    @property
    def label(self) -> str:
        return f"{self.integrator} {self.rule} {self.value:g}"


def integrator_of(name: str) -> Integrator:
    return Euler() if name == "euler" else PredictorCorrector()


def step_rule_of(scene: Scene, rule: str, value: float) -> StepRule:
    if rule == "adaptive":
        return StepRule(disp_max=value)
    if rule == "capped":
        return StepRule(disp_max=value, dt_max=scene.dt_cap)
    return StepRule(fixed_dt=value)


def run_one(
    scene: Scene, start: State, integrator: str, rule: str, value: float, stat: bool,
    transient: float,
) -> Result:  # fmt: skip
    step_rule = step_rule_of(scene, rule, value)
    rheology = Rheology(every=scene.every)
    sim = Simulation(
        start.copy(), scene.models(), scene.control(), integrator=integrator_of(integrator),
        step_rule=step_rule, observers=[rheology],
    )  # fmt: skip
    result = Result(scene.name, integrator, rule, value, step_rule.dt_max)
    strain0, step0 = sim.state.strain, sim.state.step
    started, cpu_started = time.perf_counter(), time.process_time()
    try:
        sim.run(strain=scene.traj_strain)
        result.traj_seconds = time.perf_counter() - started
        result.traj_steps = sim.state.step - step0
        result.traj_positions = sim.state.positions.copy()
        box = sim.state.box
        result.traj_box = LeesEdwardsBox(box.lx, box.ly, box.offset)
        result.traj_eta = rheology.columns()["eta_r"].copy()
        if stat:
            sim.run(strain=scene.stat_strain - scene.traj_strain)
    except LoopdemError as error:
        result.status = f"failed at strain {sim.state.strain - strain0:.4g}: {error}"
    result.seconds = time.perf_counter() - started
    result.cpu_seconds = time.process_time() - cpu_started
    result.strain = sim.state.strain - strain0
    result.steps = sim.state.step - step0
    columns = rheology.columns() if rheology.records else {}
    if columns:
        result.dt_median = float(np.median(columns["dt"]))
        result.max_overlap = float(np.max(columns["max_overlap"]))
    if stat and result.status == "ok":
        shifted = dict(columns, strain=columns["strain"] - strain0)
        result.stat["eta_r"] = strain_averaged_viscosity(shifted, scene.stress, transient)
        result.stat[scene.coordination] = strain_average(
            shifted["strain"], columns[scene.coordination], transient=transient
        )
    return result


def preshear(scene: Scene, n: int, strain: float) -> State:
    sim = Simulation(
        packed_state(n, scene.area_fraction), scene.models(), scene.control(),
        step_rule=StepRule(disp_max=DEFAULT_DISP),
    )  # fmt: skip
    sim.run(strain=strain)
    return sim.state.copy()


def study(scene: Scene, args: argparse.Namespace) -> list[Result]:
    started = time.perf_counter()
    start = preshear(scene, args.n, args.preshear)
    seconds = time.perf_counter() - started
    print(f"\n[{scene.name}] pre-sheared {args.preshear} strain in {seconds:.0f} s; "
          f"dt cap of the capped rule {scene.dt_cap:.3g}")  # fmt: skip
    plan = []  # (integrator, rule, value, statistics run?, role)
    smallest, largest = min(args.disp), max(args.disp)
    for integrator in ("euler", "predictor_corrector"):
        for disp in args.disp:
            role = ""
            if integrator == "predictor_corrector" and math.isclose(disp, args.stat_disp_min):
                role = "stat reference"
            plan.append((integrator, "adaptive", disp, disp >= args.stat_disp_min, role))
        for disp in sorted({largest, DEFAULT_DISP}, reverse=True):
            plan.append((integrator, "capped", disp, disp == largest, ""))
        for dt in scene.fixed:
            stat = integrator == "euler" and dt in scene.stat_fixed
            plan.append((integrator, "fixed", dt, stat, ""))
    plan.append(("predictor_corrector", "adaptive", smallest / 2, False, "traj reference"))
    results = []
    for integrator, rule, value, stat, role in plan:
        result = run_one(scene, start, integrator, rule, value, stat, args.transient)
        result.role = role
        results.append(result)
        print(
            f"  {result.label:>28}: {result.steps:7d} steps, {result.strain:.3g} strain, "
            f"{result.seconds:7.1f} s  {result.status[:70]}",
            flush=True,
        )
    return results


def compare(scene: Scene, results: list[Result]) -> list[list]:
    traj_ref = next(r for r in results if r.role == "traj reference")
    stat_ref = next(r for r in results if r.role == "stat reference")
    rows = []
    for r in results:
        row = {"scene": scene.name, "integrator": r.integrator, "rule": r.rule, "value": r.value,
               "dt_max": r.dt_max if r.dt_max is not None else math.nan, "role": r.role,
               "status": "ok" if r.status == "ok" else "failed"}  # fmt: skip
        row["steps_per_strain"] = r.steps / r.strain if r.strain > 0 else math.nan
        row["seconds_per_strain"] = r.seconds / r.strain if r.strain > 0 else math.nan
        row["cpu_seconds_per_strain"] = r.cpu_seconds / r.strain if r.strain > 0 else math.nan
        row["dt_median"] = r.dt_median
        row["max_overlap"] = r.max_overlap
        if r.traj_positions is not None and r is not traj_ref:
            row["traj_error"] = rms_difference(r.traj_positions, traj_ref.traj_positions,
                                               traj_ref.traj_box)  # fmt: skip
            count = min(len(r.traj_eta), len(traj_ref.traj_eta))
            row["traj_eta_error"] = float(np.max(np.abs(
                r.traj_eta[:count] / traj_ref.traj_eta[:count] - 1.0)))  # fmt: skip
        else:
            row["traj_error"] = row["traj_eta_error"] = math.nan
        for key, short in (("eta_r", "eta"), (scene.coordination, "coord")):
            mine, ref = r.stat.get(key), stat_ref.stat.get(key)
            row[f"{short}_mean"] = mine.mean if mine else math.nan
            row[f"{short}_error"] = mine.error if mine else math.nan
            if mine and ref and r is not stat_ref:
                row[f"{short}_diff"] = mine.mean - ref.mean
                row[f"{short}_diff_error"] = math.hypot(mine.error, ref.error)
            else:
                row[f"{short}_diff"] = row[f"{short}_diff_error"] = math.nan
        row["coordination"] = scene.coordination
        rows.append(row)
    return rows


HEADERS = [
    "scene",
    "integrator",
    "rule",
    "value",
    "dt_max",
    "role",
    "status",
    "steps_per_strain",
    "seconds_per_strain",
    "cpu_seconds_per_strain",
    "dt_median",
    "max_overlap",
    "traj_error",
    "traj_eta_error",
    "eta_mean",
    "eta_error",
    "eta_diff",
    "eta_diff_error",
    "coordination",
    "coord_mean",
    "coord_error",
    "coord_diff",
    "coord_diff_error",
]


def read_rows(path) -> list[dict]:
    """Rows of an accuracy.csv written before, numbers as floats."""
    return read_csv(path, {"scene", "integrator", "rule", "role", "status", "coordination"})


def convergence_orders(rows: list[dict]) -> list[list]:
    """Slope of log(trajectory error) against log(steps per strain), per method."""
    out = []
    for scene in dict.fromkeys(r["scene"] for r in rows):
        for integrator in ("euler", "predictor_corrector"):
            for rule in ("adaptive", "capped", "fixed"):
                mine = [r for r in rows if (r["scene"], r["integrator"], r["rule"]) ==
                        (scene, integrator, rule) and np.isfinite(r["traj_error"])
                        and r["status"] == "ok" and r["role"] == ""]  # fmt: skip
                if len(mine) < 3:
                    continue
                x = np.log([r["steps_per_strain"] for r in mine])
                y = np.log([r["traj_error"] for r in mine])
                slope_all = -np.polyfit(x, y, 1)[0]
                fine = sorted(mine, key=lambda r: r["steps_per_strain"])[-3:]
                slope_fine = -np.polyfit(np.log([r["steps_per_strain"] for r in fine]),
                                         np.log([r["traj_error"] for r in fine]), 1)[0]  # fmt: skip
                out.append([scene, integrator, rule, len(mine), slope_all, slope_fine])
    return out


COST_LABEL = {
    "cpu_seconds_per_strain": "CPU seconds per strain unit (= wall seconds on an idle core)",
    "seconds_per_strain": "wall seconds per strain unit (shared machine)",
}


def plot(rows: list[dict], all_scenes: dict[str, Scene], cost: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    names = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(len(names), 3, figsize=(15, 4.3 * len(names)), squeeze=False)
    styles = {("euler", "adaptive"): ("tab:blue", "o-"), ("predictor_corrector", "adaptive"):
              ("tab:red", "s-"), ("euler", "fixed"): ("tab:blue", "^--"),
              ("predictor_corrector", "fixed"): ("tab:red", "v--"),
              ("euler", "capped"): ("tab:cyan", "D:"),
              ("predictor_corrector", "capped"): ("tab:orange", "D:")}  # fmt: skip
    short = {"euler": "Euler", "predictor_corrector": "PC"}
    for ax_row, name in zip(axes, names, strict=True):
        scene = all_scenes[name]
        mine = [r for r in rows if r["scene"] == name]
        panels = [("traj_error", None, f"RMS position error after strain {scene.traj_strain} [a]"),
                  ("eta_diff", "eta_diff_error", "|strain-averaged eta_r - reference| / reference"),
                  ("coord_diff", "coord_diff_error",
                   f"|strain-averaged {scene.coordination} - reference|")]  # fmt: skip
        for ax, (key, err_key, ylabel) in zip(ax_row, panels, strict=True):
            scale = {}
            if key == "eta_diff":
                ref = next(r for r in mine if r["role"] == "stat reference")
                scale = {"all": ref["eta_mean"]}
            noise = []
            for (integrator, rule), (colour, style) in styles.items():
                line = [r for r in mine if (r["integrator"], r["rule"]) == (integrator, rule)
                        and r["role"] != "traj reference" and np.isfinite(r[key])]  # fmt: skip
                line.sort(key=lambda r: r[cost])
                if not line:
                    continue
                s = scale.get("all", 1.0)
                x = np.array([r[cost] for r in line])
                y = np.abs([r[key] for r in line]) / s
                what = {"adaptive": "adaptive disp_max", "fixed": "fixed dt",
                        "capped": f"disp_max + dt_max {scene.dt_cap:.2g}"}[rule]  # fmt: skip
                label = f"{short[integrator]}, {what}"
                if err_key:
                    e = np.array([r[err_key] for r in line]) / s
                    noise.extend(e)
                    ax.errorbar(x, np.maximum(y, 1e-6), yerr=[np.minimum(e, 0.9 * y), e],
                                fmt=style, color=colour, ms=5, capsize=2, label=label)  # fmt: skip
                else:
                    ax.plot(x, y, style, color=colour, ms=5, label=label)
                for r, xi, yi in zip(line, x, y, strict=True):
                    ax.annotate(f"{r['value']:g}", (xi, max(yi, 1e-6)), fontsize=6,
                                xytext=(3, 3), textcoords="offset points")  # fmt: skip
                    if r["rule"] == "adaptive" and math.isclose(r["value"], DEFAULT_DISP):
                        ax.plot(xi, max(yi, 1e-6), "*", ms=16, mfc="none", mec="k", mew=1.3)
            if noise:
                level = float(np.nanmedian(noise))
                ax.axhline(level, color="grey", ls=":", lw=1.2)
                ax.annotate("median 1-sigma sampling error", (ax.get_xlim()[0], level),
                            fontsize=7, color="grey", va="bottom")  # fmt: skip
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xlabel(COST_LABEL[cost])
            ax.set_ylabel(ylabel, fontsize=8)
            ax.set_title(f"{scene.label}", fontsize=9)
            ax.grid(alpha=0.3, which="both")
        ax_row[0].plot([], [], "*", ms=12, mfc="none", mec="k", label="default disp_max 1e-3")
        ax_row[0].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, "accuracy.png")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", nargs="+", default=["smooth", "seed"])
    parser.add_argument("--n", type=int, default=200)
    parser.add_argument("--disp", type=float, nargs="+", default=DISP_LADDER)
    parser.add_argument(
        "--stat-disp-min",
        type=float,
        default=3e-4,
        help="smallest disp_max with a statistics run (PC there is the reference)",
    )
    parser.add_argument(
        "--stat-strain",
        type=float,
        default=None,
        help="strain of the statistics runs (default 3 smooth, 1 seed)",
    )
    parser.add_argument(
        "--transient",
        type=float,
        default=0.0,
        help="strain discarded at the start of each statistics run",
    )
    parser.add_argument("--preshear", type=float, default=0.5)
    parser.add_argument(
        "--wall", action="store_true", help="chart wall seconds instead of CPU seconds per strain"
    )
    parser.add_argument(
        "--plot-only",
        action="store_true",
        help="only redraw the chart and tables from the existing accuracy.csv",
    )
    parser.add_argument(
        "--merge",
        action="store_true",
        help="keep the rows of the other scenes from the existing accuracy.csv",
    )
    args = parser.parse_args()  # fmt: skip
    all_scenes = scenes(args.stat_strain)
    started = time.perf_counter()
    print(machine_note())
    new_rows = []
    for name in args.scenes if not args.plot_only else []:
        scene = all_scenes[name]
        new_rows.extend(compare(scene, study(scene, args)))
    rows = new_rows
    if (args.merge or args.plot_only) and (FIGURES / "accuracy.csv").exists():
        redone = set(args.scenes) if not args.plot_only else set()
        kept = [r for r in read_rows(FIGURES / "accuracy.csv") if r["scene"] not in redone]
        rows = kept + new_rows
    table = [
        [
            r["scene"],
            r["integrator"],
            r["rule"],
            r["value"],
            r["role"] or "-",
            r["status"],
            r["steps_per_strain"],
            r["seconds_per_strain"],
            r["cpu_seconds_per_strain"],
            r["dt_median"],
            r["traj_error"],
            r["eta_mean"],
            r["eta_error"],
            r["eta_diff"],
            r["coord_mean"],
            r["coord_diff"],
            r["max_overlap"],
        ]
        for r in rows
    ]
    print(f"\nN = {args.n}; trajectory reference: PC disp_max {min(args.disp) / 2:g}; "
          f"statistics reference: PC disp_max {args.stat_disp_min:g}")  # fmt: skip
    print_table(
        [
            "scene",
            "integrator",
            "rule",
            "value",
            "role",
            "status",
            "steps/strain",
            "s/strain",
            "cpu s/strain",
            "dt median",
            "traj err [a]",
            "eta_r",
            "+-",
            "d eta_r",
            "Z(_mu)",
            "d Z(_mu)",
            "max overlap",
        ],
        table,
    )
    print("\nObserved convergence order of the trajectory error (error ~ steps^-p)")
    print_table(["scene", "integrator", "rule", "points", "p (all)", "p (finest 3)"],
                convergence_orders(rows))  # fmt: skip
    write_csv(FIGURES / "accuracy.csv", HEADERS, [[r[h] for h in HEADERS] for r in rows])
    plot(rows, all_scenes, "seconds_per_strain" if args.wall else "cpu_seconds_per_strain")
    print(f"\ntotal {time.perf_counter() - started:.0f} s; {machine_note()}")


if __name__ == "__main__":
    main()
