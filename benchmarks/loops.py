"""Benchmark of the loop decomposition (observers.loops) on realistic contact networks.

Run ``python -m benchmarks.loops`` (about two minutes on two cores). For each
system size N and target mean degree it builds a dense random bidisperse packing
(radii 1 and 1.4 in equal areas, area fraction 0.82, periodic box, from
:func:`framework.packing.random_packing`), takes as edges the ``N * degree / 2``
pairs with the smallest surface gaps (a frictional network of that degree made of
the closest contacts), and reports:

- the time per snapshot of :func:`analysis.loops.decompose` for each method
  (best of several calls, after a warm-up call that loads the numba cache), and of
  the whole :class:`observers.loops.Loops` observer (``"paper"``) on a Snapshot;
- ``n_3 .. n_8`` per particle from the three methods on the same networks.

The figure goes to ``docs/figures/loops_benchmark.png``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from analysis.loops import METHODS, decompose
from framework.box import LeesEdwardsBox
from framework.neighbours import find_pairs
from framework.packing import random_packing
from framework.snapshot import BoxView, ContactView, Snapshot
from observers.loops import Loops

SIZES = (500, 2000, 8000, 16000)
DEGREES = (2.0, 3.0, 4.0)
AREA_FRACTION = 0.82
#: Largest reduced gap of a candidate edge; the degree picks the closest ones.
CANDIDATE_REDUCED_GAP = 0.5
FIGURE = Path(__file__).resolve().parent.parent / "docs" / "figures" / "loops_benchmark.png"


def dense_packing(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, float]:
    """A relaxed random bidisperse packing (:func:`framework.packing.random_packing`).

    Returns
    -------
    positions : (n, 2) float
        Centres [a] in the square periodic box.
    radii : (n,) float
        Radii [a] (1 and 1.4, equal areas).
    side : float
        Box side [a].
    """
    packing = random_packing(n, AREA_FRACTION, seed=seed)
    return packing.positions, packing.radii, packing.lx


def closest_contacts(
    x: np.ndarray, radii: np.ndarray, side: float, degree: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """The ``n * degree / 2`` pairs with the smallest surface gaps.

    Returns
    -------
    edges : (E, 2) int64
        Pairs ``(i, j)``.
    separations : (E, 2) float
        Minimal-image ``x_j - x_i`` [a].
    largest_gap : float
        Surface gap of the last pair taken [a] (the threshold that gives the degree).
    """
    pairs = find_pairs(x, radii, LeesEdwardsBox(side, side), CANDIDATE_REDUCED_GAP)
    chosen = np.argsort(pairs.gap, kind="stable")[: int(round(degree * len(x) / 2))]
    edges = np.column_stack([pairs.i[chosen], pairs.j[chosen]])
    return edges, pairs.separation[chosen], float(pairs.gap[chosen[-1]])


def snapshot_of(x: np.ndarray, side: float, edges: np.ndarray, separations: np.ndarray):
    """A Snapshot whose frictional contacts are ``edges`` (repulsive forces along r)."""
    n, m = len(x), len(edges)
    length = np.hypot(separations[:, 0], separations[:, 1])
    force = -separations / length[:, None]
    contacts = ContactView(
        i=edges[:, 0],
        j=edges[:, 1],
        separation=separations,
        image=np.zeros(m, dtype=np.int64),
        overlap=np.zeros(m),
        normal_force=np.ones(m),
        force=force,
        tangential_force=np.zeros((m, 2)),
        frictional=np.ones(m, dtype=bool),
        sliding=np.zeros(m, dtype=bool),
    )
    return Snapshot(
        step=0,
        time=0.0,
        strain=0.0,
        shear_rate=1.0,
        dt=1e-3,
        box=BoxView(side, side, 0.0),
        stress_volume=side * side,
        positions=x,
        angles=np.zeros(n),
        radii=np.ones(n),
        velocities=np.zeros((n, 2)),
        angular_velocities=np.zeros(n),
        stress={},
        contacts=contacts,
        scalars={},
    )


def best_seconds(repeats: int, function, *args, **kwargs) -> float:
    """Shortest of ``repeats`` timed calls after a warm-up call [s].

    The minimum, not the median: the two cores are shared with other work, and the
    least disturbed call measures the cost of the method itself.
    """
    function(*args, **kwargs)  # warm-up: numba cache, allocations
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function(*args, **kwargs)
        samples.append(time.perf_counter() - start)
    return min(samples)


def run(sizes, degrees, repeats: int, figure: Path) -> None:
    timings: dict[tuple[int, float, str], float] = {}
    numbers: dict[tuple[int, float, str], np.ndarray] = {}
    print(f"packings: bidisperse 1:1.4, area fraction {AREA_FRACTION}, edges = closest gaps")
    for n in sizes:
        x, radii, side = dense_packing(n, seed=n)
        for degree in degrees:
            edges, separations, threshold = closest_contacts(x, radii, side, degree)
            print(f"N={n:6d} degree {degree:.0f}: E={len(edges)}, gap threshold {threshold:+.3f} a")
            for method in METHODS:
                timings[n, degree, method] = best_seconds(
                    repeats, decompose, n, edges, separations=separations, method=method
                )
                result = decompose(n, edges, separations=separations, method=method)
                numbers[n, degree, method] = result.loop_number / n
            snapshot = snapshot_of(x, side, edges, separations)
            observer = Loops(every=0.1)
            timings[n, degree, "observer"] = best_seconds(repeats, observer.on_sample, snapshot)

    columns = (*METHODS, "observer")
    print("\ntime per snapshot [ms] (best of repeats; observer = Loops.on_sample, 'paper')")
    print(f"{'N':>6} {'degree':>6} " + " ".join(f"{c:>12}" for c in columns))
    for n in sizes:
        for degree in degrees:
            cells = " ".join(f"{1e3 * timings[n, degree, c]:12.2f}" for c in columns)
            print(f"{n:6d} {degree:6.0f} {cells}")

    print("\nn_l per particle (n_l / N), l = 3..8")
    header = " ".join(f"{'n_' + str(order):>7}" for order in range(3, 9))
    print(f"{'N':>6} {'degree':>6} {'method':>12} {header}")
    for n in sizes:
        for degree in degrees:
            for method in METHODS:
                cells = " ".join(f"{v:7.4f}" for v in numbers[n, degree, method])
                print(f"{n:6d} {degree:6.0f} {method:>12} {cells}")

    _plot(sizes, degrees, timings, numbers, figure)
    print(f"\nfigure: {figure}")


def _plot(sizes, degrees, timings, numbers, figure: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_time, ax_number) = plt.subplots(1, 2, figsize=(11, 4.2))
    styles = {"paper": "o-", "cycle_basis": "s--", "faces": "^:"}
    colours = dict(zip(degrees, ("tab:blue", "tab:orange", "tab:green"), strict=False))
    for method, style in styles.items():
        for degree in degrees:
            ms = [1e3 * timings[n, degree, method] for n in sizes]
            ax_time.loglog(
                sizes, ms, style, color=colours[degree], label=f"{method}, k={degree:.0f}"
            )
    ax_time.axhline(20.0, color="grey", lw=0.8)
    ax_time.text(min(sizes), 21.0, "20 ms target (N=2000, k=4)", fontsize=7, color="grey")
    ax_time.set_xlabel("N (particles)")
    ax_time.set_ylabel("time per snapshot [ms]")
    ax_time.set_title("decompose() per snapshot (best of repeats)")
    ax_time.legend(fontsize=7, ncol=3)
    n_largest = max(sizes)
    orders = np.arange(3, 9)
    width = 0.13
    for d_index, degree in enumerate(degrees[1:]):
        for m_index, method in enumerate(METHODS):
            shift = (d_index * len(METHODS) + m_index - 2.5) * width
            ax_number.bar(
                orders + shift,
                numbers[n_largest, degree, method],
                width,
                color=colours[degree],
                alpha=1.0 - 0.3 * m_index,
                label=f"{method}, k={degree:.0f}",
            )
    ax_number.set_yscale("log")
    ax_number.set_xlabel("loop order l")
    ax_number.set_ylabel("n_l / N")
    ax_number.set_title(f"loops per particle, N={n_largest}")
    ax_number.legend(fontsize=7)
    fig.tight_layout()
    figure.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(figure, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--degrees", type=float, nargs="+", default=list(DEGREES))
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--figure", type=Path, default=FIGURE)
    arguments = parser.parse_args()
    run(arguments.sizes, arguments.degrees, arguments.repeats, arguments.figure)


if __name__ == "__main__":
    main()
