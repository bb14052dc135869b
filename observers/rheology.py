"""The :class:`Rheology` observer: per-sample scalars, appended to a CSV as they come."""

from __future__ import annotations

import contextlib
import csv
import os
from pathlib import Path
from typing import IO

import numpy as np

from framework.observables import COUNT_SCALARS
from framework.observer import RunContext, RunSummary
from framework.snapshot import Snapshot
from observers.recorder import Recorder


class Rheology(Recorder):
    """Record every scalar of :attr:`Snapshot.scalars` at each sample.

    The keys are documented in :mod:`framework.observables` (eta_r and its
    parts, stresses in sigma0, N1, N2, pressures, Z, Z_mu, max overlap, dt,
    ...). With an output folder every sample is appended to ``rheology.csv``
    there and flushed, so a killed run keeps its rows; counts (``step``,
    ``n_contacts``, ...) are written as integers, the strain with 12 significant
    digits (0.15, not 0.15000000000000002: the exact value stays in the records,
    the run log and the checkpoint), other values with the digits that read back
    to the same double; lines end with a line feed (no CR). A resumed run rewrites the file
    from the rows its checkpoint holds, then appends.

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
        self.csv_path: Path | None = None
        self._file: IO[str] | None = None
        self._columns: list[str] = []

    def on_start(self, sim: RunContext) -> None:
        """Open ``sim.output_dir / "rheology.csv"`` and write the rows recorded so far."""
        self.csv_path = sim.output_dir / "rheology.csv" if sim.output_dir is not None else None
        if self.csv_path is not None and self.records:
            self._rewrite()

    def on_sample(self, snapshot: Snapshot) -> None:
        """Append the snapshot's scalars (and the CSV row)."""
        record = {k: float(v) for k, v in snapshot.scalars.items()}
        self.records.append(record)
        if self.csv_path is None:
            return
        if self._file is None or any(k not in self._columns for k in record):
            self._rewrite()  # the first row, or a key not in the header yet
        else:
            self._append(record)

    def _append(self, record: dict[str, float]) -> None:
        """Append one row; a failed write (a full disk) cuts the file back to its last whole row."""
        assert self._file is not None and self.csv_path is not None
        whole = self._file.tell()
        try:
            csv.writer(self._file, lineterminator="\n").writerow(self._row(record))
            self._file.flush()
        except OSError:
            with contextlib.suppress(OSError):
                self._file.close()  # its descriptor closes even when the flush fails again
            self._file = None
            with contextlib.suppress(OSError):
                os.truncate(self.csv_path, whole)
            raise

    def _row(self, record: dict[str, float]) -> list[str]:
        cells = []
        for key in self._columns:
            value = record.get(key, np.nan)
            integral = key in COUNT_SCALARS and np.isfinite(value) and value == int(value)
            if integral:
                cells.append(str(int(value)))
            elif key == "strain":
                # the sample grid's strains as written (0.15, not 0.15000000000000002);
                # the exact value stays in the records, the run log and the checkpoints
                cells.append(f"{float(value):.12g}")
            else:
                cells.append(repr(float(value)))
        return cells

    def _rewrite(self) -> None:
        """Write the header and every record to a fresh file, which stays open for appending."""
        assert self.csv_path is not None
        self._close()
        self._columns = list(self.columns())
        self.csv_path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.csv_path, "w", newline="")  # closed in on_end
        writer = csv.writer(self._file, lineterminator="\n")  # not the csv module's CRLF
        writer.writerow(self._columns)
        writer.writerows(self._row(r) for r in self.records)
        self._file.flush()

    def _close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def columns(self) -> dict[str, np.ndarray]:
        """The records as one array per scalar (NaN where a sample lacks a key)."""
        keys: list[str] = []
        for record in self.records:
            keys.extend(k for k in record if k not in keys)
        return {k: np.array([r.get(k, np.nan) for r in self.records]) for k in keys}

    def on_end(self, summary: RunSummary) -> None:
        """Close ``rheology.csv``."""
        self._close()
