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
from numba import njit

from framework.box import LeesEdwardsBox, minimal_image_pair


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


@njit(cache=True, inline="always")
def _consider(
    i: int,
    j: int,
    positions: np.ndarray,
    radii: np.ndarray,
    lx: float,
    ly: float,
    offset: float,
    scale: float,
    extra: float,
    out_i: np.ndarray,
    out_j: np.ndarray,
    count: int,
) -> int:
    rx, ry, _ = minimal_image_pair(
        positions[j, 0] - positions[i, 0], positions[j, 1] - positions[i, 1], lx, ly, offset
    )
    reach = (radii[i] + radii[j]) * scale + extra
    if rx * rx + ry * ry <= reach * reach:
        if count < out_i.shape[0]:
            out_i[count] = i
            out_j[count] = j
        count += 1
    return count


@njit(cache=True)
def _all_pairs(
    positions: np.ndarray,
    radii: np.ndarray,
    lx: float,
    ly: float,
    offset: float,
    scale: float,
    extra: float,
    out_i: np.ndarray,
    out_j: np.ndarray,
) -> int:
    n = positions.shape[0]
    count = 0
    for i in range(n):
        for j in range(i + 1, n):
            count = _consider(
                i, j, positions, radii, lx, ly, offset, scale, extra, out_i, out_j, count
            )
    return count


@njit(cache=True)
def _cell_pairs(
    positions: np.ndarray,
    radii: np.ndarray,
    lx: float,
    ly: float,
    offset: float,
    scale: float,
    extra: float,
    ncx: int,
    ncy: int,
    out_i: np.ndarray,
    out_j: np.ndarray,
) -> int:
    n = positions.shape[0]
    wx = lx / ncx
    wy = ly / ncy
    ncell = ncx * ncy
    cell_of = np.empty(n, dtype=np.int64)
    counts = np.zeros(ncell + 1, dtype=np.int64)
    for p in range(n):
        cx = min(int(positions[p, 0] / wx), ncx - 1)
        cy = min(int(positions[p, 1] / wy), ncy - 1)
        c = cy * ncx + cx
        cell_of[p] = c
        counts[c + 1] += 1
    start = np.cumsum(counts)
    fill = start[:-1].copy()
    members = np.empty(n, dtype=np.int64)
    for p in range(n):
        c = cell_of[p]
        members[fill[c]] = p
        fill[c] += 1

    neighbour_cells = np.empty(10, dtype=np.int64)
    count = 0
    for cy in range(ncy):
        for cx in range(ncx):
            # the 3x3 (or 3 + 3 + 4 across the sheared boundary) neighbourhood
            m = 0
            for dy in (-1, 0, 1):
                ny = cy + dy
                if 0 <= ny < ncy:
                    for dx in (-1, 0, 1):
                        neighbour_cells[m] = ny * ncx + (cx + dx) % ncx
                        m += 1
                else:
                    # image above is shifted by +offset, image below by -offset
                    shift = offset if ny == ncy else -offset
                    ny = 0 if ny == ncy else ncy - 1
                    first = int(np.floor(((cx - 1) * wx - shift) / wx))
                    for dx in range(4):
                        neighbour_cells[m] = ny * ncx + (first + dx) % ncx
                        m += 1
            c = cy * ncx + cx
            for a in range(start[c], start[c + 1]):
                i = members[a]
                for q in range(m):
                    cn = neighbour_cells[q]
                    for b in range(start[cn], start[cn + 1]):
                        j = members[b]
                        if j > i:
                            count = _consider(
                                i, j, positions, radii, lx, ly, offset, scale, extra,
                                out_i, out_j, count,
                            )  # fmt: skip
    return count


@njit(cache=True)
def search_pairs(
    positions: np.ndarray,
    radii: np.ndarray,
    lx: float,
    ly: float,
    offset: float,
    scale: float,
    extra: float,
) -> tuple[np.ndarray, np.ndarray]:
    """All pairs with ``|r| <= (a_i + a_j) scale + extra`` (numba kernel, callable from numba).

    ``r`` is the minimal Lees–Edwards image (offset ``offset``; 0 for a plain
    periodic box). A cell list with cells at least one reach wide (4 cells along
    x and 3 along y at least; otherwise every pair is tested).

    Parameters
    ----------
    positions : (N, 2) float array
        Centres [a], wrapped into ``[0, lx) x [0, ly)``.
    radii : (N,) float array
        Radii [a].
    lx, ly, offset : float
        Box sides and shear offset [a].
    scale, extra : float
        The reach of a pair is ``(a_i + a_j) scale + extra`` [a].

    Returns
    -------
    i, j : (M,) int64 arrays
        Pairs with ``i < j``, sorted by the key ``i * N + j``.
    """
    n = positions.shape[0]
    reach = 2.0 * radii.max() * scale + extra
    ncx = int(lx // reach)
    ncy = int(ly // reach)
    capacity = max(4 * n, 16)
    while True:
        out_i = np.empty(capacity, dtype=np.int64)
        out_j = np.empty(capacity, dtype=np.int64)
        if ncx >= 4 and ncy >= 3:
            count = _cell_pairs(
                positions, radii, lx, ly, offset, scale, extra, ncx, ncy, out_i, out_j
            )
        else:
            count = _all_pairs(positions, radii, lx, ly, offset, scale, extra, out_i, out_j)
        if count <= capacity:
            break
        capacity = 2 * count
    order = np.argsort(out_i[:count] * n + out_j[:count])
    return out_i[:count][order], out_j[:count][order]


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


@njit(cache=True)
def _candidate_geometry(
    i: np.ndarray,
    j: np.ndarray,
    positions: np.ndarray,
    radii: np.ndarray,
    lx: float,
    ly: float,
    offset: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    m = len(i)
    separation = np.empty((m, 2))
    distance = np.empty(m)
    normal = np.empty((m, 2))
    gap = np.empty(m)
    reduced_gap = np.empty(m)
    image = np.empty(m, dtype=np.int64)
    for c in range(m):
        a, b = i[c], j[c]
        rx, ry, k = minimal_image_pair(
            positions[b, 0] - positions[a, 0], positions[b, 1] - positions[a, 1], lx, ly, offset
        )
        r = np.sqrt(rx * rx + ry * ry)
        contact = radii[a] + radii[b]
        separation[c, 0] = rx
        separation[c, 1] = ry
        distance[c] = r
        normal[c, 0] = rx / r
        normal[c, 1] = ry / r
        gap[c] = r - contact
        reduced_gap[c] = 2.0 * (r - contact) / contact
        image[c] = k
    return separation, distance, normal, gap, reduced_gap, image


def pair_table(
    i: np.ndarray, j: np.ndarray, positions: np.ndarray, radii: np.ndarray, box: LeesEdwardsBox
) -> Pairs:
    """The :class:`Pairs` table of the pairs ``(i, j)`` (sorted by key) at the given positions."""
    separation, distance, normal, gap, reduced_gap, image = _candidate_geometry(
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
        # skin distance of the smallest pair: (a_i + a_j) skin / 2 >= min radius * skin
        skin_distance = float(radii.min()) * self.skin
        if self._candidates is None or self._travel >= skin_distance:
            self._candidates = find_pairs(positions, radii, box, self.max_reduced_gap + self.skin)
            self._travel = 0.0
            self.builds += 1
            return self._candidates
        return pair_table(self._candidates.i, self._candidates.j, positions, radii, box)
