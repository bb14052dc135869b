"""The :class:`Rigidity` observer: rigid clusters of the frictional network at every sample."""

from __future__ import annotations

import numpy as np

from analysis.rigidity import MODELS, NETWORKS, contact_network, rigid_clusters
from framework.snapshot import Snapshot
from observers.log_records import records_as_arrays
from observers.recorder import Recorder

__all__ = ["Rigidity"]

#: Keys of :attr:`Rigidity.records` besides step, strain and time.
RECORD_KEYS = (
    "rigid_clusters",
    "rigid_largest_fraction",
    "rigid_fraction",
    "floppy_modes",
    "floppy_modes_per_particle",
    "rigid_independent",
    "rigid_redundant",
)
_INTEGER_KEYS = {"step", "rigid_clusters", "floppy_modes", "rigid_independent", "rigid_redundant"}


class Rigidity(Recorder):
    """Pebble-game rigidity of the contact network at every sample.

    The network is the one the :class:`~observers.loops.Loops` observer reads: the
    frictional contacts of the snapshot (CLM, spring ``F_n >= F0``), a pair touching
    through a periodic image being an ordinary bond (``network: all`` adds the
    frictionless contacts as single constraints). A frictional contact that sticks
    (``sliding`` false) is two constraints, one that slides is one. The
    :class:`~analysis.rigidity.RigidityDecomposition` is published under
    ``"rigidity"`` for the loggers after this observer, and a record appended to
    :attr:`records`: ``step``, ``strain``, ``time`` [1/gd0] and the statistics of
    :meth:`~analysis.rigidity.RigidityDecomposition.record` (clusters of at least
    ``min_size`` particles, largest-cluster fraction, fraction of particles in
    clusters, floppy modes, independent and redundant constraints). With several
    rigidity observers in a scene (one per model, say) the loggers draw and log
    the last one's clusters, and a sweep row averages the first one's records.

    Parameters
    ----------
    every : float
        Sampling interval in strain.
    model : {"disks", "bodies", "points"}
        Framework model (:mod:`analysis.rigidity`): disks with their geometry
        (default), Henkes et al.'s (3,3) bodies, or (2,3) points.
    network : {"frictional", "all"}
        Which contacts form the network.
    min_size : int
        Smallest cluster counted in the statistics [particles], at least 2.
    at_start : bool
        Also sample the initial state.

    Examples
    --------
    >>> Rigidity(every=0.1, model="bodies").name
    'rigidity'
    """

    priority = 0
    name = "rigidity"

    def __init__(
        self,
        every: float = 0.1,
        model: str = "disks",
        network: str = "frictional",
        min_size: int = 2,
        at_start: bool = False,
    ) -> None:
        super().__init__(every=every, at_start=at_start)
        if model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {model!r}")
        if network not in NETWORKS:
            raise ValueError(f"network must be one of {NETWORKS}, got {network!r}")
        if int(min_size) < 2:
            raise ValueError(f"min_size must be at least 2 particles, got {min_size}")
        self.model = model
        self.network = network
        self.min_size = int(min_size)

    def on_sample(self, snapshot: Snapshot) -> None:
        """Decompose the network, publish it as ``"rigidity"`` and record its statistics."""
        contacts = snapshot.contacts
        selected, sticking = contact_network(contacts.frictional, contacts.sliding, self.network)
        edges = np.column_stack([contacts.i[selected], contacts.j[selected]])
        decomposition = rigid_clusters(
            snapshot.n_particles, edges, sticking, model=self.model, min_size=self.min_size
        )
        self.publish(snapshot, "rigidity", decomposition)
        self.append_record(snapshot, decomposition.record())

    def as_arrays(self) -> dict[str, np.ndarray]:
        """The records as one array per key (one entry per sample, in order).

        Returns
        -------
        dict[str, ndarray]
            ``step`` and the counts as int64, the rest float64.
        """
        return records_as_arrays(
            self.records, ["step", "strain", "time", *RECORD_KEYS], _INTEGER_KEYS
        )
