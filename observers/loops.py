"""The :class:`Loops` observer: the loop decomposition of the frictional network at every sample.

The decomposition itself (:func:`analysis.loops.decompose`) is a library that works
on any network; ``docs/loops.md`` explains the rule and the methods.
"""

from __future__ import annotations

import numpy as np

from analysis.loops import METHODS, LoopDecomposition, decompose
from framework.snapshot import Snapshot
from framework.units import STRESS_TO_SIGMA0
from observers.log_records import loop_record, records_as_arrays
from observers.recorder import Recorder

__all__ = ["Loops", "loop_stresses"]


def loop_stresses(
    decomposition: LoopDecomposition,
    separation: np.ndarray,
    force: np.ndarray,
    stress_volume: float,
) -> dict[str, float]:
    """The contact shear stress carried by the loops of each order (the seed's Fig. S1).

    The stress of a contact is its xy contribution to the contact stress
    (PHYSICS.md §5.2) in sigma0: ``6 pi (r_x F_y + r_y F_x) / (2 V)``; the contacts
    of a pair touching twice add up on the pair's edge, and the share of the loops
    of order ``l`` is the sum over their edges of ``edge_attribute`` times it.

    Parameters
    ----------
    decomposition : LoopDecomposition
        The loops of the network of these contacts (its ``input_edge`` maps each
        contact to its edge).
    separation : (E, 2) float
        ``r = x_j - x_i`` of each contact (minimal image) [a].
    force : (E, 2) float
        Contact force on i from j [F0].
    stress_volume : float
        V [a^3].

    Returns
    -------
    dict[str, float]
        ``stress_3 .. stress_<max_order>``, ``stress_connected`` and
        ``stress_isolated`` [sigma0]; they add up to the contacts' shear stress.
    """
    contact_stress = (
        STRESS_TO_SIGMA0
        * 0.5
        * (separation[:, 0] * force[:, 1] + separation[:, 1] * force[:, 0])
        / stress_volume
    )
    counted = decomposition.input_edge >= 0
    edge_stress = np.bincount(
        decomposition.input_edge[counted],
        weights=contact_stress[counted],
        minlength=len(decomposition.edges),
    )
    by_order, connected, isolated = decomposition.sum_by_order(edge_stress)
    stresses = {
        f"stress_{order}": float(stress)
        for order, stress in zip(decomposition.orders, by_order, strict=True)
    }
    stresses["stress_connected"] = connected
    stresses["stress_isolated"] = isolated
    return stresses


class Loops(Recorder):
    """Loop decomposition of the frictional contact network at every sample.

    At each sample the frictional contacts of the snapshot (``contacts.frictional``,
    the CLM criterion spring ``F_n >= F0``) form the network; it is decomposed by
    :func:`~analysis.loops.decompose` (with the contacts' own minimal-image
    separations for ``"faces"``). For the observers after this one (loggers,
    renderers) the :class:`~analysis.loops.LoopDecomposition` is published under
    the key ``"loops"`` and the stress per loop order (:func:`loop_stresses`) under
    ``"loop_stresses"``; one record is appended to :attr:`records`.

    Each record holds ``step``, ``strain``, ``time`` [1/gd0] and the ``/loops``
    record of the run log (:func:`observers.log_records.loop_record`): ``n_l`` with
    the 1/k attribution [loops per snapshot] and ``count_l`` for ``l = 3 ..
    max_order``, ``isolated`` and ``connected`` [edges], ``z_mu`` [frictional
    contacts per particle], ``cycle_rank`` and the seed's Fig. S1 stresses
    [sigma0]: ``stress_3 .. stress_<max_order>``, ``stress_connected``,
    ``stress_isolated``, which add up to the frictional part of the contact shear
    stress.

    Parameters
    ----------
    every : float
        Sampling interval in strain (the seed's 0.1).
    max_order : int
        Largest loop order [edges] (the seed's 8).
    method : {"paper", "cycle_basis", "faces"}
        Decomposition method (:mod:`analysis.loops`, ``docs/loops.md``).
    at_start : bool
        Also sample the initial state.

    Examples
    --------
    >>> loops = Loops(every=0.1)
    >>> loops.priority, loops.name
    (0, 'loops')
    """

    priority = 0
    name = "loops"

    def __init__(
        self,
        every: float = 0.1,
        max_order: int = 8,
        method: str = "paper",
        at_start: bool = False,
    ) -> None:
        super().__init__(every=every, at_start=at_start)
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        if int(max_order) < 3:
            raise ValueError(f"max_order must be at least 3 (the shortest loop), got {max_order}")
        self.max_order = int(max_order)
        self.method = method

    def on_sample(self, snapshot: Snapshot) -> None:
        """Decompose the frictional network, publish it as ``"loops"`` and record it."""
        contacts = snapshot.contacts
        frictional = np.asarray(contacts.frictional, dtype=bool)
        edges = np.column_stack([contacts.i[frictional], contacts.j[frictional]])
        separation = np.asarray(contacts.separation, dtype=np.float64)[frictional]
        force = np.asarray(contacts.force, dtype=np.float64)[frictional]
        decomposition = decompose(
            snapshot.n_particles,
            edges,
            max_order=self.max_order,
            method=self.method,
            separations=separation,
        )
        stresses = loop_stresses(decomposition, separation, force, snapshot.stress_volume)
        self.publish(snapshot, "loops", decomposition)
        self.publish(snapshot, "loop_stresses", stresses)
        self.append_record(snapshot, loop_record(decomposition, stresses))

    def as_arrays(self) -> dict[str, np.ndarray]:
        """Return the records as one array per key (one entry per sample, in order).

        Returns
        -------
        dict[str, ndarray]
            ``step``, ``count_<l>``, ``isolated``, ``connected`` and ``cycle_rank``
            as int64, the rest float64 (units as in the class docstring); a key
            missing from records restored from an older checkpoint is NaN there
            (:func:`observers.log_records.records_as_arrays`).
        """
        orders = range(3, self.max_order + 1)
        keys = ["step", "strain", "time"]
        for order in orders:
            keys += [f"n_{order}", f"count_{order}"]
        keys += ["isolated", "connected", "z_mu", "cycle_rank"]
        keys += [f"stress_{order}" for order in orders]
        keys += ["stress_connected", "stress_isolated"]
        integer = {"step", "isolated", "connected", "cycle_rank"} | {f"count_{o}" for o in orders}
        return records_as_arrays(self.records, keys, integer)
