"""Fits of the seed's Fig. 9: divergences of eta_r and how well each variable collapses it.

The collapse is measured two ways for each variable x (Z_mu, n_3): the rms scatter
(in decades of eta_r) about a fitted divergence ``eta_r = A (x_J - x)^(-alpha)``
(:func:`fit_divergence`), and the rms distance of each log eta_r from the median of
its nearest neighbours in x (:func:`neighbour_scatter`, no functional form
assumed). The results go to ``fits.json`` (:func:`write_fits`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from framework.json_data import jsonable
from workflows.figures.data import SweepData

__all__ = [
    "DivergenceFit",
    "JammingFractionFit",
    "collapse_measures",
    "fit_divergence",
    "fit_jamming_fraction",
    "neighbour_scatter",
    "write_fits",
]


@dataclass(frozen=True)
class DivergenceFit:
    """Fit of ``eta_r = A (x_J - x)^(-alpha)`` in log space.

    Attributes
    ----------
    x_j, x_j_err : float
        Divergence point and its standard error [unit of x].
    alpha, alpha_err : float
        Exponent and its standard error.
    log10_a : float
        log10 of the prefactor A.
    rms_dex : float
        rms of log10(eta_r) about the fit [decades].
    points : int
        Number of points fitted.
    reduced_chi2 : float
        chi^2 per degree of freedom with the errors used (covariance scaled by it
        when above 1).
    converged : bool
        The optimiser met its tolerance and the exponent stayed below
        :data:`ALPHA_MAX`; False when the data prefer no finite divergence (x_J
        and alpha growing together towards an exponential).
    """

    x_j: float
    x_j_err: float
    alpha: float
    alpha_err: float
    log10_a: float
    rms_dex: float
    points: int
    reduced_chi2: float
    converged: bool = True

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """The fitted eta_r at x (NaN at and beyond x_J)."""
        x = np.asarray(x, dtype=float)
        gap = self.x_j - x
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(gap > 0, 10**self.log10_a * gap ** (-self.alpha), np.nan)


#: Largest exponent the fit may reach; a fit that ends there has no finite divergence.
ALPHA_MAX = 50.0


#: The seed's exponent of eta_r ~ (n3J - n3)^-alpha, fitted again with it fixed.
SEED_ALPHA = 2.0


def fit_divergence(
    x: np.ndarray,
    eta: np.ndarray,
    eta_err: np.ndarray | None = None,
    floor_dex: float = 0.02,
    alpha: float | None = None,
) -> DivergenceFit | None:
    """Least-squares fit of ``log10 eta_r = log10 A - alpha log10(x_J - x)``.

    Parameters
    ----------
    x : (n,) float
        The structural variable (n_3, Z_mu, ...).
    eta : (n,) float
        Viscosities, > 0.
    eta_err : (n,) float, optional
        Standard errors of eta; the weight of a point is
        ``1 / (err / (eta ln 10))^2 + floor_dex^2)``.
    floor_dex : float
        Error floor in decades, so that a few very precise points do not decide the fit.
    alpha : float, optional
        Fix the exponent (e.g. the seed's 2) and fit only A and x_J; its error is
        then 0.

    Returns
    -------
    DivergenceFit or None
        None with fewer than 4 usable points (3 with a fixed exponent) or when the
        fit fails.
    """
    from scipy.optimize import least_squares

    x, eta = np.asarray(x, dtype=float), np.asarray(eta, dtype=float)
    error = np.full_like(x, np.nan) if eta_err is None else np.asarray(eta_err, dtype=float)
    good = np.isfinite(x) & np.isfinite(eta) & (eta > 0)
    x, y = x[good], np.log10(eta[good])
    free = alpha is None
    if len(x) < (4 if free else 3):
        return None
    sigma_dex = np.where(np.isfinite(error[good]), error[good] / (eta[good] * math.log(10)), 0.0)
    sigma = np.sqrt(sigma_dex**2 + floor_dex**2)
    span = max(float(np.ptp(x)), 1e-12)
    x_max = float(x.max())

    def residual(p: np.ndarray) -> np.ndarray:
        gap = np.maximum(p[1] - x, 1e-12 * span)
        exponent = p[2] if free else alpha
        return (p[0] - exponent * np.log10(gap) - y) / sigma

    best = None
    alpha0 = 2.0 if alpha is None else float(alpha)
    low = [-np.inf, x_max + 1e-6 * span] + ([1e-3] if free else [])
    high = [np.inf, np.inf] + ([ALPHA_MAX] if free else [])
    for start in (0.1, 0.5, 2.0):
        gap0 = np.maximum(x_max + start * span - x, 1e-12)
        a0 = float(np.mean(y + alpha0 * np.log10(gap0)))
        try:
            solution = least_squares(
                residual,
                [a0, x_max + start * span] + ([alpha0] if free else []),
                bounds=(low, high),
                max_nfev=400,
                x_scale="jac",
            )
        except ValueError:
            continue
        if best is None or solution.cost < best.cost:
            best = solution
    if best is None:
        return None
    parameters = len(best.x)
    dof = max(len(x) - parameters, 1)
    chi2 = float(2 * best.cost / dof)
    try:
        covariance = np.linalg.inv(best.jac.T @ best.jac) * max(chi2, 1.0)
        errors = np.sqrt(np.clip(np.diag(covariance), 0, None))
    except np.linalg.LinAlgError:
        errors = np.full(parameters, np.nan)
    log_a, x_j = float(best.x[0]), float(best.x[1])
    exponent = float(best.x[2]) if free else alpha0
    predicted = log_a - exponent * np.log10(np.maximum(x_j - x, 1e-12 * span))
    return DivergenceFit(
        x_j=x_j,
        x_j_err=float(errors[1]),
        alpha=exponent,
        alpha_err=float(errors[2]) if free else 0.0,
        log10_a=log_a,
        rms_dex=float(np.sqrt(np.mean((predicted - y) ** 2))),
        points=len(x),
        reduced_chi2=chi2,
        converged=bool(best.success) and (not free or exponent < 0.999 * ALPHA_MAX),
    )


def neighbour_scatter(x: np.ndarray, eta: np.ndarray, k: int = 4) -> float:
    """Root-mean-square distance [decades] of log10 eta_r from its neighbours' median in x.

    A form-free collapse measure: x is scaled to [0, 1], and for every point the
    median of log10 eta_r of the k points closest in x (itself excluded) is the
    local master curve.

    Parameters
    ----------
    x, eta : (n,) float
        Variable and viscosities.
    k : int
        Neighbours per point.

    Returns
    -------
    float
        The rms [decades]; NaN with fewer than k + 1 points.
    """
    x, eta = np.asarray(x, dtype=float), np.asarray(eta, dtype=float)
    good = np.isfinite(x) & np.isfinite(eta) & (eta > 0)
    x, y = x[good], np.log10(eta[good])
    if len(x) < k + 1:
        return float("nan")
    scaled = (x - x.min()) / max(float(np.ptp(x)), 1e-300)
    distances = np.abs(scaled[:, None] - scaled[None, :])
    np.fill_diagonal(distances, np.inf)
    nearest = np.argsort(distances, axis=1, kind="stable")[:, :k]
    local = np.median(y[nearest], axis=1)
    return float(np.sqrt(np.mean((y - local) ** 2)))


def collapse_measures(data: SweepData, fit_fraction: float = 0.05) -> dict[str, Any]:
    """Fig. 9 numbers: eta_r(n_3) and eta_r(Z_mu) fits and scatter, on the same points.

    With rigidity columns in the tables, eta_r against the largest rigid cluster's
    fraction (``rigid_largest_fraction``) is measured the same way.

    Parameters
    ----------
    data : SweepData
        All points.
    fit_fraction : float
        Points with ``n_3 > fit_fraction * max(n_3)`` (loops present: the
        thickened states the seed fits) are fitted; jammed points never are.

    Returns
    -------
    dict
        For ``n_3`` and ``Z_mu``: the fit (x_J, alpha, errors, rms) on the fitted
        points, the neighbour scatter on those points and on all points; the
        selection and the number of points; n3J per particle.
    """
    eta, eta_err = data.column("eta_steady_mean"), data.column("eta_steady_err")
    n3, _, n3_unit = data.count("n_3")
    z_mu = data.column("Z_mu_mean")
    threshold = fit_fraction * np.nanmax(n3) if np.any(np.isfinite(n3)) else np.inf
    fitted = np.isfinite(n3) & (n3 > threshold) & np.isfinite(eta) & ~data.jammed
    out: dict[str, Any] = {
        "selection": f"n_3 > {fit_fraction:g} max(n_3) = {threshold:.4g} ({n3_unit})",
        "points_fitted": int(fitted.sum()),
        "points_all": int(np.count_nonzero(np.isfinite(eta) & ~data.jammed)),
        "points_jammed": int(np.count_nonzero(data.jammed)),
        "n_3_unit": n3_unit,
    }
    sizes = data.column("n_particles")
    variables = [("n_3", n3), ("Z_mu", z_mu)]
    largest = data.column("rigid_largest_fraction_mean")
    if np.any(np.isfinite(largest)):  # the points had a rigidity observer
        variables.append(("rigid_largest_fraction", largest))
    for name, x in variables:
        fit = fit_divergence(x[fitted], eta[fitted], eta_err[fitted])
        entry: dict[str, Any] = {
            "neighbour_scatter_fitted_dex": neighbour_scatter(x[fitted], eta[fitted]),
            "neighbour_scatter_all_dex": neighbour_scatter(x, eta),
        }
        if name == "n_3":
            seed = fit_divergence(x[fitted], eta[fitted], eta_err[fitted], alpha=SEED_ALPHA)
            if seed is not None:
                entry["alpha_fixed"] = {
                    "alpha": seed.alpha,
                    "x_j": seed.x_j,
                    "x_j_err": seed.x_j_err,
                    "log10_a": seed.log10_a,
                    "rms_dex": seed.rms_dex,
                    "reduced_chi2": seed.reduced_chi2,
                }
        if fit is not None:
            entry.update(
                x_j=fit.x_j,
                x_j_err=fit.x_j_err,
                alpha=fit.alpha,
                alpha_err=fit.alpha_err,
                log10_a=fit.log10_a,
                rms_dex=fit.rms_dex,
                reduced_chi2=fit.reduced_chi2,
                points=fit.points,
                converged=fit.converged,
                x_min=float(np.nanmin(x[fitted])),
                x_max=float(np.nanmax(x[fitted])),
            )
        out[name] = entry
    finite_sizes = sizes[np.isfinite(sizes)]
    if "x_j" in out["n_3"] and not data.per_particle and finite_sizes.size:
        size = float(finite_sizes[0])
        out["n_3"]["x_j_per_particle"] = out["n_3"]["x_j"] / size
        out["n_3"]["x_j_per_particle_err"] = out["n_3"]["x_j_err"] / size
        out["n_particles"] = size
    return out


def write_fits(data: SweepData, measures: dict[str, Any], path: Path) -> Path:
    """Write ``fits.json``: the families' references and the collapse measures.

    Strict JSON: a fit that could not be made (NaN) is ``null``.

    Parameters
    ----------
    data : SweepData
        The joined tables.
    measures : dict
        :func:`collapse_measures` of ``data``.
    path : Path
        The file to write.

    Returns
    -------
    Path
        ``path``.
    """
    summary = {
        "phi_ref": data.phi_ref,
        "mu_ref": data.mu_ref,
        "points": len(data),
        "counts": "per particle" if data.per_particle else "per snapshot",
        "collapse": measures,
    }
    path.write_text(json.dumps(jsonable(summary), indent=1, allow_nan=False) + "\n")
    return path


@dataclass(frozen=True)
class JammingFractionFit:
    """Fit of ``eta_r^(-1/2) = c (phi_J - phi)`` (Mari et al. 2014; Singh et al. 2018).

    Attributes
    ----------
    phi_j, phi_j_err : float
        The area fraction where the fitted line reaches zero (eta_r diverges) and its
        standard error.
    slope, intercept : float
        The line ``eta_r^(-1/2) = intercept + slope phi``.
    points : int
        Points fitted.
    reduced_chi2 : float
        chi^2 per degree of freedom (NaN with two points); the covariance is scaled by
        it when above 1.
    """

    phi_j: float
    phi_j_err: float
    slope: float
    intercept: float
    points: int
    reduced_chi2: float


def fit_jamming_fraction(
    phi: np.ndarray, eta: np.ndarray, eta_err: np.ndarray
) -> JammingFractionFit | None:
    """Weighted straight line through ``eta_r^(-1/2)`` against phi, and where it reaches 0.

    Near jamming ``eta_r ~ (phi_J - phi)^(-2)``, so ``eta_r^(-1/2)`` is linear in phi
    with its zero at phi_J. Each point is weighted by the error of ``eta_r^(-1/2)``,
    ``err / (2 eta_r^(3/2))``; the error of phi_J = −intercept / slope is propagated
    from the covariance of the line (scaled by the reduced chi^2 when above 1).

    Parameters
    ----------
    phi : (n,) float
        Area fractions.
    eta, eta_err : (n,) float
        Steady relative viscosities and their standard errors (> 0).

    Returns
    -------
    JammingFractionFit or None
        None with fewer than two usable points or a line that does not fall with phi.

    Examples
    --------
    >>> phi = np.array([0.70, 0.74, 0.78])
    >>> eta = 4.0 * (1 - phi / 0.84) ** -2  # diverging at 0.84
    >>> fit = fit_jamming_fraction(phi, eta, 0.01 * eta)
    >>> round(fit.phi_j, 10)
    0.84
    """
    phi, eta, eta_err = (np.asarray(v, dtype=float) for v in (phi, eta, eta_err))
    good = np.isfinite(phi) & np.isfinite(eta) & (eta > 0) & np.isfinite(eta_err) & (eta_err > 0)
    phi, eta, eta_err = phi[good], eta[good], eta_err[good]
    if len(phi) < 2 or np.ptp(phi) == 0:
        return None
    y = eta**-0.5
    sigma = 0.5 * eta_err * eta**-1.5
    design = np.column_stack([np.ones_like(phi), phi]) / sigma[:, None]
    normal = design.T @ design
    covariance = np.linalg.inv(normal)
    intercept, slope = covariance @ (design.T @ (y / sigma))
    if not slope < 0:
        return None
    dof = len(phi) - 2
    chi2 = float(np.sum(((intercept + slope * phi - y) / sigma) ** 2) / dof) if dof else math.nan
    if dof and chi2 > 1:
        covariance = covariance * chi2
    phi_j = -intercept / slope
    gradient = np.array([-1.0 / slope, intercept / slope**2])
    phi_j_err = float(math.sqrt(gradient @ covariance @ gradient))
    return JammingFractionFit(
        float(phi_j), phi_j_err, float(slope), float(intercept), len(phi), chi2
    )
