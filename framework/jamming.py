"""Shear jamming under imposed stress: a run that stopped flowing is a result, not a hang.

Two tests exist. :class:`StandstillCriterion` (``run.jam_test: standstill``) rests on
the state: over a window of ``W`` time units, long against the slowest relaxation of
a contact (:func:`standstill_window`, PHYSICS.md §8.8), the strain stays within
``1e-5`` of its value at the window's start, every particle's non-affine
displacement within ``1e-3 a`` and the set of contacts is the same at every step
(none made, none broken); or the same holds for every step against the state a whole
number of periods before it, for a period of up to ``cycle`` steps (a limit cycle of
the step, not of the physics). The older :class:`JamCriterion` (``run.jam_test:
viscosity``, the default that keeps the committed scenes' meaning) is a viscosity
threshold, described next.

Under stress control a dense frictional state can stop flowing (shear jamming, the
seed's discussion of DST): the shear rate decays to zero and the run would take
steps forever without reaching its strain. :class:`JamCriterion` turns that into a
physical outcome: the run is *jammed* when its strain advanced by less than
``strain`` over the last window of simulated time ``T = strain * viscosity /
sigma~``, i.e. when its mean shear rate over ``T`` is that of a relative viscosity
above ``viscosity``. The defaults (``viscosity = 1e7``, ``strain = 0.01``) sit two
orders of magnitude above the largest viscosities of the seed's flowing states
(eta_r up to 1e5), and the window (``T = 1e5 / sigma~``) is long compared with the
transient stops of a discontinuously thickening flow.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from framework.state import State

#: The standstill window in units of the slowest relaxation time of one contact
#: (:func:`contact_relaxation_time`): network modes softer than a contact's spring by
#: up to this factor relax within the window (PHYSICS.md §8.8).
WINDOW_RELAXATIONS = 1000.0
#: A standstill window spans at least this many steps (with implicit springs the step
#: of a still state grows to ``1e6 / kn``, longer than the window: a window of one or
#: two steps would test nothing).
MIN_WINDOW_STEPS = 100
#: The longest limit cycle of the step [steps] the standstill test looks through: the
#: implicit-spring step of a still state cycles with period 2 or 3 on contacts at
#: ``|gap| < 1e-4 a`` (docs/reproduction.md, "The jamming line at N = 1000 and 2000").
MAX_STEP_CYCLE = 4


@dataclass(frozen=True)
class JamCriterion:
    """When a stress-controlled run counts as jammed (module docstring).

    Parameters
    ----------
    viscosity : float
        Relative viscosity beyond which the run has stopped flowing [eta0], > 1.
    strain : float
        Strain that must be advanced within the window ``strain * viscosity / sigma~``.
    """

    viscosity: float = 1e7
    strain: float = 0.01

    def __post_init__(self) -> None:
        if not self.viscosity > 1:
            raise ValueError(f"jam viscosity must be > 1, got {self.viscosity}")
        if not self.strain > 0:
            raise ValueError(f"jam strain must be > 0, got {self.strain}")

    def window(self, stress: float) -> float:
        """The time window [1/gd0] at imposed stress ``stress`` [sigma0]."""
        return self.strain * self.viscosity / stress


class JamDetector:
    """Watches (time, strain) step by step and says when the run has jammed.

    It keeps a few marks, spaced by an eighth of the window, so the strain is
    compared over a span between the window and 9/8 of it.

    Parameters
    ----------
    criterion : JamCriterion
        Viscosity and strain of the test.
    stress : float
        Imposed shear stress sigma~ [sigma0].

    Examples
    --------
    >>> detector = JamDetector(JamCriterion(viscosity=100.0, strain=0.01), stress=1.0)
    >>> detector.window  # a fluid of eta_r = 100 shears 0.01 in 1 time unit at sigma~ = 1
    1.0
    >>> any(detector.update(0.01 * k, 1e-6 * k) for k in range(200))  # eta_r ~ 1e4
    True
    """

    def __init__(self, criterion: JamCriterion, stress: float) -> None:
        if not stress > 0:
            raise ValueError(f"jam detection needs a positive imposed stress, got {stress}")
        self.criterion = criterion
        self.window = criterion.window(stress)
        self._marks: deque[tuple[float, float]] = deque()

    def update(self, time: float, strain: float) -> bool:
        """Record the clocks after a step; True when the run is jammed."""
        marks = self._marks
        if not marks or time - marks[-1][0] >= self.window / 8:
            marks.append((time, strain))
        while len(marks) >= 2 and time - marks[1][0] >= self.window:
            marks.popleft()
        start_time, start_strain = marks[0]
        return (
            time - start_time >= self.window and abs(strain - start_strain) < self.criterion.strain
        )

    def observe(self, state: State) -> bool:
        """:meth:`update` with the clocks of ``state`` (the interface of both detectors)."""
        return self.update(state.time, state.strain)

    def describe(self) -> str:
        """Why the run counts as jammed (the run summary's message)."""
        return (
            f"the strain advanced by less than {self.criterion.strain:g} over the last "
            f"{self.window:.4g} time units (mean eta_r above {self.criterion.viscosity:.3g})"
        )

    def mean_viscosity(self, time: float, strain: float, stress: float) -> float:
        """sigma~ over the mean rate since the oldest mark (inf when the strain stood still)."""
        start_time, start_strain = self._marks[0] if self._marks else (time, strain)
        advanced = abs(strain - start_strain)
        return stress * (time - start_time) / advanced if advanced > 0 else math.inf


def contact_relaxation_time(
    kn: float, regularization: float | None = None, dashpot_time: float = 0.0
) -> float:
    """The slowest relaxation time of one contact's normal spring [1/gd0].

    A contact spring of stiffness ``kn a_bar`` relaxes against the largest normal
    resistance its particles meet: the squeeze lubrication of a near-contact pair,
    ``XA11 = a_i g1 / delta_L`` (PHYSICS.md §4.3; ``a / (4 delta_L)`` for equal
    disks, the same ratio to ``kn a_bar`` for every pair of the 1:1.4 mixture within
    6 %), the contact dashpot (``tau_n``, §6.2) or the Stokes drag of a small disk
    (1 in code units, §3). Hence ``max(1 / (4 delta_L), 1, kn tau_n) / kn``.

    Parameters
    ----------
    kn : float
        Normal spring constant [F0/a].
    regularization : float or None
        Lubrication regularisation delta_L (None: no lubrication).
    dashpot_time : float
        Contact dashpot relaxation time tau_n [1/gd0] (0: none).

    Returns
    -------
    float
        The relaxation time [1/gd0].

    Examples
    --------
    >>> round(contact_relaxation_time(3000.0, 1e-3, 1e-3), 6)  # sigma~ = 30 of the seed
    0.083333
    """
    if not kn > 0:
        raise ValueError(f"kn must be > 0, got {kn}")
    resistance = max(1.0, kn * dashpot_time)
    if regularization is not None:
        resistance = max(resistance, 1.0 / (4.0 * regularization))
    return resistance / kn


def standstill_window(
    kn: float, regularization: float | None = None, dashpot_time: float = 0.0
) -> float:
    """The default standstill window ``W`` [1/gd0]: :data:`WINDOW_RELAXATIONS` relaxations.

    Examples
    --------
    >>> round(standstill_window(1e4, 1e-3, 1e-3), 6)  # sigma~ = 100 of the seed
    25.0
    """
    return WINDOW_RELAXATIONS * contact_relaxation_time(kn, regularization, dashpot_time)


@dataclass(frozen=True)
class StandstillCriterion:
    """A jam test on the state (module docstring).

    Parameters
    ----------
    window : float
        Time W [1/gd0] over which the state must stand still, > 0.
    strain : float
        Largest change of the strain within the window.
    displacement : float
        Largest net non-affine displacement of any particle within the window [a].
    min_steps : int
        Fewest steps the window spans.
    cycle : int
        Longest period [steps] of a limit cycle of the step that counts as standing
        still: with period ``p`` each step is compared with the state a whole number of
        periods before it, at the window's start (``p = 1``: every step with the
        window's first state). A still state seen through a step that is not converged
        (implicit springs at a step of 1e2-1e3 relaxation times) returns to itself
        every two or three steps while contacts at ``|gap| < 1e-4 a`` are made and
        broken in between (PHYSICS.md §8.8); 1 turns the cycle test off.
    """

    window: float
    strain: float = 1e-5
    displacement: float = 1e-3
    min_steps: int = MIN_WINDOW_STEPS
    cycle: int = MAX_STEP_CYCLE

    def __post_init__(self) -> None:
        for name in ("window", "strain", "displacement"):
            if not getattr(self, name) > 0:
                raise ValueError(f"standstill {name} must be > 0, got {getattr(self, name)}")
        if self.min_steps < 1:
            raise ValueError(f"standstill min_steps must be >= 1, got {self.min_steps}")
        if self.cycle < 1:
            raise ValueError(f"standstill cycle must be >= 1 step, got {self.cycle}")


@dataclass
class StandstillRecord:
    """What a :class:`StandstillDetector` saw: its restarts by cause and its longest still span.

    Attributes
    ----------
    restarts : dict
        Windows of period 1 (each step against the window's first state) restarted
        because the strain moved (``strain``), a particle moved (``displacement``) or
        a contact was made or broken (``contacts``).
    longest : float
        The longest span [1/gd0] over which all three held, at any period.
    longest_steps : int
        Its steps.
    longest_period : int
        Its period [steps] (1: the state itself stood still; 2 or more: it returned to
        itself on a cycle of the step).
    """

    restarts: dict[str, int] = field(
        default_factory=lambda: {"strain": 0, "displacement": 0, "contacts": 0}
    )
    longest: float = 0.0
    longest_steps: int = 0
    longest_period: int = 1


@dataclass(frozen=True)
class _Snapshot:
    """What the detector compares of one state: clocks, positions [a] and contact keys."""

    time: float
    strain: float
    positions: np.ndarray
    keys: np.ndarray

    @classmethod
    def of(cls, state: State) -> _Snapshot:
        return cls(state.time, state.strain, state.positions.copy(), state.contacts.keys.copy())


class _CycleWindow:
    """A standstill window of one period ``p``: its first ``p`` states and its step count."""

    def __init__(self, anchors: list[_Snapshot]) -> None:
        self.anchors = anchors
        self.steps = len(anchors) - 1  # steps since the window's first state

    @property
    def start(self) -> _Snapshot:
        return self.anchors[0]

    def anchor(self) -> _Snapshot:
        """The state a whole number of periods before the current step."""
        return self.anchors[self.steps % len(self.anchors)]


class StandstillDetector:
    """Watches the state step by step and says when it has stood still for a window.

    Each step is compared with the state at the window's start: strain, non-affine
    displacement ``x(t) - x(t0) - (gamma(t) - gamma(t0)) y(t0) e_x`` (Lees-Edwards
    minimal image at the current offset, so a particle that crossed the box counts its
    true travel) and the sorted contact keys. Any of them out of bounds starts a new
    window at that step. A window of period ``p`` (up to the criterion's ``cycle``)
    compares step ``k`` with the window's state at step ``k0 + (k - k0) mod p``
    instead, so a limit cycle of the step passes while any net change over the window
    does not; the test passes when a window of any period spans ``W`` and
    ``min_steps``.

    Parameters
    ----------
    criterion : StandstillCriterion
        Window, thresholds and longest cycle.
    state : State
        The state at the start of the run.

    Examples
    --------
    >>> import numpy as np
    >>> from framework.box import LeesEdwardsBox
    >>> from framework.state import State
    >>> state = State(np.array([[1.0, 1.0], [4.0, 4.0]]), np.zeros(2), np.ones(2),
    ...               LeesEdwardsBox(10.0, 10.0))
    >>> detector = StandstillDetector(StandstillCriterion(window=1.0, min_steps=5), state)
    >>> still = []
    >>> for k in range(20):
    ...     state.time += 0.125
    ...     still.append(detector.observe(state))
    >>> still.index(True)  # the eighth step completes a window of 1.0
    7
    >>> detector.still_since  # time and strain where the standing window began
    (0.0, 0.0)
    """

    def __init__(self, criterion: StandstillCriterion, state: State) -> None:
        self.criterion = criterion
        self.window = criterion.window
        self.record = StandstillRecord()
        self._history: deque[_Snapshot] = deque([_Snapshot.of(state)], maxlen=criterion.cycle)
        self._windows: dict[int, _CycleWindow | None] = dict.fromkeys(range(1, criterion.cycle + 1))
        self._windows[1] = _CycleWindow(list(self._history))
        #: the period [steps] of the window that passed (None until one has)
        self.period: int | None = None

    def nonaffine_displacement(self, state: State, since: _Snapshot | None = None) -> np.ndarray:
        """(N,) net non-affine displacement [a] of every particle since ``since``.

        ``since`` defaults to the first state of the period-1 window.
        """
        if since is None:
            window = self._windows[1]
            assert window is not None
            since = window.start
        separation, _ = state.box.minimal_image(state.positions - since.positions)
        separation[:, 0] -= (state.strain - since.strain) * since.positions[:, 1]
        separation[:, 0] -= state.box.lx * np.floor(separation[:, 0] / state.box.lx + 0.5)
        return np.hypot(separation[:, 0], separation[:, 1])

    def _departure(self, state: State, anchor: _Snapshot) -> str | None:
        """Which bound ``state`` breaks against ``anchor`` (None: none)."""
        criterion = self.criterion
        if abs(state.strain - anchor.strain) >= criterion.strain:
            return "strain"
        if not np.array_equal(state.contacts.keys, anchor.keys):
            return "contacts"
        if np.max(self.nonaffine_displacement(state, anchor)) >= criterion.displacement:
            return "displacement"
        return None

    def observe(self, state: State) -> bool:
        """Record the state after a step; True when it stood still for a whole window."""
        self._history.append(_Snapshot.of(state))
        passed = False
        for period, window in self._windows.items():
            if window is None:
                if len(self._history) == period:  # the period's first states are known
                    self._windows[period] = _CycleWindow(list(self._history))
                continue
            window.steps += 1
            cause = self._departure(state, window.anchor())
            if cause is not None:
                if period == 1:
                    self.record.restarts[cause] += 1
                self._windows[period] = _CycleWindow(list(self._history)[-period:])
                continue
            span = state.time - window.start.time
            if span > self.record.longest:
                self.record.longest, self.record.longest_steps = span, window.steps
                self.record.longest_period = period
            if not passed and span >= self.window and window.steps >= self.criterion.min_steps:
                passed, self.period = True, period
        return passed

    @property
    def still_since(self) -> tuple[float, float]:
        """Time and strain at the start of the window that passed (else of period 1)."""
        window = self._windows[self.period or 1]
        assert window is not None
        return window.start.time, window.start.strain

    def describe(self) -> str:
        """Why the run counts as jammed (the run summary's message)."""
        cycle = (
            f", returning to itself every {self.period} steps (a cycle of the step)"
            if self.period is not None and self.period > 1
            else ""
        )
        return (
            f"standing still for {self.window:.4g} time units (at least "
            f"{self.criterion.min_steps} steps): strain within {self.criterion.strain:g}, "
            f"every non-affine displacement within {self.criterion.displacement:g} a, "
            f"no contact made or broken{cycle}"
        )


@dataclass(frozen=True)
class RunBudget:
    """What a run may spend before it ends as ``undecided (creeping)``.

    A run that reaches neither its length nor a jam within the budget has neither
    flowed nor been shown jammed: it stops with status ``undecided`` (a result with
    its last numbers, not a failure).

    Parameters
    ----------
    steps : int or None
        Largest step count (the state's step, restored by a resume).
    cpu_seconds : float or None
        Largest CPU time of the process [s] within one call of ``Simulation.run``.
    """

    steps: int | None = None
    cpu_seconds: float | None = None

    def __post_init__(self) -> None:
        if self.steps is not None and self.steps < 1:
            raise ValueError(f"budget steps must be >= 1, got {self.steps}")
        if self.cpu_seconds is not None and not self.cpu_seconds > 0:
            raise ValueError(f"budget cpu_seconds must be > 0, got {self.cpu_seconds}")

    def spent(self, step: int, cpu_seconds: float) -> str | None:
        """The reason the budget is spent at ``step`` after ``cpu_seconds``, else None."""
        if self.steps is not None and step >= self.steps:
            return f"step budget of {self.steps} steps spent"
        if self.cpu_seconds is not None and cpu_seconds >= self.cpu_seconds:
            return f"CPU budget of {self.cpu_seconds / 60:.4g} minutes spent"
        return None
