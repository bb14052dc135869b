"""The observer hook that watches a run.

Users subclass :class:`Observer` and implement :meth:`Observer.on_sample`; the
engine calls it with a read-only :class:`~framework.snapshot.Snapshot` at every
sampling interval (in strain). ``on_start`` and ``on_end`` are optional.

Examples
--------
>>> class MeanOverlap(Observer):
...     def on_start(self, sim):
...         self.values = []
...     def on_sample(self, snapshot):
...         self.values.append(float(snapshot.contacts.overlap.mean(initial=0.0)))
>>> MeanOverlap(every=0.05).every
0.05
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from framework.snapshot import Snapshot

if TYPE_CHECKING:
    import numpy as np

    from framework.state import State


class RunContext(Protocol):
    """What an observer may read of the simulation it watches, in ``on_start``.

    :class:`framework.simulation.Simulation` is one; the observers type against
    this, so that the engine's observer base does not depend on the simulation.

    Attributes
    ----------
    state : State
        The state at the start of the run.
    output_dir : Path or None
        Where observers write their files (None: the current folder).
    scene : SceneConfig or None
        The scene the simulation was built from (None for one built in Python).
    observers : list of Observer
        Every observer of the run, in the order they are called.
    """

    state: State
    output_dir: Path | None
    scene: Any
    observers: list[Observer]

    def conventions(self) -> dict[str, Any]:
        """How to read the run's numbers (stress volume, friction law, time-step rule)."""
        ...

    def state_dict(self) -> dict[str, np.ndarray]:
        """Everything needed to continue the run bit-identically (for checkpoints)."""
        ...

    def cpu_seconds(self) -> float:
        """CPU seconds [s] the run has spent stepping, earlier segments included."""
        ...

    def cpu_steps(self) -> int:
        """The steps :meth:`cpu_seconds` covers."""
        ...


@dataclass
class RunSummary:
    """What a finished (or failed) run hands to ``on_end``.

    Attributes
    ----------
    steps : int
        Steps taken in this call of ``run``.
    strain, time : float
        Strain and time at the end.
    wall_seconds : float
        Wall-clock duration of the call [s].
    status : str
        ``"completed"``, ``"interrupted"`` or ``"failed"``.
    error : str or None
        The error message when the run failed.
    extra : dict
        Free-form results, filled by observers' ``on_end``.
    """

    steps: int
    strain: float
    time: float
    wall_seconds: float
    status: str = "completed"
    error: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)


class Observer:
    """Base class of everything that watches a run.

    Parameters
    ----------
    every : float
        Sampling interval in strain (default 0.1, the seed's). The engine
        shortens the step before a sample so samples land exactly on
        multiples of ``every``.
    at_start : bool
        Also sample the initial state (strain 0) before the first step.

    Notes
    -----
    Observers are called in order of :attr:`priority` (lower first), then in
    the order they were attached: analysis observers (priority 0) run before
    loggers (priority 10), so a logger can read what an analysis published.
    """

    priority: int = 0
    name: str = "observer"
    #: wall-clock seconds after which the engine calls :meth:`on_wall_clock` when no
    #: sample came (inf: never); for work that must not wait for a run that crawls
    wall_interval: float = math.inf
    #: whether it still takes a sample that another observer failed (so that every log
    #: ends at the same sample); False for a checkpoint writer, which must not save it
    completes_failed_samples: bool = True

    def __init__(self, every: float = 0.1, at_start: bool = False) -> None:
        if not every > 0:
            raise ValueError(f"observer sampling interval 'every' must be > 0, got {every}")
        self.every = float(every)
        self.at_start = bool(at_start)

    def on_start(self, sim: RunContext) -> None:
        """Call once before the first step of a ``run`` (open files, read constants)."""

    def on_sample(self, snapshot: Snapshot) -> None:
        """Look at one sample; the snapshot is read-only."""
        raise NotImplementedError(f"{type(self).__name__} must implement on_sample(snapshot)")

    def on_wall_clock(self, sim: RunContext) -> None:
        """Call between samples once :attr:`wall_interval` seconds passed without one.

        The engine counts from the observer's last sample or call (or the start of
        ``run``); ``sim`` is at the end of a whole step and must not be changed.
        """

    def on_end(self, summary: RunSummary) -> None:
        """Call once when ``run`` returns, also after an error (flush, close)."""

    def state_dict(self) -> dict[str, Any]:
        """Running accumulators to keep in a checkpoint (JSON-serialisable); {} if none."""
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned (on resume)."""

    def publish(self, snapshot: Snapshot, key: str, value: Any) -> None:
        """Share ``value`` with the observers that come after this one in the same sample."""
        snapshot.results[key] = value


#: Relative tolerance within which a strain counts as reaching a multiple of an interval
#: (the engine lands its calls on multiples of ``every`` to about 1e-9).
STRAIN_TOLERANCE = 1e-9


def strain_tolerance(strain: float) -> float:
    """How close [strain] a strain must come to ``strain`` to count as reaching it."""
    return STRAIN_TOLERANCE * max(1.0, abs(strain))


class SampleSchedule:
    """When an observer sampling every ``every`` strain is due: at each multiple of ``every``.

    The engine keeps one per observer (it shortens the step before the next
    multiple, so calls land on it); a logger that the engine calls at a fine
    interval (``scalars_every``) and that writes full frames every ``every``
    strain keeps one for its frames: the first call at or after each multiple.

    Parameters
    ----------
    every : float
        The interval [strain], > 0.

    Examples
    --------
    >>> schedule = SampleSchedule(0.05)
    >>> schedule.start(0.0, at_start=False)
    >>> [schedule.due(s) for s in (0.01, 0.04, 0.05, 0.06, 0.1)]
    [False, False, True, False, True]
    """

    def __init__(self, every: float) -> None:
        if not every > 0:
            raise ValueError(f"the sampling interval must be > 0, got {every}")
        self.every = float(every)
        #: strain of the next sample
        self.next_strain = 0.0

    def after(self, strain: float) -> float:
        """The first multiple of ``every`` beyond ``strain`` [strain]."""
        return (math.floor(strain / self.every + STRAIN_TOLERANCE) + 1) * self.every

    def start(self, strain: float, at_start: bool) -> None:
        """Start at ``strain``: a sample is due there if ``at_start``, else at the next multiple."""
        self.next_strain = strain if at_start else self.after(strain)

    def due(self, strain: float) -> bool:
        """True when a call at ``strain`` is due a sample (then the next one is scheduled)."""
        target = self.next_strain
        if strain >= target - strain_tolerance(target):
            self.next_strain = self.after(strain)
            return True
        return False
