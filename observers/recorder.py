"""The :class:`Recorder` base: an observer keeping one record per sample, also across a resume."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from framework.observer import Observer
from framework.snapshot import Snapshot

__all__ = ["Recorder"]


class Recorder(Observer):
    """An observer whose result is a list of records, one per sample, in :attr:`records`.

    The records go into checkpoints (:meth:`state_dict`) and come back on resume
    (:meth:`load_state_dict`), so a resumed run holds every sample's record.

    Parameters
    ----------
    every : float
        Sampling interval in strain.
    at_start : bool
        Also sample the initial state.
    """

    def __init__(self, every: float = 0.1, at_start: bool = False) -> None:
        super().__init__(every=every, at_start=at_start)
        self.records: list[dict[str, float]] = []

    def append_record(self, snapshot: Snapshot, values: Mapping[str, float]) -> None:
        """Append ``step``, ``strain`` and ``time`` [1/gd0] of ``snapshot``, then ``values``."""
        record: dict[str, float] = {
            "step": snapshot.step,
            "strain": snapshot.strain,
            "time": snapshot.time,
        }
        record.update(values)
        self.records.append(record)

    def state_dict(self) -> dict[str, Any]:
        """The records so far (kept in checkpoints)."""
        return {"records": self.records}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore the records of a checkpoint."""
        self.records = [dict(r) for r in state.get("records", [])]
