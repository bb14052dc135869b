"""Observers that watch a run, and the engine interfaces users subclass.

:class:`Observer`, :class:`Snapshot` and :class:`RunSummary` belong to the engine
(:mod:`framework`) and are re-exported here for users; the concrete observers live
in the submodules.
"""

from framework.observer import Observer, RunSummary
from framework.snapshot import Snapshot
from observers.loops import LoopDecomposition, Loops, decompose

__all__ = ["LoopDecomposition", "Loops", "Observer", "RunSummary", "Snapshot", "decompose"]
