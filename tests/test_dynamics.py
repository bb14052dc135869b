"""Rate and stress control, integrators, solver paths (PHYSICS.md §5, §8, §11)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import make_state, random_state

from framework.control import RateControl, StressControl
from framework.errors import InstabilityError
from framework.integrators import Euler, PredictorCorrector, StepRule
from framework.observer import Observer
from framework.packing import random_packing
from framework.resistance import build_pattern
from framework.simulation import Simulation
from models.contact import ContactDashpot, LinearSpringContact
from models.friction import CriticalLoad
from models.stokes_drag import StokesDrag


def frictional_sim(rng, dashpot=None, control=None, n=150, integrator=None):
    state = random_state(rng, n=n, area_fraction=0.8)
    model = LinearSpringContact(kn=2e3, kt=1e3, friction=CriticalLoad(1.0), dashpot=dashpot)
    return Simulation(
        state,
        [StokesDrag(), model],
        control or StressControl(10.0),
        integrator=integrator,
        overlap_limit=10.0,
    )


@pytest.mark.parametrize("dashpot", [None, ContactDashpot(relaxation_time=1e-3)])
def test_stress_control_meets_target_every_step(rng, dashpot):
    # §5.3 / §11 check 8: Sigma_0,xy + gd Sigma_1,xy = sigma_target to round-off at every step
    sim = frictional_sim(rng, dashpot=dashpot)
    for _ in range(150):
        motion = sim.motion()
        total = 6 * math.pi * motion.total_stress[0, 1]
        assert total == pytest.approx(10.0, rel=1e-10)
        sim.step()
    assert len(sim.state.contacts) > 0
    parts = sum(v for v in sim.motion().stress.values())
    np.testing.assert_allclose(parts, sim.motion().total_stress, rtol=1e-12, atol=1e-15)


def test_dilute_scene_has_solvent_viscosity_exactly():
    # §11 check 1: no pairs -> non-affine velocity 0, eta_r = 1, gd~ = sigma~
    state = make_state([[3.0, 3.0], [13.0, 14.0]], [1.0, 1.4])
    sim = Simulation(state, [StokesDrag(), LinearSpringContact(kn=1e3)], StressControl(2.5))
    sim.run(strain=0.05)
    snapshot = sim.snapshot()
    assert snapshot.scalars["eta_r"] == pytest.approx(1.0, rel=4e-16)  # two roundings
    assert snapshot.shear_rate == pytest.approx(2.5, rel=1e-14)
    np.testing.assert_array_equal(sim.motion().velocity, 0.0)
    np.testing.assert_allclose(snapshot.angular_velocities, -0.5 * 2.5, rtol=1e-14)


def test_contact_only_scene_never_builds_a_sparse_matrix(rng):
    # DESIGN: drag + springs without dashpot is diagonal: counters, not timing
    sim = frictional_sim(rng)
    sim.run(strain=0.01)
    counters = sim.solver.counters
    assert counters.diagonal_solves > 0
    assert counters.sparse_assemblies == counters.factorizations == counters.pattern_builds == 0


def test_dashpot_scene_solves_sparse_and_matches_dense(rng):
    sim = frictional_sim(rng, dashpot=ContactDashpot(relaxation_time=1e-3), n=60)
    sim.run(strain=0.005)
    assert sim.solver.counters.factorizations > 0
    evaluation, motion = sim.evaluation(), sim.motion()
    n = sim.state.n_particles
    dense = np.diag(evaluation.drag.ravel())
    for index, blocks in zip(evaluation.pair_index, evaluation.pair_blocks, strict=True):
        for row, block in zip(index, blocks, strict=True):
            i, j = sim.pairs.i[row], sim.pairs.j[row]
            dofs = np.r_[3 * i : 3 * i + 3, 3 * j : 3 * j + 3]
            dense[np.ix_(dofs, dofs)] += block
    np.testing.assert_allclose(dense, dense.T, atol=0)
    assert np.linalg.eigvalsh(dense).min() > 0  # R_FU is SPD
    rhs = np.stack([s.force for s in evaluation.sources.values()], axis=-1).reshape(3 * n, -1)
    sparse = sim.solver.solve(
        evaluation.drag, evaluation.pair_index, evaluation.pair_blocks, sim.pairs.i,
        sim.pairs.j, rhs.reshape(n, 3, -1),
    ).reshape(3 * n, -1)  # fmt: skip
    np.testing.assert_allclose(sparse, np.linalg.solve(dense, rhs), rtol=1e-10, atol=1e-12)
    assert motion.velocity.shape == (n, 3)


def test_pattern_layout_matches_scipy(rng):
    # the hand-built CSR pattern places every block where scipy's COO->CSR would
    n = 7
    i = np.array([0, 0, 2, 3, 5])
    j = np.array([1, 4, 3, 6, 6])
    pattern = build_pattern(n, i, j)
    data = np.zeros(pattern.nnz)
    dense = np.zeros((3 * n, 3 * n))
    for p in range(n):
        for a in range(3):
            for b in range(3):
                value = 100 * p + 10 * a + b + 1.0
                data[pattern.diagonal_base[p] + a * pattern.diagonal_stride[p] + b] = value
                dense[3 * p + a, 3 * p + b] = value
    for q in range(len(i)):
        for a in range(3):
            for b in range(3):
                up = 1000.0 + 100 * q + 10 * a + b
                data[pattern.upper_base[q] + a * pattern.upper_stride[q] + b] = up
                dense[3 * i[q] + a, 3 * j[q] + b] = up
                data[pattern.lower_base[q] + a * pattern.lower_stride[q] + b] = -up
                dense[3 * j[q] + a, 3 * i[q] + b] = -up
    import scipy.sparse as sp

    matrix = sp.csr_matrix((data, pattern.indices, pattern.indptr), shape=dense.shape)
    np.testing.assert_array_equal(matrix.toarray(), dense)


def relaxing_pair(integrator, dt):
    # two disks on the x axis, overlap 0.05, drag + normal springs: the overlap decays
    # as d0 exp(-lambda t) with lambda = kn a_bar (1/a_i + 1/a_j) (no affine relative motion)
    state = make_state([[10.0, 10.0], [12.35, 10.0]], [1.0, 1.4])
    sim = Simulation(
        state,
        [StokesDrag(), LinearSpringContact(kn=10.0)],
        RateControl(1.0),
        integrator=integrator,
        step_rule=StepRule(fixed_dt=dt),
    )
    sim.run(time=0.1)
    return 2.4 - sim.pairs.distance[0]


@pytest.mark.parametrize("integrator, order", [(Euler(), 1), (PredictorCorrector(), 2)])
def test_integrator_convergence_order(integrator, order):
    rate = 10.0 * 1.2 * (1 / 1.0 + 1 / 1.4)
    exact = 0.05 * math.exp(-rate * 0.1)
    errors = [abs(relaxing_pair(integrator, dt) - exact) for dt in (4e-3, 2e-3, 1e-3)]
    observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # a first (second) order method halves (quarters) its error when dt halves;
    # the observed order lies within 0.1 of the nominal one at these step sizes
    np.testing.assert_allclose(observed, order, atol=0.1)


def test_determinism_bit_identical(rng):
    seed_state = random_state(rng, n=120, area_fraction=0.8)
    runs = []
    for _ in range(2):
        sim = Simulation(
            seed_state.copy(),
            [StokesDrag(), LinearSpringContact(kn=2e3, kt=1e3, friction=CriticalLoad(1.0))],
            StressControl(10.0),
            overlap_limit=10.0,
        )
        sim.run(strain=0.01)
        runs.append(sim.state)
    assert np.array_equal(runs[0].positions, runs[1].positions)
    assert np.array_equal(runs[0].contacts.stretch, runs[1].contacts.stretch)
    assert runs[0].step == runs[1].step


class Counter(Observer):
    def on_start(self, sim):
        self.strains = getattr(self, "strains", [])

    def on_sample(self, snapshot):
        self.strains.append(snapshot.strain)
        assert not snapshot.positions.flags.writeable


def test_samples_land_exactly_on_requested_strains(rng):
    sim = frictional_sim(rng, control=RateControl(1.0))
    counter = Counter(every=0.004)
    sim.attach(counter)
    sim.run(strain=0.01)
    sim.run(strain=0.01)
    # 0.004, 0.008, ... up to 0.02: five samples over two runs, none duplicated
    np.testing.assert_allclose(counter.strains, 0.004 * np.arange(1, 6), rtol=0, atol=1e-15)


class RecordingMonitor:
    """A step monitor (what a progress bar is to the run loop) that keeps what it is told."""

    def __init__(self, ask=True):
        self.strains, self.current, self.closed, self.ask = [], [], 0, ask

    def update(self, strain_added, current):
        self.strains.append(strain_added)
        if self.ask:
            self.current.append(current())

    def close(self):
        self.closed += 1


def test_the_run_loop_tells_its_monitor_every_step_and_changes_nothing(rng):
    # the monitor gets the strain of every step, sums to the run's strain, and asking it
    # for the shear rate and eta_r (a solve at the new configuration) leaves the run as it is
    runs = []
    for ask in (False, True):
        sim = frictional_sim(np.random.default_rng(7), control=RateControl(1.0))
        monitor = RecordingMonitor(ask)
        summary = sim.run(strain=0.01, monitor=monitor)
        runs.append((sim, monitor, summary))
    (quiet, _, _), (sim, monitor, summary) = runs
    assert len(monitor.strains) == summary.steps > 10 and monitor.closed == 1
    assert sum(monitor.strains) == pytest.approx(0.01, rel=1e-12)
    assert all(rate == 1.0 for rate, _ in monitor.current)
    assert monitor.current[-1][1] == sim.viscosity()
    np.testing.assert_array_equal(sim.state.positions, quiet.state.positions)
    np.testing.assert_array_equal(sim.state.contacts.stretch, quiet.state.contacts.stretch)


def test_a_failing_run_closes_its_monitor():
    state = make_state([[3.0, 3.0], [13.0, 14.0]], [1.0, 1.4])
    sim = Simulation(state, [StokesDrag()], RateControl(1.0), step_rule=StepRule(fixed_dt=1e-3))
    monitor = RecordingMonitor()
    with pytest.raises(ValueError, match="needs a strain"):
        sim.run(monitor=monitor)  # no length: refused before the loop
    state.positions[0, 0] = np.nan  # the first refresh after a step finds it
    with pytest.raises(InstabilityError):
        sim.run(strain=0.01, monitor=monitor)
    assert monitor.closed == 1


def test_lees_edwards_translation_invariance(rng):
    # §11 check 12: shifting every particle by ly/2 moves contacts across the sheared
    # boundary; non-affine velocities, stretches and stresses must not change
    state = random_state(rng, n=150, area_fraction=0.8)
    state.box.offset = 0.37 * state.box.lx
    shifted = state.copy()
    shifted.positions[:, 1] += 0.5 * state.box.ly
    shifted.box.wrap(shifted.positions)
    sims = []
    for s in (state, shifted):
        model = LinearSpringContact(kn=2e3, kt=1e3, friction=CriticalLoad(1.0))
        sim = Simulation(s, [StokesDrag(), model], StressControl(10.0), overlap_limit=10.0)
        for _ in range(100):
            sim.step()
        sims.append(sim)
    a, b = (s.motion() for s in sims)
    np.testing.assert_allclose(a.velocity, b.velocity, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(a.total_stress, b.total_stress, rtol=1e-8)
    np.testing.assert_array_equal(sims[0].state.contacts.keys, sims[1].state.contacts.keys)
    np.testing.assert_allclose(
        sims[0].state.contacts.stretch, sims[1].state.contacts.stretch, rtol=1e-6, atol=1e-12
    )


def test_blow_up_is_detected_and_names_the_fix(rng):
    # a fixed step far beyond the spring's stability limit dt < 2 tau (§8.4)
    packing = random_packing(100, 0.8, seed=2)
    state = make_state(packing.positions, packing.radii, packing.lx, packing.ly)
    sim = Simulation(
        state,
        [StokesDrag(), LinearSpringContact(kn=2e3)],
        RateControl(1.0),
        step_rule=StepRule(fixed_dt=5e-3),
        overlap_limit=0.1,
    )
    with pytest.raises(InstabilityError, match="disp_max|kn"):
        sim.run(strain=1.0)


@pytest.mark.parametrize("convention", ["consistent", "literal_2d"])
def test_einstein_term_of_an_isolated_sphere(convention):
    # §11 check 1 with the one-body stresslet on: eta_r = 1 + 2.5 phi_3D (volume of a layer
    # one small radius thick) or 1 + 2.5 phi with the 2D area fraction; no velocity changes
    state = make_state([[3.0, 3.0], [13.0, 14.0]], [1.0, 1.4])
    sim = Simulation(state, [StokesDrag()], StressControl(2.0), einstein=convention)
    area = 20.0 * 20.0
    if convention == "consistent":
        expected = 1 + 2.5 * (4 / 3) * math.pi * (1.0 + 1.4**3) / area
    else:
        expected = 1 + 2.5 * math.pi * (1.0 + 1.4**2) / area
    scalars = sim.snapshot().scalars
    assert scalars["eta_r"] == pytest.approx(expected, rel=1e-14)
    assert scalars["eta_einstein"] == pytest.approx(expected - 1, rel=1e-13)
    np.testing.assert_array_equal(sim.motion().velocity, 0.0)
