"""N = 200 beside N = 500: the tables of docs/reproduction.md, from the committed results.

Run from the repository root::

    python docs/figures/size_comparison.py            # every row of both sweeps

For each curve (a phi at mu = 1, or a mu at phi = 0.78) with points at both sizes it
prints a Markdown table: the steady viscosity sigma~ / <gd~>_t, Z_mu and n_3 per
particle, each ± one block standard error, and the difference of the viscosities in
combined errors. The N = 200 rows are the ``-small`` sweeps
(``docs/figures/seed_*-small_results.csv``), the N = 500 rows the committed store
``docs/sweeps/seed-n500/``. A point missing at one size prints as ``–``; a jammed or
truncated point prints its status.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SMALL = [ROOT / f"docs/figures/seed_{name}-small_results.csv" for name in ("phi", "mu")]
N500 = [ROOT / f"docs/sweeps/seed-n500/seed_{name}-n500.csv" for name in ("phi", "mu")]


def rows_by_point(paths: list[Path]) -> dict[tuple[float, float, float], dict[str, str]]:
    """Rows keyed by (phi, mu, sigma~); a point in both files keeps its first row."""
    table: dict[tuple[float, float, float], dict[str, str]] = {}
    for path in paths:
        with path.open() as handle:
            for row in csv.DictReader(handle):
                key = (float(row["phi"]), float(row["mu"]), float(row["sigma"]))
                table.setdefault(key, row)
    return table


def value(row: dict[str, str] | None, name: str, digits: int) -> str:
    """``mean ± err`` of a column, or the point's status when it has no steady value."""
    if row is None:
        return "–"
    if row["status"] != "completed":
        return row["status"]
    mean, err = float(row[f"{name}_mean"]), float(row[f"{name}_err"] or "nan")
    if not math.isfinite(mean):
        return "–"
    if not math.isfinite(err) or err == 0.0:
        return f"{mean:.{digits}g}"
    return f"{mean:.{digits}g} ± {err:.2g}"


def difference(small: dict[str, str] | None, large: dict[str, str] | None) -> str:
    """(eta_500 - eta_200) in combined block errors."""
    if small is None or large is None:
        return "–"
    if small["status"] != "completed" or large["status"] != "completed":
        return "–"
    a, b = float(small["eta_steady_mean"]), float(large["eta_steady_mean"])
    error = math.hypot(float(small["eta_steady_err"]), float(large["eta_steady_err"]))
    return f"{(b - a) / error:+.1f}" if error > 0 else "–"


def curve_table(small: dict, large: dict, phi: float, mu: float) -> list[str]:
    """Markdown lines of one curve, or nothing when N = 500 has no point of it yet."""
    stresses = sorted({k[2] for k in (*small, *large) if k[0] == phi and k[1] == mu})
    if not any((phi, mu, s) in large for s in stresses):
        return []
    lines = [
        f"phi = {phi:g}, mu = {mu:g}:",
        "",
        "| sigma~ | eta_r, N = 200 | eta_r, N = 500 | Δ/err | Z_mu, 200 | Z_mu, 500 "
        "| n_3 / N, 200 | n_3 / N, 500 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in stresses:
        a, b = small.get((phi, mu, s)), large.get((phi, mu, s))
        lines.append(
            f"| {s:g} | {value(a, 'eta_steady', 4)} | {value(b, 'eta_steady', 4)} "
            f"| {difference(a, b)} | {value(a, 'Z_mu', 3)} | {value(b, 'Z_mu', 3)} "
            f"| {value(a, 'n_3_per_particle', 2)} | {value(b, 'n_3_per_particle', 2)} |"
        )
    return lines + [""]


def main() -> None:
    """Print the table of every curve that has N = 500 points."""
    small, large = rows_by_point(SMALL), rows_by_point(N500)
    curves = sorted({(k[0], k[1]) for k in large})
    for phi, mu in curves:
        print("\n".join(curve_table(small, large, phi, mu)))


if __name__ == "__main__":
    main()
