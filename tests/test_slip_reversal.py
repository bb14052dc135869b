"""The slip-reversal bound (PHYSICS.md §8.9): a sliding contact's force may not flip in a step.

A sliding contact carries its Coulomb bound along its stretch, fixed over the step (an
explicit term, also under implicit springs). Two small disks with drag only and a
sliding contact show the period-2 swing this term makes at a step above
``2 / (3.5 kt)`` (the force flips sign at every step and never decays), and that the
bound removes it: the first step ends with the contact sticking, whose implicit spring
then relaxes the stretch. Plus the rate on constructed contacts and the scene key.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import make_state

from framework.config import parse_scene
from framework.control import RateControl
from framework.integrators import Euler, StepRule, reversal_rate
from framework.simulation import Simulation
from framework.state import SLIDING, STATIC, ContactStore
from models.contact import LinearSpringContact
from models.friction import Coulomb
from models.stokes_drag import StokesDrag
from workflows.build import build_simulation

#: tangential stiffness [F0/a]; the normal one is 1, so the overlap (0.1 a) and with it
#: the normal force (0.1 F0, the Coulomb bound at mu = 1) relax by only 2 kn dt = 1e-3
#: of themselves per step
KT = 1e4
#: the relative tangential mobility of two small disks under drag (test_implicit_springs)
MOBILITY = 3.5
BOUND = 0.1
#: a step 10x the tangential spring's explicit limit 2 / (3.5 kt): the slip of one step
#: (3.5 BOUND dt) undoes the stretch at the bound (BOUND / kt) 35 times over
DT = 20.0 / (MOBILITY * KT)


def sliding_pair(springs: str, reversal_floor: float | None) -> Simulation:
    """Two small disks overlapping by 0.1 a, their contact sliding with the stretch at the bound.

    The displacement rule sets the step from the disks' speed (``BOUND`` [a gd0]: drag
    mobility 1 / a) to :data:`DT`.
    """
    state = make_state([[10.0, 10.0], [11.9, 10.0]], [1.0, 1.0], 40.0, 40.0)
    state.contacts = ContactStore(
        np.array([1]), np.array([[0.0, BOUND / KT]]), np.array([SLIDING], dtype=np.int8)
    )
    contact = LinearSpringContact(kn=1.0, kt=KT, friction=Coulomb(1.0))
    rule = StepRule(disp_max=BOUND * DT, reversal_floor=reversal_floor)
    return Simulation(state, [StokesDrag(), contact], RateControl(1e-12), Euler(springs), rule)


def tangential_stretch(sim: Simulation) -> float:
    return float(sim.state.contacts.stretch[0, 1])


@pytest.mark.parametrize("springs", ["explicit", "implicit"])
def test_without_the_bound_the_sliding_force_flips_at_every_step(springs):
    sim = sliding_pair(springs, None)
    signs = []
    for _ in range(8):
        sim.step()
        assert sim.state.contacts.friction_state[0] == SLIDING
        # at the bound, which falls with the overlap by 2 kn dt = 1.1e-3 per step
        assert abs(tangential_stretch(sim)) == pytest.approx(BOUND / KT, rel=1e-2)
        signs.append(np.sign(tangential_stretch(sim)))
    assert signs == [-1.0, 1.0] * 4  # a period-2 swing at the full bound, undamped


@pytest.mark.parametrize("springs", ["explicit", "implicit"])
def test_the_bound_stops_the_reversal_in_the_sticking_range(springs):
    sim = sliding_pair(springs, 1e-9)
    start = tangential_stretch(sim)
    sim.step()
    # the step that undoes the stretch exactly: |zeta| / (3.5 BOUND) = 1 / (3.5 kt)
    assert sim.state.time == pytest.approx(1.0 / (MOBILITY * KT), rel=1e-9)
    assert sim.integrator.counters.set_by == {"reversal": 1}
    assert sim.state.contacts.friction_state[0] == STATIC
    assert abs(tangential_stretch(sim)) < 1e-6 * start


def test_the_bound_under_implicit_springs_lets_the_sticking_spring_relax():
    sim = sliding_pair("implicit", 1e-9)
    stretches = []
    for _ in range(6):
        sim.step()
        stretches.append(abs(tangential_stretch(sim)))
    assert (sim.state.contacts.friction_state == STATIC).all()
    assert max(stretches) < 1e-6 * BOUND / KT


def test_a_contact_that_keeps_sliding_one_way_is_not_bounded():
    store = ContactStore(
        np.array([1, 2, 3]),
        np.array([[1e-4, 0.0], [0.0, 2e-4], [1e-4, 0.0]]),
        np.array([SLIDING, SLIDING, STATIC], dtype=np.int8),
    )
    forward = np.array([[0.3, 0.0], [0.0, 0.2], [-9.0, 0.0]])  # the sticking one reverses
    assert reversal_rate(store, forward, 1e-6) == 0.0
    backward = np.array([[-0.3, 5.0], [0.0, 0.2], [-9.0, 0.0]])  # only the component along zeta
    assert reversal_rate(store, backward, 1e-6) == pytest.approx(0.3 / 1e-4)
    assert reversal_rate(store, backward, 1e-3) == pytest.approx(0.3 / 1e-3)  # the floor
    assert reversal_rate(store, None, 1e-6) == 0.0


def test_scene_key_sets_the_bound_and_refuses_a_fixed_step(tmp_path):
    data = {
        "schema_version": 1,
        "name": "reversal",
        "particles": {"n": 20, "area_fraction": 0.6},
        "control": {"type": "rate", "shear_rate": 1.0},
        "models": [{"type": "stokes_drag"}],
        "integrator": {"reversal_floor": 1e-4},
        "run": {"strain": 0.01},
    }
    sim = build_simulation(parse_scene(data))
    assert sim.step_rule.reversal_floor == 1e-4
    data["integrator"] = {"reversal_floor": 1e-4, "fixed_dt": 1e-3}
    with pytest.raises(ValueError, match="fixed_dt excludes reversal_floor"):
        parse_scene(data)
