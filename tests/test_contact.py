"""Linear springs, friction laws and the contact dashpot (PHYSICS.md §6, §10.4, §11.10–11)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import make_state, random_state

from framework.control import RateControl, StressControl
from framework.forces import Evaluation, ForceModel, Source
from framework.integrators import StepRule
from framework.simulation import Simulation
from framework.state import NOT_FRICTIONAL, SLIDING, STATIC
from models.contact import ContactDashpot, LinearSpringContact
from models.contact_kernels import relative_tangential_velocity, spring_pair_force
from models.friction import Coulomb, CriticalLoad
from models.lubrication_kernels import (
    N_PAIR_COEFFICIENTS,
    dashpot_coefficients,
    pair_resistance_block,
)
from models.stokes_drag import StokesDrag

# ---- pair kernel and friction laws (exact arithmetic: rtol 1e-12 covers round-off) ----


def test_spring_pair_kernel_matches_formulas():
    # §6.1: F_{i<-j} = -kn a_bar d n + kt a_bar zeta; (n x F^t)_z
    n = np.array([0.6, 0.8])
    fx, fy, fn, arm = spring_pair_force(n[0], n[1], 0.01, 1.2, 1e4, 5e3, -0.8e-3, 0.6e-3)
    assert fn == pytest.approx(1e4 * 1.2 * 0.01, rel=1e-14)
    ft = 5e3 * 1.2 * np.array([-0.8e-3, 0.6e-3])
    np.testing.assert_allclose([fx, fy], -fn * n + ft, rtol=1e-14)
    assert arm == pytest.approx(n[0] * ft[1] - n[1] * ft[0], rel=1e-14)


def test_contact_normal_force_reference_values():
    # §10.4: kn = 1e4, d = 0.01: F_n = 100, 120, 140 for small-small, small-large, large-large
    for a_bar, expected in [(1.0, 100.0), (1.2, 120.0), (1.4, 140.0)]:
        assert spring_pair_force(1.0, 0.0, 0.01, a_bar, 1e4, 5e3, 0, 0)[2] == pytest.approx(
            expected, rel=1e-14
        )


@pytest.mark.parametrize(
    "bound, stretch, force", [("mu_(Fn-F0)", 0.0198, 99.0), ("mu_Fn", 0.02, 100.0)]
)
def test_critical_load_rescales_to_the_bound(bound, stretch, force):
    # §10.4: F_n = 100, mu = 1, kt a_bar |zeta| = 150 -> sliding, rescaled to the bound
    law = CriticalLoad(mu=1.0, bound=bound)
    zeta = np.array([[0.018, -0.024]])  # |zeta| = 0.03
    out, state = law.apply(np.array([100.0]), zeta, np.array([5000.0]), np.array([STATIC]))
    assert state[0] == SLIDING
    assert np.hypot(*out[0]) == pytest.approx(stretch, rel=1e-12)
    assert 5000.0 * np.hypot(*out[0]) == pytest.approx(force, rel=1e-12)
    np.testing.assert_allclose(out[0] / np.hypot(*out[0]), zeta[0] / 0.03, rtol=1e-12)


def test_critical_load_below_f0_resets_stretch():
    # §6.4: F_n < F0 -> frictionless, zeta <- 0 (reset, not frozen); at F_n = F0 frictional
    law = CriticalLoad(mu=1.0)
    out, state = law.apply(
        np.array([0.999, 1.0, 5.0]),
        np.array([[1e-4, 0.0], [0.0, 0.0], [1e-5, 0.0]]),
        np.full(3, 5000.0),
        np.full(3, STATIC, dtype=np.int8),
    )
    np.testing.assert_array_equal(state, [NOT_FRICTIONAL, STATIC, STATIC])
    np.testing.assert_array_equal(out[0], [0.0, 0.0])
    # bound mu (F_n - F0) = 0 at F_n = F0: any stretch would slide; zero stretch is static
    np.testing.assert_array_equal(out[2], [1e-5, 0.0])


def test_coulomb_uses_dynamic_coefficient_after_sliding():
    law = Coulomb(mu_static=1.0, mu_dynamic=0.5)
    zeta = np.array([[0.03, 0.0], [0.03, 0.0]])
    out, state = law.apply(
        np.array([100.0, 100.0]), zeta, np.full(2, 5000.0), np.array([STATIC, SLIDING])
    )
    np.testing.assert_allclose(5000.0 * out[:, 0], [100.0, 50.0], rtol=1e-12)
    np.testing.assert_array_equal(state, [SLIDING, SLIDING])


def test_pure_rolling_gives_no_stretch_increment(rng):
    # §11 check 10: U_j - U_i = (a_i w_i + a_j w_j) t  ->  u_t = 0 (no shear, so no affine part)
    for _ in range(20):
        theta = rng.uniform(0, 2 * np.pi)
        n = np.array([[np.cos(theta), np.sin(theta)]])
        t = np.array([-n[0, 1], n[0, 0]])
        radii = np.array([1.0, 1.4])
        w = rng.normal(size=2)
        velocity = np.zeros((2, 3))
        velocity[0, :2] = rng.normal(size=2)
        velocity[1, :2] = velocity[0, :2] + (radii[0] * w[0] + radii[1] * w[1]) * t
        velocity[:, 2] = w
        u = relative_tangential_velocity(
            np.array([0]), np.array([1]), n, 2.4 * n, radii, velocity, 0.0
        )
        np.testing.assert_allclose(u, 0.0, atol=1e-14)


# ---- contacts inside a simulation ---------------------------------------------------


def contact_pair_sim(distance, friction=None, dashpot=None, control=None, angle=0.0):
    n = np.array([np.cos(angle), np.sin(angle)])
    positions = np.array([[10.0, 10.0], [10.0, 10.0]]) + np.outer([0, 1], distance * n)
    state = make_state(positions, [1.0, 1.0])
    model = LinearSpringContact(kn=1e4, kt=5e3, friction=friction, dashpot=dashpot)
    return Simulation(state, [StokesDrag(), model], control or RateControl(1.0)), model


def test_newtons_third_law_on_random_contacts(rng):
    # §11 check 3: contact forces are pairwise equal and opposite -> total force 0
    state = random_state(rng, n=200, area_fraction=0.8)
    model = LinearSpringContact(kn=1e3, kt=5e2, friction=CriticalLoad(1.0))
    sim = Simulation(state, [StokesDrag(), model], StressControl(5.0), overlap_limit=10.0)
    sim.run(strain=0.02)
    evaluation = sim.evaluation()
    force = evaluation.sources["contact"].force
    assert len(sim.state.contacts) > 50 and np.count_nonzero(model.is_frictional(sim.state)) > 10
    scale = np.abs(force[:, :2]).max()
    np.testing.assert_allclose(force[:, :2].sum(axis=0), 0.0, atol=1e-12 * scale * len(force))


def test_tangential_force_torque_signs():
    # §6.1: n = e_x, F^t on i along +y -> torques on i and j both +a F^t (same sign)
    sim, model = contact_pair_sim(1.99, friction=Coulomb(1.0))
    sim.state.contacts.stretch[:] = [[0.0, 1e-4]]
    sim.refresh_geometry()
    sim.state.contacts.stretch[:] = [[0.0, 1e-4]]  # refresh re-applied the law; keep it
    force = Evaluation(sim.state, sim.pairs)
    model.contribute(force)
    generalized = force.sources["contact"].force
    ft = 5e3 * 1.0 * 1e-4
    assert generalized[0, 2] == pytest.approx(ft, rel=1e-12)
    assert generalized[1, 2] == pytest.approx(ft, rel=1e-12)
    assert generalized[0, 1] == pytest.approx(ft, rel=1e-12)
    assert generalized[1, 1] == pytest.approx(-ft, rel=1e-12)


def test_critical_load_contact_has_no_torque_below_f0():
    # §11 check 11: d = 5e-5 -> F_n = 0.5 < F0: not frictional, zero stretch, zero torque
    sim, model = contact_pair_sim(2.0 - 5e-5, friction=CriticalLoad(1.0), angle=-0.7)
    for _ in range(20):
        sim.step()
    assert sim.state.contacts.friction_state[0] == NOT_FRICTIONAL
    np.testing.assert_array_equal(sim.state.contacts.stretch, 0.0)
    np.testing.assert_array_equal(sim.evaluation().sources["contact"].force[:, 2], 0.0)


class ConstantForce(ForceModel):
    """Test model: a constant rate-independent force on each particle."""

    name = "push"

    def __init__(self, force):
        self.force = np.asarray(force, dtype=float)

    def contribute(self, evaluation):
        generalized = np.zeros((evaluation.state.n_particles, 3))
        generalized[:, :2] = self.force
        evaluation.add_source("push", Source(generalized, np.zeros((2, 2)), False))


def test_spring_relaxes_to_force_over_stiffness():
    # §11 check 10: two small spheres pushed together by F relax to d = F / (kn a_bar);
    # the relaxation is exponential with rate kn a_bar (1/a_i + 1/a_j) = 2e3, so after
    # t = 0.02 (40 relaxation times) the residual is e^-40 relative: below round-off
    push = 0.5
    state = make_state([[10.0, 10.0], [11.999, 10.0]], [1.0, 1.0])
    contact = LinearSpringContact(kn=1e3)
    sim = Simulation(
        state,
        [StokesDrag(), contact, ConstantForce([[push, 0.0], [-push, 0.0]])],
        RateControl(1e-9),
        step_rule=StepRule(fixed_dt=1e-5),
    )
    sim.run(time=0.02)
    overlap = 2.0 - sim.pairs.distance[0]
    assert overlap == pytest.approx(push / 1e3, rel=1e-9)


def test_dashpot_force_equals_resistance_product(rng):
    # §6.2: F^dash = -(block rows of i) . (U_i, W_i, U_j + LE jump, W_j), full velocities
    sim, model = contact_pair_sim(
        1.99, friction=CriticalLoad(1.0), dashpot=ContactDashpot(relaxation_time=1e-3), angle=0.4
    )
    motion = sim.motion()
    evaluation = sim.evaluation()
    coefficients = np.empty(N_PAIR_COEFFICIENTS)
    dashpot_coefficients(1.0, 1.0, 4 * 1e4 * 1e-3, np.log(1e3), coefficients)
    block = np.empty((6, 6))
    pairs = sim.pairs
    pair_resistance_block(coefficients, pairs.normal[0, 0], pairs.normal[0, 1], block)
    # equal small spheres: beta_n = kn tau_n (§6.2)
    assert coefficients[0] == pytest.approx(1e4 * 1e-3, rel=1e-14)
    rate = motion.shear_rate
    full = np.concatenate([motion.velocity[0], motion.velocity[1]])
    full += rate * np.array([0, 0, -0.5, pairs.separation[0, 1], 0, -0.5])
    expected = -(block @ full)[:2]
    spring = model.forces(evaluation).force_on_i[0]
    np.testing.assert_allclose(
        model.total_force_on_i(evaluation, motion)[0], spring + expected, rtol=1e-12
    )
    # and the velocities solve the force balance: drag + dashpot + springs = 0
    drag = np.array([1.0, 1.0, 4 / 3])
    residual = -drag * motion.velocity[0] + (-(block @ full))[:3]
    residual += evaluation.sources["contact"].force[0]
    np.testing.assert_allclose(residual, 0.0, atol=1e-10 * np.abs(spring).max())


def test_frictionless_scene_carries_no_tangential_state(rng):
    state = random_state(rng, n=100, area_fraction=0.75)
    sim = Simulation(
        state, [StokesDrag(), LinearSpringContact(kn=1e3)], RateControl(1.0), overlap_limit=10.0
    )
    sim.run(strain=0.01)
    assert sim.state.contacts.stretch is None
    assert len(sim.state.contacts) > 0
    assert sim.tangential_velocity() is None


def test_the_stresses_of_several_fields_are_those_of_one_pass_each_bit_for_bit():
    # the contact stress of all forcing sources in one pass over the contacts
    # (pair_block_stresses) must be, column by column, the stress of the per-field
    # kernel pair_block_forces (the same products in the same order), so that the
    # engine's trajectories do not change
    from models.contact_kernels import pair_block_forces, pair_block_stresses

    rng = np.random.default_rng(11)
    n, m, columns = 40, 90, 4
    i = rng.integers(0, n - 1, m)
    j = rng.integers(i + 1, n)
    separation = rng.normal(size=(m, 2))
    blocks = rng.normal(size=(m, 6, 6))
    velocities = rng.normal(size=(n, 3, columns))
    stresses = pair_block_stresses(i, j, separation, blocks, velocities)
    for s in range(columns):
        field = np.ascontiguousarray(velocities[:, :, s])
        expected = pair_block_forces(i, j, separation, blocks, field, 0.0, False, n)[2]
        assert np.array_equal(stresses[s], expected), s
    assert stresses.shape == (columns, 2, 2)
    assert not np.array_equal(stresses[0], stresses[1])
