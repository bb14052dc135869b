"""Intel MKL PARDISO through its C interface, for a real symmetric positive-definite matrix.

MKL's ``pardiso`` routine (``mkl_rt``, from the ``mkl`` wheel: ``pip install
"loopdem[pardiso]"``) runs in phases: 11 analyses the pattern (METIS
nested-dissection order and symbolic factorisation), 22 factorises numerically,
33 solves, -1 frees the internal memory. The matrix is given as the upper triangle
in CSR with one-based indices (matrix type 2). ``threads`` sets the threads of
this factor's calls (MKL's ``mkl_set_num_threads_local``); None leaves MKL's
count, one per physical core unless ``MKL_NUM_THREADS`` says otherwise. The
OpenMP threads sleep as soon as a call ends (``KMP_BLOCKTIME=0`` unless set):
MKL's default of 200 ms of spinning takes the core from the rest of the step.

Measured on the base scene's matrices (``benchmarks/solvers.py``): 1.7-2 times
faster numeric factorisation than CHOLMOD (cvxopt) on one thread, 3.4 times at
N = 16,000 on two; the same solution to 1e-14.
"""

from __future__ import annotations

import ctypes
import glob
import os
import sys
import weakref

import numpy as np

from framework.errors import SolverError

_MATRIX_TYPE_SPD = 2

# the documented meaning of PARDISO's error codes that a user can act on
_ERRORS = {
    -1: "input inconsistent",
    -2: "not enough memory",
    -3: "reordering problem",
    -4: "zero pivot: the matrix is not positive definite",
    -5: "unclassified internal error",
    -7: "diagonal matrix is singular",
    -8: "32-bit integer overflow: the matrix is too large for this interface",
    -9: "not enough memory for the out-of-core solver",
}

_library: ctypes.CDLL | None = None


def _load() -> ctypes.CDLL | None:
    """``libmkl_rt`` of the running Python's environment, or None when it is absent."""
    global _library
    if _library is None:
        os.environ.setdefault("KMP_BLOCKTIME", "0")  # read when MKL's OpenMP starts
        candidates = sorted(glob.glob(os.path.join(sys.prefix, "lib", "libmkl_rt.so*")))
        candidates += ["libmkl_rt.so.3", "libmkl_rt.so.2", "libmkl_rt.so"]
        for name in candidates:
            try:
                _library = ctypes.CDLL(name)
                break
            except OSError:
                continue
    return _library


def pardiso_available() -> bool:
    """Whether MKL's PARDISO can be loaded (the ``mkl`` wheel, or a system MKL)."""
    return _load() is not None


class PardisoFactor:
    """The factor of one SPD matrix pattern: analyse once, factorise and solve per step.

    Parameters
    ----------
    indptr, indices : int arrays
        CSR structure of the upper triangle (column >= row), columns sorted in
        each row, zero-based; kept for the life of the factor.
    threads : int or None
        Threads of the factorisation and solves (None: MKL's count).

    Raises
    ------
    SolverError
        When MKL is missing or the analysis fails.
    """

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, threads: int | None = None) -> None:
        library = _load()
        if library is None:
            raise SolverError(
                "solver backend 'pardiso' needs Intel MKL: pip install mkl "
                "(or 'loopdem[pardiso]'), or choose 'cholmod'"
            )
        self.n_rows = len(indptr) - 1
        self.threads = 0 if threads is None else int(threads)  # 0: MKL's own count
        self._values = np.zeros(len(indices))
        # the arrays PARDISO keeps between phases: its opaque internal pointers, the
        # one-based structure, the parameters, the order
        self._arrays = (
            library,
            np.zeros(64, dtype=np.int64),
            self._values,
            (np.asarray(indptr) + 1).astype(np.int32),
            (np.asarray(indices) + 1).astype(np.int32),
            np.zeros(self.n_rows, dtype=np.int32),
            _parameters(),
        )
        self._call(11)
        # frees PARDISO's memory when the factor is collected or at exit
        self.release = weakref.finalize(self, _call, self._arrays, -1, self.n_rows, 0)

    def factor(self, values: np.ndarray) -> None:
        """Numeric factorisation of the matrix with these upper-triangle ``values``."""
        self._values[:] = values
        self._call(22)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """Solution for each column of ``rhs`` (n_rows, S) with the last factor."""
        rhs = np.asfortranarray(rhs, dtype=float)
        solution = np.zeros_like(rhs, order="F")
        self._call(33, rhs, solution)
        return solution

    def _call(
        self, phase: int, rhs: np.ndarray | None = None, solution: np.ndarray | None = None
    ) -> None:
        _call(self._arrays, phase, self.n_rows, self.threads, rhs, solution)


def _parameters() -> np.ndarray:
    """PARDISO's ``iparm`` (zero-based here; the manual counts from 1).

    METIS nested dissection, no iterative refinement (PARDISO's default of two steps
    triples the cost of a solve and gains nothing on an SPD matrix: 7e-15 relative
    error without it), no matrix check.
    """
    iparm = np.zeros(64, dtype=np.int32)
    iparm[0] = 1  # the entries below are given, not defaults
    iparm[1] = 2  # fill-reducing order: METIS nested dissection
    iparm[7] = 0  # iterative refinement steps
    iparm[9] = 8  # pivot perturbation 1e-8 (used by indefinite types only)
    return iparm


_INT_P = ctypes.POINTER(ctypes.c_int32)
_DOUBLE_P = ctypes.POINTER(ctypes.c_double)


def _call(
    arrays: tuple,
    phase: int,
    n_rows: int,
    threads: int,
    rhs: np.ndarray | None = None,
    solution: np.ndarray | None = None,
) -> None:
    """One call of ``pardiso`` in ``phase``; a failure is a :class:`SolverError`."""
    library, handle, values, ia, ja, perm, iparm = arrays
    if rhs is None or solution is None:
        rhs = solution = np.zeros((n_rows, 1), order="F")
    error = ctypes.c_int32(0)
    previous_threads = library.MKL_Set_Num_Threads_Local(ctypes.c_int(threads))
    library.pardiso(
        handle.ctypes.data_as(ctypes.c_void_p),
        ctypes.byref(ctypes.c_int32(1)),  # maxfct: one factor kept
        ctypes.byref(ctypes.c_int32(1)),  # mnum: that factor
        ctypes.byref(ctypes.c_int32(_MATRIX_TYPE_SPD)),
        ctypes.byref(ctypes.c_int32(phase)),
        ctypes.byref(ctypes.c_int32(n_rows)),
        values.ctypes.data_as(_DOUBLE_P),
        ia.ctypes.data_as(_INT_P),
        ja.ctypes.data_as(_INT_P),
        perm.ctypes.data_as(_INT_P),
        ctypes.byref(ctypes.c_int32(rhs.shape[1])),
        iparm.ctypes.data_as(_INT_P),
        ctypes.byref(ctypes.c_int32(0)),  # msglvl: silent
        rhs.ctypes.data_as(_DOUBLE_P),
        solution.ctypes.data_as(_DOUBLE_P),
        ctypes.byref(error),
    )
    library.MKL_Set_Num_Threads_Local(ctypes.c_int(previous_threads))
    if error.value != 0:
        what = _ERRORS.get(error.value, "see MKL's PARDISO documentation")
        raise SolverError(
            f"PARDISO phase {phase} failed with error {error.value} ({what}); check for "
            "non-positive drag or non-finite lubrication coefficients, or choose 'cholmod'"
        )
