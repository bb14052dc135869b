"""The numbers of docs/reproduction.md, computed from the committed sweep tables.

Run from the repository root::

    python docs/figures/reproduction_numbers.py            # or: ... TABLE [TABLE ...]

It reads ``docs/figures/seed_phi-small_results.csv`` and
``docs/figures/seed_mu-small_results.csv`` (copies of the ``results.csv`` of the two
``-small`` sweeps), prints one block per claim of the seed paper and writes
``docs/figures/reproduction_numbers.json``. Viscosities are the steady ones,
sigma~ / <gd~>_t; errors are block standard errors (workflows.sweep).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from workflows.figures.data import SweepData, load_results
from workflows.figures.fits import collapse_measures

HERE = Path(__file__).parent
TABLES = [HERE / "seed_phi-small_results.csv", HERE / "seed_mu-small_results.csv"]


def curve(data, kind: str, value: float) -> np.ndarray:
    """Row indices of the flowing points of one curve of a family, sorted by stress.

    A jammed point (status ``jammed``) has no steady state: it is listed apart
    (``jammed_points``), not on the curve.
    """
    for _, v, rows in data.family(kind):
        if math.isclose(v, value):
            return rows[~data.jammed[rows]]
    return np.array([], dtype=int)


def jammed_points(data) -> list[dict]:
    """phi, mu, sigma~ and the strain reached of every jammed point."""
    return [
        {name: float(data.column(name)[k]) for name in ("phi", "mu", "sigma", "strain_reached")}
        for k in np.flatnonzero(data.jammed)
    ]


def thickening(data, kind: str, value: float) -> dict:
    """Largest d ln eta / d ln sigma between neighbouring stresses (>= 1: gd falls, DST)."""
    rows = curve(data, kind, value)
    if len(rows) < 2:  # a sweep still running
        return {"sigma": data.column("sigma")[rows].tolist(), "max_slope": math.nan}
    sigma = data.column("sigma")[rows]
    eta, err = data.column("eta_steady_mean")[rows], data.column("eta_steady_err")[rows]
    slopes = np.diff(np.log(eta)) / np.diff(np.log(sigma))
    slope_err = np.hypot(err[1:] / eta[1:], err[:-1] / eta[:-1]) / np.diff(np.log(sigma))
    k = int(np.nanargmax(slopes))
    rate = data.column("shear_rate_steady")[rows]
    return {
        "sigma": sigma.tolist(),
        "eta": eta.round(2).tolist(),
        "eta_err": err.round(2).tolist(),
        "rate": rate.tolist(),
        "max_slope": float(slopes[k]),
        "max_slope_err": float(slope_err[k]),
        "max_slope_between": [float(sigma[k]), float(sigma[k + 1])],
        "rate_falls": bool(slopes[k] > 1),
        "rate_falls_by_sigmas": float((slopes[k] - 1) / slope_err[k]),
    }


def at(data, kind: str, value: float, name: str, stresses) -> list:
    """(sigma, mean, err) of a column along a curve at the given stresses."""
    rows = curve(data, kind, value)
    sigma = data.column("sigma")[rows]
    mean, err = data.column(f"{name}_mean")[rows], data.column(f"{name}_err")[rows]
    out = []
    for target in stresses:
        hit = np.flatnonzero(np.isclose(sigma, target))
        if hit.size:
            out.append([float(target), float(mean[hit[0]]), float(err[hit[0]])])
        elif len(stresses) == 1:  # a sweep still running: no point there yet
            out.append([float(target), math.nan, math.nan])
    return out


def peak(data, kind: str, value: float, name: str) -> list:
    """Stress of the maximum of a column along a curve, and the maximum."""
    rows = curve(data, kind, value)
    mean = data.column(f"{name}_mean")[rows]
    k = int(np.nanargmax(mean))
    return [float(data.column("sigma")[rows][k]), float(mean[k])]


def highest_common(data, kind: str, low: float, high: float) -> float:
    """Highest stress at which both curves ``kind`` = low and high have a finite n_3."""
    values = []
    for value in (low, high):
        rows = curve(data, kind, value)
        finite = np.isfinite(data.column("n_3_mean")[rows])
        values.append(set(data.column("sigma")[rows][finite].tolist()))
    common = values[0] & values[1]
    return max(common) if common else math.nan


def subset(data: SweepData, keep: np.ndarray) -> SweepData:
    """The points where ``keep`` is true."""
    return SweepData(
        columns={name: values[keep] for name, values in data.columns.items()},
        snapshots=[f for f, k in zip(data.snapshots, keep, strict=True) if k],
        phi_ref=data.phi_ref,
        mu_ref=data.mu_ref,
        per_particle=data.per_particle,
    )


def ratio(a: list, b: list) -> list:
    """Ratio of two [sigma, mean, err] entries and its propagated error (NaN over zero)."""
    if not b[1]:
        return [math.nan, math.nan]
    value = a[1] / b[1]
    error = value * math.hypot(a[2] / a[1], b[2] / b[1])
    return [value, error]


def main(tables: list[Path] | None = None, out: Path | None = None) -> dict:
    """Print and return the numbers of every claim (and write them as JSON)."""
    data = load_results(tables or TABLES)
    sigma = data.column("sigma")
    top = float(np.nanmax(sigma))
    phis = [v for _, v, _ in data.family("phi")]
    mus = [v for _, v, _ in data.family("mu")]
    numbers: dict = {"top_stress": top, "n_particles": sorted(set(data.column("n_particles")))}
    numbers["jammed_points"] = jammed_points(data)
    numbers["thickening_phi"] = {f"{p:g}": thickening(data, "phi", p) for p in phis}
    numbers["thickening_mu"] = {f"{m:g}": thickening(data, "mu", m) for m in mus}
    low = (0.1, 0.3, 1.0, 2.0)
    numbers["Z_mu_low"] = {f"{p:g}": at(data, "phi", p, "Z_mu", low) for p in phis}
    numbers["Z_mu_top_phi"] = {f"{p:g}": at(data, "phi", p, "Z_mu", [top]) for p in phis}
    numbers["Z_mu_top_mu"] = {f"{m:g}": at(data, "mu", m, "Z_mu", [top]) for m in mus}
    numbers["edge_peaks"] = {
        f"{p:g}": {name: peak(data, "phi", p, name) for name in ("isolated", "connected")}
        for p in phis
    }
    numbers["loops_low"] = {
        f"{p:g}": {name: at(data, "phi", p, name, low) for name in ("n_3", "n_4")} for p in phis
    }
    # n_l at the top stress along phi (from the least to the densest packing that flowed
    # there) and along mu (the seed compares mu = 0.1 and 10); a state that jammed has no
    # value there, so each is also compared at the highest stress where both ends have one
    for kind, values in (("phi", phis), ("mu", mus)):
        n3 = {v: at(data, kind, v, "n_3", [top])[0] for v in values}
        flowing = [v for v in values if math.isfinite(n3[v][1])] or values
        ends = {"top": (flowing[0], flowing[-1], top)}
        ends["both"] = (values[0], values[-1], highest_common(data, kind, values[0], values[-1]))
        for label, (low, high, stress) in ends.items():
            counts = {
                name: {v: at(data, kind, v, name, [stress])[0] for v in values}
                for name in ("n_3", "n_4")
            }
            numbers[f"{kind}_growth_{label}"] = {
                "stress": stress,
                "compared": [low, high],
                **{name: {f"{v:g}": c[v][1:] for v in values} for name, c in counts.items()},
                **{
                    f"{name}_ratio_last_first": ratio(c[high], c[low]) for name, c in counts.items()
                },
            }
    numbers["collapse"] = collapse_measures(data)
    # the seed's fit leaves out weak friction (mu >= 0.3 in its conclusions)
    numbers["collapse_mu_ge_0.3"] = collapse_measures(subset(data, data.column("mu") >= 0.3))
    numbers["low_stress_eta_by_mu"] = {
        f"{m:g}": at(data, "mu", m, "eta_steady", [0.1]) for m in mus
    }
    numbers["stationarity"] = {
        "max_abs_eta_r_drift": float(np.nanmax(np.abs(data.column("eta_r_drift")))),
        "points_with_abs_drift_over_2": int(np.sum(np.abs(data.column("eta_r_drift")) > 2)),
        "max_overlap": float(np.nanmax(data.column("max_overlap_max"))),
        "points": len(data),
    }
    text = json.dumps(numbers, indent=1, default=float)
    (out or HERE / "reproduction_numbers.json").write_text(text + "\n")
    print(text)
    return numbers


if __name__ == "__main__":
    import sys

    arguments = [Path(a) for a in sys.argv[1:]]
    main(arguments or None, Path("reproduction_numbers.json") if arguments else None)
