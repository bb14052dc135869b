"""The jamming line across system sizes: per state and N, how many runs jammed and where.

A verdict on a state rests on every run of it, never on a fraction of one: "k of M
runs jammed within the first S strain units", with each jam strain (docs/reproduction.md,
"The jamming line at N = 1000 and 2000"). The runs come from sweep stores (the
jamming-line store, the N = 200 and N = 500 stores, the convergence study); each run
is an :class:`Outcome`, and :func:`cells` groups them
by state and N.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from workflows.figures.checks import point_records, series
from workflows.sweep.table import UNDECIDED

__all__ = [
    "RECORD_COLUMNS",
    "Cell",
    "Outcome",
    "apply_rejudged",
    "cells",
    "n3j_sizes",
    "record_verdict",
    "store_outcomes",
]

#: n_3 per particle at N = 500, the range of the N = 500 report (claim 10)
N3_PER_PARTICLE_N500 = (0.047, 0.052)
#: the seed's n3J: 150, third-order loops or edges in them (3 per loop)
SEED_N3J = 150.0


@dataclass(frozen=True)
class Outcome:
    """One run of one state: how it ended and its numbers.

    Attributes
    ----------
    point_id, source : str
        The run's id and where it is stored.
    n, seed : int
        Particles and packing seed.
    phi, mu, sigma : float
        Area fraction, friction coefficient and imposed stress sigma~ [sigma0].
    status : str
        ``completed``, ``jammed``, ``undecided (creeping)`` or ``truncated``.
    strain : float
        Strain reached (for a jammed run: where the jam test passed).
    eta_r, eta_r_err : float
        The steady viscosity sigma~ / <gd~>_t after the transient and its block error
        (the report's viscosity, PHYSICS.md §9; NaN when the run did not flow).
    n_3, n_3_err : float
        Block mean of n_3 after the transient and its error.
    n_3_last : float
        n_3 of the last sample (at the jam, for a jammed run).
    cpu_minutes : float
        CPU minutes of stepping (NaN when not recorded).
    rejudged : bool
        The run ended ``undecided`` and a continuation of its last checkpoint passed
        the jam test of today (:func:`apply_rejudged`): jammed by ``strain`` at the
        latest.
    rejudged_under_bound : bool
        That continuation ran under the slip-reversal bound (PHYSICS.md §8.9), which
        the run itself did not have.
    """

    point_id: str
    source: str
    n: int
    seed: int
    phi: float
    mu: float
    sigma: float
    status: str
    strain: float
    eta_r: float = math.nan
    eta_r_err: float = math.nan
    n_3: float = math.nan
    n_3_err: float = math.nan
    n_3_last: float = math.nan
    cpu_minutes: float = math.nan
    rejudged: bool = False
    rejudged_under_bound: bool = False


def _number(row: dict[str, Any], key: str) -> float:
    value = row.get(key)
    try:
        return math.nan if value is None or value == "" else float(value)
    except (TypeError, ValueError):
        return math.nan


def _outcome(row: dict[str, Any], source: str, n_3_last: float) -> Outcome:
    status = str(row.get("status", "completed"))
    short = _number(row, "strain_reached") < _number(row, "strain") * (1 - 1e-6)
    marked = str(row.get("truncated", "0")) in ("1", "True", "true")
    if status == "completed" and (marked or short):  # a walltime cut is no flowing run
        status = "truncated"
    return Outcome(
        point_id=str(row["point_id"]), source=source, n=int(_number(row, "n_particles")),
        seed=int(_number(row, "seed")) if math.isfinite(_number(row, "seed")) else 1,
        phi=_number(row, "phi"), mu=_number(row, "mu"), sigma=_number(row, "sigma"),
        status=status, strain=_number(row, "strain_reached"),
        eta_r=_number(row, "eta_steady_mean"), eta_r_err=_number(row, "eta_steady_err"),
        n_3=_number(row, "n_3_mean"), n_3_err=_number(row, "n_3_err"), n_3_last=n_3_last,
        cpu_minutes=_number(row, "cpu_s") / 60.0,
    )  # fmt: skip


def store_outcomes(store: str | Path, source: str | None = None) -> list[Outcome]:
    """Every finished point of a sweep store (``STORE/points/<id>.json``) as an outcome."""
    store = Path(store)
    found = []
    for point_id, record in point_records(store).items():
        row = dict(record["row"])
        row["truncated"] = record["done"].get("truncated", False)
        values = series(store, point_id)
        n_3 = values.get("loops/n_3", np.array([]))
        last = float(n_3[-1]) if len(n_3) else math.nan
        found.append(_outcome(row, source or store.name, last))
    return found


#: the columns of a re-judgement's CSV (``benchmarks/jam_flicker.py --record``)
RECORD_COLUMNS = [
    "point_id", "strain_from", "time_from", "steps", "strain_change", "time_change",
    "verdict", "passed_at_step", "period", "cycle", "window", "cpu_s", "reversal_floor",
]  # fmt: skip


def record_verdict(path: Path, row: dict) -> None:
    """Write ``row`` to the CSV at ``path``, replacing an earlier row of its point."""
    rows = []
    if path.exists():
        with path.open(newline="") as file:
            rows = [r for r in csv.DictReader(file) if r["point_id"] != row["point_id"]]
    rows.append(row)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=RECORD_COLUMNS)
        writer.writeheader()
        writer.writerows(sorted(rows, key=lambda r: r["point_id"]))


def apply_rejudged(outcomes: Iterable[Outcome], verdicts: str | Path) -> list[Outcome]:
    """``outcomes`` with the undecided runs a re-judgement found jammed marked so.

    ``verdicts`` is the CSV ``benchmarks/jam_flicker.py --record`` writes: one row per
    point continued from its last checkpoint under the current standstill test. An
    undecided run whose row says ``jammed`` becomes ``jammed`` at the strain it was
    continued from (its jam strain is at most that), with ``rejudged`` set (and
    ``rejudged_under_bound`` when the row has a ``reversal_floor``); every other
    outcome is returned as it is.
    """
    path = Path(verdicts)
    if not path.exists():
        return list(outcomes)
    with path.open(newline="") as file:
        jammed = {r["point_id"]: r for r in csv.DictReader(file) if r["verdict"] == "jammed"}
    return [
        dataclasses.replace(
            run,
            status="jammed",
            strain=float(jammed[run.point_id]["strain_from"]),
            rejudged=True,
            rejudged_under_bound=bool(jammed[run.point_id].get("reversal_floor")),
        )
        if run.status == UNDECIDED and run.point_id in jammed
        else run
        for run in outcomes
    ]


@dataclass
class Cell:
    """The runs of one state at one N, and what they say together."""

    phi: float
    mu: float
    sigma: float
    n: int
    runs: list[Outcome] = field(default_factory=list)

    def with_status(self, status: str) -> list[Outcome]:
        """The runs that ended with ``status``."""
        return [r for r in self.runs if r.status == status]

    @property
    def verdict(self) -> str:
        """``k of M jammed (at strains ...)``, with the flowing and undecided runs."""
        jammed = sorted(
            (r.strain, r.rejudged, r.rejudged_under_bound) for r in self.with_status("jammed")
        )
        parts = [f"{len(jammed)} of {len(self.runs)} jammed"]
        if jammed:
            strains = (
                f"≤ {s:.3g} (re-judged{', reversal bound' if bound else ''})"
                if later
                else f"{s:.3g}"
                for s, later, bound in jammed
            )
            parts[0] += " (at " + ", ".join(strains) + ")"
        flowed = self.with_status("completed")
        if flowed:
            parts.append(f"{len(flowed)} flowed to {min(r.strain for r in flowed):.3g}")
        creeping = self.with_status(UNDECIDED)
        if creeping:
            reached = ", ".join(f"{r.strain:.3g}" for r in creeping)
            parts.append(f"{len(creeping)} undecided (budget spent at {reached})")
        cut = self.with_status("truncated")
        if cut:
            parts.append(f"{len(cut)} truncated at " + ", ".join(f"{r.strain:.3g}" for r in cut))
        return "; ".join(parts)

    def flowing_mean(self, name: str) -> tuple[float, float]:
        """Mean of ``name`` (``eta_r``, ``n_3``) over the runs that flowed, and its error.

        The error combines the runs' block errors (independent runs).
        """
        flowed = [r for r in self.with_status("completed") if math.isfinite(getattr(r, name))]
        if not flowed:
            return math.nan, math.nan
        values = np.array([getattr(r, name) for r in flowed])
        errors = np.array([getattr(r, f"{name}_err") for r in flowed])
        return float(values.mean()), float(np.sqrt(np.sum(errors**2)) / len(flowed))

    def n3_at_jam_per_particle(self) -> list[float]:
        """n_3 / N at the last sample of every jammed run (claim 10)."""
        return [r.n_3_last / r.n for r in self.with_status("jammed") if math.isfinite(r.n_3_last)]


def cells(outcomes: Iterable[Outcome]) -> dict[tuple[float, float, float, int], Cell]:
    """The outcomes grouped by (phi, mu, sigma~, N), in that order of keys."""
    grouped: dict[tuple[float, float, float, int], Cell] = {}
    for outcome in outcomes:
        key = (outcome.phi, outcome.mu, outcome.sigma, outcome.n)
        grouped.setdefault(key, Cell(*key)).runs.append(outcome)
    return dict(sorted(grouped.items()))


def n3j_sizes(n3_per_particle: float) -> dict[str, float]:
    """The N at which a per-particle n_3 reaches the seed's 150, under both readings.

    Read as loops, n_3 = 150 at N = 150 / (n_3 / N); read as edges of third-order
    loops (3 per loop), at a third of that.
    """
    return {
        "loops": SEED_N3J / n3_per_particle,
        "edges": SEED_N3J / 3.0 / n3_per_particle,
    }
