"""Pair search in a Lees–Edwards box (PHYSICS.md §7, "Cell lists").

:class:`NeighbourList` returns one :class:`Pairs` table per evaluation; every
model reads the same table, so pairs are found once per step, not once per
model. It keeps a Verlet list (pairs within the range plus a skin, found by
:func:`find_pairs`) and only recomputes the geometry of those candidates until
particles may have crossed the skin.
A pair (i, j), ``i < j``, is listed when its reduced gap
``xi = 2 |r| / (a_i + a_j) - 2`` is at most ``max_reduced_gap``; ``r`` is the
minimal Lees–Edwards image. Pairs are sorted by their key ``i * N + j``, so the
table does not depend on how cells are laid out.

The cell list uses square-ish cells at least as wide as the largest
interaction range. Cells in the top (bottom) row also scan the bottom (top) row
shifted by the shear offset: four cells, because the offset is not a multiple of
the cell width. With fewer than 4 cells along x or 3 along y the search falls
back to the exact all-pairs loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from framework.box import LeesEdwardsBox
from framework.neighbours_kernels import candidate_geometry, search_pairs


@dataclass(frozen=True)
class Pairs:
    """Pairs within range at one configuration (all arrays have length M).

    Attributes
    ----------
    i, j : int64
        Particle indices, ``i < j``.
    keys : int64
        ``i * N + j``, sorted ascending (the canonical pair key).
    separation : (M, 2) float
        ``r = x_j - x_i`` at the minimal image [a].
    distance : float
        ``|r|`` [a].
    normal : (M, 2) float
        ``n = r / |r|``, from i to j.
    gap : float
        Surface gap ``h = |r| - a_i - a_j`` [a]; negative in overlap.
    reduced_gap : float
        ``xi = h / a_bar`` with ``a_bar = (a_i + a_j) / 2``.
    image : int64
        Lees–Edwards image index of j (PHYSICS.md §7).
    """

    i: np.ndarray
    j: np.ndarray
    keys: np.ndarray
    separation: np.ndarray
    distance: np.ndarray
    normal: np.ndarray
    gap: np.ndarray
    reduced_gap: np.ndarray
    image: np.ndarray

    def __len__(self) -> int:
        return len(self.i)

    def max_overlap(self) -> float:
        """Largest overlap d / a_bar over the pairs (= -xi_min, 0 without overlap)."""
        if len(self) == 0:
            return 0.0
        return max(0.0, -float(self.reduced_gap.min()))


def find_pairs(
    positions: np.ndarray,
    radii: np.ndarray,
    box: LeesEdwardsBox,
    max_reduced_gap: float,
) -> Pairs:
    """Find every pair whose reduced gap is at most ``max_reduced_gap``.

    Parameters
    ----------
    positions : (N, 2) float array
        Centres [a], inside the box.
    radii : (N,) float array
        Radii [a].
    box : LeesEdwardsBox
        The sheared periodic box.
    max_reduced_gap : float
        Largest reduced gap ``xi`` kept (0 keeps contacts only).

    Returns
    -------
    Pairs
        The pair table, sorted by key.
    """
    scale = 1.0 + 0.5 * max_reduced_gap
    reach = 2.0 * float(radii.max()) * scale
    if reach > 0.5 * min(box.lx, box.ly):
        raise ValueError(
            f"the box ({box.lx:.4g} x {box.ly:.4g} a) is too small for an interaction range of "
            f"{reach:.4g} a: each side must exceed twice the range; use more particles"
        )
    i, j = search_pairs(positions, radii, box.lx, box.ly, box.offset, scale, 0.0)
    return pair_table(i, j, positions, radii, box)


def pair_table(
    i: np.ndarray, j: np.ndarray, positions: np.ndarray, radii: np.ndarray, box: LeesEdwardsBox
) -> Pairs:
    """The :class:`Pairs` table of the pairs ``(i, j)`` (sorted by key) at the given positions."""
    separation, distance, normal, gap, reduced_gap, image = candidate_geometry(
        i, j, positions, radii, box.lx, box.ly, box.offset
    )
    return Pairs(i, j, i * len(radii) + j, separation, distance, normal, gap, reduced_gap, image)


class NeighbourList:
    """Verlet list over :func:`find_pairs`, valid across the sheared boundary.

    The candidates are the pairs within ``max_reduced_gap + skin``. Between
    rebuilds only their minimal-image geometry is recomputed. The list is
    rebuilt once ``2 * max non-affine displacement + |strain change| * reach``
    since the last build may exceed the skin distance (the affine motion moves
    two particles a distance ``|d strain| |r_y|`` apart), so no pair within
    ``max_reduced_gap`` is ever missed.

    Parameters
    ----------
    max_reduced_gap : float
        Interaction range in reduced gap (what the models need).
    skin : float
        Extra reduced gap kept in the candidate list.

    Attributes
    ----------
    builds : int
        Number of full cell-list searches so far.
    """

    def __init__(self, max_reduced_gap: float, skin: float = 0.2) -> None:
        if skin < 0:
            raise ValueError(f"neighbour skin must be >= 0, got {skin}")
        self.max_reduced_gap = float(max_reduced_gap)
        self.skin = float(skin)
        self.builds = 0
        self._candidates: Pairs | None = None
        self._travel = 0.0  # bound on the relative displacement since the build [a]

    def moved(self, max_nonaffine_displacement: float, strain_change: float, reach: float) -> None:
        """Record a step: largest non-affine displacement [a], strain increment, pair reach [a]."""
        self._travel += 2.0 * max_nonaffine_displacement + abs(strain_change) * reach

    def skin_distance(self, radii: np.ndarray) -> float:
        """The skin as a distance [a]: that of the smallest pair, ``min radius * skin``.

        A pair's skin is ``(a_i + a_j) skin / 2`` in centre distance, at least this.
        """
        return float(radii.min()) * self.skin

    def state_dict(self) -> dict[str, np.ndarray]:
        """The candidate list and the travel since its build (for exact resumes)."""
        c = self._candidates
        empty = np.zeros(0, dtype=np.int64)
        return {
            "candidate_i": c.i if c is not None else empty,
            "candidate_j": c.j if c is not None else empty,
            "has_candidates": np.array(c is not None),
            "travel": np.array(self._travel),
            "builds": np.array(self.builds),
        }

    def load_state_dict(
        self, state: dict[str, np.ndarray], positions: np.ndarray, radii: np.ndarray,
        box: LeesEdwardsBox,
    ) -> None:  # fmt: skip
        """Restore a candidate list saved by :meth:`state_dict` at the given configuration."""
        self.builds = int(state["builds"])
        self._travel = float(state["travel"])
        if not bool(state["has_candidates"]):
            self._candidates = None
            return
        i = np.asarray(state["candidate_i"], dtype=np.int64)
        j = np.asarray(state["candidate_j"], dtype=np.int64)
        self._candidates = pair_table(i, j, positions, radii, box)

    def pairs(self, positions: np.ndarray, radii: np.ndarray, box: LeesEdwardsBox) -> Pairs:
        """The pair table (candidates with fresh geometry) at the given positions."""
        skin_distance = self.skin_distance(radii)
        if self._candidates is None or self._travel >= skin_distance:
            self._candidates = find_pairs(positions, radii, box, self.max_reduced_gap + self.skin)
            self._travel = 0.0
            self.builds += 1
            return self._candidates
        return pair_table(self._candidates.i, self._candidates.j, positions, radii, box)
