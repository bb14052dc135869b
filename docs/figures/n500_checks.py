"""The checks of docs/reproduction.md's N = 500 statements, recomputed from the committed store.

Run from the repository root::

    python docs/figures/n500_checks.py

It reads the store ``docs/sweeps/seed-n500/`` (tables and per-point records) and the
N = 200 tables ``docs/figures/seed_*-small_results.csv``, prints each number the
report quotes for claims 4, 7, 8, 9 and 10, the cost, the phi 0.78 sigma~ 100 point
while it flowed and phi_J per stress, and writes
``docs/figures/reproduction-n500/checks.json``. ``tests/test_reproduction_n500.py``
asserts the same numbers, so a change of the data or the code that moves one fails.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from framework.json_data import jsonable
from workflows.figures.checks import (
    collapse_ratio,
    cost,
    edge_order_with_phi,
    friction_ratios,
    identical_series,
    interval_viscosities,
    jamming_fractions,
    point_records,
    series,
    subset,
)
from workflows.figures.data import load_results
from workflows.figures.fits import collapse_measures

ROOT = Path(__file__).resolve().parents[2]
STORE = ROOT / "docs" / "sweeps" / "seed-n500"
TABLES = [STORE / "seed_phi-n500.csv", STORE / "seed_mu-n500.csv"]
SMALL = [ROOT / "docs" / "figures" / f"seed_{k}-small_results.csv" for k in ("phi", "mu")]
N3J = 23.4  # the alpha = 2 fit of claim 10 (fits.json, N = 500, all mu)


def phi078_sigma100() -> dict:
    """The point that stopped under the 1e7 test, on its samples after the transient."""
    values = series(STORE, "area_fraction0.78_stress100-da67aa89")
    strain, n3 = values["loops/strain"], values["loops/n_3"]
    kept = strain > 2.0 + 1e-9
    intervals = interval_viscosities(values, 100.0)[values["rheology/strain"][1:] > 2.0 + 1e-9]
    record = point_records(STORE)["area_fraction0.78_stress100-da67aa89"]["row"]
    return {
        "samples_after_transient": int(kept.sum()),
        "n_3_with_stop": float(n3[kept].mean()),
        "n_3_flowing": float(n3[kept][:-1].mean()),
        "eta_flowing_intervals_mean": float(intervals[:-1].mean()),
        "eta_stop_interval": float(intervals[-1]),
        "row_eta_steady": [record["eta_steady_mean"], record["eta_steady_err"]],
    }


def n3_snapshots(records: dict) -> list[dict]:
    """Flowing points whose single snapshots (after the transient) reach the fitted n3J."""
    out = []
    for point_id, record in records.items():
        if record["row"]["status"] != "completed":
            continue
        values = series(STORE, point_id)
        n3 = values["loops/n_3"][values["loops/strain"] > 2.0 + 1e-9]
        if n3.max() > N3J:
            out.append(
                {"point": point_id, "max": float(n3.max()), "above": float(np.mean(n3 > N3J))}
            )
    return sorted(out, key=lambda e: -e["max"])


def bit_identical(records: dict) -> list[str]:
    """The points at sigma~ <= 0.3 whose records equal phi 0.78, mu 1's to the last bit."""
    same = []
    for stress in ("0.1", "0.3"):
        reference = series(
            STORE, next(p for p in records if p.startswith(f"area_fraction0.78_stress{stress}-"))
        )
        for point_id in records:
            if point_id.startswith("mu") and point_id.split("_stress")[1].split("-")[0] == stress:
                if identical_series(series(STORE, point_id), reference):
                    same.append(point_id)
    return sorted(same)


def small_n3j() -> dict:
    """n3J per particle at N = 200 (alpha = 2) without the truncated runs (status truncated)."""
    data = load_results(SMALL)  # keeps completed and jammed rows only
    out = {}
    for name, keep in [
        ("all_mu", np.ones(len(data), dtype=bool)),
        ("mu_ge_0.3", data.column("mu") >= 0.3),
    ]:
        fit = collapse_measures(subset(data, keep))["n_3"]["alpha_fixed"]
        out[name] = [fit["x_j"] / 200, fit["x_j_err"] / 200]
    return out


def main() -> dict:
    """Compute, print and write every check (checks.json)."""
    data = load_results(TABLES)
    records = point_records(STORE)
    numbers = {
        "claim_8_friction_ratios": friction_ratios(data),
        "claim_4_edge_order": edge_order_with_phi(data),
        "claim_9_collapse": collapse_ratio(data),
        "claim_9_collapse_mu_ge_0.3": collapse_ratio(subset(data, data.column("mu") >= 0.3)),
        "claim_7_bit_identical": bit_identical(records),
        "claim_10_snapshots_above_n3J": n3_snapshots(records),
        "claim_10_small_n3J_per_particle": small_n3j(),
        "phi078_sigma100": phi078_sigma100(),
        "cost": cost(records),
        "phi_J": jamming_fractions(data),
    }
    out = ROOT / "docs" / "figures" / "reproduction-n500" / "checks.json"
    out.write_text(json.dumps(jsonable(numbers), indent=1) + "\n")
    for key, value in numbers.items():
        print(f"{key}: {json.dumps(jsonable(value))}")
    return numbers


if __name__ == "__main__":
    main()
