"""The :class:`Checkpoint` observer: periodic, atomic checkpoints and one at the end."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from framework.checkpoint import write_checkpoint
from framework.observer import Observer, RunSummary
from framework.snapshot import Snapshot

if TYPE_CHECKING:
    from framework.simulation import Simulation


class Checkpoint(Observer):
    """Write the complete state every ``every`` strain and when a run ends.

    Checkpoints go to ``checkpoint.npz`` in the run's output folder (the
    previous one is kept as ``checkpoint.prev.npz``); at the end of a run —
    completed, interrupted or failed — one more is written (a failed state goes
    to ``checkpoint.failed.npz``). ``loopdem run --resume DIR`` continues from
    the latest; the continued run is bit-identical to an uninterrupted one.
    It runs after every other observer (priority 20), so the accumulators it
    saves include the current sample.

    Parameters
    ----------
    every : float
        Strain between checkpoints.
    directory : str or Path, optional
        Folder to write to (default: the simulation's output folder).
    """

    priority = 20
    name = "checkpoint"

    def __init__(self, every: float = 1.0, directory: str | Path | None = None) -> None:
        super().__init__(every)
        self.directory = Path(directory) if directory is not None else None
        self.written = 0
        self._sim: Simulation | None = None

    def on_start(self, sim: Simulation) -> None:
        """Find the folder to write to."""
        self._sim = sim
        if self.directory is None:
            self.directory = sim.output_dir
        if self.directory is None:
            raise ValueError(
                "the checkpoint observer needs a folder: give it 'directory' or run with an "
                "output folder (loopdem run --out DIR)"
            )

    def on_sample(self, snapshot: Snapshot) -> None:
        """Write a checkpoint of the current state."""
        self._write("running")

    def on_end(self, summary: RunSummary) -> None:
        """Write the final checkpoint with the run's status."""
        if self._sim is not None:
            self._write(summary.status)

    def _write(self, status: str) -> None:
        assert self._sim is not None and self.directory is not None
        write_checkpoint(self._sim, self.directory, status)
        self.written += 1
