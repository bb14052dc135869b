r"""The relative step rule against the displacement rule and the error control (issue 24).

Two parts (docs/accuracy-and-speed.md, section 10):

``study DIR`` reads the results table of the sweep ``configs/studies/step_rules.yaml``
(N = 500) together with the implicit-springs study of the same scenes
(``docs/figures/implicit_springs.csv``: the capped explicit references, implicit
disp_max 1e-3 and 3e-3, error control 1e-4) and prints, scene by scene, the steps and
CPU seconds per strain unit, the averages of eta_r, Z_mu and n_3 with their block
errors, each one's distance from the reference in combined errors, and per setting a
chi^2 over every scene and observable; it writes ``docs/figures/step_rules.csv`` and
the chart ``step_rules.png`` (CPU per strain unit against the largest distance).

``n2000`` runs the thickened state at N = 2000 (phi 0.78, sigma~ 30, kn 3000, mu 1
and mu 10) from one fixed start over one fixed strain window with each setting, in
one process, and prints the steps and CPU per strain unit, what set the steps, the
contact flips per strain unit, and the time split of a step in CPU time
(``docs/figures/step_rules_n2000.csv``).

Run::

    OMP_THREAD_LIMIT=1 OPENBLAS_NUM_THREADS=1 python -m benchmarks.step_rules n2000
    python -m benchmarks.step_rules study runs/step_rules
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from pathlib import Path

import numpy as np

from benchmarks.common import (
    FIGURES,
    machine_note,
    print_table,
    save_figure,
    time_sections_in_process_time,
    write_csv,
)
from framework.config import load_scene
from workflows.build import build_simulation

SEED_SCENE = Path(__file__).resolve().parents[1] / "configs" / "seed_base.yaml"

#: the settings of the N = 2000 comparison: name -> integrator keys (implicit springs)
N2000_SETTINGS = {
    "disp 1e-3": {},
    "relative 0.1": {"integrator.step_rule": "relative", "integrator.relative_tolerance": 0.1},
    "relative 0.2": {"integrator.step_rule": "relative", "integrator.relative_tolerance": 0.2},
    "relative 0.4": {"integrator.step_rule": "relative", "integrator.relative_tolerance": 0.4},
}
#: the sections of the step, in the order of the table (framework.timing)
SECTIONS = (
    "factorization", "solve", "assembly", "pattern", "model:lubrication", "model:contact",
    "model:stokes_drag", "stress", "neighbours", "contacts", "integrate", "step_rule",
    "observers",
)  # fmt: skip


def thickened_scene(
    n: int, mu: float, changes: dict, observers: list | None = None, stress: float = 30.0
):
    """The seed scene at phi 0.78 under ``stress``, implicit springs.

    kn = max(1e3, 100 sigma~), kt = kn / 2 (kn 3000 at sigma~ 30).
    """
    kn = max(1e3, 100.0 * stress)
    overrides = {
        "particles.n": n, "control.stress": stress,
        "models.linear_spring_contact.kn": kn, "models.linear_spring_contact.kt": kn / 2,
        "models.linear_spring_contact.friction.mu": mu, "integrator.springs": "implicit",
        "observers": observers or [], "run.jam_viscosity": None, "run.checkpoints": False,
        **changes,
    }  # fmt: skip
    return load_scene(SEED_SCENE, overrides)


def fixed_start(
    n: int, mu: float, strain: float, folder: Path, stress: float = 30.0
) -> dict[str, np.ndarray]:
    """The state after ``strain`` from the packing (relative rule 0.2), cached in ``folder``."""
    path = folder / f"start_n{n}_mu{mu:g}_stress{stress:g}_strain{strain:g}.npz"
    if not path.exists():
        scene = thickened_scene(n, mu, N2000_SETTINGS["relative 0.2"], stress=stress)
        sim = build_simulation(scene)
        started = time.process_time()
        sim.run(until_strain=strain)
        print(f"start, mu {mu:g}, sigma~ {stress:g}: {sim.state.step} steps to strain "
              f"{strain:g}, {time.process_time() - started:.0f} CPU s", flush=True)  # fmt: skip
        folder.mkdir(parents=True, exist_ok=True)
        np.savez(path, **sim.state_dict())
    with np.load(path) as saved:
        return {k: saved[k] for k in saved.files}


#: the settings of the paired-trajectory comparison (implicit springs), the first the
#: reference: ten times finer than today's disp_max
TRAJECTORY_SETTINGS = {
    "disp 1e-4 (reference)": {"integrator.disp_max": 1e-4},
    "disp 1e-3": {},
    "disp 3e-3": {"integrator.disp_max": 3e-3},
    "error 1e-4": {"integrator.error_tolerance": 1e-4},
    "error 3e-4": {"integrator.error_tolerance": 3e-4},
    **{name: N2000_SETTINGS[name] for name in ("relative 0.1", "relative 0.2", "relative 0.4")},
}


def trajectories(n: int, window: float, out: Path) -> None:
    """Paired trajectory errors from one start over ``window`` (the method of section 1)."""
    from benchmarks.common import rms_difference

    records = []
    for mu, stress in ((1.0, 30.0), (10.0, 10.0)):
        start = fixed_start(n, mu, 1.0, out, stress)
        finals = {}
        for setting, changes in TRAJECTORY_SETTINGS.items():
            sim = build_simulation(thickened_scene(n, mu, changes, stress=stress))
            sim.load_state_dict(start)
            strain0, step0, started = sim.state.strain, sim.state.step, time.process_time()
            sim.run(until_strain=strain0 + window)
            finals[setting] = sim.state.positions.copy()
            reference = finals[next(iter(TRAJECTORY_SETTINGS))]
            records.append({
                "mu": mu, "sigma": stress, "setting": setting,
                "steps_per_strain": (sim.state.step - step0) / window,
                "cpu_per_strain_s": (time.process_time() - started) / window,
                "rms_error": rms_difference(sim.state.positions, reference, sim.state.box),
            })  # fmt: skip
            print(records[-1], flush=True)
    headers = list(records[0])
    print(machine_note())
    print_table(headers, [[r[h] for h in headers] for r in records])
    write_csv(
        FIGURES / "step_rules_trajectories.csv", headers, [[r[h] for h in headers] for r in records]
    )


def window_run(n: int, mu: float, setting: str, start: dict, window: float, out: Path) -> dict:
    """One setting from the fixed start over ``window``: cost, counters, time split."""
    observers = [
        {"type": "rheology", "every": window / 5},
        {"type": "loops", "every": window / 5},
        {"type": "mcap", "every": window / 5},
    ]
    scene = thickened_scene(n, mu, N2000_SETTINGS[setting], observers)
    sim = build_simulation(scene, out / f"mu{mu:g}_{setting.replace(' ', '_')}")
    sim.load_state_dict(start)
    strain0, time0, step0 = sim.state.strain, sim.state.time, sim.state.step
    sim.timers.reset()
    started = time.process_time()
    sim.run(until_strain=strain0 + window)
    cpu = time.process_time() - started
    steps = sim.state.step - step0
    counters = sim.integrator.counters.as_dict()
    record = {
        "mu": mu, "setting": setting, "steps": steps, "steps_per_strain": steps / window,
        "cpu_per_strain_min": cpu / window / 60, "ms_per_step": 1e3 * cpu / steps,
        "eta_r": 30.0 * (sim.state.time - time0) / window,
        "flips_per_strain": (counters["stick_slip_flips"] + counters["critical_load_flips"])
        / window,
        "redos_per_step": (counters["redone_for_speed"] + counters["redone_for_target"]) / steps,
        "set_by": ", ".join(
            f"{k[7:]} {v / steps:.0%}" for k, v in counters.items() if k.startswith("set_by_")
        ),
        "max_overlap": sim.max_overlap(),
    }  # fmt: skip
    for section in SECTIONS:
        record[section] = 1e3 * sim.timers.seconds.get(section, 0.0) / steps
    record["other"] = record["ms_per_step"] - sum(record[s] for s in SECTIONS)
    return record


def n2000(n: int, start_strain: float, window: float, settings: list[str], out: Path) -> None:
    time_sections_in_process_time()
    records = []
    for mu in (1.0, 10.0):
        start = fixed_start(n, mu, start_strain, out)
        for setting in settings:
            record = window_run(n, mu, setting, start, window, out)
            records.append(record)
            print(f"{record['mu']:g} {setting}: {record['steps_per_strain']:.0f} steps/strain, "
                  f"{record['cpu_per_strain_min']:.1f} CPU min/strain, {record['set_by']}",
                  flush=True)  # fmt: skip
    headers = list(records[0])
    print(machine_note())
    print_table(headers[:10], [[r[h] for h in headers[:10]] for r in records])
    split = [[r["mu"], r["setting"], *(r[s] for s in SECTIONS), r["other"]] for r in records]
    print_table(["mu", "setting", *SECTIONS, "other"], split)
    write_csv(FIGURES / f"step_rules_n{n}.csv", headers, [[r[h] for h in headers] for r in records])


#: the implicit-springs study of the same scenes (section 6 of the accuracy page)
SECTION_6 = FIGURES / "implicit_springs.csv"
REFERENCE = "explicit, dt <= tau"
#: the observables compared: table column, label
OBSERVABLES = (("eta_steady", "eta_r"), ("Z_mu", "Z_mu"), ("n_3", "n_3"))


def setting_of(row: dict) -> str:
    """The name of the setting a study row ran (the names of section 6 for its settings)."""

    def value(key: str) -> object:
        item = row.get(f"integrator.{key}")
        return None if isinstance(item, float) and not math.isfinite(item) else item

    if value("springs") != "implicit":
        return REFERENCE if value("dt_max") is not None else "explicit, disp 1e-3"
    if value("step_rule") == "relative":
        return f"implicit, relative {float(value('relative_tolerance')):g}"  # type: ignore[arg-type]
    if value("error_tolerance") is not None:
        return f"implicit, error {float(value('error_tolerance')):.0e}".replace("e-0", "e-")  # type: ignore[arg-type]
    return f"implicit, disp {float(value('disp_max')):.0e}".replace("e-0", "e-")  # type: ignore[arg-type]


def study_records(folder: Path) -> list[dict]:
    """Section 6's records and this study's, one per (scene, setting)."""
    from workflows.sweep.table import read_table

    records = []
    with open(SECTION_6, newline="") as handle:
        for row in csv.DictReader(handle):
            number = {k: float(v) if v else math.nan for k, v in row.items()
                      if k not in ("variant", "status")}  # fmt: skip
            records.append({
                "phi": 0.78, "mu": number["mu"], "sigma": number["sigma"],
                "setting": row["variant"], "source": "section 6", "status": row["status"],
                "strain": number["strain_reached"], "steps_per_strain": number["steps_per_strain"],
                "cpu_per_strain_s": math.nan, "redos_per_step": number["redos_per_step"],
                "flips_per_strain": math.nan, "max_overlap": number["max_overlap"],
                **{f"{label}{k}": number[f"{label}{k}"]
                   for _, label in OBSERVABLES for k in ("", "_err")},
            })  # fmt: skip
    table = read_table(folder)
    for n in range(len(table["point_id"])):
        row = {k: v[n] for k, v in table.items()}
        reached = float(row["strain_reached"])
        steps = float(row["steps"])
        flips = float(row.get("stick_slip_flips", math.nan)) + float(
            row.get("critical_load_flips", math.nan)
        )
        records.append({
            "phi": float(row["phi"]), "mu": float(row["mu"]), "sigma": float(row["sigma"]),
            "setting": setting_of(row), "source": "this study", "status": row["status"],
            "strain": reached, "steps_per_strain": steps / reached,
            "cpu_per_strain_s": _cpu_per_step(row) * steps / reached,
            "redos_per_step": (float(row.get("redone_for_speed", 0) or 0)
                               + float(row.get("redone_for_target", 0) or 0)) / steps,
            "flips_per_strain": flips / reached, "max_overlap": float(row["max_overlap_max"]),
            **{f"{label}{k}": float(row[f"{column}{suffix}"])
               for column, label in OBSERVABLES
               for k, suffix in (("", "_mean"), ("_err", "_err"))},
        })  # fmt: skip
    return records


def _cpu_per_step(row: dict) -> float:
    """CPU seconds per step of a sweep row, from the steps its ``cpu_s`` covers.

    ``cpu_steps`` where the row has it; rows written before it record the CPU of their
    last segment only, whose steps the ``set_by_*`` counters count.
    """

    def number(value: object) -> float:
        try:
            found = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            return 0.0
        return found if math.isfinite(found) else 0.0

    covered = number(row.get("cpu_steps"))
    if not covered > 0:
        covered = sum(number(v) for k, v in row.items() if k.startswith("set_by_"))
    return number(row.get("cpu_s")) / covered if covered > 0 else math.nan


def compare(records: list[dict]) -> list[dict]:
    """Each record's distance from its scene's reference, in combined errors, per observable."""
    for record in records:
        scene = (record["phi"], record["mu"], record["sigma"])
        references = [r for r in records if (r["phi"], r["mu"], r["sigma"]) == scene
                      and r["setting"] == REFERENCE and r["status"] == "completed"]  # fmt: skip
        reference = references[0] if references else None
        for _, label in OBSERVABLES:
            distance = math.nan
            if reference is not None and record is not reference:
                scale = math.hypot(record[f"{label}_err"], reference[f"{label}_err"])
                if scale > 0:
                    distance = (record[label] - reference[label]) / scale
            record[f"{label}_sigmas"] = distance
        if reference is not None:
            record["fewer_steps"] = reference["steps_per_strain"] / record["steps_per_strain"]
        else:
            record["fewer_steps"] = math.nan
    return records


def chi_squared(records: list[dict]) -> list[dict]:
    """Per setting: chi^2 of its distances over every scene and observable, and its p-value.

    Only runs that flowed to their end count (a jammed run's averages are not those of
    the flowing state); the three observables of one run are correlated, so the
    p-value is indicative.
    """
    from scipy.stats import chi2

    summary = []
    for setting in sorted({r["setting"] for r in records} - {REFERENCE}):
        distances = [
            r[f"{label}_sigmas"]
            for r in records
            if r["setting"] == setting and r["status"] == "completed"
            for _, label in OBSERVABLES
            if math.isfinite(r[f"{label}_sigmas"])
        ]
        if not distances:
            continue
        value = float(np.sum(np.square(distances)))
        summary.append({
            "setting": setting, "terms": len(distances), "chi2": value,
            "p": float(chi2.sf(value, len(distances))),
            "largest": float(np.max(np.abs(distances))),
            "mean_distance": float(np.mean(distances)),
        })  # fmt: skip
    return summary


STUDY_HEADERS = [
    "phi", "mu", "sigma", "setting", "source", "status", "strain", "steps_per_strain",
    "fewer_steps", "cpu_per_strain_s", "redos_per_step", "flips_per_strain", "eta_r",
    "eta_r_err", "eta_r_sigmas", "Z_mu", "Z_mu_err", "Z_mu_sigmas", "n_3", "n_3_err",
    "n_3_sigmas", "max_overlap",
]  # fmt: skip


def plot_study(records: list[dict]) -> Path:
    """Steps per strain unit against the largest distance from the reference, per scene."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = sorted({(r["phi"], r["mu"], r["sigma"]) for r in records})
    settings = sorted({r["setting"] for r in records} - {REFERENCE})
    markers = dict(zip(settings, "os^vDP*Xhd<>", strict=False))
    fig, ax = plt.subplots(figsize=(9, 6))
    for colour, scene in zip(plt.cm.viridis(np.linspace(0, 0.9, len(scenes))), scenes, strict=True):
        for r in records:
            if (r["phi"], r["mu"], r["sigma"]) != scene or r["setting"] == REFERENCE:
                continue
            distance = max(abs(r[f"{label}_sigmas"]) for _, label in OBSERVABLES)
            if r["status"] == "jammed" or not math.isfinite(distance):
                continue
            ax.scatter(r["steps_per_strain"], distance, marker=markers[r["setting"]],
                       color=colour, s=50)  # fmt: skip
        ax.plot([], [], color=colour, lw=6, label=f"phi {scene[0]:g}, mu {scene[1]:g}, "
                f"sigma~ {scene[2]:g}")  # fmt: skip
    for setting, marker in markers.items():
        ax.scatter([], [], marker=marker, color="0.3", label=setting)
    ax.axhline(2.0, color="0.5", ls="--", lw=1)
    ax.set_xscale("log")
    ax.set_xlabel("steps per strain unit (N = 500)")
    ax.set_ylabel("largest |distance| from the capped reference [combined errors]")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("Relative step rule, displacement rule, error control: cost against accuracy")
    fig.tight_layout()
    return save_figure(fig, "step_rules.png")


def study(folder: Path) -> None:
    records = study_records(folder)
    for record in records:  # sigma~ as written in the scene files (0.3, not 0.30000000000000004)
        record["sigma"] = float(f"{record['sigma']:.6g}")
    scenes = {(r["phi"], r["mu"], r["sigma"]) for r in records if r["source"] == "this study"}
    records = compare([r for r in records if (r["phi"], r["mu"], r["sigma"]) in scenes])
    records.sort(key=lambda r: (r["phi"], r["mu"], r["sigma"], r["setting"]))
    print(machine_note())
    print_table(STUDY_HEADERS, [[r[h] for h in STUDY_HEADERS] for r in records])
    summary = chi_squared(records)
    print_table(list(summary[0]), [list(s.values()) for s in summary])
    write_csv(
        FIGURES / "step_rules.csv", STUDY_HEADERS, [[r[h] for h in STUDY_HEADERS] for r in records]
    )
    print(f"wrote {plot_study(records)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parts = parser.add_subparsers(dest="part", required=True)
    large = parts.add_parser("n2000", help="the fixed-window comparison at N = 2000")
    large.add_argument("--n", type=int, default=2000)
    large.add_argument("--start", type=float, default=0.5, help="strain of the fixed start")
    large.add_argument("--window", type=float, default=0.1, help="strain window")
    large.add_argument("--settings", nargs="+", default=list(N2000_SETTINGS))
    large.add_argument("--out", type=Path, default=Path("runs/step_rules_n2000"))
    paired = parts.add_parser("trajectories", help="paired trajectory errors from one start")
    paired.add_argument("--n", type=int, default=500)
    paired.add_argument("--window", type=float, default=0.05, help="strain window")
    paired.add_argument("--out", type=Path, default=Path("runs/step_rules_trajectories"))
    study_parser = parts.add_parser("study", help="the N = 500 study's table and chart")
    study_parser.add_argument("folder", type=Path)
    args = parser.parse_args()
    if args.part == "n2000":
        n2000(args.n, args.start, args.window, args.settings, args.out)
    elif args.part == "trajectories":
        trajectories(args.n, args.window, args.out)
    else:
        study(args.folder)


if __name__ == "__main__":
    main()
