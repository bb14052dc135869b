"""The :class:`CheckpointWriter` observer (scene type ``checkpoint``): periodic checkpoints.

The file format (atomic writes, checksums, resuming) is :mod:`framework.checkpoint`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

from framework.checkpoint import write_checkpoint
from framework.observer import Observer, RunContext, RunSummary, strain_tolerance
from framework.snapshot import Snapshot


class CheckpointWriter(Observer):
    """Write the complete state every ``every`` strain and when a run ends.

    Checkpoints go to ``checkpoint.npz`` in the run's output folder (the
    previous one is kept as ``checkpoint.prev.npz``); at the end of a run —
    completed, interrupted or failed — one more is written (a failed state goes
    to ``checkpoint.failed.npz``). ``loopdem run --resume DIR`` continues from
    the latest; the continued run is bit-identical to an uninterrupted one.
    It runs after every other observer (priority 20), so the accumulators it
    saves include the current sample.

    With ``strain_interval`` or ``time_interval`` it looks at every sample but writes
    only once one of them (or ``wall_minutes``) has passed since its last checkpoint
    (the schedule ``loopdem run`` gives every run, sampling at the strains of the
    scene's other observers so that no step changes). With ``wall_minutes`` it also
    writes between samples once that much wall clock passed without a checkpoint, so
    a run that crawls (a state near jamming that needs hours per sample) loses at
    most ``wall_minutes`` of work when it is killed. A checkpoint between samples
    changes no step: the resumed run is bit-identical too.

    Parameters
    ----------
    every : float
        Strain between samples [strain].
    directory : str or Path, optional
        Folder to write to (default: the simulation's output folder).
    strain_interval : float, optional
        Strain between checkpoints [strain].
    time_interval : float, optional
        Time between checkpoints [1/gd0].
    wall_minutes : float, optional
        Largest wall clock between checkpoints [min] (None: only at samples).

    Examples
    --------
    >>> CheckpointWriter(every=0.05, strain_interval=0.5, wall_minutes=10).wall_interval
    600.0
    """

    priority = 20
    name = "checkpoint"
    #: a sample that another observer failed is not saved: the resume starts before it
    completes_failed_samples = False

    def __init__(
        self,
        every: float = 1.0,
        directory: str | Path | None = None,
        strain_interval: float | None = None,
        time_interval: float | None = None,
        wall_minutes: float | None = None,
    ) -> None:
        super().__init__(every)
        if wall_minutes is not None and not wall_minutes > 0:
            raise ValueError(f"checkpoint wall_minutes must be > 0 when given, got {wall_minutes}")
        self.directory = Path(directory) if directory is not None else None
        self.strain_interval = math.inf if strain_interval is None else float(strain_interval)
        self.time_interval = math.inf if time_interval is None else float(time_interval)
        self.wall_interval = math.inf if wall_minutes is None else 60.0 * float(wall_minutes)
        self.written = 0
        #: called after each checkpoint is written (``loopdem run`` updates its manifest)
        self.after_write: Callable[[], None] | None = None
        self._sim: RunContext | None = None
        self._last = (0.0, 0.0, 0.0)  # strain, time, wall clock of the last checkpoint

    @property
    def periodic(self) -> bool:
        """Whether it writes at every sample (no strain or time interval given)."""
        return math.inf == self.strain_interval == self.time_interval

    def on_start(self, sim: RunContext) -> None:
        """Find the folder to write to."""
        self._sim = sim
        if self.directory is None:
            self.directory = sim.output_dir
        if self.directory is None:
            raise ValueError(
                "the checkpoint observer needs a folder: give it 'directory' or run with an "
                "output folder (loopdem run --out DIR)"
            )
        self._last = (sim.state.strain, sim.state.time, time.monotonic())

    def on_sample(self, snapshot: Snapshot) -> None:
        """Write a checkpoint of the current state when one is due."""
        strain, time_, wall = self._last
        tolerance = strain_tolerance(snapshot.strain)
        due = (
            self.periodic
            or snapshot.strain - strain >= self.strain_interval - tolerance
            or snapshot.time - time_ >= self.time_interval * (1 - 1e-9)
            or time.monotonic() - wall >= self.wall_interval
        )
        if due:
            self._write("running")

    def on_wall_clock(self, sim: RunContext) -> None:
        """Write a checkpoint between samples (``wall_minutes`` passed without a sample)."""
        self._write("running")

    def on_end(self, summary: RunSummary) -> None:
        """Write the final checkpoint with the run's status."""
        if self._sim is not None:
            self._write(summary.status)

    def _write(self, status: str) -> None:
        assert self._sim is not None and self.directory is not None
        write_checkpoint(self._sim, self.directory, status)
        self.written += 1
        if self.after_write is not None:
            self.after_write()
        state = self._sim.state
        self._last = (state.strain, state.time, time.monotonic())
