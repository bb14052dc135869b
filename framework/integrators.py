"""Time integration (PHYSICS.md §8): step-size rule, Euler and predictor–corrector.

An integrator moves a simulation by one step using its services
(:class:`Steppable`: ``motion``, ``move``, ``refresh_geometry``, ...); it holds
no physical state of its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from time import perf_counter
from typing import Literal, Protocol

import numpy as np

from framework.errors import InstabilityError
from framework.forces import ContactModel, Motion
from framework.neighbours import Pairs
from framework.state import NOT_FRICTIONAL, SLIDING, STATIC, ContactStore, State
from framework.step_bounds import pair_rates, relative_step
from framework.timing import Timers

StepRuleKind = Literal["displacement", "relative"]


@dataclass(frozen=True)
class StepRule:
    """Adaptive step size: the displacement rule (§8.3) or the relative rule (§8.7).

    ``displacement`` (the default): ``dt = disp_max / max(v_max, s_max)`` with
    ``v_max`` the largest non-affine translational speed and ``s_max`` the largest
    contact sliding speed, then ``dt <= disp_max / |gd|`` (strain per step at most
    ``disp_max``). ``relative``: the shortest of the per-pair bounds of
    :mod:`framework.step_bounds`, all scaled by ``tolerance``. Then the optional
    clamps. A ``fixed_dt`` bypasses the rule (for stability studies).

    Parameters
    ----------
    disp_max : float
        Largest displacement per step [a] (LF_DEM default 1e-3; displacement rule).
    dt_min, dt_max : float or None
        Optional clamps [1/gd0].
    fixed_dt : float or None
        Constant step [1/gd0] instead of the adaptive rule.
    error_tolerance : float or None
        Error-controlled step (PHYSICS.md §8.6, Euler only): the largest local
        displacement error per step [a] instead of the largest displacement; the
        first step still follows ``disp_max``, which also keeps bounding the strain
        per step. With ``kind = "relative"`` the step is the shorter of the
        error-controlled step and the relative rule's.
    kind : {"displacement", "relative"}
        Which rule sets the step.
    tolerance : float
        The relative rule's tolerance, in (0, 1].
    gap_floor : float
        The relative rule's gap floor ``delta`` [reduced gap]: the scene's lubrication
        regularisation.
    reversal_floor : float or None
        The slip-reversal bound (PHYSICS.md §8.9), after either rule: a sliding contact
        whose slip opposes its stretch may at most undo ``max(|zeta|, reversal_floor)``
        of it in one step [a]; None (the default): no such bound.
    """

    disp_max: float = 1e-3
    dt_min: float | None = None
    dt_max: float | None = None
    fixed_dt: float | None = None
    error_tolerance: float | None = None
    kind: StepRuleKind = "displacement"
    tolerance: float = 0.1
    gap_floor: float = 1e-3
    reversal_floor: float | None = None

    def __post_init__(self) -> None:
        if not self.disp_max > 0:
            raise ValueError(f"disp_max must be > 0, got {self.disp_max}")
        for name in ("dt_min", "dt_max", "fixed_dt", "error_tolerance", "reversal_floor"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"{name} must be > 0 when given, got {value}")
        if self.dt_min is not None and self.dt_max is not None and self.dt_min > self.dt_max:
            raise ValueError(f"dt_min ({self.dt_min}) must not exceed dt_max ({self.dt_max})")
        if self.kind not in ("displacement", "relative"):
            raise ValueError(f"step rule must be 'displacement' or 'relative', got {self.kind!r}")
        if not 0 < self.tolerance <= 1:
            raise ValueError(
                f"the relative rule's tolerance must be in (0, 1], got {self.tolerance}"
            )
        if not self.gap_floor > 0:
            raise ValueError(f"gap_floor must be > 0, got {self.gap_floor}")
        if self.reversal_floor is not None and self.fixed_dt is not None:
            raise ValueError("fixed_dt excludes reversal_floor (a fixed step has no bounds)")

    def step_size(
        self, max_speed: float, max_sliding_speed: float, shear_rate: float
    ) -> tuple[float, str]:
        """The displacement rule's step [1/gd0] for the given speeds [a gd0] and shear rate [gd0].

        Returns the step and what set it: ``"speed"``, ``"sliding"``, ``"strain"``,
        ``"fixed"``, or a clamp (``"dt_min"``, ``"dt_max"``).
        """
        if self.fixed_dt is not None:
            return self.fixed_dt, "fixed"
        speeds = {"speed": max_speed, "sliding": max_sliding_speed, "strain": abs(shear_rate)}
        bound = max(speeds, key=speeds.__getitem__)
        if not speeds[bound] > 0:
            raise InstabilityError(
                "nothing moves (zero velocities and zero shear rate): the step size is undefined"
            )
        return self.clamp(self.disp_max / speeds[bound], bound)

    def error_step(self, previous_dt: float, error: float, shear_rate: float) -> tuple[float, str]:
        """The step [1/gd0] after one of ``previous_dt`` whose local error was ``error`` [a].

        Euler's local error grows as dt^2, so the step that meets the tolerance is
        ``previous_dt (tolerance / error)^(1/2)``, taken with the safety factor
        :data:`ERROR_SAFETY` and within the growth and shrink limits
        :data:`MAX_GROWTH`, :data:`MIN_SHRINK` (PHYSICS.md §8.6); then the strain per
        step is bounded by ``disp_max`` and the clamps apply. Returns the step and
        what set it (``"error"``, ``"strain"`` or a clamp).
        """
        if self.fixed_dt is not None:
            return self.fixed_dt, "fixed"
        assert self.error_tolerance is not None
        if error > 0:
            factor = ERROR_SAFETY * math.sqrt(self.error_tolerance / error)
            factor = min(MAX_GROWTH, max(MIN_SHRINK, factor))
        else:
            factor = MAX_GROWTH
        dt, bound = previous_dt * factor, "error"
        if shear_rate != 0 and self.disp_max / abs(shear_rate) < dt:
            dt, bound = self.disp_max / abs(shear_rate), "strain"
        return self.clamp(dt, bound)

    def clamp(self, dt: float, bound: str) -> tuple[float, str]:
        """``dt`` [1/gd0] within ``dt_min``, ``dt_max``, and what sets it then."""
        if self.dt_min is not None and dt < self.dt_min:
            return self.dt_min, "dt_min"
        if self.dt_max is not None and dt > self.dt_max:
            return self.dt_max, "dt_max"
        return dt, bound


class Steppable(Protocol):
    """The services of the simulation an integrator moves (``framework.simulation.Simulation``).

    Attributes
    ----------
    state : State
        The state, changed in place by ``move`` and the stretch updates.
    step_rule : StepRule
        The adaptive step parameters.
    spring_step : float
        Step [1/gd0] the springs of the next motion are integrated over (0: explicit).
    contact_model : ContactModel or None
        The scene's contact model.
    timers : Timers
        Seconds per section of the step (the relative rule adds ``step_rule``).
    """

    state: State
    step_rule: StepRule
    spring_step: float
    contact_model: ContactModel | None
    timers: Timers

    def motion(self) -> Motion:
        """Velocities and stresses at the current configuration."""
        ...

    def tangential_velocity(self) -> np.ndarray | None:
        """Contact sliding velocities at the current motion (None without friction)."""
        ...

    def move(self, motion: Motion, dt: float) -> np.ndarray:
        """Advance clocks, box and particles by ``dt``; the positions before wrapping."""
        ...

    def refresh_geometry(self) -> None:
        """Find the pairs at the current positions and update the contacts."""
        ...

    def set_spring_step(self, dt: float) -> None:
        """Integrate the springs of the next motion implicitly over ``dt`` (0: explicit)."""
        ...

    def record_travel(self, max_nonaffine_displacement: float, strain_change: float) -> None:
        """Tell the neighbour list how far particles moved."""
        ...

    @property
    def pairs(self) -> Pairs:
        """The pair table of the current configuration."""
        ...

    def neighbour_reach(self) -> tuple[float, float]:
        """The neighbour list's skin distance [a] and the reach of its strain term [a]."""
        ...

    def spring_force_rates(
        self, gap_rate: np.ndarray, sliding: np.ndarray | None
    ) -> np.ndarray | None:
        """Per contact, its spring forces' rates relative to the force it carries [gd0]."""
        ...


def max_sliding_speed(sliding: np.ndarray | None) -> float:
    """Largest contact sliding speed [a gd0] (0 without contacts)."""
    if sliding is None or len(sliding) == 0:
        return 0.0
    return float(np.sqrt(np.max(np.einsum("ij,ij->i", sliding, sliding))))


def reversal_rate(contacts: ContactStore, sliding: np.ndarray | None, floor: float) -> float:
    """The inverse of the longest step [gd0] the slip-reversal bound allows (PHYSICS.md §8.9).

    A sliding contact carries its Coulomb bound along its stretch ``zeta``, fixed over the
    step. When its slip ``u_t`` opposes ``zeta``, one step longer than
    ``|zeta| / s`` (``s = -u_t . zeta / |zeta|``, the rate at which the slip undoes the
    stretch) carries the stretch through the sticking range to the bound on the other
    side: the force flips sign without the contact sticking in between, and it can
    flip back at the next step, a period-2 swing of an explicit term. The rate is the
    largest ``s / max(|zeta|, floor)``; 0 when no sliding contact reverses.

    Parameters
    ----------
    contacts : ContactStore
        The contacts at the start of the step (stretches [a], friction states).
    sliding : (M, 2) float or None
        Their sliding velocities ``u_t`` [a gd0] (None without friction).
    floor : float
        The smallest stretch the bound divides by [a].

    Examples
    --------
    >>> import numpy as np
    >>> from framework.state import SLIDING, ContactStore
    >>> store = ContactStore(np.array([1]), np.array([[2e-4, 0.0]]),
    ...                      np.array([SLIDING], dtype=np.int8))
    >>> reversal_rate(store, np.array([[-0.5, 0.1]]), 1e-5)  # 0.5 / 2e-4
    2500.0
    """
    if sliding is None or contacts.stretch is None or len(sliding) == 0:
        return 0.0
    slides = contacts.friction_state == SLIDING
    stretch, slip = contacts.stretch[slides], sliding[slides]
    length = np.sqrt(np.einsum("ij,ij->i", stretch, stretch))
    undoing = -np.einsum("ij,ij->i", slip, stretch) / np.where(length > 0, length, 1.0)
    reversing = undoing > 0
    if not reversing.any():
        return 0.0
    return float(np.max(undoing[reversing] / np.maximum(length[reversing], floor)))


def _reversal_limited(
    sim: Steppable, sliding: np.ndarray | None, wanted: tuple[float, str]
) -> tuple[float, str]:
    """``wanted`` (step [1/gd0], bound) shortened by the slip-reversal bound, when it is on."""
    rule = sim.step_rule
    if rule.reversal_floor is None:
        return wanted
    rate = reversal_rate(sim.state.contacts, sliding, rule.reversal_floor)
    if rate * wanted[0] <= 1.0:
        return wanted
    return rule.clamp(1.0 / rate, "reversal")


def _limit(dt: float, shear_rate: float, strain_left: float, time_left: float) -> float:
    """Shorten ``dt`` so that the step ends exactly on the next strain or time target."""
    if shear_rate > 0 and math.isfinite(strain_left):
        dt = min(dt, strain_left / shear_rate)
    return min(dt, time_left)


SpringScheme = Literal["explicit", "implicit"]

#: implicit springs: a step is redone when its velocities ask for a step more than
#: this factor smaller than the one it was solved with (PHYSICS.md §6.6)
REDO_RATIO = 1.5
#: implicit springs: at most this many redos per step (the last solve is then taken)
MAX_REDOS = 4
#: the step grows at most by this factor per step (implicit plan, error control)
MAX_GROWTH = 2.0
#: error control: the step shrinks at most by this factor per step
MIN_SHRINK = 0.2
#: error control: the step aims at this fraction of the tolerated error (squared)
ERROR_SAFETY = 0.9
#: implicit springs: the step never exceeds this over kn [1/gd0]: the spring blocks
#: dt kn a_bar then stay within ~1e6 of the drag diagonal, where the Cholesky pivots
#: are accurate. A state that stops flowing (shear jamming) would otherwise let the
#: step double without bound; the jam test (framework.jamming) ends such a run.
MAX_STIFFNESS_STEP = 1e6


@dataclass
class StepCounters:
    """What set the steps, and how often the contact network and the rate flipped.

    Attributes
    ----------
    redone_for_speed : int
        Implicit springs: redos because the solved velocities asked for a step more
        than :data:`REDO_RATIO` times smaller.
    redone_for_target : int
        Implicit springs: redos to shorten a step that would have passed the next
        sample's strain.
    set_by : dict[str, int]
        Steps taken, by the bound that set each: the rule's (``speed``, ``sliding``,
        ``strain``; ``error``; the relative rule's :data:`framework.step_bounds.BOUNDS`;
        ``reversal``, the slip-reversal bound),
        a clamp (``dt_min``, ``dt_max``, ``fixed``), ``target`` (shortened to land on
        a sample or the end), and with implicit springs ``growth`` (at most
        :data:`MAX_GROWTH` times the last step) and ``stiffness`` (the cap
        :data:`MAX_STIFFNESS_STEP` / kn).
    stick_slip_flips : int
        Contacts kept over a step whose Coulomb state changed (sticking <-> sliding).
    critical_load_flips : int
        Contacts kept over a step that crossed the critical load (frictionless <->
        frictional).
    rate_sign_changes : int
        Steps whose shear rate had the opposite sign of the last step's.
    """

    redone_for_speed: int = 0
    redone_for_target: int = 0
    set_by: dict[str, int] = field(default_factory=dict)
    stick_slip_flips: int = 0
    critical_load_flips: int = 0
    rate_sign_changes: int = 0

    def count_step(self, bound: str) -> None:
        """One step taken, set by ``bound``."""
        self.set_by[bound] = self.set_by.get(bound, 0) + 1

    def count_flips(self, before: ContactStore, after: ContactStore) -> None:
        """Count the friction-state changes of the contacts kept from ``before`` to ``after``."""
        _, old, new = np.intersect1d(
            before.keys, after.keys, assume_unique=True, return_indices=True
        )
        was, now = before.friction_state[old], after.friction_state[new]
        frictional_before, frictional_after = was != NOT_FRICTIONAL, now != NOT_FRICTIONAL
        self.critical_load_flips += int(np.count_nonzero(frictional_before != frictional_after))
        self.stick_slip_flips += int(
            np.count_nonzero(frictional_before & frictional_after & (was != now))
        )

    def as_dict(self) -> dict[str, int]:
        """Flat counters (``set_by_<bound>`` for each bound seen), for tables and manifests."""
        flat = {
            "redone_for_speed": self.redone_for_speed,
            "redone_for_target": self.redone_for_target,
            "stick_slip_flips": self.stick_slip_flips,
            "critical_load_flips": self.critical_load_flips,
            "rate_sign_changes": self.rate_sign_changes,
        }
        flat.update({f"set_by_{bound}": n for bound, n in sorted(self.set_by.items())})
        return flat


@dataclass(frozen=True)
class LastStep:
    """What the error control keeps of the last step.

    Attributes
    ----------
    velocity : (N, 3) float
        Non-affine velocities it moved with [a gd0, gd0].
    shear_rate : float
        Its shear rate [gd0].
    dt : float
        Its size [1/gd0].
    """

    velocity: np.ndarray
    shear_rate: float
    dt: float


def displacement_error(last: LastStep, motion: Motion, radii: np.ndarray) -> float:
    """Local displacement error of the last Euler step [a] (PHYSICS.md §8.6).

    Euler moves with the velocity at the start of the step; the velocity at its end
    differs by ``dU``, so the step misplaced a particle by about ``dt |dU| / 2``. The
    largest over particles of the translation and the surface rotation ``a dOmega``,
    and of the affine motion over a contact distance, ``2 a_max |d gd|``.

    Parameters
    ----------
    last : LastStep
        The step taken.
    motion : Motion
        The velocities at its end.
    radii : (N,) float
        Radii [a].
    """
    change = motion.velocity - last.velocity
    rate_change = motion.shear_rate - last.shear_rate
    spin = radii * (change[:, 2] - 0.5 * rate_change)
    particle = np.einsum("ij,ij->i", change[:, :2], change[:, :2]) + spin**2
    largest = max(float(np.sqrt(particle.max())), 2.0 * float(radii.max()) * abs(rate_change))
    return 0.5 * last.dt * largest


class Integrator:
    """Base class: one step of the overdamped dynamics.

    Attributes
    ----------
    counters : StepCounters
        What set the steps taken so far (and, for Euler, the flips and redos).
    """

    name = "integrator"
    #: how the contact springs are integrated (PHYSICS.md §6.6)
    springs: SpringScheme = "explicit"

    def __init__(self) -> None:
        self.counters = StepCounters()

    def step(self, sim: Steppable, strain_left: float, time_left: float) -> float:
        """Advance ``sim`` by one step no longer than the targets allow; return dt."""
        raise NotImplementedError

    def state_dict(self) -> dict[str, np.ndarray]:
        """What the integrator carries from step to step (for checkpoints); {} if nothing."""
        return {}

    def load_state_dict(self, saved: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict` output."""


class Euler(Integrator):
    """Forward Euler (LF_DEM integration_method 0, PHYSICS.md §8.1; loopdem default).

    Parameters
    ----------
    springs : {"explicit", "implicit"}
        ``"explicit"``: the springs act with their force at the start of the step
        (stable below twice the stiffest contact relaxation time, §8.4).
        ``"implicit"``: linearised backward Euler in the springs (§6.6): the step
        size is planned from the previous step's velocities and enters R_FU, so
        only the step rule sets it. :attr:`counters` records the redone solves.

    Notes
    -----
    With ``StepRule(error_tolerance=...)`` the step is error-controlled (§8.6):
    :attr:`last` keeps the velocities of the last step, whose change over the step
    estimates its local error; it is part of the simulation's checkpoint.
    """

    name = "euler"

    def __init__(self, springs: SpringScheme = "explicit") -> None:
        if springs not in ("explicit", "implicit"):
            raise ValueError(f"springs must be 'explicit' or 'implicit', got {springs!r}")
        super().__init__()
        self.springs = springs
        #: velocities and step of the last step (error control, §8.6)
        self.last: LastStep | None = None
        #: implicit springs: what set the planned step ("resumed": a checkpoint's plan)
        self._planned_by = "resumed"

    def step(self, sim: Steppable, strain_left: float, time_left: float) -> float:
        """One Euler step: velocities at X(t), move, update pairs and contacts."""
        if self.springs == "implicit":
            return self._implicit_step(sim, strain_left, time_left)
        motion = sim.motion()
        sliding = sim.tangential_velocity()
        wanted, bound = self._wanted(sim, motion, sliding, sliding)
        dt = _limit(wanted, motion.shear_rate, strain_left, time_left)
        self._advance(sim, motion, sliding, dt, bound if dt == wanted else "target")
        return dt

    def _wanted(
        self,
        sim: Steppable,
        motion: Motion,
        bounding: np.ndarray | None,
        sliding: np.ndarray | None,
    ) -> tuple[float, str]:
        """The step the rule asks for, and its bound: from the last step's error, or the rule.

        ``bounding`` are the sliding velocities the rule bounds the step by, ``sliding``
        all of them (for the slip-reversal bound).
        """
        rule = sim.step_rule
        if rule.error_tolerance is None or self.last is None:
            wanted = _wanted_step(sim, motion, bounding)
        else:
            error = displacement_error(self.last, motion, sim.state.radii)
            wanted = rule.error_step(self.last.dt, error, motion.shear_rate)
            if rule.kind == "relative":
                wanted = min(wanted, _wanted_step(sim, motion, bounding))
        return _reversal_limited(sim, sliding, wanted)

    def _advance(
        self,
        sim: Steppable,
        motion: Motion,
        sliding: np.ndarray | None,
        dt: float,
        bound: str,
    ) -> None:
        """Move by ``dt`` with ``motion``, grow the stretches, find the new contacts, count."""
        before = sim.state.contacts
        sim.move(motion, dt)
        if sliding is not None:
            assert sim.state.contacts.stretch is not None
            sim.state.contacts.stretch += sliding * dt
        sim.refresh_geometry()
        counters = self.counters
        counters.count_step(bound)
        counters.count_flips(before, sim.state.contacts)
        if self.last is not None and self.last.shear_rate * motion.shear_rate < 0:
            counters.rate_sign_changes += 1
        self.last = LastStep(motion.velocity, motion.shear_rate, dt)

    def state_dict(self) -> dict[str, np.ndarray]:
        """The last step's velocities and size (what the error control continues from)."""
        if self.last is None:
            return {}
        return {
            "last_velocity": self.last.velocity,
            "last_step": np.array([self.last.shear_rate, self.last.dt]),
        }

    def load_state_dict(self, saved: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict` output (an empty one clears the record)."""
        if "last_velocity" not in saved:
            self.last = None
            return
        shear_rate, dt = (float(v) for v in saved["last_step"])
        self.last = LastStep(np.array(saved["last_velocity"]), shear_rate, dt)

    def _implicit_step(self, sim: Steppable, strain_left: float, time_left: float) -> float:
        """One step with implicit springs at a planned dt, redone when the plan was off."""
        if sim.spring_step == 0.0:  # nothing planned yet (first step): explicit velocities
            first_sliding = sim.tangential_velocity()
            first = self._wanted(sim, sim.motion(), first_sliding, first_sliding)
            sim.set_spring_step(self._plan(first, (_spring_step_cap(sim), "stiffness")))
        full = sim.spring_step  # the step before it is shortened to land on a target
        dt = min(full, time_left)
        bound = self._planned_by if dt == full else "target"
        for attempt in range(MAX_REDOS + 1):
            sim.set_spring_step(dt)
            motion = sim.motion()
            sliding = sim.tangential_velocity()
            wanted, wanted_by = self._wanted(sim, motion, _sticking(sim, sliding), sliding)
            if attempt == MAX_REDOS:
                break
            if dt > REDO_RATIO * wanted:
                full = wanted
                dt = min(wanted, time_left)
                bound = wanted_by if dt == full else "target"
                self.counters.redone_for_speed += 1
                continue
            shortened = _limit(dt, motion.shear_rate, strain_left, time_left)
            if shortened < dt and dt == min(full, time_left):
                dt, bound = shortened, "target"
                self.counters.redone_for_target += 1
                continue
            break
        self._advance(sim, motion, sliding, dt, bound)
        sim.set_spring_step(
            self._plan(
                (wanted, wanted_by),
                (MAX_GROWTH * full, "growth"),
                (_spring_step_cap(sim), "stiffness"),
            )
        )
        return dt

    def _plan(self, *candidates: tuple[float, str]) -> float:
        """The shortest of the candidate next steps; remember what set it."""
        planned, self._planned_by = min(candidates)
        return planned


def _spring_step_cap(sim: Steppable) -> float:
    """The largest implicit spring step [1/gd0]: :data:`MAX_STIFFNESS_STEP` / spring stiffness."""
    model = sim.contact_model
    return MAX_STIFFNESS_STEP / model.spring_stiffness if model is not None else math.inf


def _sticking(sim: Steppable, sliding: np.ndarray | None) -> np.ndarray | None:
    """The sliding velocities with those of the contacts that do not stick zeroed (§6.6).

    The sliding term of the step rule keeps explicit springs stable (§8.4); with
    implicit springs it only has to bound the change of the stretches that carry a
    spring force, those of sticking contacts. A sliding contact's force stays at the
    Coulomb bound and a contact below the critical load has none, however far it slides.
    The rows stay aligned with the contacts (the relative rule divides by their forces).
    """
    if sliding is None:
        return None
    sticks = sim.state.contacts.friction_state == STATIC
    return np.where(sticks[:, None], sliding, 0.0)


def _wanted_step(sim: Steppable, motion: Motion, sliding: np.ndarray | None) -> tuple[float, str]:
    """The step [1/gd0] the step rule asks for at the given velocities and sliding speeds.

    ``sliding`` holds the contacts' sliding velocities that bound the step (those that
    do not are zero rows); returns the step and the bound that sets it.
    """
    rule = sim.step_rule
    if rule.kind == "displacement" or rule.fixed_dt is not None:
        return rule.step_size(motion.max_speed, max_sliding_speed(sliding), motion.shear_rate)
    started = perf_counter()
    pairs = sim.pairs
    gap_rate, turn_rate = pair_rates(pairs, motion.velocity, motion.shear_rate)
    skin_distance, reach = sim.neighbour_reach()
    dt, bound = relative_step(
        rule.tolerance,
        rule.gap_floor,
        pairs,
        sim.state.radii,
        gap_rate,
        turn_rate,
        sim.spring_force_rates(gap_rate, sliding),
        motion.shear_rate,
        motion.max_speed,
        skin_distance,
        reach,
    )
    sim.timers.add("step_rule", perf_counter() - started)
    return rule.clamp(dt, bound)


class PredictorCorrector(Integrator):
    """Heun / mid-point predictor–corrector (LF_DEM integration_method 1, §8.2).

    ``X' = X + U(X) dt``; ``X(t+dt) = X + (U(X) + U(X')) dt / 2``; the stretch
    uses the averaged sliding velocity. Under stress control the box offset and
    the strain advance with the mean of the two shear rates, which is the value
    consistent with the particles' affine displacement (LF_DEM advances them with
    the predictor rate only and marks this mode experimental).
    """

    name = "predictor_corrector"

    def step(self, sim: Steppable, strain_left: float, time_left: float) -> float:
        """One predictor–corrector step (two velocity evaluations)."""
        state = sim.state
        first = sim.motion()
        first_sliding = sim.tangential_velocity()
        wanted, bound = _reversal_limited(
            sim, first_sliding, _wanted_step(sim, first, first_sliding)
        )
        dt = _limit(wanted, first.shear_rate, strain_left, time_left)
        self.counters.count_step(bound if dt == wanted else "target")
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
        first_total = first.total_velocity(start_positions)
        second_total = second.total_velocity(unwrapped)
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
