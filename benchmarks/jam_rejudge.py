"""Re-judge the N = 500 jams with the standstill test: reruns from the committed scenes.

Each point is rebuilt from its sweep file (the scene of the committed store, same id),
with ``run.jam_test: standstill`` (window and thresholds at their defaults,
framework.jamming, PHYSICS.md §8.8) and a CPU budget instead of the viscosity
threshold that stopped it, and run from strain 0 with the sweep's observers (the
sample strains shorten steps, so they are part of the trajectory). Until the old stop
the rerun repeats the committed run only to round-off (threads, BLAS): the script
compares its samples with the committed series and records the relative difference of
eta_r at the first sample and the strain from which the two differ by more than 1e-6. A point ends
``jammed`` (standing still over the window: at which strain), ``completed`` (flowed to
strain 20) or ``undecided`` (budget spent: creeping). One row per point goes to the
CSV as soon as the point ends, so a killed session keeps the points it finished.

Run (one core, one point at a time)::

    export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
    python -m benchmarks.jam_rejudge --cpu-minutes 9      # the committed rows: 12 for the
                                                          # first point, 9 for the others
    python -m benchmarks.jam_rejudge --continue --cpu-minutes 10 --points ID [ID ...]
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from framework.checkpoint import read_checkpoint, restore
from framework.config import parse_scene
from framework.jamming import RunBudget, StandstillDetector
from workflows.build import build_simulation
from workflows.sweep.points import expand
from workflows.sweep.spec import load_sweep
from workflows.sweep.worker import _series

ROOT = Path(__file__).resolve().parent.parent
STORE = ROOT / "docs" / "sweeps" / "seed-n500" / "points"
#: the five points the N = 500 sweeps recorded as jammed, with their sweep file
JAMS = [
    ("seed_phi-n500", "area_fraction0.78_stress100-da67aa89"),
    ("seed_phi-n500", "area_fraction0.79_stress30-df7b3f1a"),
    ("seed_phi-n500", "area_fraction0.79_stress100-068f302d"),
    ("seed_mu-n500", "mu10_stress30-7ef2f320"),
    ("seed_mu-n500", "mu10_stress100-254f5973"),
]
COLUMNS = [
    "point_id", "old_status", "old_strain", "outcome", "strain_end", "jam_strain",
    "window", "still_span", "still_steps", "restarts_strain", "restarts_displacement",
    "restarts_contacts", "steps", "budget_cpu_minutes", "extra_cpu_minutes", "cpu_s",
    "wall_s", "eta_r_window", "eta_r_last_interval",
    "eta_r_last", "Z_mu_last", "n_3_last", "max_overlap_last", "rerun_first_sample_rel_diff",
    "rerun_apart_from_strain", "message",
]  # fmt: skip


def _scene(sweep_name: str, point_id: str, cpu_minutes: float) -> Any:
    sweep = load_sweep(ROOT / "configs" / "sweeps" / f"{sweep_name}.yaml")
    point = next(p for p in expand(sweep) if p.id == point_id)
    data = point.scene.model_dump(mode="json")
    data["run"].update(jam_test="standstill", budget_cpu_minutes=cpu_minutes)
    return parse_scene(data, f"{sweep_name}:{point_id}")


def _compare(series: dict[str, np.ndarray], point_id: str) -> tuple[float, float]:
    """How the rerun's eta_r samples compare with the committed ones before the old stop.

    Returns the relative difference at the first sample and the strain of the first
    sample that differs by more than 1e-6 (NaN when all shared samples agree): a rerun
    repeats the committed trajectory only to round-off (threads, BLAS), and a dense
    state amplifies that difference.
    """
    committed = np.load(STORE / f"{point_id}.series.npz")
    old = committed["rheology/eta_r"][:-1]  # the last committed sample is the stop's
    shared = min(len(old), len(series["rheology/eta_r"]))
    if shared == 0:
        return math.nan, math.nan
    difference = np.abs(series["rheology/eta_r"][:shared] / old[:shared] - 1.0)
    apart = np.flatnonzero(difference > 1e-6)
    strain = committed["rheology/strain"][apart[0]] if len(apart) else math.nan
    return float(difference[0]), float(strain)


def rejudge(
    sweep_name: str,
    point_id: str,
    cpu_minutes: float,
    work: Path,
    previous: dict[str, str] | None = None,
) -> dict[str, Any]:
    """Rerun one point with the standstill test; its result row.

    With ``previous`` (the point's row of an earlier, undecided run) the run continues
    from that run's final checkpoint for another ``cpu_minutes``, and the row sums
    both runs' CPU and wall time (the scene keeps the first run's budget, which is part
    of the checkpoint's scene hash; the new budget replaces it after the restore).
    """
    first_budget = float(previous["budget_cpu_minutes"]) if previous else cpu_minutes
    scene = _scene(sweep_name, point_id, first_budget)
    folder = work / point_id
    folder.mkdir(parents=True, exist_ok=True)
    sim = build_simulation(scene, folder)
    if previous is not None:
        restore(sim, read_checkpoint(folder))
        sim.budget = RunBudget(cpu_seconds=60.0 * cpu_minutes)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    summary = sim.run(until_strain=scene.run.strain)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    series = _series(sim)
    detector = sim.jam_detector
    assert isinstance(detector, StandstillDetector)
    still_time, still_strain = detector.still_since
    stress = scene.control.stress
    moved = abs(sim.state.strain - still_strain)
    window_eta = stress * (sim.state.time - still_time) / moved if moved > 0 else math.inf
    strain, times = series["rheology/strain"], series["rheology/time"]
    last = math.nan
    if len(strain) > 1:
        last = stress * (times[-1] - times[-2]) / (strain[-1] - strain[-2])
    done = json.loads((STORE / f"{point_id}.json").read_text())["done"]
    if previous is None:
        first, apart = _compare(series, point_id)
        np.savez_compressed(folder / "series.npz", **series)  # type: ignore[arg-type]
    else:  # the samples of the continuation only
        first = float(previous["rerun_first_sample_rel_diff"] or "nan")
        apart = float(previous["rerun_apart_from_strain"] or "nan")
        np.savez_compressed(folder / "series-continued.npz", **series)  # type: ignore[arg-type]
        cpu += float(previous["cpu_s"])
        wall += float(previous["wall_s"])
    record = detector.record
    longest, longest_steps = record.longest, record.longest_steps
    if previous is not None and float(previous["still_span"]) > longest:
        longest, longest_steps = float(previous["still_span"]), int(previous["still_steps"])
    return {
        "point_id": point_id,
        "old_status": "jammed" if done.get("jammed") else "completed",
        "old_strain": done["strain"],
        "outcome": {"undecided": "undecided (creeping)"}.get(summary.status, summary.status),
        "strain_end": sim.state.strain,
        "jam_strain": still_strain if summary.status == "jammed" else math.nan,
        "window": detector.window,
        "still_span": longest,
        "still_steps": longest_steps,
        "restarts_strain": record.restarts["strain"],
        "restarts_displacement": record.restarts["displacement"],
        "restarts_contacts": record.restarts["contacts"],
        "steps": sim.state.step,
        "budget_cpu_minutes": first_budget,
        "extra_cpu_minutes": cpu_minutes if previous is not None else 0.0,
        "cpu_s": cpu,
        "wall_s": wall,
        "eta_r_window": window_eta,
        "eta_r_last_interval": last,
        "eta_r_last": float(series["rheology/eta_r"][-1]),
        "Z_mu_last": float(series["rheology/Z_mu"][-1]),
        "n_3_last": float(series["loops/n_3"][-1]),
        "max_overlap_last": float(series["rheology/max_overlap"][-1]),
        "rerun_first_sample_rel_diff": first,
        "rerun_apart_from_strain": apart,
        "message": summary.error or "",
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cpu-minutes", type=float, default=9.0, help="CPU budget per point")
    parser.add_argument("--points", nargs="*", help="point ids (default: the five jams)")
    parser.add_argument("--out", default=str(ROOT / "docs" / "figures" / "jam_rejudge-n500.csv"))
    parser.add_argument("--work", default=str(ROOT / "runs" / "jam_rejudge"))
    parser.add_argument(
        "--continue",
        dest="extend",
        action="store_true",
        help="continue each undecided point of the CSV from its checkpoint for --cpu-minutes",
    )
    args = parser.parse_args()
    out = Path(args.out)
    rows: dict[str, dict[str, str]] = {}
    if out.exists():
        with out.open() as handle:
            rows = {row["point_id"]: row for row in csv.DictReader(handle)}
    if args.extend:
        for sweep_name, point_id in JAMS:
            row = rows.get(point_id)
            if row is None or not row["outcome"].startswith("undecided"):
                continue
            if args.points and point_id not in args.points:
                continue
            print(f"{point_id}: continued, {args.cpu_minutes} more CPU minutes", flush=True)
            rows[point_id] = rejudge(sweep_name, point_id, args.cpu_minutes, Path(args.work), row)
            with out.open("w", newline="") as handle:
                writer = csv.DictWriter(handle, COLUMNS)
                writer.writeheader()
                writer.writerows(rows.values())
            print("  " + "  ".join(f"{k}={rows[point_id][k]}" for k in COLUMNS), flush=True)
        return
    done = set(rows)
    for sweep_name, point_id in JAMS:
        if (args.points and point_id not in args.points) or point_id in done:
            continue
        print(f"{point_id}: standstill test, {args.cpu_minutes} CPU minutes", flush=True)
        row = rejudge(sweep_name, point_id, args.cpu_minutes, Path(args.work))
        new = not out.exists()
        with out.open("a", newline="") as handle:
            writer = csv.DictWriter(handle, COLUMNS)
            if new:
                writer.writeheader()
            writer.writerow(row)
        print("  " + "  ".join(f"{k}={row[k]}" for k in COLUMNS), flush=True)


if __name__ == "__main__":
    main()
