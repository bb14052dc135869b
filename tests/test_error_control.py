"""The error-controlled step (PHYSICS.md §8.6): local error estimate, step update, resume.

Euler's local displacement error over a step is dt |dU| / 2, with dU the change of the
velocity over the step; the controller takes the next step as dt (tol / error)^(1/2)
(times a safety factor, within growth limits), so the global error of a relaxation
falls as the square root of the tolerance (first order in the step).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import clm_models, make_state

from framework.config import parse_scene
from framework.control import RateControl
from framework.errors import ConfigError
from framework.forces import Motion
from framework.integrators import (
    ERROR_SAFETY,
    MAX_GROWTH,
    MIN_SHRINK,
    Euler,
    LastStep,
    StepRule,
    displacement_error,
)
from framework.simulation import Simulation
from models.contact import LinearSpringContact
from models.stokes_drag import StokesDrag
from workflows.build import build_simulation


def motion(velocity, rate=0.0):
    zero = np.zeros((2, 2))
    return Motion(rate, np.array(velocity, dtype=float), {}, zero, zero)


def test_error_of_a_steady_motion_is_zero_and_of_a_change_half_dt_dU():
    radii = np.array([1.0, 1.4])
    last = LastStep(np.array([[0.3, 0.1, 0.0], [0.0, 0.0, 0.0]]), 0.5, 0.01)
    assert displacement_error(last, motion(last.velocity, 0.5), radii) == 0.0
    # particle 1 speeds up by (0.3, 0.4) and spins by 0.5 / 1.4: |dU| = 0.5, a dOmega = 0.5
    changed = motion([[0.3, 0.1, 0.0], [0.3, 0.4, 0.5 / 1.4]], 0.5)
    assert displacement_error(last, changed, radii) == pytest.approx(0.5 * 0.01 * math.sqrt(0.5))
    # a change of the shear rate alone: the affine motion over a contact, 2 a_max |d gd|
    rate_only = motion(last.velocity, 0.6)
    spin = 1.4 * 0.05  # the affine spin -gd/2 changes too
    assert displacement_error(last, rate_only, radii) == pytest.approx(
        0.5 * 0.01 * max(2 * 1.4 * 0.1, spin)
    )


def test_step_update_meets_the_tolerance_within_its_limits():
    rule = StepRule(disp_max=1e-3, error_tolerance=1e-4)
    # error four times the tolerance: half the step, times the safety factor
    assert rule.error_step(0.01, 4e-4, 0.0) == (pytest.approx(0.01 * ERROR_SAFETY * 0.5), "error")
    assert rule.error_step(0.01, 1e-12, 0.0) == (pytest.approx(MAX_GROWTH * 0.01), "error")
    assert rule.error_step(0.01, 0.0, 0.0) == (pytest.approx(MAX_GROWTH * 0.01), "error")
    assert rule.error_step(0.01, 1.0, 0.0) == (pytest.approx(MIN_SHRINK * 0.01), "error")
    # the strain per step stays below disp_max, and the clamps hold
    assert rule.error_step(0.01, 1e-12, 1.0) == (pytest.approx(1e-3), "strain")
    clamped = StepRule(disp_max=1e-3, error_tolerance=1e-4, dt_max=0.012)
    assert clamped.error_step(0.01, 1e-12, 0.0) == (pytest.approx(0.012), "dt_max")


KN = 1e4


def relaxation_error(tolerance):
    """Two small disks overlapping by 0.01 relax against drag (d' = -2 kn d) over t = 5e-4."""
    state = make_state([[10.0, 10.0], [11.99, 10.0]], [1.0, 1.0], 40.0, 40.0)
    sim = Simulation(
        state, [StokesDrag(), LinearSpringContact(kn=KN)], RateControl(1e-12),
        Euler("implicit"), StepRule(disp_max=1e-3, error_tolerance=tolerance),
    )  # fmt: skip
    summary = sim.run(time=5e-4)
    r = sim.state.positions[1] - sim.state.positions[0]
    overlap = 2.0 - math.hypot(*r)
    return abs(overlap - 0.01 * math.exp(-2 * KN * sim.state.time)), summary.steps


def test_global_error_falls_as_the_square_root_of_the_tolerance():
    errors, steps = zip(*(relaxation_error(t) for t in (1e-6, 1e-7, 1e-8)), strict=True)
    # local error ~ dt^2 = tol, global error ~ dt ~ tol^(1/2): a factor 10^(1/2) per decade
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 2.0) & (ratios < 5.0)), ratios
    assert steps[0] < steps[1] < steps[2]


SCENE = {
    "name": "controlled",
    "seed": 4,
    "particles": {"n": 30, "area_fraction": 0.78},
    "control": {"type": "stress", "stress": 5.0},
    "models": clm_models(kn=2000.0, lubricated=True),
    "integrator": {"springs": "implicit", "error_tolerance": 1e-4},
    "run": {"strain": 0.05},
    "observers": [{"type": "rheology", "every": 0.01}],
}


def test_only_euler_carries_a_last_step():
    from framework.integrators import PredictorCorrector

    assert PredictorCorrector().state_dict() == {}
    euler = Euler()
    assert euler.state_dict() == {}
    euler.last = LastStep(np.zeros((2, 3)), 0.1, 1e-3)
    saved = euler.state_dict()
    euler.load_state_dict({})
    assert euler.last is None
    euler.load_state_dict(saved)
    assert euler.last.dt == 1e-3 and euler.last.shear_rate == 0.1


def test_scene_keys_are_validated():
    assert build_simulation(parse_scene(SCENE)).step_rule.error_tolerance == 1e-4
    with pytest.raises(ConfigError, match="euler"):
        parse_scene(
            {**SCENE, "integrator": {"type": "predictor_corrector", "error_tolerance": 1e-4}}
        )
    with pytest.raises(ConfigError, match="fixed_dt"):
        parse_scene({**SCENE, "integrator": {"fixed_dt": 1e-3, "error_tolerance": 1e-4}})


@pytest.mark.parametrize("springs", ["explicit", "implicit"])
def test_resume_carries_the_last_step_and_is_bit_identical(springs):
    scene = parse_scene({**SCENE, "integrator": {"springs": springs, "error_tolerance": 1e-4}})
    reference = build_simulation(scene)
    reference.run(max_steps=40)
    first = build_simulation(scene)
    first.run(max_steps=25)
    saved = {k: np.array(v) for k, v in first.state_dict().items()}
    assert "integrator_last_velocity" in saved
    second = build_simulation(scene)
    second.load_state_dict(saved)
    second.run(max_steps=15)
    np.testing.assert_array_equal(second.state.positions, reference.state.positions)
    assert second.state.time == reference.state.time
