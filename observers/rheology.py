"""The :class:`Rheology` observer: per-sample scalars and a CSV at the end."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from framework.observer import Observer, RunSummary
from framework.snapshot import Snapshot

if TYPE_CHECKING:
    from framework.simulation import Simulation


class Rheology(Observer):
    """Record every scalar of :attr:`Snapshot.scalars` at each sample.

    The keys are documented in :mod:`framework.observables` (eta_r and its
    parts, stresses in sigma0, N1, N2, pressures, Z, Z_mu, max overlap, dt,
    ...). At the end of a run with an output folder the records are written
    to ``rheology.csv`` there (one row per sample).

    Parameters
    ----------
    every : float
        Sampling interval in strain.
    at_start : bool
        Also record the initial state.

    Examples
    --------
    >>> Rheology(every=0.05).every
    0.05
    """

    name = "rheology"

    def __init__(self, every: float = 0.1, at_start: bool = False) -> None:
        super().__init__(every, at_start)
        self.records: list[dict[str, float]] = []
        self.csv_path: Path | None = None

    def on_start(self, sim: Simulation) -> None:
        """Note where the CSV goes (``sim.output_dir / "rheology.csv"``)."""
        self.csv_path = sim.output_dir / "rheology.csv" if sim.output_dir is not None else None

    def on_sample(self, snapshot: Snapshot) -> None:
        """Append the snapshot's scalars."""
        self.records.append({k: float(v) for k, v in snapshot.scalars.items()})

    def state_dict(self) -> dict[str, Any]:
        """The records so far (kept in checkpoints)."""
        return {"records": self.records}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore the records of a checkpoint."""
        self.records = [dict(r) for r in state.get("records", [])]

    def columns(self) -> dict[str, np.ndarray]:
        """The records as one array per scalar (NaN where a sample lacks a key)."""
        keys: list[str] = []
        for record in self.records:
            keys.extend(k for k in record if k not in keys)
        return {k: np.array([r.get(k, np.nan) for r in self.records]) for k in keys}

    def on_end(self, summary: RunSummary) -> None:
        """Write ``rheology.csv`` when an output folder is set."""
        if self.csv_path is None or not self.records:
            return
        columns = self.columns()
        self.csv_path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.csv_path, "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(columns)
            writer.writerows(zip(*(values.tolist() for values in columns.values()), strict=True))
