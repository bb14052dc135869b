"""Sparse solver backends side by side on the same matrices: speed against accuracy.

Matrices: R_FU of the seed's base scene (phi 0.78, sigma~ 3, lubrication, dashpot
as lubrication at contact) after a short run, at each N. For each backend the
factorisation + the three solves of one step are timed (best of ``--repeat``).
The direct backends (CHOLMOD, SuperLU, and PARDISO when MKL is installed) are
compared with conjugate gradients at a ladder of tolerances: relative residual,
velocity error against CHOLMOD and the error of eta_r computed from those
velocities; the relative residual ``max_s |R_FU v_s - F_s| / |F_s|`` over the
right-hand sides is checked against the matrix assembled independently with
scipy. Prints a table, writes
``docs/figures/solvers.csv`` and ``docs/figures/solvers.png``.

Run: ``python -m benchmarks.solvers [--sizes 1000 8000] [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.common import FIGURES, print_table, save_figure, seed_scene, write_csv
from framework.dynamics import solve_motion
from framework.forces import Evaluation
from framework.observables import relative_viscosity
from framework.pardiso import pardiso_available
from framework.resistance import ResistanceSolver
from framework.simulation import Simulation
from models.contact import ContactDashpot

TOLERANCES = [1e-2, 1e-4, 1e-6, 1e-8, 1e-10]


def one_evaluation(sim: Simulation, solver: ResistanceSolver) -> tuple[float, np.ndarray, float]:
    """Seconds, velocities and eta_r of one velocity evaluation with ``solver``."""
    evaluation = Evaluation(sim.state, sim.pairs)
    started = time.perf_counter()
    motion = solve_motion(evaluation, sim.models, solver, sim.control, sim.stress_volume)
    return time.perf_counter() - started, motion.velocity, relative_viscosity(motion)


def relative_residual(sim: Simulation, solver: ResistanceSolver) -> float:
    """Largest ``|R v - F| / |F|`` over the right-hand sides of one evaluation (untimed)."""
    import scipy.sparse as sp

    evaluation = Evaluation(sim.state, sim.pairs)
    solve_motion(evaluation, sim.models, solver, sim.control, sim.stress_volume)
    n = sim.state.n_particles
    rows, cols, values = [np.arange(3 * n)], [np.arange(3 * n)], [evaluation.drag.ravel()]
    for index, blocks in zip(evaluation.pair_index, evaluation.pair_blocks, strict=True):
        i, j = sim.pairs.i[index], sim.pairs.j[index]
        dofs = np.concatenate([3 * i[:, None] + np.arange(3), 3 * j[:, None] + np.arange(3)], 1)
        rows.append(np.broadcast_to(dofs[:, :, None], blocks.shape).ravel())
        cols.append(np.broadcast_to(dofs[:, None, :], blocks.shape).ravel())
        values.append(blocks.ravel())
    matrix = sp.csr_matrix(
        (np.concatenate(values), (np.concatenate(rows), np.concatenate(cols))), (3 * n, 3 * n)
    )
    rhs = np.stack([s.force for s in evaluation.sources.values()], axis=-1)
    solution = solver.solve(evaluation.drag, evaluation.pair_index, evaluation.pair_blocks,
                            sim.pairs.i, sim.pairs.j, rhs).reshape(3 * n, -1)  # fmt: skip
    rhs = rhs.reshape(3 * n, -1)
    return float(np.max(np.linalg.norm(matrix @ solution - rhs, axis=0)
                        / np.linalg.norm(rhs, axis=0)))  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 8000])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    rows = []
    for n in args.sizes:
        sim = seed_scene(n, stress=3.0, kn=500.0, dashpot=ContactDashpot(relaxation_time=-1.0))
        sim.run(strain=0.05)
        reference = None
        direct = ["cholmod", "superlu"] + ["pardiso"] * pardiso_available()
        variants = [(b, None) for b in direct] + [("cg", t) for t in TOLERANCES]
        for backend, tolerance in variants:
            solver = ResistanceSolver(n, backend, cg_tolerance=tolerance or 1e-8)
            best = np.inf
            for _ in range(args.repeat):
                seconds, velocity, eta = one_evaluation(sim, solver)
                best = min(best, seconds)
            if reference is None:
                reference = (velocity, eta)
            error = np.abs(velocity - reference[0]).max() / np.abs(reference[0]).max()
            label = backend if tolerance is None else f"cg rtol={tolerance:g}"
            rows.append([n, label, 1e3 * best, error, abs(eta - reference[1]) / reference[1],
                         relative_residual(sim, solver)])  # fmt: skip
    print("R_FU of the base scene; time of one velocity evaluation (assembly + factor + 3 solves)")
    headers = ["N", "backend", "ms", "velocity error", "eta_r error", "residual"]
    print_table(headers, rows)
    write_csv(FIGURES / "solvers.csv", headers, rows)
    plot(rows, args.sizes)


def plot(rows: list[list], sizes: list[int]) -> None:
    """Error of eta_r against time, one panel per N, direct backends marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(sizes), figsize=(5 * len(sizes), 4), squeeze=False)
    for ax, n in zip(axes[0], sizes, strict=True):
        mine = [r for r in rows if r[0] == n]
        cg = [r for r in mine if r[1].startswith("cg")]
        floor = 1e-16
        for column, style, what in ((4, "o-", "eta_r error"), (3, "s--", "velocity error"),
                                    (5, "^:", "residual")):  # fmt: skip
            ax.plot([r[2] for r in cg], [max(r[column], floor) for r in cg], style,
                    label=f"CG: {what}")  # fmt: skip
        for r in cg:
            ax.annotate(r[1].split("=")[1], (r[2], max(r[4], floor)), fontsize=7)
        for r in mine:
            if not r[1].startswith("cg"):
                ax.plot(r[2], max(r[4], floor), "D", ms=9,
                        label=f"{r[1]} (eta_r error {r[4]:.0e}, residual {r[5]:.0e})")  # fmt: skip
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("ms per velocity evaluation")
        ax.set_ylabel("relative error (against CHOLMOD) / relative residual")
        ax.set_title(f"N = {n}")
        ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, "solvers.png", dpi=120)


if __name__ == "__main__":
    main()
