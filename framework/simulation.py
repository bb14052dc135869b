"""The :class:`Simulation`: composes state, models, control, integrator and observers.

It has no physics of its own; it orders the work of its parts. One step
(DESIGN.md "Data flow of one step"):

.. code-block:: text

    motion    = velocities at X(t)          # pairs -> models -> solver -> control
    dt        = step_rule(motion)           # shortened to land on the next sample
    box, t, strain advance; x += U dt (wrap); theta += omega dt
    stretch  += u_t dt                      # old normal, old image
    pairs     = neighbours(x)               # one table for every model
    contacts  = create / keep / break; project stretch; friction law
    check     : finite values, overlap below the limit
    every sampling interval: Snapshot -> observers (in priority order)
"""

from __future__ import annotations

import dataclasses
import math
import time as wallclock
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from time import perf_counter
from typing import Any, Protocol

import numpy as np

from framework.box import LeesEdwardsBox
from framework.control import Control, StressControl
from framework.dynamics import EinsteinConvention, einstein_viscosity, solve_motion
from framework.errors import InstabilityError, LoopdemError, ObserverError, RunInterrupted
from framework.forces import ContactModel, Evaluation, ForceModel, Motion
from framework.integrators import Euler, Integrator, StepRule
from framework.interrupts import StopRequest
from framework.jamming import (
    JamCriterion,
    JamDetector,
    RunBudget,
    StandstillCriterion,
    StandstillDetector,
)
from framework.neighbours import NeighbourList, Pairs
from framework.observables import build_snapshot, relative_viscosity
from framework.observer import (
    STRAIN_TOLERANCE,
    Observer,
    RunSummary,
    SampleSchedule,
    strain_tolerance,
)
from framework.resistance import ResistanceSolver
from framework.snapshot import ContactView, Snapshot
from framework.state import ContactStore, State
from framework.step_bounds import REFERENCE_OVERLAP
from framework.timing import Timers


class StepMonitor(Protocol):
    """What the run loop tells after every step (a progress display, ``workflows.progress``)."""

    def update(self, strain_added: float, current: Callable[[], tuple[float, float]]) -> None:
        """Account one step of ``strain_added``; ``current()`` gives the shear rate and eta_r."""
        ...

    def close(self) -> None:
        """The run ended (also after an error)."""
        ...


class Simulation:
    """A sheared suspension and everything that advances and watches it.

    Parameters
    ----------
    state : State
        Initial state (positions, radii, box, clocks, contact history).
    models : sequence of ForceModel
        Force models, e.g. ``[StokesDrag(), LinearSpringContact(...)]``. At most
        one :class:`~framework.forces.ContactModel`.
    control : Control
        :class:`~framework.control.RateControl` or :class:`~framework.control.StressControl`.
    integrator : Integrator
        :class:`~framework.integrators.Euler` (default) or ``PredictorCorrector``.
    step_rule : StepRule
        Adaptive step parameters (``disp_max`` [a] ...).
    observers : iterable of Observer
        Watchers called every sampling interval.
    stress_volume_thickness : float
        Thickness of the layer that normalises stresses [a] (PHYSICS.md §2; 1.0
        is LF_DEM's convention).
    einstein : {"none", "consistent", "literal_2d"}
        One-body stresslet convention (PHYSICS.md §3).
    overlap_limit : float
        Largest overlap d / a_bar before the run stops as unstable (§8.4).
    solver_backend : str
        Sparse backend of :class:`~framework.resistance.ResistanceSolver`.
    neighbour_skin : float
        Extra reduced gap of the Verlet list (:class:`~framework.neighbours.NeighbourList`);
        the sparse pattern of R_FU is built from the same candidates, so it
        stays valid for as long as the list.
    jamming : JamCriterion, StandstillCriterion or None
        When a stress-controlled run counts as jammed and stops with status
        ``"jammed"`` (:mod:`framework.jamming`); None: never.
    budget : RunBudget or None
        Steps or CPU time after which a run that neither reached its length nor
        jammed stops with status ``"undecided"``; None: no budget.

    Examples
    --------
    >>> import numpy as np
    >>> from framework.box import LeesEdwardsBox
    >>> from framework.control import RateControl
    >>> from models.stokes_drag import StokesDrag
    >>> state = State(np.array([[2.0, 2.0], [7.0, 7.0]]), np.zeros(2), np.ones(2),
    ...               LeesEdwardsBox(10.0, 10.0))
    >>> sim = Simulation(state, [StokesDrag()], RateControl(1.0))
    >>> summary = sim.run(strain=0.01)
    >>> summary.status, summary.steps, round(sim.state.strain, 12)
    ('completed', 10, 0.01)
    """

    def __init__(
        self,
        state: State,
        models: Sequence[ForceModel],
        control: Control,
        integrator: Integrator | None = None,
        step_rule: StepRule | None = None,
        observers: Iterable[Observer] = (),
        stress_volume_thickness: float = 1.0,
        einstein: EinsteinConvention = "none",
        overlap_limit: float = 0.1,
        solver_backend: str = "auto",
        neighbour_skin: float = 0.2,
        jamming: JamCriterion | StandstillCriterion | None = JamCriterion(),  # noqa: B008 (frozen, immutable)
        budget: RunBudget | None = None,
    ) -> None:
        if not stress_volume_thickness > 0:
            raise ValueError(f"stress_volume_thickness must be > 0, got {stress_volume_thickness}")
        if not overlap_limit > 0:
            raise ValueError(f"overlap_limit must be > 0, got {overlap_limit}")
        self.state = state
        self.models = list(models)
        names = [m.name for m in self.models]
        if len(set(names)) != len(names):
            raise ValueError(f"force model names must be unique, got {names}")
        contact_models = [m for m in self.models if isinstance(m, ContactModel)]
        if len(contact_models) > 1:
            raise ValueError("a scene can have at most one contact model")
        self.contact_model: ContactModel | None = contact_models[0] if contact_models else None
        self.control = control
        self.integrator = integrator or Euler()
        self.step_rule = step_rule or StepRule()
        self.observers: list[Observer] = []
        for observer in observers:
            self.attach(observer)
        self.stress_volume_thickness = float(stress_volume_thickness)
        self.einstein_convention: EinsteinConvention = einstein
        self.einstein = einstein_viscosity(
            einstein, state.radii, state.box.area, self.stress_volume_thickness
        )
        self.overlap_limit = float(overlap_limit)
        self.jamming = jamming
        self.budget = budget
        #: the jam detector of the last run (its record says what it saw), or None
        self.jam_detector: JamDetector | StandstillDetector | None = None
        #: seconds spent per section of the step (framework.timing)
        self.timers = Timers()
        self.solver = ResistanceSolver(state.n_particles, solver_backend, self.timers)
        self.interaction_range = max([m.reduced_gap_range for m in self.models] + [0.0])
        self.neighbours = NeighbourList(self.interaction_range, neighbour_skin)
        self.last_dt = 0.0
        #: CPU seconds [s] of the run's earlier segments and the steps they took
        #: (restored from a checkpoint; a checkpoint that did not record them: 0, 0)
        self.cpu_seconds_before = 0.0
        self.cpu_steps_before = 0
        self._cpu_origin: float | None = None  # process_time() when this segment started
        self._cpu_origin_step = 0  # state.step when this segment started
        #: step [1/gd0] the springs of the current motion are integrated over
        #: (implicit springs, PHYSICS.md §6.6; planned by the integrator), 0: explicit
        self.spring_step = 0.0
        #: folder where observers write their files (set by the builder / CLI)
        self.output_dir: Path | None = None
        #: the scene this simulation was built from, if any
        self.scene: Any = None
        self._pairs: Pairs | None = None
        self._evaluation: Evaluation | None = None
        self._motion: Motion | None = None
        if (
            self.contact_model is not None
            and state.contacts.stretch is None
            and len(state.contacts) == 0
        ):
            state.contacts = self.contact_model.empty_store()
        self.refresh_geometry()

    # --- composition ----------------------------------------------------------------
    def attach(self, observer: Observer) -> None:
        """Add an observer (kept sorted by priority, stable for equal priorities)."""
        if not isinstance(observer, Observer):
            raise TypeError(
                f"observers must subclass framework.observer.Observer, got {observer!r}"
            )
        self.observers.append(observer)
        self.observers.sort(key=lambda o: o.priority)

    @property
    def stress_volume(self) -> float:
        """V = lx ly thickness [a^3]."""
        return self.state.box.area * self.stress_volume_thickness

    @property
    def pairs(self) -> Pairs:
        """The pair table of the current configuration."""
        assert self._pairs is not None
        return self._pairs

    # --- services used by the integrators -------------------------------------------
    def refresh_geometry(self) -> None:
        """Find pairs at the current positions, update contacts, check for blow-up."""
        state = self.state
        if not np.all(np.isfinite(state.positions)):
            raise InstabilityError(
                f"non-finite positions at step {state.step} (strain {state.strain:.6g}): the "
                "integration blew up; lower disp_max or use a smaller fixed_dt"
            )
        started = perf_counter()
        self._pairs = self.neighbours.pairs(state.positions, state.radii, state.box)
        found = perf_counter()
        self.timers.add("neighbours", found - started)
        if self.contact_model is not None:
            self.contact_model.update_contacts(state, self._pairs)
            self.timers.add("contacts", perf_counter() - found)
        self._evaluation = None
        self._motion = None
        overlap = self.max_overlap()
        if overlap > self.overlap_limit:
            raise InstabilityError(
                f"overlap d/a_bar = {overlap:.4g} exceeds the limit {self.overlap_limit} at step "
                f"{state.step} (strain {state.strain:.6g}): the springs are too soft for this "
                "stress (raise kn and kt) or the step is too large (lower disp_max)"
            )

    def set_spring_step(self, dt: float) -> None:
        """Integrate the springs of the next motion implicitly over ``dt`` [1/gd0] (0: explicit)."""
        if dt != self.spring_step:
            self.spring_step = float(dt)
            self._evaluation = None
            self._motion = None

    def evaluation(self) -> Evaluation:
        """The evaluation of the current configuration (computed once, then cached)."""
        if self._evaluation is None:
            self.motion()
        assert self._evaluation is not None
        return self._evaluation

    def motion(self) -> Motion:
        """Velocities and stresses at the current configuration (cached)."""
        if self._motion is None:
            evaluation = Evaluation(self.state, self.pairs, self.spring_step)
            motion = solve_motion(
                evaluation,
                self.models,
                self.solver,
                self.control,
                self.stress_volume,
                self.einstein,
                self.timers,
            )
            if not np.all(np.isfinite(motion.velocity)):
                raise InstabilityError(
                    f"non-finite velocities at step {self.state.step}: lower disp_max"
                )
            self._evaluation, self._motion = evaluation, motion
        return self._motion

    def tangential_velocity(self) -> np.ndarray | None:
        """Contact sliding velocities u_t at the current motion, or None without friction."""
        model = self.contact_model
        if model is None or not model.tangential:
            return None
        motion = self.motion()
        return model.tangential_velocity(self.evaluation(), motion.velocity, motion.shear_rate)

    def max_overlap(self) -> float:
        """Largest overlap d / a_bar over all pairs (= -xi_min, 0 without overlap)."""
        return self.pairs.max_overlap()

    def move(self, motion: Motion, dt: float) -> np.ndarray:
        """Advance clocks, box and particles by ``dt`` with the velocities of ``motion``.

        Returns the new positions before wrapping (used by the predictor–corrector).
        """
        started = perf_counter()
        state = self.state
        rate = motion.shear_rate
        dt = float(dt)
        state.time += dt
        state.strain += rate * dt
        state.box.advance(rate, dt)
        velocity = motion.total_velocity(state.positions)
        state.positions = state.positions + velocity * dt
        self.record_travel(motion.max_speed * dt, rate * dt)
        unwrapped = state.positions.copy()
        state.box.wrap(state.positions)
        state.angles = state.angles + motion.total_angular_velocity * dt
        self._evaluation = None
        self._motion = None
        self.timers.add("integrate", perf_counter() - started)
        return unwrapped

    def record_travel(self, max_nonaffine_displacement: float, strain_change: float) -> None:
        """Tell the neighbour list how far particles moved (for its rebuild rule)."""
        _, reach = self.neighbour_reach()
        self.neighbours.moved(max_nonaffine_displacement, strain_change, reach)

    def neighbour_reach(self) -> tuple[float, float]:
        """The neighbour list's skin distance [a] and the reach of its strain term [a].

        The list is rebuilt once ``2 * max non-affine displacement + |strain change| *
        reach`` since its build exceeds the skin distance
        (:class:`framework.neighbours.NeighbourList`).
        """
        radii = self.state.radii
        reach = 2.0 * float(radii.max()) * (1.0 + 0.5 * self.neighbours.max_reduced_gap)
        return self.neighbours.skin_distance(radii), reach

    def spring_force_rates(
        self, gap_rate: np.ndarray, sliding: np.ndarray | None
    ) -> np.ndarray | None:
        """Per contact, the rates of its spring forces relative to the force it carries [gd0].

        Parameters
        ----------
        gap_rate : (M,) float
            ``dh/dt`` of every pair of the current table [a gd0].
        sliding : (K, 2) float or None
            The contacts' sliding velocities that bound the step [a gd0] (zero rows
            for those that do not).

        Returns
        -------
        (K, 2) float or None
            :meth:`framework.forces.ContactModel.spring_force_rates`; None without
            a contact model.
        """
        if self.contact_model is None:
            return None
        return self.contact_model.spring_force_rates(
            self.evaluation(), gap_rate, sliding, REFERENCE_OVERLAP
        )

    # --- checkpoints ----------------------------------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        """Everything needed to continue this run bit-identically (arrays and scalars).

        The state (positions, angles, radii, box offset, clocks, step, contact
        history), the Verlet list (the sparse pattern follows from it), the
        last step size and the planned implicit spring step. Observers' accumulators
        are saved separately.
        """
        state = self.state
        contacts = state.contacts
        out = {
            "positions": state.positions,
            "angles": state.angles,
            "radii": state.radii,
            "box": np.array([state.box.lx, state.box.ly, state.box.offset]),
            "clocks": np.array([state.time, state.strain, self.last_dt]),
            "step": np.array(state.step),
            "spring_step": np.array(self.spring_step),
            "contact_keys": contacts.keys,
            "contact_friction_state": contacts.friction_state,
        }
        if contacts.stretch is not None:
            out["contact_stretch"] = contacts.stretch
        out.update({f"neighbours_{k}": v for k, v in self.neighbours.state_dict().items()})
        out.update({f"integrator_{k}": v for k, v in self.integrator.state_dict().items()})
        return out

    def load_state_dict(self, saved: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict` output (the particle count must match)."""
        if len(saved["radii"]) != self.state.n_particles:
            raise ValueError(
                f"checkpoint has {len(saved['radii'])} particles, the simulation "
                f"{self.state.n_particles}"
            )
        lx, ly, offset = (float(v) for v in saved["box"])
        time, strain, last_dt = (float(v) for v in saved["clocks"])
        stretch = saved.get("contact_stretch")
        self.state = State(
            np.array(saved["positions"]),
            np.array(saved["angles"]),
            np.array(saved["radii"]),
            LeesEdwardsBox(lx, ly, offset),
            time,
            strain,
            int(saved["step"]),
            ContactStore(
                np.array(saved["contact_keys"], dtype=np.int64),
                None if stretch is None else np.array(stretch),
                np.array(saved["contact_friction_state"], dtype=np.int8),
            ),
        )
        self.last_dt = last_dt
        self.spring_step = float(saved.get("spring_step", 0.0))
        neighbours = {
            k[len("neighbours_") :]: v for k, v in saved.items() if k.startswith("neighbours_")
        }
        self.neighbours.load_state_dict(
            neighbours, self.state.positions, self.state.radii, self.state.box
        )
        prefix = "integrator_"
        self.integrator.load_state_dict(
            {k[len(prefix) :]: v for k, v in saved.items() if k.startswith(prefix)}
        )
        self.solver = ResistanceSolver(self.state.n_particles, self.solver.backend, self.timers)
        self._pairs = self.neighbours.pairs(self.state.positions, self.state.radii, self.state.box)
        self._evaluation = None
        self._motion = None

    # --- running --------------------------------------------------------------------
    def step(self, strain_left: float = math.inf, time_left: float = math.inf) -> float:
        """Take one step (shortened to honour the targets); return dt [1/gd0]."""
        dt = self.integrator.step(self, strain_left, time_left)
        self.state.step += 1
        self.last_dt = dt
        return dt

    def run(
        self,
        strain: float | None = None,
        time: float | None = None,
        max_steps: int | None = None,
        monitor: StepMonitor | None = None,
        walltime: float | None = None,
        handle_signals: bool = False,
        until_strain: float | None = None,
        until_time: float | None = None,
    ) -> RunSummary:
        """Run for a strain or a time interval, sampling the observers on the way.

        Parameters
        ----------
        strain : float, optional
            Strain to add to the current strain.
        time : float, optional
            Time [1/gd0] to add to the current time.
        until_strain, until_time : float, optional
            The strain, or time [1/gd0], to run to instead (not with ``strain``,
            ``time``): a resumed run then ends exactly where the uninterrupted one
            does, where ``strain = total - current`` can miss it by a rounding error.
        max_steps : int, optional
            Stop after this many steps whatever the targets.
        monitor : StepMonitor, optional
            Told the strain of every step (a progress bar:
            ``workflows.progress.RunProgress``); closed when the run ends.
        walltime : float, optional
            Wall-clock limit [s]; when reached the run stops as if interrupted.
        handle_signals : bool
            Catch SIGINT and SIGTERM: finish the current step, call every
            observer's ``on_end`` (logs closed, a CheckpointWriter writes the
            state) and raise :class:`~framework.errors.RunInterrupted`. An
            ignored SIGINT (inherited SIG_IGN: a background job) stays ignored;
            SIGTERM is always caught (:mod:`framework.interrupts`).

        Returns
        -------
        RunSummary
            Steps, final strain and time, wall seconds and status (``"completed"``,
            ``"jammed"`` when a stress-controlled run stopped flowing,
            :mod:`framework.jamming`: every observer then takes a final sample, or
            ``"undecided"`` when the budget was spent first: the same final sample);
            also passed to every observer's ``on_end``.

        Raises
        ------
        RunInterrupted
            On a caught signal or the wall-clock limit (after ``on_end``).
        LoopdemError
            On a numerical failure (``InstabilityError``, ``SolverError``), after
            every observer's ``on_end`` saw the summary with status ``"failed"``.
        """
        if strain is not None and until_strain is not None:
            raise ValueError("give run either strain or until_strain, not both")
        if time is not None and until_time is not None:
            raise ValueError("give run either time or until_time, not both")
        state = self.state
        end_strain = _end(state.strain, strain, until_strain)
        end_time = _end(state.time, time, until_time)
        if math.inf == end_strain == end_time and max_steps is None:
            raise ValueError("run needs a strain, a time or max_steps")
        started = wallclock.perf_counter()
        steps = 0
        detector = self._jam_detector()
        self.jam_detector = detector
        jammed = False
        undecided: str | None = None
        self._cpu_origin = wallclock.process_time()
        self._cpu_origin_step = state.step
        stop = StopRequest(handle_signals)
        opened: list[Observer] = []  # the observers whose on_start ran: they get on_end
        try:
            for observer in self.observers:
                opened.append(observer)
                _call(observer, "on_start", self)
            schedules = [SampleSchedule(o.every) for o in self.observers]
            wall_calls = _WallClockCalls(self.observers)
            for schedule in schedules:
                schedule.start(state.strain, at_start=False)
            for observer in self.observers:
                if observer.at_start:
                    _call(observer, "on_sample", self.snapshot())
            with stop:
                while True:
                    state = self.state
                    if state.strain >= end_strain * (1 - STRAIN_TOLERANCE) - STRAIN_TOLERANCE:
                        break
                    if state.time >= end_time or (max_steps is not None and steps >= max_steps):
                        break
                    if stop.reason is None and walltime is not None:
                        if wallclock.perf_counter() - started >= walltime:
                            stop.reason = f"wall-clock limit of {walltime:.0f} s reached"
                    if stop.reason is not None:
                        raise RunInterrupted(stop.reason, stop.signal_number)
                    target = min([s.next_strain for s in schedules] + [end_strain])
                    before = state.strain
                    self.step(target - state.strain, end_time - state.time)
                    steps += 1
                    self._snap_strain(target)
                    jammed = detector is not None and detector.observe(state)
                    if not jammed and self.budget is not None:
                        undecided = self.budget.spent(state.step, self.cpu_seconds())
                    due = [k for k, s in enumerate(schedules) if s.due(state.strain)]
                    if jammed or undecided:  # a final sample of every observer, then stop
                        due = list(range(len(self.observers)))
                    if due:
                        observed = perf_counter()
                        _sample(self.observers, due, self.snapshot())
                        self.timers.add("observers", perf_counter() - observed)
                        wall_calls.sampled(due)
                    wall_calls.call_due(self)
                    if monitor is not None:
                        monitor.update(state.strain - before, self._rate_and_viscosity)
                    if jammed or undecided:
                        break
        except BaseException as error:  # every failure closes the observers' files
            interrupted = isinstance(error, RunInterrupted | KeyboardInterrupt)
            summary = RunSummary(
                steps,
                self.state.strain,
                self.state.time,
                wallclock.perf_counter() - started,
                status="interrupted" if interrupted else "failed",
                error=str(error) or type(error).__name__,
            )
            self._finish(summary, monitor, opened, cause=error)
            self._end_cpu_segment()
            raise
        summary = RunSummary(
            steps, self.state.strain, self.state.time, wallclock.perf_counter() - started
        )
        if jammed:
            assert detector is not None
            summary.status = "jammed"
            summary.error = f"jammed at strain {self.state.strain:.6g}: {detector.describe()}"
        elif undecided:
            summary.status = "undecided"
            summary.error = (
                f"undecided (creeping) at strain {self.state.strain:.6g}: {undecided} before "
                "the run reached its length or passed the jam test"
            )
        self._finish(summary, monitor, opened)
        self._end_cpu_segment()
        return summary

    def cpu_seconds(self) -> float:
        """CPU seconds [s] the run has spent stepping, earlier segments included.

        The segments before a checkpoint count (:attr:`cpu_seconds_before`, restored
        from the checkpoint), so a CPU budget holds for a point resumed over several
        sittings; the current segment counts while :meth:`run` runs.
        """
        if self._cpu_origin is None:
            return self.cpu_seconds_before
        return self.cpu_seconds_before + wallclock.process_time() - self._cpu_origin

    def cpu_steps(self) -> int:
        """The steps :meth:`cpu_seconds` covers.

        Fewer than ``state.step`` after a resume from a checkpoint that did not record
        its CPU time.
        """
        if self._cpu_origin is None:
            return self.cpu_steps_before
        return self.cpu_steps_before + self.state.step - self._cpu_origin_step

    def _end_cpu_segment(self) -> None:
        self.cpu_seconds_before, self.cpu_steps_before = self.cpu_seconds(), self.cpu_steps()
        self._cpu_origin = None

    def _jam_detector(self) -> JamDetector | StandstillDetector | None:
        """A fresh jam detector for a stress-controlled run with a criterion, else None."""
        if self.jamming is None or not isinstance(self.control, StressControl):
            return None
        if isinstance(self.jamming, StandstillCriterion):
            return StandstillDetector(self.jamming, self.state)
        return JamDetector(self.jamming, self.control.stress)

    def _rate_and_viscosity(self) -> tuple[float, float]:
        motion = self.motion()
        return motion.shear_rate, self.viscosity()

    def _finish(
        self,
        summary: RunSummary,
        monitor: StepMonitor | None,
        observers: list[Observer],
        cause: BaseException | None = None,
    ) -> None:
        """Close the monitor and call the ``on_end`` of ``observers``, even if one fails.

        A failing ``on_end`` is raised after all observers were closed, unless the run
        already failed with ``cause``: then it is noted on ``cause``, which propagates.
        """
        if monitor is not None:
            monitor.close()
        failures = []
        for observer in observers:
            try:
                _call(observer, "on_end", summary)
            except Exception as error:  # the others must still close their files
                failures.append(error)
                if cause is not None:
                    cause.add_note(str(error))
        if failures and cause is None:
            raise failures[0]

    def _snap_strain(self, target: float) -> None:
        if math.isfinite(target) and abs(self.state.strain - target) <= strain_tolerance(target):
            self.state.strain = target

    def viscosity(self) -> float:
        """Current relative viscosity eta_r = sigma~_xy / gd~ (from the cached motion)."""
        return relative_viscosity(self.motion())

    def snapshot(self) -> Snapshot:
        """A read-only :class:`~framework.snapshot.Snapshot` of the current state."""
        motion = self.motion()
        if self.contact_model is None:
            contacts = ContactView.empty()
            contact_scalars = {"max_stretch": 0.0, "contact_energy": 0.0}
        else:
            contacts, contact_scalars = self.contact_model.contact_view(self.evaluation(), motion)
        return build_snapshot(
            self.state,
            motion,
            self.pairs,
            contacts,
            contact_scalars,
            self.last_dt,
            self.stress_volume,
            self.interaction_range,
        )

    def conventions(self) -> dict[str, Any]:
        """How to read the numbers of this run (written into run logs).

        Returns
        -------
        dict
            The stress volume [a^3], its thickness [a] and rule, the Einstein
            convention, the friction law and its parameters (None without
            friction), and the integrator with its time-step rule.
        """
        friction = self.contact_model.friction if self.contact_model is not None else None
        rule = self.step_rule
        rule_doc = (type(rule).__doc__ or "").strip().splitlines()
        return {
            "stress_volume": self.stress_volume,
            "stress_volume_thickness": self.stress_volume_thickness,
            "stress_volume_rule": "V = lx ly thickness; stresses are sums over pairs / V",
            "einstein": self.einstein_convention,
            "friction": (
                {"law": type(friction).__name__, **_public_parameters(friction)}
                if friction is not None
                else None
            ),
            "time_step": {
                "integrator": type(self.integrator).__name__,
                "rule": rule_doc[0] if rule_doc else type(rule).__name__,
                **dataclasses.asdict(rule),
            },
        }


def _public_parameters(obj: object) -> dict[str, Any]:
    """The plain-valued attributes of a model object (its parameters)."""
    return {
        key: value
        for key, value in vars(obj).items()
        if not key.startswith("_") and isinstance(value, int | float | str | bool | None)
    }


def _end(current: float, add: float | None, until: float | None) -> float:
    """Where a run stops on one clock: ``until``, or ``current + add``, or never."""
    if until is not None:
        return float(until)
    return current + add if add is not None else math.inf


def _call(observer: Observer, hook: str, argument: Any) -> None:
    """Call an observer's hook; an error that is not loopdem's becomes an :class:`ObserverError`.

    The message names the strain, the observer, the hook and the original error (kept
    as the cause): ``failed at strain 0.012 in observer Boom (on_sample): ...``.
    """
    try:
        getattr(observer, hook)(argument)
    except LoopdemError:
        raise
    except Exception as error:
        state = getattr(argument, "state", argument)  # a snapshot, a summary or the simulation
        strain = float(getattr(state, "strain", math.nan))
        raise ObserverError(
            f"failed at strain {strain:.6g} in observer {type(observer).__name__} ({hook}): "
            f"{type(error).__name__}: {error}",
            observer=type(observer).__name__,
        ) from error


def _sample(observers: Sequence[Observer], due: Sequence[int], snap: Snapshot) -> None:
    """Give the snapshot to the observers ``due``; the first that fails is raised after the rest.

    An observer that raises does not cut the sample short: every other observer that
    records samples (:attr:`~framework.observer.Observer.completes_failed_samples`) takes
    it, so every log of the run ends at the same last sample.
    """
    failure: ObserverError | None = None
    for k in due:
        observer = observers[k]
        if failure is not None and not observer.completes_failed_samples:
            continue
        try:
            _call(observer, "on_sample", snap)
        except ObserverError as error:
            failure = failure or error
    if failure is not None:
        raise failure


class _WallClockCalls:
    """Call each observer's ``on_wall_clock`` once its ``wall_interval`` passed unsampled.

    Only observers with a finite :attr:`~framework.observer.Observer.wall_interval`
    are watched; the clock of one restarts at each of its samples and calls.
    """

    def __init__(self, observers: Sequence[Observer]) -> None:
        now = wallclock.monotonic()
        self._observers = observers
        self._due_at = {
            k: now + o.wall_interval
            for k, o in enumerate(observers)
            if math.isfinite(o.wall_interval)
        }

    def sampled(self, indices: Iterable[int]) -> None:
        """Restart the clocks of the observers just sampled."""
        if self._due_at:
            now = wallclock.monotonic()
            for k in indices:
                if k in self._due_at:
                    self._due_at[k] = now + self._observers[k].wall_interval

    def call_due(self, sim: Simulation) -> None:
        """Call the observers whose interval has passed, and restart their clocks."""
        if not self._due_at:
            return
        now = wallclock.monotonic()
        for k, due_at in self._due_at.items():
            if now >= due_at:
                _call(self._observers[k], "on_wall_clock", sim)
                self._due_at[k] = wallclock.monotonic() + self._observers[k].wall_interval
