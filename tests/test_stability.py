"""Stability limits (PHYSICS.md §8.4) and model costs by counters (issue 6).

Fast: tiny packings of the seed's physics. The first group checks that a step
far beyond the Euler limit ``dt < 2 tau`` is stopped with an error that names
the fix, that the adaptive rule runs the same scene cleanly, and that no run
of a small (kn, dt) map ends silently with non-finite values. The second group
extends ``test_dynamics.test_contact_only_scene_never_builds_a_sparse_matrix``
to every model combination of ``benchmarks/model_cost.py``: a scene never does
work for a model it does not list.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import make_state

import observers.loops as loops_module
from framework.control import RateControl, StressControl
from framework.errors import InstabilityError, LoopdemError
from framework.integrators import Euler, PredictorCorrector, StepRule
from framework.packing import random_packing
from framework.simulation import Simulation
from models.contact import ContactDashpot, LinearSpringContact
from models.friction import CriticalLoad
from models.lubrication import Lubrication
from models.stokes_drag import StokesDrag
from observers.loops import Loops
from observers.rheology import Rheology

KN = 2000.0


def two_tau(kn):
    """Euler limit 2 tau of a contact with drag only and kt = kn / 2 (PHYSICS.md §8.4).

    Normal mode: relative mobility 1/a_i + 1/a_j against the stiffness kn a_bar,
    tau_n = 1 / (2 kn) for every pair of the 1 : 1.4 mixture (1 / (2.06 kn) for a
    mixed pair); tangential mode: tau_t = 1 / (3.5 kt). The normal one is shorter.
    """
    return 2 * min(1 / (2 * kn), 1 / (3.5 * kn / 2))


class Packed:
    """A random packing compressed by 0.5 %: its closest pairs start in contact."""

    def __init__(self, n, area_fraction, seed, squeeze=0.995):
        packing = random_packing(n, area_fraction, seed=seed)
        self.positions = packing.positions * squeeze
        self.radii = packing.radii
        self.lx, self.ly = packing.lx * squeeze, packing.ly * squeeze


@pytest.fixture(scope="module")
def packing():
    return Packed(40, 0.80, seed=3)


def frictional_sim(packing, step_rule, integrator=None, kn=KN, control=None):
    state = make_state(packing.positions, packing.radii, packing.lx, packing.ly)
    contact = LinearSpringContact(kn=kn, kt=kn / 2, friction=CriticalLoad(1.0))
    return Simulation(
        state,
        [StokesDrag(), contact],
        control or StressControl(5.0),
        integrator=integrator,
        step_rule=step_rule,
    )


def all_finite(sim):
    state = sim.state
    arrays = [state.positions, state.angles]
    if state.contacts.stretch is not None:
        arrays.append(state.contacts.stretch)
    return all(np.all(np.isfinite(a)) for a in arrays)


@pytest.mark.parametrize("integrator", [Euler(), PredictorCorrector()])
def test_fixed_dt_far_beyond_the_limit_stops_and_names_the_fix(packing, integrator):
    sim = frictional_sim(packing, StepRule(fixed_dt=4 * two_tau(KN)), integrator)
    with pytest.raises(InstabilityError) as caught:
        sim.run(strain=1.0)
    message = str(caught.value)
    # the error says what failed and which parameter to change
    assert "overlap" in message or "non-finite" in message
    assert "disp_max" in message or "fixed_dt" in message
    assert sim.state.strain < 1.0


def test_the_same_scene_with_the_adaptive_step_runs_cleanly(packing):
    sim = frictional_sim(packing, StepRule(disp_max=1e-3))
    rheology = Rheology(every=0.005)
    sim.attach(rheology)
    sim.run(strain=0.02)
    columns = rheology.columns()
    assert sim.state.strain == pytest.approx(0.02)
    assert all_finite(sim)
    assert columns["max_overlap"].max() < 0.03  # the seed's overlap target
    assert columns["Z_mu"].max() > 0  # frictional contacts were there to be unstable
    np.testing.assert_allclose(columns["sigma_xy"], 5.0, rtol=1e-10)  # stress control closure


def test_the_detector_catches_every_blow_up_of_a_small_map(packing):
    # (kn, dt) map with Euler and PC around the analytic limit: every run either stops
    # with a loopdem error or ends finite with its overlap below the limit (never a
    # silent NaN run), and the limit itself holds within 25 %. Rate control: from this
    # squeezed start (contact stress far above sigma~ = 5, and only the solvent's
    # viscosity to resist the shear rate) stress control starts with a large transient
    # rate that, for the softer kn = 1000, overlaps beyond the limit even at 0.8 x 2 tau
    for integrator in (Euler(), PredictorCorrector()):
        for kn in (2000.0, 4000.0):
            for factor in (0.5, 0.8, 1.25, 4.0):
                rule = StepRule(fixed_dt=factor * two_tau(kn))
                sim = frictional_sim(packing, rule, integrator, kn=kn, control=RateControl(1.0))
                case = (integrator.name, kn, factor)
                try:
                    for _ in range(200):
                        sim.step()
                        assert all_finite(sim), case
                except LoopdemError:
                    assert factor > 1, case  # stopped: only beyond the limit
                    continue
                assert factor < 1, case  # ran through: only below the limit
                assert np.all(np.isfinite(sim.motion().velocity)), case
                assert sim.max_overlap() <= sim.overlap_limit, case


# --- a scene pays only for the models it lists ---------------------------------------

COMBINATIONS = {
    # name: (models, needs a sparse solve, carries tangential state)
    "drag only": (lambda: [StokesDrag()], False, False),
    "contacts, frictionless": (lambda: [StokesDrag(), LinearSpringContact(kn=KN)], False, False),
    "contacts + CLM": (
        lambda: [StokesDrag(), LinearSpringContact(KN, KN / 2, CriticalLoad(1.0))],
        False,
        True,
    ),
    "contacts + CLM + dashpot": (
        lambda: [
            StokesDrag(),
            LinearSpringContact(KN, KN / 2, CriticalLoad(1.0), ContactDashpot(1e-3)),
        ],
        True,
        True,
    ),
    "normal lubrication + CLM": (
        lambda: [
            StokesDrag(),
            Lubrication(mode="normal"),
            LinearSpringContact(KN, KN / 2, CriticalLoad(1.0), ContactDashpot(1e-3)),
        ],
        True,
        True,
    ),
    "full lubrication + CLM": (
        lambda: [
            StokesDrag(),
            Lubrication(),
            LinearSpringContact(KN, KN / 2, CriticalLoad(1.0), ContactDashpot(1e-3)),
        ],
        True,
        True,
    ),
    "full lubrication, frictionless": (
        lambda: [
            StokesDrag(),
            Lubrication(),
            LinearSpringContact(KN, dashpot=ContactDashpot(1e-3, tangential=False)),
        ],
        True,
        False,
    ),
}


class CountingDecompose:
    def __init__(self, function):
        self.function = function
        self.calls = 0

    def __call__(self, *args, **kwargs):
        self.calls += 1
        return self.function(*args, **kwargs)


def counted_run(packing, monkeypatch, name, integrator, loops=False, steps=30):
    build = COMBINATIONS[name][0]
    counter = CountingDecompose(loops_module.decompose)
    monkeypatch.setattr(loops_module, "decompose", counter)
    state = make_state(packing.positions, packing.radii, packing.lx, packing.ly)
    # samples every few steps (the steps are shortened to land on them)
    observers = [Rheology(every=1e-4)] + ([Loops(every=2e-4)] if loops else [])
    # without a contact model particles pass through each other: no overlap limit there
    limit = 1e9 if name == "drag only" else 0.1
    sim = Simulation(state, build(), StressControl(5.0), integrator=integrator,
                     observers=observers, overlap_limit=limit)  # fmt: skip
    sim.run(max_steps=steps)
    return sim, counter


@pytest.mark.parametrize("integrator", [Euler(), PredictorCorrector()])
@pytest.mark.parametrize("name", list(COMBINATIONS))
def test_a_scene_never_pays_for_a_model_it_does_not_list(packing, monkeypatch, name, integrator):
    _, sparse, tangential = COMBINATIONS[name]
    steps = 30
    sim, counter = counted_run(packing, monkeypatch, name, integrator, steps=steps)
    counters = sim.solver.counters
    evaluations = steps * (2 if isinstance(integrator, PredictorCorrector) else 1)
    if name == "drag only":
        # no forcing source at all: nothing to solve
        assert counters.diagonal_solves == counters.factorizations == 0
    elif sparse:
        # one factorisation per velocity evaluation (+1 for a sample at the end), no division
        assert evaluations <= counters.factorizations <= evaluations + 1
        assert counters.sparse_assemblies == counters.factorizations
        assert counters.diagonal_solves == 0
        # a new pattern (and CHOLMOD symbolic analysis) only with a new neighbour list
        assert 1 <= counters.pattern_builds <= sim.neighbours.builds
        assert counters.symbolic_analyses in (0, counters.pattern_builds)
    else:
        # diagonal: solved by division, no sparse matrix is ever built
        assert evaluations <= counters.diagonal_solves <= evaluations + 1
        assert counters.sparse_assemblies == counters.factorizations == 0
        assert counters.pattern_builds == counters.symbolic_analyses == 0
    # tangential springs (and their stretch history) exist only with friction
    assert (sim.state.contacts.stretch is not None) == tangential
    assert (sim.tangential_velocity() is not None) == tangential
    # no loop search without a Loops observer
    assert counter.calls == 0
    if name != "drag only":
        assert len(sim.state.contacts) > 0  # the contact model had work to do


@pytest.mark.parametrize("name", ["contacts + CLM", "full lubrication + CLM"])
def test_the_loop_search_runs_once_per_loops_sample(packing, monkeypatch, name):
    sim, counter = counted_run(packing, monkeypatch, name, Euler(), loops=True)
    loops = sim.observers[-1]
    assert isinstance(loops, Loops)
    assert counter.calls == len(loops.records) > 0
