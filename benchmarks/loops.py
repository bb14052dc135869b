"""Benchmark of the loop decomposition (observers.loops) on realistic contact networks.

Run ``python -m benchmarks.loops`` (about two minutes on two cores). For each
system size N and target mean degree it builds a dense random bidisperse packing
(radii 1 and 1.4 in equal numbers, area fraction 0.82, periodic box, relaxed by
overlap descent), takes as edges the ``N * degree / 2`` pairs with the smallest
surface gaps (a frictional network of that degree made of the closest contacts),
and reports:

- the time per snapshot of :func:`observers.loops.decompose` for each method
  (best of several calls, after a warm-up call that loads the numba cache), and of
  the whole :class:`observers.loops.Loops` observer (``"paper"``) on a Snapshot;
- ``n_3 .. n_8`` per particle from the three methods on the same networks.

The figure goes to ``docs/figures/loops_benchmark.png``.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from numba import njit

from framework.box import minimal_image_pair
from framework.snapshot import BoxView, ContactView, Snapshot
from observers.loops import METHODS, Loops, decompose

SIZES = (500, 2000, 8000, 16000)
DEGREES = (2.0, 3.0, 4.0)
AREA_FRACTION = 0.82
RELAXATION_STEPS = 1500
#: Largest surface gap of a candidate edge [a]; the degree picks the closest ones.
CANDIDATE_GAP = 0.6
FIGURE = Path(__file__).resolve().parent.parent / "docs" / "figures" / "loops_benchmark.png"


@njit(cache=True)
def _cell_pairs(x, lx, ly, cutoff):
    """All pairs closer than ``cutoff`` (centre distance) in a periodic box."""
    n = len(x)
    nx_cells = max(int(lx / cutoff), 3)
    ny_cells = max(int(ly / cutoff), 3)
    head = np.full(nx_cells * ny_cells, -1, dtype=np.int64)
    following = np.empty(n, dtype=np.int64)
    for p in range(n):
        cx = min(int(x[p, 0] / lx * nx_cells), nx_cells - 1)
        cy = min(int(x[p, 1] / ly * ny_cells), ny_cells - 1)
        c = cy * nx_cells + cx
        following[p] = head[c]
        head[c] = p
    capacity = 16 * n
    first = np.empty(capacity, dtype=np.int64)
    second = np.empty(capacity, dtype=np.int64)
    count = 0
    for cy in range(ny_cells):
        for cx in range(nx_cells):
            p = head[cy * nx_cells + cx]
            while p >= 0:
                for dy in (-1, 0, 1):
                    for dx in (-1, 0, 1):
                        c = ((cy + dy) % ny_cells) * nx_cells + (cx + dx) % nx_cells
                        q = head[c]
                        while q >= 0:
                            if q > p:
                                rx, ry, _ = minimal_image_pair(
                                    x[q, 0] - x[p, 0], x[q, 1] - x[p, 1], lx, ly, 0.0
                                )
                                if rx * rx + ry * ry < cutoff * cutoff:
                                    if count == capacity:
                                        capacity *= 2
                                        first = np.concatenate((first, np.empty_like(first)))
                                        second = np.concatenate((second, np.empty_like(second)))
                                    first[count] = p
                                    second[count] = q
                                    count += 1
                            q = following[q]
                p = following[p]
    return first[:count], second[:count]


@njit(cache=True)
def _relax(x, radii, lx, ly, first, second, steps):
    """Overlap descent on a fixed pair list: move each overlapping pair half apart."""
    move = np.zeros_like(x)
    for _ in range(steps):
        move[:] = 0.0
        for t in range(len(first)):
            p = first[t]
            q = second[t]
            rx, ry, _ = minimal_image_pair(x[q, 0] - x[p, 0], x[q, 1] - x[p, 1], lx, ly, 0.0)
            dist = math.sqrt(rx * rx + ry * ry)
            overlap = radii[p] + radii[q] - dist
            if overlap > 0.0:
                f = 0.25 * overlap / dist
                move[p, 0] -= f * rx
                move[p, 1] -= f * ry
                move[q, 0] += f * rx
                move[q, 1] += f * ry
        for p in range(len(x)):
            x[p, 0] = (x[p, 0] + move[p, 0]) % lx
            x[p, 1] = (x[p, 1] + move[p, 1]) % ly


def dense_packing(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Random bidisperse disks relaxed towards no overlap.

    Parameters
    ----------
    n : int
        Number of disks.
    seed : int
        Random seed.

    Returns
    -------
    positions : (n, 2) float
        Centres [a] in the square periodic box.
    radii : (n,) float
        Radii [a] (1 and 1.4).
    side : float
        Box side [a].
    """
    rng = np.random.default_rng(seed)
    radii = np.where(np.arange(n) < n // 2, 1.0, 1.4)
    side = math.sqrt(np.sum(np.pi * radii**2) / AREA_FRACTION)
    x = rng.uniform(0.0, side, (n, 2))
    for _ in range(RELAXATION_STEPS // 100):  # refresh the pair list as disks move
        first, second = _cell_pairs(x, side, side, 2.8 + 1.0)
        _relax(x, radii, side, side, first, second, 100)
    return x, radii, side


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
    first, second = _cell_pairs(x, side, side, 2.8 + CANDIDATE_GAP)
    r = x[second] - x[first]
    r -= side * np.round(r / side)
    gap = np.hypot(r[:, 0], r[:, 1]) - radii[first] - radii[second]
    chosen = np.argsort(gap, kind="stable")[: int(round(degree * len(x) / 2))]
    return np.column_stack([first[chosen], second[chosen]]), r[chosen], float(gap[chosen[-1]])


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
