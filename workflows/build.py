"""Turn a validated :class:`~framework.config.SceneConfig` into a running :class:`Simulation`.

The scene (pure data) and the simulation (arrays, open files) are kept apart,
as OpenMM's System/Context: :func:`build_simulation` is the only bridge.
Built-in observers are named by ``type``; a ``custom`` observer is imported
from its ``package.module:ClassName`` path.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

import numpy as np

from framework.config import (
    CoulombConfig,
    CriticalLoadConfig,
    CustomObserverConfig,
    LinearSpringContactConfig,
    LubricationConfig,
    ModelConfig,
    ObserverConfig,
    RateControlConfig,
    SceneConfig,
    StokesDragConfig,
)
from framework.control import Control, RateControl, StressControl
from framework.errors import ConfigError, InstabilityError
from framework.forces import ForceModel
from framework.integrators import Euler, Integrator, PredictorCorrector, StepRule
from framework.jamming import JamCriterion, RunBudget, StandstillCriterion, standstill_window
from framework.observer import Observer
from framework.resistance import unavailable_backend
from framework.simulation import Simulation
from framework.state import State
from framework.step_bounds import REFERENCE_OVERLAP


def initial_state(scene: SceneConfig) -> State:
    """The initial :class:`State` of a scene (random packing or file)."""
    from framework.configuration_files import load_configuration
    from framework.packing import random_packing

    p = scene.particles
    if p.file is not None:
        if not Path(p.file).is_file():
            raise ConfigError(f"particles.file: initial configuration {str(p.file)!r} not found")
        packing = load_configuration(p.file)
    else:
        assert p.n is not None and p.area_fraction is not None
        try:
            packing = random_packing(
                p.n,
                p.area_fraction,
                size_ratio=p.size_ratio,
                aspect_ratio=p.aspect_ratio,
                seed=scene.seed,
                small_area_share=p.small_area_share,
            )
        except ValueError as error:  # a parameter out of the packing's range
            if isinstance(error, ConfigError):
                raise
            raise ConfigError(f"particles: {error}") from None
    n = len(packing.radii)
    try:
        return State(packing.positions, np.zeros(n), packing.radii, packing.box())
    except ValueError as error:
        source = f"particles.file {str(p.file)!r}" if p.file is not None else "particles"
        raise ConfigError(f"{source}: {error}") from None


def build_model(config: ModelConfig) -> ForceModel:
    """One force model from its config."""
    from models.contact import ContactDashpot, LinearSpringContact
    from models.friction import Coulomb, CriticalLoad, FrictionLaw
    from models.stokes_drag import StokesDrag

    if isinstance(config, StokesDragConfig):
        return StokesDrag(config.coefficient)
    if isinstance(config, LubricationConfig):
        from models.lubrication import Lubrication

        return Lubrication(
            regularization=config.regularization,
            cutoff_gap=config.cutoff_gap,
            mode=config.mode,
            rotation_stresslet=config.rotation_stresslet,
        )
    if isinstance(config, LinearSpringContactConfig):
        friction: FrictionLaw | None = None
        if isinstance(config.friction, CriticalLoadConfig):
            friction = CriticalLoad(
                config.friction.mu, config.friction.critical_load, config.friction.bound
            )
        elif isinstance(config.friction, CoulombConfig):
            friction = Coulomb(config.friction.mu_static, config.friction.mu_dynamic)
        kt = config.kt if config.kt is not None else 0.5 * config.kn
        dashpot = None
        if config.dashpot is not None:
            dashpot = ContactDashpot(
                relaxation_time=config.dashpot.relaxation_time,
                regularization=config.dashpot.regularization,
                tangential=config.dashpot.tangential,
            )
        return LinearSpringContact(config.kn, kt, friction, dashpot)
    raise ConfigError(f"unknown model config {config!r}")


def build_control(scene: SceneConfig) -> Control:
    """The shear control of a scene."""
    if isinstance(scene.control, RateControlConfig):
        return RateControl(scene.control.shear_rate)
    return StressControl(scene.control.stress)


def jam_criterion(scene: SceneConfig) -> JamCriterion | StandstillCriterion | None:
    """When the scene's run counts as jammed (``run.jam_test`` and its keys).

    ``viscosity``: the ``run.jam_viscosity`` threshold over ``run.jam_strain`` (None
    when the threshold is null); ``standstill``: the state test over
    ``run.jam_window``, by default :func:`framework.jamming.standstill_window` of the
    scene's stiffest spring, lubrication regularisation and dashpot.
    """
    run = scene.run
    if run.jam_test == "standstill":
        window = run.jam_window
        if window is None:
            springs = [m for m in scene.models if m.type == "linear_spring_contact"]
            if not springs:
                raise ConfigError("run.jam_test standstill needs run.jam_window without springs")
            lubrication = [m for m in scene.models if m.type == "lubrication"]
            dashpot = springs[0].dashpot
            window = standstill_window(
                springs[0].kn,
                lubrication[0].regularization if lubrication else None,
                dashpot.relaxation_time if dashpot is not None else 0.0,
            )
        return StandstillCriterion(
            window,
            run.jam_still_strain,
            run.jam_still_displacement,
            cycle=run.jam_still_cycle,
        )
    if run.jam_viscosity is None:
        return None
    return JamCriterion(run.jam_viscosity, run.jam_strain)


def run_budget(scene: SceneConfig) -> RunBudget | None:
    """The scene's budget (``run.budget_steps``, ``run.budget_cpu_minutes``), or None."""
    run = scene.run
    if run.budget_steps is None and run.budget_cpu_minutes is None:
        return None
    cpu = None if run.budget_cpu_minutes is None else 60.0 * run.budget_cpu_minutes
    return RunBudget(steps=run.budget_steps, cpu_seconds=cpu)


def relative_gap_floor(scene: SceneConfig) -> float:
    """The relative rule's gap floor delta [reduced gap] (PHYSICS.md §8.7).

    With lubrication its regularisation delta_L: the resistance ``1 / (h + delta_L
    a_bar)`` is what the gap bound resolves. Without it nothing but the creation of a
    contact depends on a gap, and the floor is the reference overlap
    (:data:`framework.step_bounds.REFERENCE_OVERLAP`): a new contact then starts with
    at most ``tolerance`` times the reference force, as the overlap bound allows.
    """
    for model in scene.models:
        if isinstance(model, LubricationConfig):
            return model.regularization
    return REFERENCE_OVERLAP


def build_integrator(scene: SceneConfig) -> tuple[Integrator, StepRule]:
    """The integrator and its step rule."""
    config = scene.integrator
    rule = StepRule(
        config.disp_max,
        config.dt_min,
        config.dt_max,
        config.fixed_dt,
        config.error_tolerance,
        kind=config.step_rule,
        tolerance=config.relative_tolerance,
        gap_floor=relative_gap_floor(scene),
        reversal_floor=config.reversal_floor,
    )
    integrator: Integrator = (
        PredictorCorrector() if config.type == "predictor_corrector" else Euler(config.springs)
    )
    return integrator, rule


#: built-in observers: type -> "module:Class"
BUILTIN_OBSERVERS = {
    "rheology": "observers.rheology:Rheology",
    "loops": "observers.loops:Loops",
    "rigidity": "observers.rigidity:Rigidity",
    "mcap": "observers.mcap_log:McapLog",
    "rerun": "observers.rerun_log:RerunLog",
    "checkpoint": "observers.checkpoint_writer:CheckpointWriter",
}


def import_object(path: str, what: str) -> Any:
    """Import ``package.module:Name``; errors name the path and what is missing."""
    module_name, _, attribute = path.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise ConfigError(
            f"{what}: cannot import module {module_name!r} ({error}); check the import path "
            "and that the package is installed or on PYTHONPATH"
        ) from None
    except Exception as error:  # the module itself fails: a user's observer, not loopdem
        raise ConfigError(
            f"{what}: importing module {module_name!r} failed: {type(error).__name__}: {error}"
        ) from error
    if not hasattr(module, attribute):
        raise ConfigError(f"{what}: module {module_name!r} has no attribute {attribute!r}")
    return getattr(module, attribute)


def build_observer(config: ObserverConfig, position: int) -> Observer:
    """One observer from its config (every field but ``type`` becomes a keyword argument)."""
    where = f"observers.{position}"
    if isinstance(config, CustomObserverConfig):
        cls = import_object(config.path, f"{where}.path")
        options: dict[str, Any] = {"every": config.every, **config.options}
    else:
        cls = import_object(BUILTIN_OBSERVERS[config.type], where)
        options = config.model_dump(exclude={"type"})
    if not (isinstance(cls, type) and issubclass(cls, Observer)):
        raise ConfigError(f"{where}: {cls!r} is not a subclass of framework.observer.Observer")
    try:
        return cls(**options)
    except TypeError as error:
        raise ConfigError(f"{where}: cannot build {cls.__name__}: {error}") from None
    except Exception as error:  # a user's observer that refuses its options
        raise ConfigError(
            f"{where}: cannot build {cls.__name__}: {type(error).__name__}: {error}"
        ) from error


def build_simulation(scene: SceneConfig, output_dir: str | Path | None = None) -> Simulation:
    """Build the simulation a scene describes.

    Parameters
    ----------
    scene : SceneConfig
        A validated scene.
    output_dir : str or Path, optional
        Where observers write their files (``Simulation.output_dir``).
    """
    problem = unavailable_backend(scene.run.solver)
    if problem is not None:
        raise ConfigError(f"run.solver: {problem}")
    observers = [build_observer(o, k) for k, o in enumerate(scene.observers)]
    models = [build_model(m) for m in scene.models]
    integrator, rule = build_integrator(scene)
    state = initial_state(scene)
    try:
        sim = Simulation(
            state,
            models,
            build_control(scene),
            integrator=integrator,
            step_rule=rule,
            observers=observers,
            stress_volume_thickness=scene.stress.volume_thickness,
            einstein=scene.stress.einstein,
            overlap_limit=scene.run.overlap_limit,
            solver_backend=scene.run.solver,
            jamming=jam_criterion(scene),
            budget=run_budget(scene),
        )
    except (InstabilityError, ValueError) as error:
        raise ConfigError(
            f"particles: the initial configuration cannot start a run: {error}. Relax the "
            "configuration (or raise run.overlap_limit) before running it"
        ) from None
    sim.output_dir = Path(output_dir) if output_dir is not None else None
    sim.scene = scene
    return sim
