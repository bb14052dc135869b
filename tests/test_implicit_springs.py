"""Implicit contact springs (linearised backward Euler, PHYSICS.md §6.6).

Checks: the exact discrete solution of one spring against drag, normal and
tangential, at steps far beyond the explicit limit (where the explicit scheme is
shown to blow up); the pair block against a finite-difference linearisation of the
explicit spring forces; first-order convergence to the continuous relaxation; a
packed frictional scene at ten times the explicit limit that stays finite and
bounded; stress-control closure with the implicit forces in the stress; the scene
key, and bit-identical resume of the planned step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import clm_models, make_state

from framework.config import load_scene, parse_scene
from framework.control import RateControl, StressControl
from framework.errors import ConfigError, InstabilityError
from framework.forces import Evaluation
from framework.integrators import Euler, StepRule
from framework.packing import random_packing
from framework.simulation import Simulation
from framework.state import STATIC, ContactStore
from framework.units import STRESS_TO_SIGMA0
from models.contact import LinearSpringContact
from models.contact_kernels import implicit_spring_blocks
from models.friction import Coulomb, CriticalLoad
from models.stokes_drag import StokesDrag
from workflows.build import build_simulation

KN = 1e4
#: a shear rate small enough not to disturb a two-disk relaxation (affine motion ~1e-12)
QUIET = RateControl(1e-12)


def two_disks(overlap, springs, dt, kn=KN, kt=0.0, friction=None, stretch=None):
    """Two small disks along x overlapping by ``overlap``, drag only, fixed dt."""
    state = make_state([[10.0, 10.0], [12.0 - overlap, 10.0]], [1.0, 1.0], 40.0, 40.0)
    if stretch is not None:  # a sticking contact with a tangential stretch along t = (0, 1)
        state.contacts = ContactStore(
            np.array([1]), np.array([[0.0, stretch]]), np.array([STATIC], dtype=np.int8)
        )
    contact = LinearSpringContact(kn=kn, kt=kt, friction=friction)
    return Simulation(state, [StokesDrag(), contact], QUIET, Euler(springs), StepRule(fixed_dt=dt))


def overlap_of(sim):
    r = sim.state.positions[1] - sim.state.positions[0]
    return 2.0 - math.hypot(*r)


@pytest.mark.parametrize("dt_over_limit", [0.01, 1.0, 10.0, 1e3])
def test_normal_spring_and_drag_give_the_exact_backward_euler_solution(dt_over_limit):
    # relative mobility 1/a_i + 1/a_j = 2 against the pair stiffness kn a_bar = kn:
    # d' = -2 kn d, so backward Euler gives d_{n+1} = d_n / (1 + 2 kn dt) for any dt
    # (the explicit limit is dt = 2 tau_n = 1 / kn)
    dt = dt_over_limit / KN
    sim = two_disks(0.01, "implicit", dt)
    overlaps = [overlap_of(sim)]
    for _ in range(3):
        sim.step()
        overlaps.append(overlap_of(sim))
    exact = 0.01 / (1.0 + 2.0 * KN * dt) ** np.arange(4)
    # the overlap is 2 - |x_j - x_i| with x ~ 12: round-off of a few 1e-15
    np.testing.assert_allclose(overlaps, exact, rtol=1e-9, atol=1e-14)


def test_the_explicit_scheme_overshoots_where_the_implicit_one_is_exact():
    # forward Euler at 10 x its limit: d_1 = d_0 (1 - 2 kn dt) = -19 d_0, the disks
    # fly apart instead of relaxing (in a packing this is the blow-up tested below)
    dt = 10.0 / KN
    sim = two_disks(0.01, "explicit", dt)
    sim.step()
    assert overlap_of(sim) == pytest.approx(0.01 * (1.0 - 2.0 * KN * dt), rel=1e-9)


@pytest.mark.parametrize("dt_over_limit", [0.01, 1.0, 10.0])
def test_sticking_tangential_spring_and_drag_relax_exactly(dt_over_limit):
    # Two small disks, drag only: a tangential force f t on i (-f t on j) with torques
    # a f on both gives the relative tangential surface velocity -f (1/a + 1/a + 3/(4a)
    # + 3/(4a)) = -3.5 f (mobility 3.5, PHYSICS.md §8.4), so zeta_{n+1} = zeta_n /
    # (1 + 3.5 kt dt). kn = 1 keeps the normal relaxation negligible over the steps;
    # Coulomb with a huge mu keeps the contact sticking; a stretch of 1e-6 makes the
    # rotation of the normal (neglected by the linearisation) O(1e-12).
    kt = KN
    dt = dt_over_limit / (3.5 * kt)
    sim = two_disks(0.1, "implicit", dt, kn=1.0, kt=kt, friction=Coulomb(1e9), stretch=1e-6)
    stretches = [sim.state.contacts.stretch[0, 1]]
    for _ in range(3):
        sim.step()
        assert sim.state.contacts.friction_state[0] == STATIC
        stretches.append(np.linalg.norm(sim.state.contacts.stretch[0]))
    ratios = np.array(stretches[1:]) / np.array(stretches[:-1])
    np.testing.assert_allclose(ratios, 1.0 / (1.0 + 3.5 * kt * dt), rtol=1e-5)


def test_pair_block_is_the_linearisation_of_the_spring_forces(rng):
    # Move the pair by eps * w (positions, angles) and increment the stretch by the
    # tangential surface velocity as the integrator does; the change of the explicit
    # spring force per eps must equal -B w (force = -B w, §6.6), to O(eps).
    radii = np.array([1.0, 1.4])
    normal = np.array([[0.6, 0.8]])
    kn, kt = 3.0, 2.0
    block = implicit_spring_blocks(
        np.array([0]), np.array([1]), normal, radii, kn, kt, np.array([True])
    )[0]
    np.testing.assert_allclose(block, block.T, atol=1e-15)
    assert np.linalg.eigvalsh(block).min() > -1e-12  # positive semi-definite
    assert np.linalg.matrix_rank(block, tol=1e-9) == 2  # one normal, one tangential mode
    sliding = implicit_spring_blocks(
        np.array([0]), np.array([1]), normal, radii, kn, kt, np.array([False])
    )[0]
    assert np.linalg.matrix_rank(sliding, tol=1e-9) == 1  # no tangential stiffness

    def spring_force(w, eps):
        n = normal[0]
        t = np.array([-n[1], n[0]])
        gap_vector = (2.4 - 0.02) * n + eps * (w[3:5] - w[0:2])
        distance = np.linalg.norm(gap_vector)
        n_new = gap_vector / distance
        overlap = 2.4 - distance
        u_t = (w[3:5] - w[0:2]) @ t - (radii[0] * w[2] + radii[1] * w[5])
        stretch = 0.003 * t + eps * u_t * t
        stretch = stretch - (stretch @ n_new) * n_new  # projection onto the new tangent
        a_bar = radii.mean()
        f_t = kt * a_bar * stretch
        force_i = -kn * a_bar * overlap * n_new + f_t
        torque = n_new[0] * f_t[1] - n_new[1] * f_t[0]
        return np.array([*force_i, radii[0] * torque, *(-force_i), radii[1] * torque])

    for _ in range(3):
        w = rng.normal(size=6)
        eps = 1e-7
        derivative = (spring_force(w, eps) - spring_force(w, -eps)) / (2 * eps)
        # the linearisation keeps n fixed; the rotation of n by the motion changes the
        # force at first order in eps only through the spring force present, which is
        # kn a_bar d = 0.072 and kt a_bar |zeta| = 0.0072 here, against B ~ kn, kt
        np.testing.assert_allclose(derivative, -block @ w, atol=0.25 * np.abs(w).max())


def test_pair_block_matches_the_derivative_without_preload(rng):
    # With no force in the spring at the start (overlap 0, stretch 0) the linearisation
    # is exact to first order: the finite difference equals -B w to round-off.
    radii = np.array([1.0, 1.4])
    normal = np.array([[-0.28, 0.96]])
    kn, kt = 5.0, 3.0
    block = implicit_spring_blocks(
        np.array([0]), np.array([1]), normal, radii, kn, kt, np.array([True])
    )[0]
    n = normal[0]
    t = np.array([-n[1], n[0]])
    a_bar = radii.mean()
    for _ in range(3):
        w = rng.normal(size=6)
        u_n = (w[3:5] - w[0:2]) @ n
        u_t = (w[3:5] - w[0:2]) @ t - (radii[0] * w[2] + radii[1] * w[5])
        # over dt the overlap grows by -u_n dt, the stretch by u_t dt (along t)
        f_i = kn * a_bar * u_n * n + kt * a_bar * u_t * t
        expected = np.array(
            [*f_i, radii[0] * kt * a_bar * u_t, *(-f_i), radii[1] * kt * a_bar * u_t]
        )
        np.testing.assert_allclose(-block @ w, expected, rtol=1e-12, atol=1e-12)


def test_affine_forcing_is_the_blocks_times_the_affine_velocity(rng):
    # the rank-one shortcut of add_implicit_springs against the general 6x6 product
    from models.contact_kernels import add_implicit_springs, pair_block_forces

    m, n = 7, 9
    i = rng.integers(0, n - 1, m)
    j = np.minimum(i + 1 + rng.integers(0, 3, m), n - 1)
    angle = rng.uniform(0, 2 * np.pi, m)
    normal = np.stack([np.cos(angle), np.sin(angle)], axis=1)
    radii = rng.choice([1.0, 1.4], n)
    separation = normal * (radii[i] + radii[j] - 0.01)[:, None]
    sticking = rng.random(m) < 0.5
    blocks = np.zeros((m, 6, 6))
    force, stress = add_implicit_springs(
        blocks, i, j, normal, separation, radii, 3.0, 2.0, sticking, n
    )
    expected_force, _, expected_stress = pair_block_forces(
        i, j, separation, blocks, np.zeros((n, 3)), 1.0, True, n
    )
    np.testing.assert_allclose(force, expected_force, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(stress, expected_stress, rtol=1e-12, atol=1e-14)


def test_two_relaxing_disks_converge_at_first_order():
    # continuous solution d(t) = d0 exp(-2 kn t); backward Euler's error is O(dt)
    total = 2.0 / KN
    errors = []
    for steps in (8, 16, 32, 64):
        sim = two_disks(0.01, "implicit", total / steps)
        for _ in range(steps):
            sim.step()
        errors.append(abs(overlap_of(sim) - 0.01 * math.exp(-2 * KN * total)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 1.0) < 0.15), orders


@pytest.fixture(scope="module")
def squeezed():
    """A random packing compressed by 0.5 %: its closest pairs start in contact."""
    packing = random_packing(60, 0.80, seed=3)
    return packing.positions * 0.995, packing.radii, packing.lx * 0.995, packing.ly * 0.995


def frictional(squeezed, springs, rule, control=None):
    positions, radii, lx, ly = squeezed
    contact = LinearSpringContact(kn=2000.0, kt=1000.0, friction=CriticalLoad(1.0))
    return Simulation(
        make_state(positions, radii, lx, ly), [StokesDrag(), contact],
        control or StressControl(5.0), Euler(springs), rule,
    )  # fmt: skip


def test_packed_scene_at_ten_times_the_explicit_limit_stays_finite_and_bounded(squeezed):
    # drag-only limits (PHYSICS.md §8.4): tau_n = 1 / (2 kn), tau_t = 1 / (3.5 kt)
    limit = 2 * min(1 / (2 * 2000.0), 1 / (3.5 * 1000.0))
    explicit = frictional(squeezed, "explicit", StepRule(fixed_dt=10 * limit))
    with pytest.raises(InstabilityError):
        explicit.run(max_steps=200)
    sim = frictional(squeezed, "implicit", StepRule(fixed_dt=10 * limit), RateControl(0.05))
    overlaps = []
    for _ in range(200):
        sim.step()
        overlaps.append(sim.max_overlap())
        assert np.all(np.isfinite(sim.state.positions))
    assert len(sim.state.contacts) > 0
    assert max(overlaps) < 0.03  # the seed's overlap target: bounded, no growth
    energy_early, energy_late = np.mean(overlaps[:50]), np.mean(overlaps[-50:])
    assert energy_late < 2 * energy_early


def test_stress_control_meets_the_imposed_stress_with_implicit_forces(squeezed):
    # the stress includes the end-of-step spring forces, so sigma_xy = sigma~ to round-off
    sim = frictional(squeezed, "implicit", StepRule(disp_max=1e-3))
    for _ in range(20):
        sim.step()
        motion = sim.motion()
        assert sim.spring_step > 0
        assert STRESS_TO_SIGMA0 * motion.total_stress[0, 1] == pytest.approx(5.0, rel=1e-10)
        assert "implicit_springs" in motion.stress


def test_clocks_stay_python_floats(squeezed):
    # implicit steps do not land on the samples exactly, so nothing snaps the clocks: they
    # must be plain floats by construction (Dask's event messages accept no numpy scalars)
    sim = frictional(squeezed, "implicit", StepRule(disp_max=1e-3))
    for _ in range(5):
        sim.step()
    snapshot = sim.snapshot()
    for value in (sim.state.strain, sim.state.time, snapshot.strain, snapshot.shear_rate):
        assert type(value) is float


def test_implicit_blocks_enter_the_matrix_only_with_a_step(squeezed):
    sim = frictional(squeezed, "implicit", StepRule(disp_max=1e-3))
    explicit = Evaluation(sim.state, sim.pairs, 0.0)
    for model in sim.models:
        model.contribute(explicit)
    assert not explicit.pair_blocks and "implicit_springs" not in explicit.sources
    implicit = Evaluation(sim.state, sim.pairs, 1e-3)
    for model in sim.models:
        model.contribute(implicit)
    assert len(implicit.pair_blocks) == 1 and "implicit_springs" in implicit.sources


def test_adaptive_implicit_step_is_set_by_the_rule_not_the_spring_limit(squeezed):
    # kn = 2000 limits explicit Euler to 2 tau ~ 5e-4; the implicit steps grow past it
    # once the packing has relaxed, and a step is redone when its velocities ask for less
    sim = frictional(squeezed, "implicit", StepRule(disp_max=1e-3), RateControl(0.05))
    dts = [sim.step() for _ in range(300)]
    limit = 2 * min(1 / (2 * 2000.0), 1 / (3.5 * 1000.0))
    assert max(dts) > 5 * limit
    assert max(dts) <= 1e-3 / 0.05 * (1 + 1e-12)  # strain per step <= disp_max
    counters = sim.integrator.counters
    assert counters.redone_for_speed + counters.redone_for_target < 0.2 * len(dts)


SCENE = {
    "name": "implicit",
    "seed": 4,
    "particles": {"n": 30, "area_fraction": 0.78},
    "control": {"type": "stress", "stress": 5.0},
    "models": clm_models(kn=2000.0, lubricated=True),
    "integrator": {"springs": "implicit"},
    "run": {"strain": 0.05},
    "observers": [{"type": "rheology", "every": 0.01}],
}


def test_scene_key_selects_the_scheme_and_refuses_the_predictor_corrector():
    sim = build_simulation(parse_scene(SCENE))
    assert sim.integrator.springs == "implicit"
    bad = {**SCENE, "integrator": {"type": "predictor_corrector", "springs": "implicit"}}
    with pytest.raises(ConfigError, match="springs: implicit"):
        parse_scene(bad)


def test_set_override_selects_implicit_springs():
    from pathlib import Path

    base = Path(__file__).parents[1] / "configs" / "quickstart.yaml"
    scene = load_scene(base, {"integrator.springs": "implicit"})
    assert scene.integrator.springs == "implicit"


def test_resume_with_the_planned_step_is_bit_identical():
    scene = parse_scene(SCENE)
    reference = build_simulation(scene)
    reference.run(max_steps=40)
    first = build_simulation(scene)
    first.run(max_steps=25)
    saved = {k: np.array(v) for k, v in first.state_dict().items()}
    assert float(saved["spring_step"]) > 0
    second = build_simulation(scene)
    second.load_state_dict(saved)
    second.run(max_steps=15)
    np.testing.assert_array_equal(second.state.positions, reference.state.positions)
    np.testing.assert_array_equal(second.state.contacts.stretch, reference.state.contacts.stretch)
