"""The relative step rule (PHYSICS.md §8.7): each per-pair bound on constructed pairs.

Checks: the gap bound of a closing pair, ``dt = tol (h + delta a_bar) / |dh/dt|``,
also for a pair still outside the interaction range (in the neighbour skin), and its
absence for an opening pair; the rotation bound of a rigidly rotating pair,
``dt = tol / omega``; the overlap bound of a contact against the force it carries and
against the reference force of a new contact; the stretch bound of a sticking contact
and none for a sliding one (implicit springs); the strain and travel bounds; a
head-on approach that is not missed; a two-disk collision in shear that matches the
displacement rule; a packed frictional scene under stress control that stays stable
with either spring scheme; the counters that name the bound of each step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import clm_models, make_state

from framework.config import parse_scene
from framework.control import RateControl, StressControl
from framework.forces import Motion
from framework.integrators import Euler, StepRule, _sticking, _wanted_step
from framework.packing import random_packing
from framework.simulation import Simulation
from framework.state import SLIDING, STATIC, ContactStore, State
from framework.step_bounds import (
    REFERENCE_OVERLAP,
    ROTATION_PER_TOLERANCE,
    STRAIN_PER_TOLERANCE,
    pair_rates,
    relative_step,
)
from models.contact import LinearSpringContact
from models.friction import Coulomb
from models.stokes_drag import StokesDrag
from workflows.build import build_simulation

TOL = 0.1
KN = 1e3


def relative(tolerance=TOL, **changes):
    return StepRule(kind="relative", tolerance=tolerance, **changes)


def two_disks(gap, springs="explicit", rule=None, friction=None, stretch=None, state=STATIC):
    """Two small disks along x, surfaces ``gap`` apart (negative: overlapping)."""
    positions = [[10.0, 10.0], [12.0 + gap, 10.0]]
    disks = make_state(positions, [1.0, 1.0], 40.0, 40.0)
    if stretch is not None:  # a frictional contact, stretched along t = (0, 1)
        disks.contacts = ContactStore(
            np.array([1]), np.array([[0.0, stretch]]), np.array([state], dtype=np.int8)
        )
    contact = LinearSpringContact(kn=KN, kt=KN / 2, friction=friction)
    return Simulation(
        disks, [StokesDrag(), contact], RateControl(1e-12), Euler(springs), rule or relative()
    )


def motion_of(velocity, shear_rate=1e-12):
    zero = np.zeros((2, 2))
    return Motion(shear_rate, np.asarray(velocity, dtype=float), {}, zero, zero)


def bound_of(sim, velocity, shear_rate=1e-12, sliding=None):
    return _wanted_step(sim, motion_of(velocity, shear_rate), sliding)


def test_a_closing_pair_is_bounded_by_its_gap_and_an_opening_one_is_not():
    sim = two_disks(gap=0.01)
    closing = [[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]]  # dh/dt = -1
    dt, bound = bound_of(sim, closing)
    assert bound == "gap"
    assert dt == pytest.approx(TOL * (0.01 + 1e-3 * 1.0) / 1.0, rel=1e-12)
    opening = [[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]]
    dt, bound = bound_of(sim, opening)
    assert bound == "travel"  # only the neighbour skin bounds an opening pair
    assert dt == pytest.approx(TOL * 0.2 / (2 * 0.5), rel=1e-9)


def test_a_pair_in_the_skin_entering_range_is_bounded_too():
    # reduced gap 0.15: beyond the contact range (drag and springs only), within the
    # neighbour skin 0.2
    sim = two_disks(gap=0.15)
    assert sim.interaction_range == 0.0
    assert len(sim.pairs) == 1 and sim.pairs.reduced_gap[0] == pytest.approx(0.15)
    dt, bound = bound_of(sim, [[5.0, 0.0, 0.0], [-5.0, 0.0, 0.0]])
    assert bound == "gap"
    assert dt == pytest.approx(TOL * (0.15 + 1e-3) / 10.0, rel=1e-12)


def test_a_rigidly_rotating_pair_is_bounded_by_the_turn_of_its_normal():
    sim = two_disks(gap=0.1)  # centres 2.1 apart, rotating about their midpoint at omega
    omega = 2.0
    half = 0.5 * 2.1 * omega
    velocity = [[0.0, -half, 0.0], [0.0, half, 0.0]]
    gap_rate, turn_rate = pair_rates(sim.pairs, np.asarray(velocity), 0.0)
    assert gap_rate[0] == pytest.approx(0.0, abs=1e-15)
    assert turn_rate[0] == pytest.approx(omega, rel=1e-12)
    # the travel bound of the neighbour list is as strict for a rigid rotation
    # (2 |u| / skin = 10.5 omega against omega / ROTATION_PER_TOLERANCE = 10 omega):
    # without a skin to respect, the rotation sets the step
    dt, bound = relative_step(
        TOL, 1e-3, sim.pairs, sim.state.radii, gap_rate, turn_rate, None, 0.0, half, 0.0, 0.0
    )
    assert bound == "rotation"
    assert dt == pytest.approx(TOL * ROTATION_PER_TOLERANCE / omega, rel=1e-12)
    assert bound_of(sim, velocity)[1] == "travel"


def test_a_contact_is_bounded_by_the_force_it_carries_or_the_reference_force():
    # overlap 0.05: it carries kn a_bar d = 50 F0, far above F_ref = kn * 0.01 = 10 F0
    deep = two_disks(gap=-0.05)
    closing = [[0.05, 0.0, 0.0], [-0.05, 0.0, 0.0]]  # dh/dt = -0.1
    dt, bound = bound_of(deep, closing)
    assert bound == "overlap"
    assert dt == pytest.approx(TOL * 50.0 / (KN * 0.1), rel=1e-12)
    # overlap 1e-3: 1 F0 carried, so the reference force sets the scale
    new = two_disks(gap=-1e-3)
    dt, bound = bound_of(new, closing)
    assert bound == "overlap"
    assert dt == pytest.approx(TOL * KN * REFERENCE_OVERLAP / (KN * 0.1), rel=1e-12)


def test_a_sticking_contact_is_bounded_by_its_stretch_and_a_sliding_one_is_not():
    # shear the pair tangentially: j's surface moves along y relative to i's
    velocity = [[0.0, 0.0, 0.0], [0.0, 0.5, 0.0]]
    sticking = two_disks(-0.05, "implicit", friction=Coulomb(10.0), stretch=1e-3)
    sliding_velocity = sticking.tangential_velocity()
    assert sliding_velocity is not None
    sliding = _sticking(sticking, sliding_velocity)
    dt, bound = bound_of(sticking, velocity, sliding=sliding)
    u_t = math.hypot(*sliding_velocity[0])
    carried = math.hypot(KN * 0.05, KN / 2 * 1e-3)
    assert bound == "stretch"
    assert dt == pytest.approx(TOL * carried / (KN / 2 * u_t), rel=1e-12)
    slipping = two_disks(-0.05, "implicit", friction=Coulomb(1e-3), stretch=1e-3, state=SLIDING)
    assert slipping.state.contacts.friction_state[0] == SLIDING
    sliding = _sticking(slipping, slipping.tangential_velocity())
    dt, bound = bound_of(slipping, velocity, sliding=sliding)
    assert bound != "stretch"


def test_strain_and_travel_bound_a_state_without_pairs():
    state = make_state([[2.0, 2.0], [12.0, 12.0]], [1.0, 1.0])
    sim = Simulation(state, [StokesDrag()], RateControl(1.0), Euler(), relative())
    assert len(sim.pairs) == 0
    dt, bound = bound_of(sim, np.zeros((2, 3)), shear_rate=1.0)
    assert bound == "strain"
    assert dt == pytest.approx(TOL * STRAIN_PER_TOLERANCE)
    dt, bound = bound_of(sim, [[3.0, 0.0, 0.0], [0.0, 0.0, 0.0]], shear_rate=1.0)
    skin_distance, reach = sim.neighbour_reach()
    assert bound == "travel"
    assert dt == pytest.approx(TOL * skin_distance / (2 * 3.0 + reach), rel=1e-12)


def test_a_fast_head_on_approach_is_not_missed():
    """A disk driven at 50 a gd0 into another: the contact forms at a small overlap.

    Driven by a constant force against drag, the disk would cross the 0.2 a gap in a
    few displacement-rule steps at disp_max 0.1; the gap bound shrinks the steps as
    the gap closes, so the contact starts with an overlap below tol delta a_bar and
    the springs then carry half the push (the other half drags the pushed disk), an
    overlap of 25 F0 / (kn a_bar) = 0.025 a.
    """
    state = make_state([[10.0, 10.0], [12.2, 10.0]], [1.0, 1.0], 40.0, 40.0)

    class Push(StokesDrag):
        name = "push"

        def contribute(self, evaluation):
            super().contribute(evaluation)
            force = np.zeros((2, 3))
            force[0, 0] = 50.0
            from framework.forces import Source

            evaluation.add_source("push", Source(force, np.zeros((2, 2)), False))

    contact = LinearSpringContact(kn=KN, kt=KN / 2)
    sim = Simulation(state, [Push(), contact], RateControl(1e-12), Euler(), relative())
    first_overlap = None
    for _ in range(200):
        sim.step()
        overlap = sim.max_overlap()
        if overlap > 0 and first_overlap is None:
            first_overlap = overlap
    assert first_overlap is not None
    assert first_overlap <= TOL * 1e-3 * (1 + 1e-9)
    # the force balance: both disks move at 25 a gd0, the contact carries 25 = kn a_bar d
    assert sim.max_overlap() == pytest.approx(25.0 / KN, rel=1e-6)


def collide_in_shear(rule):
    """Two disks on crossing streamlines of a simple shear at gd = 20: they collide.

    Returns the separation after strain 4 (they have rolled over each other), the
    largest overlap and the steps.
    """
    state = make_state([[12.0, 10.0], [9.5, 11.5]], [1.0, 1.4], 40.0, 40.0)
    contact = LinearSpringContact(kn=KN, kt=KN / 2, friction=Coulomb(1.0))
    models = [StokesDrag(), contact]
    sim = Simulation(state, models, RateControl(20.0), Euler("implicit"), rule)
    largest = 0.0
    for _ in range(40):
        sim.run(strain=0.1)
        largest = max(largest, sim.max_overlap())
    return sim.state.positions[1] - sim.state.positions[0], largest, sim.state.step


def test_a_two_disk_collision_matches_the_displacement_rule_step_for_step():
    """Euler is first order with either rule: the error per step's share of the strain.

    The reference is Richardson's extrapolation of the displacement rule at disp_max
    1e-3 and 5e-4 (second order). The relative rule takes fewer steps, so its error is
    larger; at equal steps it must be as accurate: error x steps within 1.5 times the
    displacement rule's (measured 0.8), and the largest overlap within 2 %.
    """
    coarse, overlap, coarse_steps = collide_in_shear(StepRule(disp_max=1e-3))
    fine, _, _ = collide_in_shear(StepRule(disp_max=5e-4))
    reference = 2.0 * fine - coarse
    assert overlap > 5e-3  # they did collide
    separation, relative_overlap, steps = collide_in_shear(relative())
    assert steps < coarse_steps / 4
    default_cost = np.abs(coarse - reference).max() * coarse_steps
    assert np.abs(separation - reference).max() * steps <= 1.5 * default_cost
    assert relative_overlap == pytest.approx(overlap, rel=0.02)


@pytest.mark.parametrize("springs", ["explicit", "implicit"])
def test_a_packed_frictional_scene_is_stable_under_the_relative_rule(springs):
    """N = 60 at phi 0.8 under sigma~ = 10, kn = 1e3, 0.03 strain (the state jams
    later, drag-only and frictional): the explicit springs need dt <
    2 tau (PHYSICS.md §8.4); the overlap and stretch bounds keep every step a fraction
    tol of the spring time of a relaxing contact, so neither scheme may blow up."""
    packing = random_packing(60, 0.8, 1.4, seed=3)
    state = State(packing.positions, np.zeros(60), packing.radii, packing.box())
    models = [StokesDrag(), LinearSpringContact(kn=KN, kt=KN / 2, friction=Coulomb(1.0))]
    sim = Simulation(state, models, StressControl(10.0 / 6 / math.pi), Euler(springs), relative())
    summary = sim.run(strain=0.03)
    assert summary.status == "completed"
    assert np.all(np.isfinite(sim.state.positions))
    assert sim.max_overlap() < 0.05
    counts = sim.integrator.counters.set_by
    assert sum(counts.values()) == sim.state.step
    relative_bounds = {"gap", "overlap", "stretch", "rotation", "strain", "travel", "target"}
    implicit_plan = {"growth", "stiffness"} if springs == "implicit" else set()
    assert set(counts) <= relative_bounds | implicit_plan


def test_the_scene_keys_select_the_rule_and_keep_the_default_identity():
    from framework.config import scene_identity

    scene = parse_scene(
        {
            "schema_version": 1,
            "name": "t",
            "particles": {"n": 40, "area_fraction": 0.7},
            "control": {"type": "stress", "stress": 3.0},
            "models": clm_models(1e3, lubricated=True),
            "integrator": {"step_rule": "relative", "relative_tolerance": 0.2},
            "run": {"strain": 0.01},
        }
    )
    sim = build_simulation(scene)
    rule = sim.step_rule
    assert (rule.kind, rule.tolerance) == ("relative", 0.2)
    assert rule.gap_floor == 1e-3  # the lubrication regularisation of clm_models
    dry = parse_scene({**scene.model_dump(mode="json"), "models": clm_models(1e3)})
    assert build_simulation(dry).step_rule.gap_floor == REFERENCE_OVERLAP
    identity = scene_identity(scene)["integrator"]
    assert identity["step_rule"] == "relative" and identity["relative_tolerance"] == 0.2
    default = parse_scene({**scene.model_dump(mode="json"), "integrator": {}})
    assert "step_rule" not in scene_identity(default)["integrator"]
    with pytest.raises(ValueError, match="fixed_dt excludes step_rule"):
        parse_scene(
            {
                **scene.model_dump(mode="json"),
                "integrator": {"step_rule": "relative", "fixed_dt": 1e-3},
            }
        )
