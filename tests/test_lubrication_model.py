"""Lubrication inside the engine: LF_DEM side by side, SPD system, dissipation (PHYSICS.md §4–5)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import make_state

from framework.box import LeesEdwardsBox
from framework.configuration_files import read_lfdem_configuration
from framework.control import RateControl, StressControl
from framework.packing import random_packing
from framework.simulation import Simulation
from framework.state import State
from models.contact import ContactDashpot, LinearSpringContact
from models.friction import CriticalLoad
from models.lubrication import Lubrication
from models.stokes_drag import StokesDrag
from observers.rheology import Rheology

REFERENCE = Path(__file__).parent / "data" / "lfdem_phi076"
LFDEM_DATA = REFERENCE / "data_D2N500VF0.76Bidi1.4_0.5Square_1__clm_kn3000_stress50cl_shear.dat"


def lfdem_simulation(rotation_stresslet="lfdem", observers=()):
    """The reference run's scene with LF_DEM's conventions (reference README)."""
    packing = read_lfdem_configuration(REFERENCE / "D2N500VF0.76Bidi1.4_0.5Square_1_.dat")
    state = State(
        packing.positions,
        np.zeros(len(packing.radii)),
        packing.radii,
        LeesEdwardsBox(packing.lx, packing.ly),
    )
    models = [
        StokesDrag(),
        Lubrication(regularization=1e-3, cutoff_gap=0.5, rotation_stresslet=rotation_stresslet),
        LinearSpringContact(
            kn=3000.0,
            kt=1500.0,
            friction=CriticalLoad(mu=1.0),
            dashpot=ContactDashpot(relaxation_time=-1.0),  # lubrication at contact
        ),
    ]
    return Simulation(state, models, StressControl(50.0), observers=observers)


def test_lfdem_strain_zero_row():
    # reference row at strain 0 (no contacts): rate, viscosity, N1/rate, N2/rate, particle
    # pressure, number of interactions, minimum gap; LF_DEM prints 6 significant digits, so
    # the tolerance is half a unit of the 6th digit (5e-6 relative)
    row = np.loadtxt(LFDEM_DATA)[0]
    scalars = lfdem_simulation().snapshot().scalars
    for key, column in [
        ("shear_rate", 2),
        ("eta_r", 3),
        ("N1_rate", 9),
        ("N2_rate", 10),
        ("pressure", 11),
        ("min_reduced_gap", 14),
    ]:
        assert scalars[key] == pytest.approx(row[column], rel=5e-6), key
    assert scalars["n_pairs"] == row[19]
    assert scalars["eta_r"] == pytest.approx(35.6843, abs=5e-5)


def test_lfdem_first_hundredths_of_strain():
    # the trajectory is deterministic: viscosity, minimum gap, Z and Z_f follow LF_DEM's rows
    # at strains 0.01 .. 0.05 to its printed digits (5e-6 relative on eta, Z and Z_f are
    # multiples of 2/500 and must be equal); contacts first appear at 0.03
    rheology = Rheology(every=0.01)
    sim = lfdem_simulation(observers=[rheology])
    sim.run(strain=0.05)
    ours = rheology.columns()
    reference = np.loadtxt(LFDEM_DATA)[1:6]
    np.testing.assert_allclose(ours["strain"], reference[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours["eta_r"], reference[:, 3], rtol=1e-5)
    np.testing.assert_allclose(ours["min_reduced_gap"], reference[:, 14], rtol=2e-4, atol=2e-9)
    np.testing.assert_array_equal(ours["Z"], reference[:, 17])
    np.testing.assert_array_equal(ours["Z_mu"], reference[:, 18])
    assert ours["Z"][-1] > 0
    # the same step rule: LF_DEM's steps per output interval are (time span) / (mean dt)
    # of its rows (21, 25, 30, 36, 41: 153 steps to strain 0.05), loopdem's its step count
    rows = np.loadtxt(LFDEM_DATA)[:6]
    lfdem_steps = np.rint(np.diff(rows[:, 0]) / rows[1:, 22])
    np.testing.assert_array_equal(np.diff(np.concatenate([[0], ours["step"]])), lfdem_steps)


def test_default_rotation_stresslet_changes_the_viscosity_slightly():
    # Jeffrey's YH against LF_DEM's YM (§4.4): a 0.03 % change of eta_r at strain 0
    lfdem = lfdem_simulation("lfdem").snapshot().scalars["eta_r"]
    jeffrey = lfdem_simulation("jeffrey").snapshot().scalars["eta_r"]
    assert jeffrey == pytest.approx(35.6957, abs=5e-4)
    assert 1e-4 < abs(jeffrey - lfdem) / lfdem < 1e-3


def lubricated_sim(n, area_fraction, seed, control, contacts=True, rotation="jeffrey"):
    packing = random_packing(n, area_fraction, seed=seed)
    state = make_state(packing.positions, packing.radii, packing.lx, packing.ly)
    models = [StokesDrag(), Lubrication(rotation_stresslet=rotation)]
    if contacts:
        models.append(
            LinearSpringContact(
                kn=1e3, kt=5e2, friction=CriticalLoad(1.0), dashpot=ContactDashpot(1e-3)
            )
        )
    return Simulation(state, models, control)


def assemble_dense(sim):
    evaluation = sim.evaluation()
    dense = np.diag(evaluation.drag.ravel())
    for index, blocks in zip(evaluation.pair_index, evaluation.pair_blocks, strict=True):
        for row, block in zip(index, blocks, strict=True):
            dofs = np.r_[3 * sim.pairs.i[row] : 3 * sim.pairs.i[row] + 3,
                         3 * sim.pairs.j[row] : 3 * sim.pairs.j[row] + 3]  # fmt: skip
            dense[np.ix_(dofs, dofs)] += block
    return dense


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_resistance_matrix_is_spd_and_sparse_solve_is_exact(seed):
    # §11 check 4 at the system level: R_FU symmetric positive definite (Cholesky succeeds,
    # smallest eigenvalue > 0); the sparse solve equals the dense one to 1e-10 relative
    sim = lubricated_sim(50, 0.78, seed, StressControl(5.0))
    sim.run(strain=0.02)
    dense = assemble_dense(sim)
    np.testing.assert_array_equal(dense, dense.T)
    np.linalg.cholesky(dense)
    assert np.linalg.eigvalsh(dense).min() > 0
    evaluation = sim.evaluation()
    n = sim.state.n_particles
    rhs = np.stack([s.force for s in evaluation.sources.values()], axis=-1)
    sparse = sim.solver.solve(
        evaluation.drag, evaluation.pair_index, evaluation.pair_blocks, sim.pairs.i,
        sim.pairs.j, rhs,
    )  # fmt: skip
    exact = np.linalg.solve(dense, rhs.reshape(3 * n, -1))
    np.testing.assert_allclose(
        sparse.reshape(3 * n, -1), exact, rtol=1e-10, atol=1e-10 * abs(exact).max()
    )


@pytest.mark.parametrize("seed", [4, 5, 6])
def test_dissipation_equals_stress_power(seed):
    # energy balance under rate control, lubrication only (no contacts): the dissipation
    # [V; -E]^T G [V; -E] of the grand resistance matrix equals the particle stress power
    # sigma_p : E V = sigma_p,xy gd V and is positive; exact with Jeffrey's reciprocal
    # coefficients (round-off), and it is what ties R_SU to R_FE
    rate = 0.8
    sim = lubricated_sim(60, 0.8, seed, RateControl(rate), contacts=False)
    motion, evaluation = sim.motion(), sim.evaluation()
    v = motion.velocity.ravel()
    dense = assemble_dense(sim)
    strain_force = rate * evaluation.sources["lubrication"].force.ravel()
    strain_stress = rate**2 * evaluation.sources["lubrication"].direct_stress
    # E : S^ME(E) summed = gd * (S^ME per unit rate)_xy * gd  (E_xy = E_yx = gd / 2)
    dissipation = v @ dense @ v - 2 * v @ strain_force + strain_stress[0, 1]
    particle_stress = motion.stress["lubrication"][0, 1] * sim.stress_volume
    assert dissipation > 0
    assert particle_stress * rate == pytest.approx(dissipation, rel=1e-10)


def test_stress_control_with_lubrication_every_step():
    sim = lubricated_sim(80, 0.78, 7, StressControl(3.0))
    for _ in range(60):
        assert 6 * math.pi * sim.motion().total_stress[0, 1] == pytest.approx(3.0, rel=1e-10)
        sim.step()
    parts = sum(sim.motion().stress.values())
    np.testing.assert_allclose(parts, sim.motion().total_stress, rtol=1e-10, atol=1e-14)
    assert {"solvent", "lubrication", "contact", "dashpot"} <= set(sim.motion().stress)


@pytest.mark.parametrize("rotation", ["jeffrey", "lfdem"])
def test_stresses_of_several_fields_from_the_per_particle_weights(rotation, rng):
    # the stresses of S velocity fields from the weights accumulated with the blocks equal
    # the plain sum over the pairs of the pair kernel (the engine's arithmetic before the
    # weights) to round-off: 1e-13 of the sum of the pairs' magnitudes; each column is
    # the stress of that field alone
    from models.lubrication_kernels import rotation_stresslet_flag, velocity_stresslets

    sim = lubricated_sim(60, 0.78, 7, StressControl(50.0), rotation=rotation)
    sim.run(strain=0.08)  # ~30 contacts with dashpots
    evaluation = sim.evaluation()
    lubrication, contact = sim.models[1], sim.models[2]
    fields = rng.normal(size=(60, 3, 4))
    together = lubrication.induced_stresses(evaluation, fields)
    assert together.shape == (4, 2, 2)
    products = evaluation.products["lubrication"]
    pairs, index = sim.pairs, products.pair_index
    assert len(index) > 50
    out = np.empty((2, 3))
    flag = rotation_stresslet_flag(rotation)
    for column in range(4):
        alone = lubrication.induced_stress(evaluation, fields[:, :, column])
        np.testing.assert_allclose(together[column], alone, rtol=1e-14, atol=1e-14)
        by_hand, magnitude = np.zeros((2, 2)), 0.0
        for c, row in enumerate(index):
            n_x, n_y = pairs.normal[row]
            velocity_stresslets(products.coefficients[c], n_x, n_y, fields[pairs.i[row], :, column],
                                fields[pairs.j[row], :, column], flag, out)  # fmt: skip
            by_hand[0, 0] += out[0, 0] + out[1, 0]
            by_hand[0, 1] += out[0, 1] + out[1, 1]
            by_hand[1, 1] += out[0, 2] + out[1, 2]
            magnitude += np.abs(out).sum()
        by_hand[1, 0] = by_hand[0, 1]
        np.testing.assert_allclose(alone, by_hand, rtol=0, atol=1e-13 * magnitude)
        assert np.abs(by_hand).max() > 1e-3 * magnitude  # not a sum that cancels to nothing
    # the base class does the same column by column for models without their own method
    assert len(sim.state.contacts) > 0
    by_contacts = contact.induced_stresses(evaluation, fields)
    for column in range(4):
        alone = contact.induced_stress(evaluation, fields[:, :, column])
        assert np.abs(alone).max() > 0
        np.testing.assert_array_equal(by_contacts[column], alone)
