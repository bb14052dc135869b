"""Timings of :func:`framework.packing.random_packing` and of its neighbour search.

Run ``python -m benchmarks.initial_packing [--quick]``. Prints two tables:

1. the neighbour search used by the relaxation (numba periodic cell list) against
   ``scipy.spatial.cKDTree(boxsize=...).query_pairs`` with the same per-pair cutoff
   ``a_i + a_j + skin``, on relaxed packings (same pairs, times per build);
2. ``random_packing`` wall time, the area fraction reached and the minimum surface gap.

The first call of each numba kernel compiles it (or loads it from the cache); a
warm-up packing is made before timing.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial import cKDTree

from framework.neighbours_kernels import search_pairs
from framework.packing import NEIGHBOUR_SKIN, minimum_surface_gap, random_packing


def cell_list_pairs(positions, radii, lx, ly, skin):
    """Pairs with ``|r| <= a_i + a_j + skin`` from loopdem's cell list (offset 0)."""
    return search_pairs(positions, radii, lx, ly, 0.0, 1.0, skin)


def best_time(function, repeats: int) -> float:
    """Shortest wall time of ``repeats`` calls [s]."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def kdtree_pairs(positions, radii, lx, ly, skin):
    """Pairs with ``|r| < a_i + a_j + skin`` from a periodic cKDTree."""
    tree = cKDTree(positions, boxsize=[lx, ly])
    pairs = tree.query_pairs(2.0 * radii.max() + skin, output_type="ndarray")
    separation = positions[pairs[:, 1]] - positions[pairs[:, 0]]
    box = np.array([lx, ly])
    separation -= box * np.round(separation / box)
    distance = np.hypot(separation[:, 0], separation[:, 1])
    keep = distance < radii[pairs[:, 0]] + radii[pairs[:, 1]] + skin
    return pairs[keep]


def neighbour_table(sizes, area_fraction: float) -> None:
    print(f"neighbour search, area fraction {area_fraction}, skin {NEIGHBOUR_SKIN} a")
    print(f"{'N':>7} {'pairs':>8} {'cell list [ms]':>15} {'cKDTree [ms]':>13} {'ratio':>6}")
    for n in sizes:
        packing = random_packing(n, area_fraction, seed=0)
        args = (packing.positions, packing.radii, packing.lx, packing.ly, NEIGHBOUR_SKIN)
        first, second = cell_list_pairs(*args)
        reference = kdtree_pairs(*args)
        same = {*zip(first.tolist(), second.tolist(), strict=True)} == {
            *map(tuple, reference.tolist())
        }
        if not same:
            raise RuntimeError("cell list and cKDTree found different pairs")
        repeats = 20 if n <= 4000 else 5
        t_cells = best_time(lambda args=args: cell_list_pairs(*args), repeats)
        t_tree = best_time(lambda args=args: kdtree_pairs(*args), repeats)
        print(
            f"{n:>7} {len(first):>8} {1e3 * t_cells:>15.3f} {1e3 * t_tree:>13.3f} "
            f"{t_tree / t_cells:>6.1f}"
        )


def packing_table(cases) -> None:
    print()
    print("random_packing (seed 0, square box, size ratio 1.4, equal areas)")
    print(f"{'N':>7} {'phi target':>10} {'phi reached':>18} {'time [s]':>9} {'min gap [a]':>12}")
    for n, area_fraction in cases:
        start = time.perf_counter()
        packing = random_packing(n, area_fraction, seed=0)
        elapsed = time.perf_counter() - start
        print(
            f"{n:>7} {area_fraction:>10.3f} {packing.area_fraction:>18.15f} {elapsed:>9.2f} "
            f"{minimum_surface_gap(packing):>12.3e}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the N = 16000, phi = 0.84 case")
    options = parser.parse_args()
    random_packing(64, 0.82, seed=0)  # compile / load the numba kernels
    neighbour_table((1000, 4000, 16000), 0.78)
    cases = [(1000, 0.78), (4000, 0.78), (16000, 0.78), (500, 0.84), (2000, 0.84)]
    if not options.quick:
        cases.append((16000, 0.84))
    packing_table(cases)


if __name__ == "__main__":
    main()
