"""Resistance solver backends and pattern reuse (PHYSICS.md §5.1)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import make_state

import framework.resistance as resistance
from framework.control import StressControl
from framework.packing import random_packing
from framework.resistance import ResistanceSolver
from framework.simulation import Simulation
from models.contact import ContactDashpot, LinearSpringContact
from models.friction import CriticalLoad
from models.lubrication import Lubrication
from models.stokes_drag import StokesDrag


def scene(backend, n=120, seed=3):
    packing = random_packing(n, 0.78, seed=seed)
    state = make_state(packing.positions, packing.radii, packing.lx, packing.ly)
    contact = LinearSpringContact(kn=500, kt=250, friction=CriticalLoad(1.0),
                                  dashpot=ContactDashpot(relaxation_time=-1.0))  # fmt: skip
    return Simulation(
        state, [StokesDrag(), Lubrication(), contact], StressControl(3.0), solver_backend=backend
    )


def test_backends_agree_and_cholmod_reuses_its_analysis():
    # the same matrices through both backends: velocities agree to 1e-10 relative
    # (both are direct solves of an SPD system with condition ~1e4); CHOLMOD analyses the
    # pattern only when the neighbour list is rebuilt
    sims = [scene("superlu"), scene("cholmod")]
    for sim in sims:
        sim.run(max_steps=60)
    a, b = (s.motion().velocity for s in sims)
    np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-10 * np.abs(a).max())
    counters = sims[1].solver.counters
    assert counters.factorizations == 61
    assert counters.symbolic_analyses == counters.pattern_builds <= sims[1].neighbours.builds
    assert counters.symbolic_analyses < 10


def test_auto_falls_back_with_a_notice(monkeypatch):
    monkeypatch.setattr(resistance, "cholmod_available", lambda: False)
    with pytest.warns(UserWarning, match="falls back to SuperLU"):
        solver = ResistanceSolver(10, "auto")
    assert solver.backend == "superlu"
    with pytest.raises(ValueError, match="pip install cvxopt"):
        ResistanceSolver(10, "cholmod")
    with pytest.raises(ValueError, match="unknown solver backend"):
        ResistanceSolver(10, "umfpack")


def test_lubricated_run_is_deterministic():
    runs = []
    for _ in range(2):
        sim = scene("auto", n=80, seed=5)
        sim.run(max_steps=40)
        runs.append(sim)
    assert np.array_equal(runs[0].state.positions, runs[1].state.positions)
    assert runs[0].state.strain == runs[1].state.strain


def test_iterative_backend_meets_its_tolerance():
    # CG stops at a relative residual of 1e-10; with condition numbers up to ~1e4 the
    # velocity error is then below 1e-10 * 1e4 = 1e-6 relative to the direct solve
    direct, iterative = scene("cholmod", n=60), scene("cg", n=60)
    iterative.solver.cg_tolerance = 1e-10
    a, b = direct.motion().velocity, iterative.motion().velocity
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-6 * np.abs(a).max())
    assert iterative.solver._factorizer.iterations > 10


def test_nested_dissection_is_a_fixed_permutation():
    # the order is a permutation of the particles and the same for the same pairs
    # (a resumed run rebuilds its pattern from the saved candidate list)
    sim = scene("cholmod", n=300)
    pairs = sim.pairs
    first = resistance.nested_dissection(300, pairs.i, pairs.j)
    second = resistance.nested_dissection(300, pairs.i.copy(), pairs.j.copy())
    assert first is not None
    assert np.array_equal(np.sort(first), np.arange(300))
    assert np.array_equal(first, second)


def test_metis_order_gives_a_smaller_factor_and_the_same_motion(monkeypatch):
    # at N = 2000 METIS nested dissection gives a smaller Cholesky factor than AMD, so
    # CHOLMOD keeps it; the elimination order changes only the round-off: velocities and
    # every stress part agree to 1e-12 relative with the AMD-ordered solve of the same
    # configuration (condition ~1e4 times 1e-16 per operation, with margin)
    import cvxopt.cholmod

    best = scene("cholmod", n=2000)
    best.run(max_steps=100)  # ~300 contacts: springs and dashpots in the stress
    assert len(best.state.contacts) > 100
    amd_only = scene("cholmod", n=2000)
    amd_only.load_state_dict(best.state_dict())
    monkeypatch.setattr(resistance, "nested_dissection", lambda n, i, j: None)
    a, b = best.motion(), amd_only.motion()
    assert not np.array_equal(a.velocity, b.velocity)  # a different order was used
    scale = np.abs(b.velocity).max()
    np.testing.assert_allclose(a.velocity, b.velocity, rtol=0, atol=1e-12 * scale)
    assert a.stress.keys() == b.stress.keys()
    for part in a.stress:
        scale = np.abs(b.stress[part]).max()
        np.testing.assert_allclose(a.stress[part], b.stress[part], rtol=0, atol=1e-12 * scale)
    assert a.shear_rate == pytest.approx(b.shear_rate, rel=1e-12)
    factors = [s.solver._factorizer.symbolic for s in (best, amd_only)]
    sizes = [len(cvxopt.cholmod.getfactor(factor).V) for factor in factors]
    assert sizes[0] < sizes[1]


needs_mkl = pytest.mark.skipif(
    not resistance.pardiso_available(), reason="Intel MKL (pip install mkl) is not installed"
)


@needs_mkl
def test_pardiso_gives_the_cholmod_motion_of_the_same_configuration():
    # the same configuration (a sheared state with springs and dashpots) through both
    # direct backends: velocities, stress parts and shear rate agree to 1e-12 relative
    # (different elimination orders of an SPD system with condition ~1e4: round-off only)
    cholmod = scene("cholmod", n=500)
    cholmod.run(max_steps=100)
    assert len(cholmod.state.contacts) > 20
    pardiso = scene("pardiso", n=500)
    pardiso.load_state_dict(cholmod.state_dict())
    a, b = pardiso.motion(), cholmod.motion()
    scale = np.abs(b.velocity).max()
    np.testing.assert_allclose(a.velocity, b.velocity, rtol=0, atol=1e-12 * scale)
    for part in b.stress:
        scale = np.abs(b.stress[part]).max()
        np.testing.assert_allclose(a.stress[part], b.stress[part], rtol=0, atol=1e-12 * scale)
    assert a.shear_rate == pytest.approx(b.shear_rate, rel=1e-12)


@needs_mkl
def test_pardiso_analyses_once_per_pattern_and_runs_deterministically():
    runs = [scene("pardiso", n=120) for _ in range(2)]
    for sim in runs:
        sim.run(max_steps=60)
    assert np.array_equal(runs[0].state.positions, runs[1].state.positions)
    counters = runs[0].solver.counters
    assert counters.factorizations == 60
    assert counters.symbolic_analyses == counters.pattern_builds <= runs[0].neighbours.builds
    # 60 steps of an SPD run stay within round-off growth of the CHOLMOD run
    reference = scene("cholmod", n=120)
    reference.run(max_steps=60)
    np.testing.assert_allclose(runs[0].state.positions, reference.state.positions, atol=1e-9)


@needs_mkl
def test_pardiso_names_a_matrix_that_is_not_positive_definite():
    from framework.errors import SolverError
    from framework.pardiso import PardisoFactor

    # [[1, 2], [2, 1]] has eigenvalues 3 and -1
    factor = PardisoFactor(np.array([0, 2, 3]), np.array([0, 1, 1]))
    with pytest.raises(SolverError, match="not positive definite"):
        factor.factor(np.array([1.0, 2.0, 1.0]))
    factor.factor(np.array([2.0, 1.0, 2.0]))
    np.testing.assert_allclose(factor.solve(np.array([[3.0], [3.0]])), [[1.0], [1.0]], rtol=1e-14)


def test_pardiso_without_mkl_names_the_fix(monkeypatch):
    monkeypatch.setattr(resistance, "pardiso_available", lambda: False)
    with pytest.raises(ValueError, match="pip install mkl"):
        ResistanceSolver(10, "pardiso")
