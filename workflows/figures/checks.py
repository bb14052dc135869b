"""The numbers behind the statements of docs/reproduction.md that the figures do not show.

Each function reads a committed sweep store (``docs/sweeps/seed-n500``: its tables and
its per-point records ``points/<id>.series.npz`` and ``points/<id>.json``) and returns
plain numbers, so that a test can recompute a statement of the report and fail when
the data do not support it (``tests/test_reproduction_n500.py``;
``docs/figures/n500_checks.py`` prints them all).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from workflows.figures.data import SweepData
from workflows.figures.fits import collapse_measures


def ratio_with_error(a: float, a_err: float, b: float, b_err: float) -> tuple[float, float]:
    """``a / b`` with the error of independent means (NaN when ``b`` is 0).

    Examples
    --------
    >>> ratio_with_error(6.0, 0.3, 2.0, 0.1)
    (3.0, 0.21213203435596426)
    """
    if not b:
        return math.nan, math.nan
    value = a / b
    return value, abs(value) * math.hypot(a_err / a if a else 0.0, b_err / b)


def subset(data: SweepData, keep: np.ndarray) -> SweepData:
    """The points of ``data`` where ``keep`` is true."""
    return SweepData(
        columns={name: values[keep] for name, values in data.columns.items()},
        snapshots=[f for f, k in zip(data.snapshots, keep, strict=True) if k],
        phi_ref=data.phi_ref,
        mu_ref=data.mu_ref,
        per_particle=data.per_particle,
    )


def jackknife(
    statistic: Callable[[np.ndarray], float], members: Sequence[int], size: int
) -> tuple[float, float]:
    """Leave-one-out jackknife of a statistic of a set of points.

    Parameters
    ----------
    statistic : callable
        Takes a boolean mask of the ``size`` points and returns the statistic.
    members : sequence of int
        The points left out one at a time (the ones the statistic depends on).
    size : int
        Number of points.

    Returns
    -------
    (float, float)
        The statistic on every point and its jackknife standard error
        ``sqrt((n - 1) / n sum (s_k - mean s)^2)``.

    Examples
    --------
    >>> values = np.array([1.0, 2.0, 3.0, 4.0])
    >>> mean, error = jackknife(lambda keep: float(values[keep].mean()), range(4), 4)
    >>> round(mean, 6), round(error, 6)  # the jackknife error of a mean is s / sqrt(n)
    (2.5, 0.645497)
    """
    everything = np.ones(size, dtype=bool)
    full = statistic(everything)
    left_out = []
    for k in members:
        keep = everything.copy()
        keep[k] = False
        left_out.append(statistic(keep))
    values = np.asarray(left_out, dtype=float)
    n = len(values)
    error = (
        math.sqrt((n - 1) / n * float(np.sum((values - values.mean()) ** 2))) if n > 1 else math.nan
    )
    return full, error


def collapse_ratio(data: SweepData) -> dict[str, Any]:
    """How much better eta_r(n_3) collapses than eta_r(Z_mu) (claim 9), with jackknife errors.

    The ratios are rms(Z_mu fit) / rms(n_3 fit) and the neighbour-scatter ratio, on the
    points :func:`workflows.figures.fits.collapse_measures` fits; the jackknife leaves
    out each fitted point in turn (the selection is redone without it). Also the
    reduced chi^2 of the fits, with the points' block errors and the 0.02-decade floor.
    """

    def measures(keep: np.ndarray) -> dict[str, Any]:
        return collapse_measures(subset(data, keep))

    def rms_ratio(keep: np.ndarray) -> float:
        m = measures(keep)
        return float(m["Z_mu"]["rms_dex"] / m["n_3"]["rms_dex"])

    def scatter_ratio(keep: np.ndarray) -> float:
        m = measures(keep)
        return float(
            m["Z_mu"]["neighbour_scatter_fitted_dex"] / m["n_3"]["neighbour_scatter_fitted_dex"]
        )

    n3, _, _ = data.count("n_3")
    eta = data.column("eta_steady_mean")
    threshold = 0.05 * np.nanmax(n3)
    fitted = np.flatnonzero(np.isfinite(n3) & (n3 > threshold) & np.isfinite(eta) & ~data.jammed)
    full = measures(np.ones(len(data), dtype=bool))
    rms, rms_err = jackknife(rms_ratio, fitted.tolist(), len(data))
    scatter, scatter_err = jackknife(scatter_ratio, fitted.tolist(), len(data))
    return {
        "points": len(fitted),
        "rms_ratio": rms,
        "rms_ratio_err": rms_err,
        "scatter_ratio": scatter,
        "scatter_ratio_err": scatter_err,
        "reduced_chi2_n3_free": full["n_3"]["reduced_chi2"],
        "reduced_chi2_n3_alpha2": full["n_3"]["alpha_fixed"]["reduced_chi2"],
        "reduced_chi2_z_mu": full["Z_mu"]["reduced_chi2"],
    }


def point_records(store: str | Path) -> dict[str, dict[str, Any]]:
    """The stored record (``row`` and ``done``) of every point of a sweep store, by id."""
    records = {}
    for path in sorted((Path(store) / "points").glob("*.json")):
        record = json.loads(path.read_text())
        records[record["row"]["point_id"]] = record
    return records


def series(store: str | Path, point_id: str) -> dict[str, np.ndarray]:
    """The per-sample records of one stored point."""
    with np.load(Path(store) / "points" / f"{point_id}.series.npz") as stored:
        return {name: stored[name] for name in stored.files}


def interval_viscosities(values: dict[str, np.ndarray], stress: float) -> np.ndarray:
    """sigma~ dt / dgamma between consecutive samples (the mean viscosity of each interval)."""
    return stress * np.diff(values["rheology/time"]) / np.diff(values["rheology/strain"])


def identical_series(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    """True when two points' records are the same to the last bit (every shared array)."""
    shared = set(a) & set(b)
    return bool(shared) and all(np.array_equal(a[k], b[k]) for k in shared)


def cost(records: dict[str, dict[str, Any]]) -> dict[str, float]:
    """Steps and recorded wall time of a store's points, and the wall time per step.

    The recorded wall time is what the done markers hold: a segment killed by a
    signal or a restart is not counted, so it is a lower bound of what the sweep took.
    """
    steps = np.array([r["done"]["steps"] for r in records.values()], dtype=float)
    wall = np.array([r["done"]["wall_s"] for r in records.values()], dtype=float)
    per_step = wall / steps
    order = np.argsort(per_step)
    weights = np.cumsum(steps[order]) / steps.sum()
    return {
        "points": len(steps),
        "steps": float(steps.sum()),
        "wall_hours": float(wall.sum() / 3600),
        "ms_per_step_overall": float(1e3 * wall.sum() / steps.sum()),
        "ms_per_step_median_point": float(1e3 * np.median(per_step)),
        "ms_per_step_median_step": float(1e3 * per_step[order][np.searchsorted(weights, 0.5)]),
    }


def _row(data: SweepData, phi: float, mu: float, stress: float) -> int | None:
    found = np.flatnonzero(
        np.isclose(data.column("phi"), phi)
        & np.isclose(data.column("mu"), mu)
        & np.isclose(data.column("sigma"), stress)
    )
    return int(found[0]) if len(found) else None


def friction_ratios(data: SweepData, phi: float = 0.78) -> list[dict[str, Any]]:
    """Claim 8 at every stress: n_3 and n_4 at mu = 10 over mu = 0.1, where both flow."""
    out = []
    for stress in sorted(set(data.column("sigma").tolist())):
        high, low = _row(data, phi, 10.0, stress), _row(data, phi, 0.1, stress)
        if high is None or low is None or data.jammed[high] or data.jammed[low]:
            out.append({"sigma": stress, "flows": False})
            continue
        entry: dict[str, Any] = {"sigma": stress, "flows": True}
        for name in ("n_3", "n_4"):
            mean, err = data.column(f"{name}_mean"), data.column(f"{name}_err")
            entry[name] = ratio_with_error(mean[high], err[high], mean[low], err[low])
        out.append(entry)
    return out


def edge_order_with_phi(data: SweepData, mu: float = 1.0) -> list[dict[str, Any]]:
    """Claim 4's phi order at every stress: whether isolated and connected edges fall with phi.

    ``falls`` is True when every step to the next phi (of the flowing points) lowers the
    count by more than the combined error, ``rises`` when every step raises it so.
    """
    out = []
    phis = sorted(set(data.column("phi").tolist()))
    for stress in sorted(set(data.column("sigma").tolist())):
        entry: dict[str, Any] = {"sigma": stress}
        for name in ("isolated", "connected"):
            found = [_row(data, p, mu, stress) for p in phis]
            rows = [k for k in found if k is not None and not data.jammed[k]]
            mean, err = data.column(f"{name}_mean")[rows], data.column(f"{name}_err")[rows]
            with np.errstate(invalid="ignore", divide="ignore"):  # 0 / 0 where no edges
                steps = np.diff(mean) / np.hypot(err[1:], err[:-1])
            entry[name] = mean.tolist()
            entry[f"{name}_falls"] = bool(len(steps) and np.all(steps < -1))
            entry[f"{name}_rises"] = bool(len(steps) and np.all(steps > 1))
        out.append(entry)
    return out


def jamming_fractions(data: SweepData, mu: float = 1.0) -> list[dict[str, Any]]:
    """phi_J per stress from the flowing points of the phi family (item 2 of issue 25)."""
    from workflows.figures.fits import fit_jamming_fraction

    out = []
    for stress in sorted(set(data.column("sigma").tolist())):
        rows = np.flatnonzero(
            np.isclose(data.column("mu"), mu) & np.isclose(data.column("sigma"), stress)
        )
        flowing = rows[~data.jammed[rows]]
        fit = fit_jamming_fraction(
            data.column("phi")[flowing],
            data.column("eta_steady_mean")[flowing],
            data.column("eta_steady_err")[flowing],
        )
        entry: dict[str, Any] = {
            "sigma": stress,
            "phis": data.column("phi")[flowing].tolist(),
            "jammed_phis": data.column("phi")[rows[data.jammed[rows]]].tolist(),
        }
        if fit is not None:
            entry.update(
                phi_j=fit.phi_j, phi_j_err=fit.phi_j_err, reduced_chi2=fit.reduced_chi2,
                slope=fit.slope, intercept=fit.intercept,
            )  # fmt: skip
            # the viscosity the line predicts at each jammed phi (inf at or beyond phi_J)
            entry["predicted_eta_at_jammed"] = [
                (fit.intercept + fit.slope * p) ** -2.0 if p < fit.phi_j else math.inf
                for p in entry["jammed_phis"]
            ]
        out.append(entry)
    return out
