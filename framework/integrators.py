"""Time integration (PHYSICS.md §8): step-size rule, Euler and predictor–corrector.

An integrator moves the :class:`~framework.simulation.Simulation` by one step
using its services (``motion``, ``move``, ``refresh_geometry``); it holds no
physical state of its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from framework.errors import InstabilityError
from framework.state import ContactStore

if TYPE_CHECKING:
    from framework.simulation import Simulation


@dataclass(frozen=True)
class StepRule:
    """Adaptive step size from a maximum displacement per step (§8.3).

    ``dt = disp_max / max(v_max, s_max)`` with ``v_max`` the largest non-affine
    translational speed and ``s_max`` the largest contact sliding speed, then
    ``dt <= disp_max / |gd|`` (strain per step at most ``disp_max``), then the
    optional clamps. A ``fixed_dt`` bypasses the rule (for stability studies).

    Parameters
    ----------
    disp_max : float
        Largest displacement per step [a] (LF_DEM default 1e-3).
    dt_min, dt_max : float or None
        Optional clamps [1/gd0].
    fixed_dt : float or None
        Constant step [1/gd0] instead of the adaptive rule.
    """

    disp_max: float = 1e-3
    dt_min: float | None = None
    dt_max: float | None = None
    fixed_dt: float | None = None

    def __post_init__(self) -> None:
        if not self.disp_max > 0:
            raise ValueError(f"disp_max must be > 0, got {self.disp_max}")
        for name in ("dt_min", "dt_max", "fixed_dt"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"{name} must be > 0 when given, got {value}")
        if self.dt_min is not None and self.dt_max is not None and self.dt_min > self.dt_max:
            raise ValueError(f"dt_min ({self.dt_min}) must not exceed dt_max ({self.dt_max})")

    def step_size(self, max_speed: float, max_sliding_speed: float, shear_rate: float) -> float:
        """The step [1/gd0] for the given speeds [a gd0] and shear rate [gd0]."""
        if self.fixed_dt is not None:
            return self.fixed_dt
        speed = max(max_speed, max_sliding_speed, abs(shear_rate))
        if not speed > 0:
            raise InstabilityError(
                "nothing moves (zero velocities and zero shear rate): the step size is undefined"
            )
        dt = self.disp_max / speed
        if self.dt_min is not None:
            dt = max(dt, self.dt_min)
        if self.dt_max is not None:
            dt = min(dt, self.dt_max)
        return dt


def _limit(dt: float, shear_rate: float, strain_left: float, time_left: float) -> float:
    """Shorten ``dt`` so that the step ends exactly on the next strain or time target."""
    if shear_rate > 0 and math.isfinite(strain_left):
        dt = min(dt, strain_left / shear_rate)
    return min(dt, time_left)


class Integrator:
    """Base class: one step of the overdamped dynamics."""

    name = "integrator"

    def step(self, sim: Simulation, strain_left: float, time_left: float) -> float:
        """Advance ``sim`` by one step no longer than the targets allow; return dt."""
        raise NotImplementedError


class Euler(Integrator):
    """Forward Euler (LF_DEM integration_method 0, PHYSICS.md §8.1; loopdem default)."""

    name = "euler"

    def step(self, sim: Simulation, strain_left: float, time_left: float) -> float:
        """One Euler step: velocities at X(t), move, update pairs and contacts."""
        motion = sim.motion()
        sliding = sim.tangential_velocity()
        dt = sim.step_rule.step_size(
            sim.max_speed(motion), sim.max_sliding_speed(sliding), motion.shear_rate
        )
        dt = _limit(dt, motion.shear_rate, strain_left, time_left)
        sim.move(motion, dt)
        if sliding is not None:
            assert sim.state.contacts.stretch is not None
            sim.state.contacts.stretch += sliding * dt
        sim.refresh_geometry()
        return dt


class PredictorCorrector(Integrator):
    """Heun / mid-point predictor–corrector (LF_DEM integration_method 1, §8.2).

    ``X' = X + U(X) dt``; ``X(t+dt) = X + (U(X) + U(X')) dt / 2``; the stretch
    uses the averaged sliding velocity. Under stress control the box offset and
    the strain advance with the mean of the two shear rates, which is the value
    consistent with the particles' affine displacement (LF_DEM advances them with
    the predictor rate only and marks this mode experimental).
    """

    name = "predictor_corrector"

    def step(self, sim: Simulation, strain_left: float, time_left: float) -> float:
        """One predictor–corrector step (two velocity evaluations)."""
        state = sim.state
        first = sim.motion()
        first_sliding = sim.tangential_velocity()
        dt = sim.step_rule.step_size(
            sim.max_speed(first), sim.max_sliding_speed(first_sliding), first.shear_rate
        )
        dt = _limit(dt, first.shear_rate, strain_left, time_left)
        start_positions = state.positions.copy()
        start_angles = state.angles.copy()
        start_offset, start_time, start_strain = state.box.offset, state.time, state.strain
        start_contacts = state.contacts.copy()

        # predictor: Euler to X'
        unwrapped = sim.move(first, dt)
        if first_sliding is not None:
            assert state.contacts.stretch is not None
            state.contacts.stretch += first_sliding * dt
        sim.refresh_geometry()
        second = sim.motion()
        second_sliding = sim.tangential_velocity()

        # corrector from the start of the step with the mean velocity
        mean_rate = 0.5 * (first.shear_rate + second.shear_rate)
        first_total = first.velocity[:, :2].copy()
        first_total[:, 0] += first.shear_rate * start_positions[:, 1]
        second_total = second.velocity[:, :2].copy()
        second_total[:, 0] += second.shear_rate * unwrapped[:, 1]
        state.positions = start_positions + 0.5 * (first_total + second_total) * dt
        correction = 0.5 * (second.velocity[:, :2] - first.velocity[:, :2])
        sim.record_travel(
            float(np.sqrt(np.max(np.einsum("ij,ij->i", correction, correction)))) * dt,
            0.5 * (second.shear_rate - first.shear_rate) * dt,
        )
        state.box.offset = start_offset
        state.box.advance(mean_rate, dt)
        state.box.wrap(state.positions)
        spin = 0.5 * (first.velocity[:, 2] + second.velocity[:, 2]) - 0.5 * mean_rate
        state.angles = start_angles + spin * dt
        state.time = start_time + dt
        state.strain = start_strain + mean_rate * dt
        if first_sliding is not None and second_sliding is not None:
            state.contacts = _merge_stretch(
                start_contacts, 0.5 * dt * first_sliding, state.contacts, 0.5 * dt * second_sliding
            )
        else:
            state.contacts = start_contacts
        sim.refresh_geometry()
        return dt


def _merge_stretch(
    start: ContactStore,
    start_increment: np.ndarray,
    predicted: ContactStore,
    predicted_increment: np.ndarray,
) -> ContactStore:
    """Stretch at the start plus both half increments, over the union of contacts."""
    assert start.stretch is not None
    keys = np.union1d(start.keys, predicted.keys)
    stretch = np.zeros((len(keys), 2))
    friction_state = np.ones(len(keys), dtype=np.int8)
    at_start = np.searchsorted(keys, start.keys)
    stretch[at_start] = start.stretch + start_increment
    friction_state[at_start] = start.friction_state
    stretch[np.searchsorted(keys, predicted.keys)] += predicted_increment
    return ContactStore(keys, stretch, friction_state)
