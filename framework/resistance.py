"""Assembly and solution of the resistance system ``R_FU V = F`` (PHYSICS.md §5.1).

Three unknowns per particle, ordered (v_x, v_y, w_z). R_FU is the Stokes-drag
diagonal plus 6x6 pair blocks (lubrication, contact dashpots). Without pair
blocks the system is diagonal and is solved by division: no sparse matrix is
ever built (the counters below make that testable).

With pair blocks the matrix is assembled straight into a fixed CSR pattern by
a numba kernel. The pattern is built from the *candidate* pair table (the
Verlet list: all pairs within the interaction range plus a skin) and reused —
including the symbolic factorisation where the backend allows it — for as long
as the candidate list is unchanged. The pattern is thus a function of the
candidate list alone, which keeps a resumed run bit-identical.

Backends (measured in ``benchmarks/solvers.py``): ``"cholmod"`` — CHOLMOD
through cvxopt's wheel, supernodal Cholesky with the symbolic analysis done
once per pattern and only the numeric factorisation each step, in the
fill-reducing order with the smaller factor of METIS nested dissection (pymetis)
and AMD; ``"superlu"`` —
scipy's SuperLU tuned for SPD input (MMD_AT_PLUS_A ordering, symmetric mode,
no pivoting threshold), which needs nothing extra; ``"pardiso"`` — Intel MKL's
PARDISO (:mod:`framework.pardiso`, the ``mkl`` wheel), analysis once per pattern,
1.7-2 times faster numeric factorisation than CHOLMOD on one thread and threaded
(``MKL_NUM_THREADS``). ``"auto"`` picks CHOLMOD when cvxopt is installed and falls
back to SuperLU with a warning otherwise: it stays CHOLMOD so that a scene's
trajectory does not depend on whether MKL is installed.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from time import perf_counter

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from framework.errors import SolverError
from framework.pardiso import PardisoFactor, pardiso_available
from framework.resistance_kernels import assemble
from framework.timing import Timers

#: particle count from which the PARDISO backend uses MKL's threads
PARDISO_THREADED_FROM = 8000


@dataclass
class SolverCounters:
    """How often each kind of work was done (for tests and benchmarks)."""

    diagonal_solves: int = 0
    sparse_assemblies: int = 0
    factorizations: int = 0
    pattern_builds: int = 0
    symbolic_analyses: int = 0


@dataclass(frozen=True)
class SparsePattern:
    """Block-CSR sparsity pattern of R_FU expressed in scalar CSR form.

    Attributes
    ----------
    keys : (P,) int64
        Sorted keys ``i * N + j`` of the pairs in the pattern.
    indptr, indices : int arrays
        Scalar CSR structure of the full symmetric 3N x 3N matrix.
    diagonal_base, diagonal_stride : (N,) int64
        Data offset of entry (0, 0) of particle p's diagonal block and the
        distance between its rows.
    upper_base, lower_base, upper_stride, lower_stride : (P,) int64
        The same for the (i, j) and (j, i) blocks of each pattern pair.
    """

    keys: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    diagonal_base: np.ndarray
    diagonal_stride: np.ndarray
    upper_base: np.ndarray
    upper_stride: np.ndarray
    lower_base: np.ndarray
    lower_stride: np.ndarray

    @property
    def nnz(self) -> int:
        """Number of stored scalar entries."""
        return len(self.indices)


def build_pattern(n_particles: int, i: np.ndarray, j: np.ndarray) -> SparsePattern:
    """Build the pattern of R_FU for the candidate pairs ``(i, j)``, ``i < j``, sorted by key.

    Parameters
    ----------
    n_particles : int
        N (the matrix is 3N x 3N).
    i, j : (P,) int arrays
        Candidate pairs, sorted by ``i * N + j``.
    """
    n = n_particles
    p_count = len(i)
    rows = np.concatenate([np.arange(n), i, j])
    cols = np.concatenate([np.arange(n), j, i])
    block_keys = rows * n + cols
    order = np.argsort(block_keys, kind="stable")
    sorted_rows = rows[order]
    sorted_cols = cols[order]
    blocks_per_row = np.bincount(sorted_rows, minlength=n)
    block_ptr = np.concatenate([[0], np.cumsum(blocks_per_row)])
    local = np.arange(len(order)) - block_ptr[sorted_rows]
    # data offset of entry (0, 0) of each block and its row stride in scalar CSR
    base_sorted = 9 * block_ptr[sorted_rows] + 3 * local
    stride_sorted = 3 * blocks_per_row[sorted_rows]
    base = np.empty_like(base_sorted)
    stride = np.empty_like(stride_sorted)
    base[order] = base_sorted
    stride[order] = stride_sorted
    # scalar CSR: row 3p + a holds, for each block column q, columns 3q..3q+2
    row_lengths = np.repeat(3 * blocks_per_row, 3)
    indptr = np.concatenate([[0], np.cumsum(row_lengths)]).astype(np.int64)
    offsets = np.arange(3)
    entry = (
        base_sorted[:, None, None]
        + offsets[None, :, None] * stride_sorted[:, None, None]
        + offsets[None, None, :]
    )
    indices = np.empty(9 * len(order), dtype=np.int32)
    indices[entry.ravel()] = (
        (3 * sorted_cols[:, None, None] + offsets[None, None, :]).repeat(3, axis=1).ravel()
    )
    return SparsePattern(
        keys=i * n + j,
        indptr=indptr,
        indices=indices,
        diagonal_base=base[:n],
        diagonal_stride=stride[:n],
        upper_base=base[n : n + p_count],
        upper_stride=stride[n : n + p_count],
        lower_base=base[n + p_count :],
        lower_stride=stride[n + p_count :],
    )


def nested_dissection(n_particles: int, i: np.ndarray, j: np.ndarray) -> np.ndarray | None:
    """METIS nested-dissection order of the particles of the pair graph ``(i, j)``.

    Computed on the particle graph (one vertex per 3x3 block) with METIS's default,
    fixed seed, so the same pairs always give the same order. None when pymetis is
    not installed (the solver then uses AMD alone).

    Parameters
    ----------
    n_particles : int
        N.
    i, j : (P,) int arrays
        Pairs of the pattern.

    Returns
    -------
    (N,) int64 array or None
        ``order[k]`` is the particle eliminated k-th.
    """
    try:
        import pymetis
    except ImportError:
        return None
    graph = sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(n_particles, n_particles))
    adjacency = (graph + graph.T).tocsr()
    order, _ = pymetis.nested_dissection(
        adjacency=pymetis.CSRAdjacency(adjacency.indptr, adjacency.indices)
    )
    return np.asarray(order, dtype=np.int64)


def cholmod_available() -> bool:
    """Whether the CHOLMOD backend (cvxopt) can be imported."""
    try:
        import cvxopt.cholmod  # noqa: F401
    except ImportError:
        return False
    return True


def unavailable_backend(backend: str) -> str | None:
    """Why the solver ``backend`` cannot run on this machine, with the fix; None if it can."""
    if backend == "cholmod" and not cholmod_available():
        return "solver backend 'cholmod' needs cvxopt: pip install cvxopt, or choose 'superlu'"
    if backend == "pardiso" and not pardiso_available():
        return (
            "solver backend 'pardiso' needs Intel MKL: pip install mkl (or "
            "'loopdem[pardiso]'), or choose 'cholmod'"
        )
    return None


class _SuperLU:
    """SuperLU on the full symmetric matrix; no reusable symbolic step in scipy."""

    def __init__(self, pattern: SparsePattern, n_rows: int) -> None:
        self.pattern = pattern
        self.n_rows = n_rows

    def factor(self, data: np.ndarray) -> None:
        # the matrix is symmetric, so its CSR arrays are also its CSC arrays
        matrix = sp.csc_matrix(
            (data, self.pattern.indices, self.pattern.indptr), shape=(self.n_rows, self.n_rows)
        )
        try:
            self._factor = spla.splu(
                matrix,
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
        except RuntimeError as error:
            raise SolverError(
                f"the resistance matrix could not be factorised ({error}); check for "
                "non-positive drag or non-finite lubrication coefficients"
            ) from error

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        return np.asarray(self._factor.solve(np.ascontiguousarray(rhs)))


class _Cholmod:
    """CHOLMOD (cvxopt): symbolic analysis once per pattern, numeric factorisation per step.

    The analysis is given the METIS order of ``particle_order`` (3 unknowns per
    particle) and, with CHOLMOD's default ``nmethods = 0``, also computes AMD and keeps
    the order with the smaller factor: AMD at N ~ 500, METIS from N ~ 2000 on
    (``benchmarks/base_scene.py --orderings``). Without ``particle_order``, AMD alone.
    """

    def __init__(
        self, pattern: SparsePattern, n_rows: int, particle_order: np.ndarray | None = None
    ) -> None:
        import cvxopt
        import cvxopt.cholmod

        self._cvxopt = cvxopt
        self._cholmod = cvxopt.cholmod
        row_of_entry = np.repeat(np.arange(n_rows), np.diff(pattern.indptr))
        lower = pattern.indices >= row_of_entry  # lower triangle, column-major = CSR upper rows
        self.lower_positions = np.flatnonzero(lower)
        rows = pattern.indices[lower].astype(np.int64)
        cols = row_of_entry[lower].astype(np.int64)
        # cvxopt matrices from numpy buffers ('d', and 'i' = int64): no Python lists
        self.matrix = cvxopt.spmatrix(
            cvxopt.matrix(np.ones(len(rows))),
            cvxopt.matrix(rows),
            cvxopt.matrix(cols),
            (n_rows, n_rows),
        )
        # cvxopt stores column-major; our triplets are already in that order
        if not np.array_equal(np.array(self.matrix.I, dtype=np.int64).ravel(), rows):
            raise SolverError("internal error: CHOLMOD pattern is not in column-major order")
        if particle_order is None:
            self.symbolic = cvxopt.cholmod.symbolic(self.matrix, uplo="L")
        else:
            order = (3 * particle_order[:, None] + np.arange(3)[None, :]).ravel()
            self.symbolic = cvxopt.cholmod.symbolic(
                self.matrix, p=cvxopt.matrix(order.astype(np.int64)), uplo="L"
            )

    def factor(self, data: np.ndarray) -> None:
        self.matrix.V = self._cvxopt.matrix(np.ascontiguousarray(data[self.lower_positions]))
        try:
            self._cholmod.numeric(self.matrix, self.symbolic)
        except ArithmeticError as error:
            raise SolverError(
                f"the resistance matrix is not positive definite (CHOLMOD: {error}); check "
                "for non-positive drag or non-finite lubrication coefficients"
            ) from error

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        solution = self._cvxopt.matrix(np.asfortranarray(rhs))
        self._cholmod.solve(self.symbolic, solution)
        return np.array(solution)


class _Pardiso:
    """MKL PARDISO (:mod:`framework.pardiso`): analysis once per pattern, numeric factor per step.

    One thread below :data:`PARDISO_THREADED_FROM` particles (two threads are slower
    there: 3.6 against 2.3 ms wall per step at N = 500, equal at 4000), MKL's count
    from it on (86 against 100 ms wall at 16,000 on 2 cores; ``benchmarks/base_scene.py``).
    """

    def __init__(self, pattern: SparsePattern, n_rows: int) -> None:
        row_of_entry = np.repeat(np.arange(n_rows), np.diff(pattern.indptr))
        upper = pattern.indices >= row_of_entry  # the upper triangle, rows in CSR order
        self.upper_positions = np.flatnonzero(upper)
        row_lengths = np.bincount(row_of_entry[upper], minlength=n_rows)
        indptr = np.concatenate([[0], np.cumsum(row_lengths)])
        threads = 1 if n_rows < 3 * PARDISO_THREADED_FROM else None
        self.factor_of_pattern = PardisoFactor(indptr, pattern.indices[upper], threads)

    def factor(self, data: np.ndarray) -> None:
        self.factor_of_pattern.factor(data[self.upper_positions])

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        return self.factor_of_pattern.solve(rhs)


class _ConjugateGradient:
    """Preconditioned conjugate gradients (3x3 block-Jacobi) to a relative tolerance.

    Offered to chart speed against accuracy (``benchmarks/solvers.py``); the
    1/gap lubrication conditioning makes it slower than the direct backends.
    """

    def __init__(self, pattern: SparsePattern, n_rows: int, tolerance: float) -> None:
        self.pattern = pattern
        self.n_rows = n_rows
        self.tolerance = tolerance
        self.iterations = 0

    def factor(self, data: np.ndarray) -> None:
        pattern, n = self.pattern, self.n_rows
        self.matrix = sp.csr_matrix((data, pattern.indices, pattern.indptr), shape=(n, n))
        entry = (
            pattern.diagonal_base[:, None, None]
            + np.arange(3)[None, :, None] * pattern.diagonal_stride[:, None, None]
            + np.arange(3)[None, None, :]
        )
        inverse = np.linalg.inv(data[entry])
        self.preconditioner = sp.block_diag(list(inverse), format="csr")

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        out = np.empty_like(rhs)
        for column in range(rhs.shape[1]):
            count = [0]

            def tick(_: np.ndarray, count: list[int] = count) -> None:
                count[0] += 1

            out[:, column], info = spla.cg(
                self.matrix,
                rhs[:, column],
                rtol=self.tolerance,
                atol=0.0,
                maxiter=20 * self.n_rows,
                M=self.preconditioner,
                callback=tick,
            )
            self.iterations += count[0]
            if info != 0:
                raise SolverError(
                    f"conjugate gradients did not reach rtol {self.tolerance} in {info} "
                    "iterations; use a direct backend ('auto')"
                )
        return out


class ResistanceSolver:
    """Solve ``R_FU V = F`` for several right-hand sides with one factorisation.

    Parameters
    ----------
    n_particles : int
        N.
    backend : {"auto", "cholmod", "superlu", "pardiso", "cg"}
        Sparse backend (module docstring). ``"auto"`` falls back to SuperLU
        with a warning when cvxopt is missing; asking for ``"cholmod"`` without
        cvxopt, or ``"pardiso"`` without MKL, is an error naming the fix.
        ``"cg"`` is iterative.
    cg_tolerance : float
        Relative residual of the ``"cg"`` backend.

    Attributes
    ----------
    counters : SolverCounters
        Work done so far.
    timers : Timers
        Seconds spent in pattern builds (with the symbolic analysis), assembly,
        factorization and solve.
    """

    def __init__(
        self,
        n_particles: int,
        backend: str = "auto",
        timers: Timers | None = None,
        cg_tolerance: float = 1e-8,
    ) -> None:
        if backend not in ("auto", "cholmod", "superlu", "pardiso", "cg"):
            raise ValueError(
                f"unknown solver backend {backend!r}; choose 'auto', 'cholmod', 'superlu', "
                "'pardiso' or 'cg'"
            )
        self.cg_tolerance = float(cg_tolerance)
        problem = unavailable_backend(backend)
        if problem is not None:
            raise ValueError(problem)
        if backend == "auto" and not cholmod_available():
            warnings.warn(
                "cvxopt is not installed: the resistance solver falls back to SuperLU "
                "(about 2x slower); pip install cvxopt for CHOLMOD",
                stacklevel=2,
            )
        self.n_particles = n_particles
        if backend == "auto":
            backend = "cholmod" if cholmod_available() else "superlu"
        self.backend = backend
        self.counters = SolverCounters()
        self.timers = timers if timers is not None else Timers()
        self.pattern: SparsePattern | None = None
        self._factorizer: _SuperLU | _Cholmod | _Pardiso | _ConjugateGradient | None = None

    def solve(
        self,
        drag: np.ndarray,
        pair_index: list[np.ndarray],
        pair_blocks: list[np.ndarray],
        candidate_i: np.ndarray,
        candidate_j: np.ndarray,
        rhs: np.ndarray,
    ) -> np.ndarray:
        """Solve for every right-hand side.

        Parameters
        ----------
        drag : (N, 3) float
            Diagonal resistance [6 pi eta0 a^p]; must be positive.
        pair_index : list of (K,) int arrays
            Rows of the candidate table that carry blocks.
        pair_blocks : list of (K, 6, 6) float arrays
            The blocks.
        candidate_i, candidate_j : (P,) int arrays
            Candidate pairs (sorted by key) from which a new pattern is built.
        rhs : (N, 3, S) float
            Right-hand sides (generalised forces).

        Returns
        -------
        (N, 3, S) float
            Non-affine generalised velocities.
        """
        if not pair_index:
            self.counters.diagonal_solves += 1
            started = perf_counter()
            solution = rhs / drag[:, :, None]
            self.timers.add("solve", perf_counter() - started)
            return solution
        n = self.n_particles
        index = np.concatenate(pair_index)
        blocks = np.concatenate(pair_blocks)
        keys = candidate_i[index] * n + candidate_j[index]
        candidate_keys = candidate_i * n + candidate_j
        if self.pattern is None or not np.array_equal(self.pattern.keys, candidate_keys):
            pattern_start = perf_counter()
            self.pattern = build_pattern(n, candidate_i, candidate_j)
            self.counters.pattern_builds += 1
            if self.backend == "cholmod":
                order = nested_dissection(n, candidate_i, candidate_j)
                self._factorizer = _Cholmod(self.pattern, 3 * n, order)
                self.counters.symbolic_analyses += 1
            elif self.backend == "pardiso":
                self._factorizer = _Pardiso(self.pattern, 3 * n)
                self.counters.symbolic_analyses += 1
            elif self.backend == "cg":
                self._factorizer = _ConjugateGradient(self.pattern, 3 * n, self.cg_tolerance)
            else:
                self._factorizer = _SuperLU(self.pattern, 3 * n)
            self.timers.add("pattern", perf_counter() - pattern_start)
        pattern, factorizer = self.pattern, self._factorizer
        assert pattern is not None and factorizer is not None
        assembly_start = perf_counter()
        pattern_pair = np.searchsorted(pattern.keys, keys)
        data = np.zeros(pattern.nnz)
        assemble(
            data,
            drag,
            pattern.diagonal_base,
            pattern.diagonal_stride,
            pattern_pair,
            candidate_i[index],
            candidate_j[index],
            blocks,
            pattern.upper_base,
            pattern.upper_stride,
            pattern.lower_base,
            pattern.lower_stride,
        )
        self.counters.sparse_assemblies += 1
        started = perf_counter()
        factorizer.factor(data)
        self.counters.factorizations += 1
        factored = perf_counter()
        solution = factorizer.solve(rhs.reshape(3 * n, -1))
        self.timers.add("assembly", started - assembly_start)
        self.timers.add("factorization", factored - started)
        self.timers.add("solve", perf_counter() - factored)
        if not np.all(np.isfinite(solution)):
            raise SolverError("the resistance solve produced non-finite velocities")
        return solution.reshape(rhs.shape)
