"""Scene files: YAML validated by pydantic (DESIGN.md "Configuration").

A scene names the particles, the shear control, the force models (a list with
``type:`` selectors), the integrator, the stress conventions, the run length
and the observers. Unknown keys and out-of-range values are errors naming the
key, the value and the allowed range. Units are those of PHYSICS.md: lengths in
the small radius a, stress in sigma0, rates in gd0, forces in F0.

YAML is read by :mod:`framework.safe_yaml` (safe constructors, bounded aliases,
duplicate keys refused): a scene cannot run code, except an observer it names by
import path (``type: custom``), which is imported. NaN and infinities are refused
everywhere in a scene.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from framework.dotted_keys import index_path, set_key
from framework.errors import ConfigError
from framework.safe_yaml import read_yaml_file, reject_non_finite


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# --- particles ------------------------------------------------------------------------
class ParticlesConfig(_Strict):
    """Initial configuration: a random bidisperse packing or a file."""

    n: int | None = Field(None, ge=2, description="number of particles (random packing)")
    area_fraction: float | None = Field(
        None, gt=0.0, le=0.9, description="phi = sum pi a^2 / (lx ly), in (0, 0.9]"
    )
    size_ratio: float = Field(1.4, ge=1.0, le=100.0, description="large/small radius, in [1, 100]")
    small_area_share: float = Field(0.5, gt=0.0, lt=1.0, description="area share of small ones")
    aspect_ratio: float = Field(1.0, gt=0.0, description="lx / ly")
    file: Path | None = Field(
        None, description="loopdem .npz or LF_DEM configuration file (instead of n/phi)"
    )

    @model_validator(mode="after")
    def _source(self) -> ParticlesConfig:
        if self.file is None and (self.n is None or self.area_fraction is None):
            raise ValueError(
                "give either 'file' (an initial configuration) or both 'n' and 'area_fraction'"
            )
        if self.file is not None and (self.n is not None or self.area_fraction is not None):
            raise ValueError("'file' excludes 'n' and 'area_fraction' (they come from the file)")
        return self


# --- control --------------------------------------------------------------------------
class StressControlConfig(_Strict):
    """Imposed shear stress sigma~ [sigma0]."""

    type: Literal["stress"]
    stress: float = Field(gt=0.0, description="imposed shear stress in sigma0, > 0")


class RateControlConfig(_Strict):
    """Imposed shear rate [gd0]."""

    type: Literal["rate"]
    shear_rate: float = Field(description="imposed shear rate in gd0, non-zero")

    @model_validator(mode="after")
    def _nonzero(self) -> RateControlConfig:
        if self.shear_rate == 0:
            raise ValueError("shear_rate must be non-zero")
        return self


ControlConfig = Annotated[StressControlConfig | RateControlConfig, Field(discriminator="type")]


# --- models ---------------------------------------------------------------------------
class StokesDragConfig(_Strict):
    """One-body Stokes drag (PHYSICS.md §3)."""

    type: Literal["stokes_drag"]
    coefficient: float = Field(1.0, gt=0.0, description="LF_DEM sd_coeff")


class LubricationConfig(_Strict):
    """Regularised pairwise lubrication (PHYSICS.md §4)."""

    type: Literal["lubrication"]
    regularization: float = Field(1e-3, gt=0.0, lt=1.0, description="delta_L")
    cutoff_gap: float = Field(0.5, gt=0.0, lt=1.0, description="xi_max, reduced gap")
    mode: Literal["tangential", "normal"] = "tangential"
    rotation_stresslet: Literal["jeffrey", "lfdem"] = "jeffrey"


class CriticalLoadConfig(_Strict):
    """Critical Load Model friction (PHYSICS.md §6.4)."""

    type: Literal["critical_load"]
    mu: float = Field(ge=0.0, description="friction coefficient")
    critical_load: float = Field(1.0, gt=0.0, description="F0 in force units")
    bound: Literal["mu_(Fn-F0)", "mu_Fn"] = "mu_(Fn-F0)"


class CoulombConfig(_Strict):
    """Plain Coulomb friction."""

    type: Literal["coulomb"]
    mu_static: float = Field(ge=0.0)
    mu_dynamic: float | None = Field(None, ge=0.0)


FrictionConfig = Annotated[CriticalLoadConfig | CoulombConfig, Field(discriminator="type")]


class DashpotConfig(_Strict):
    """Implicit contact dashpot (PHYSICS.md §6.2).

    ``relaxation_time > 0`` gives C_n = 4 kn tau; ``relaxation_time <= 0`` means
    "lubrication at contact", C_n = 1 / regularization. C_t = ln(1 / regularization).
    """

    relaxation_time: float = Field(1e-3, description="tau_n [1/gd0]; <= 0: lubrication at contact")
    regularization: float = Field(1e-3, gt=0.0, lt=1.0, description="delta_L for C_n and C_t")
    tangential: bool = Field(True, description="include the tangential (YA/YB/YC) dashpot")


class LinearSpringContactConfig(_Strict):
    """Linear-spring contacts (PHYSICS.md §6)."""

    type: Literal["linear_spring_contact"]
    kn: float = Field(gt=0.0, description="normal stiffness [F0/a], > 0")
    kt: float | None = Field(None, gt=0.0, description="tangential stiffness [F0/a]; default kn/2")
    friction: FrictionConfig | None = None
    dashpot: DashpotConfig | None = None


ModelConfig = Annotated[
    StokesDragConfig | LubricationConfig | LinearSpringContactConfig,
    Field(discriminator="type"),
]


# --- integration, stress conventions, run ---------------------------------------------
class IntegratorConfig(_Strict):
    """Time integration (PHYSICS.md §8)."""

    type: Literal["euler", "predictor_corrector"] = "euler"
    disp_max: float = Field(1e-3, gt=0.0, le=0.1, description="max displacement per step [a]")
    dt_min: float | None = Field(None, gt=0.0)
    dt_max: float | None = Field(None, gt=0.0)
    fixed_dt: float | None = Field(None, gt=0.0, description="constant step instead of disp_max")
    springs: Literal["explicit", "implicit"] = Field(
        "explicit",
        description="contact springs: explicit (stable below 2 tau) or implicit (PHYSICS.md §6.6)",
    )
    error_tolerance: float | None = Field(
        None,
        gt=0.0,
        description="error-controlled step: largest local displacement error per step [a] "
        "(PHYSICS.md §8.6; euler only); null: the disp_max rule",
    )
    step_rule: Literal["displacement", "relative"] = Field(
        "displacement",
        description="what sets the step: displacement (disp_max, PHYSICS.md §8.3) or "
        "relative (per-pair bounds scaled by relative_tolerance, §8.7)",
    )
    relative_tolerance: float = Field(
        0.1,
        gt=0.0,
        le=1.0,
        description="the relative rule's tolerance: the fraction of its own scale that a "
        "pair's gap, spring force or normal may change by in one step (PHYSICS.md §8.7)",
    )
    reversal_floor: float | None = Field(
        None,
        gt=0.0,
        description="slip-reversal bound (PHYSICS.md §8.9): a sliding contact whose slip "
        "opposes its stretch undoes at most max(|stretch|, reversal_floor) [a] of it per "
        "step, so its Coulomb force cannot flip sign within one step; null: no such bound",
    )

    @model_validator(mode="after")
    def _clamps(self) -> IntegratorConfig:
        if self.error_tolerance is not None and self.type != "euler":
            raise ValueError(
                "error_tolerance is implemented for the euler integrator; set type: euler"
            )
        if self.step_rule == "relative" and self.fixed_dt is not None:
            raise ValueError("fixed_dt excludes step_rule: relative (a fixed step has no rule)")
        if self.error_tolerance is not None and self.fixed_dt is not None:
            raise ValueError("fixed_dt excludes error_tolerance (a fixed step is not controlled)")
        if self.springs == "implicit" and self.type != "euler":
            raise ValueError(
                "springs: implicit is implemented for the euler integrator; set type: euler"
            )
        if self.dt_min is not None and self.dt_max is not None and self.dt_min > self.dt_max:
            raise ValueError(f"dt_min ({self.dt_min}) must not exceed dt_max ({self.dt_max})")
        if self.fixed_dt is not None and (self.dt_min is not None or self.dt_max is not None):
            raise ValueError("fixed_dt excludes dt_min and dt_max (a fixed step has no clamps)")
        if self.fixed_dt is not None and self.reversal_floor is not None:
            raise ValueError("fixed_dt excludes reversal_floor (a fixed step has no bounds)")
        return self


class StressConfig(_Strict):
    """Stress conventions (PHYSICS.md §2–3)."""

    volume_thickness: float = Field(1.0, gt=0.0, description="V = lx ly thickness [a]")
    einstein: Literal["none", "consistent", "literal_2d"] = "none"


class CheckpointScheduleConfig(_Strict):
    """When every run writes checkpoints (besides the one at its end).

    A checkpoint is written once ``strain_fraction`` of the run's length (strain,
    or time for a run given by ``time``) or ``wall_minutes`` of wall clock have
    passed since the last one, whichever comes first; the strain at the samples of
    the scene's observers, the wall clock also between them (a checkpoint changes no
    step).
    """

    strain_fraction: float = Field(
        0.1, gt=0.0, le=1.0, description="share of the run's length between checkpoints"
    )
    wall_minutes: float = Field(10.0, gt=0.0, description="wall-clock minutes between checkpoints")


class RunConfig(_Strict):
    """Run length and safety limits."""

    strain: float | None = Field(None, gt=0.0, description="strain to run")
    time: float | None = Field(None, gt=0.0, description="time to run [1/gd0]")
    overlap_limit: float = Field(0.1, gt=0.0, le=1.0, description="stop when d/a_bar exceeds it")
    solver: Literal["auto", "cholmod", "superlu", "pardiso"] = Field(
        "auto",
        description="sparse backend: auto = CHOLMOD (cvxopt) when installed, else SuperLU; "
        "pardiso = Intel MKL's PARDISO (pip install mkl), faster and threaded",
    )
    jam_viscosity: float | None = Field(
        1e7,
        gt=1.0,
        description="stress control: stop as jammed when the mean eta_r over the window "
        "jam_strain * jam_viscosity / sigma~ exceeds this (null: never)",
    )
    jam_strain: float = Field(
        0.01, gt=0.0, description="strain a flowing run advances within the jam window"
    )
    jam_test: Literal["viscosity", "standstill"] = Field(
        "viscosity",
        description="stress control: viscosity = the jam_viscosity threshold; standstill = "
        "jammed when strain, non-affine displacements and contacts stand still over "
        "jam_window (framework.jamming, PHYSICS.md §8.8)",
    )
    jam_window: float | None = Field(
        None,
        gt=0.0,
        description="standstill window W [1/gd0] (null: 1000 contact relaxation times, "
        "framework.jamming.standstill_window)",
    )
    jam_still_strain: float = Field(
        1e-5, gt=0.0, description="standstill: largest strain change within the window"
    )
    jam_still_displacement: float = Field(
        1e-3, gt=0.0, description="standstill: largest non-affine displacement [a] in the window"
    )
    jam_still_cycle: int = Field(
        4,
        ge=1,
        description="standstill: longest cycle of the step [steps] that counts as standing "
        "still (each step against the state whole periods before it; 1: no cycle)",
    )
    budget_steps: int | None = Field(
        None,
        gt=0,
        description="stop as 'undecided (creeping)' at this step count (the run's step, "
        "restored by a resume) if it neither reached its length nor jammed (null: none)",
    )
    budget_cpu_minutes: float | None = Field(
        None,
        gt=0.0,
        description="stop as 'undecided (creeping)' after this much CPU time of stepping, "
        "the segments before a resume included (null: none)",
    )
    checkpoints: CheckpointScheduleConfig | Literal[False] = Field(
        CheckpointScheduleConfig(), description="periodic checkpoints; false (or off): none"
    )

    @model_validator(mode="after")
    def _length(self) -> RunConfig:
        if self.strain is None and self.time is None:
            raise ValueError("give the run length as 'strain' or 'time'")
        return self


# --- observers ------------------------------------------------------------------------
class _ObserverBase(_Strict):
    every: float = Field(0.1, gt=0.0, description="sampling interval in strain")


def _check_finer(scalars_every: float | None, every: float) -> None:
    """Refuse a logger's scalars interval ``scalars_every`` [strain] coarser than ``every``."""
    if scalars_every is not None and scalars_every > every:
        raise ValueError(f"scalars_every ({scalars_every}) must not exceed every ({every})")


class RheologyObserverConfig(_ObserverBase):
    """Per-sample scalars, written to rheology.csv at the end."""

    type: Literal["rheology"]


class LoopsObserverConfig(_ObserverBase):
    """Loop decomposition of the frictional network."""

    type: Literal["loops"]
    max_order: int = Field(8, ge=3, le=16, description="largest loop order, >= 3")
    method: Literal["paper", "cycle_basis", "faces"] = "paper"


class RigidityObserverConfig(_ObserverBase):
    """Pebble-game rigid clusters of the frictional network (observers.rigidity.Rigidity)."""

    type: Literal["rigidity"]
    model: Literal["disks", "bodies", "points"] = Field(
        "disks", description="disks with their geometry, Henkes et al.'s (3,3) bodies, or points"
    )
    network: Literal["frictional", "all"] = Field(
        "frictional", description="frictional contacts (the loops' network) or all contacts"
    )
    min_size: int = Field(2, ge=2, description="smallest cluster counted [particles]")


class McapObserverConfig(_ObserverBase):
    """MCAP run log (observers.mcap_log.McapLog): scene, scalars, loops, particles, contacts."""

    type: Literal["mcap"]
    filename: str = Field("run.mcap", pattern=r"\.mcap$", description="file in the output folder")
    scalars_every: float | None = Field(
        None, gt=0.0, description="finer strain interval of /rheology/fine, <= every"
    )
    chunk_size_kib: int = Field(128, ge=16, le=4096, description="MCAP chunk size [KiB]")
    compression: Literal["zstd", "lz4", "none"] = "zstd"

    @model_validator(mode="after")
    def _finer(self) -> McapObserverConfig:
        _check_finer(self.scalars_every, self.every)
        return self


class RerunObserverConfig(_ObserverBase):
    """rerun recording (observers.rerun_log.RerunLog): particles, contacts, loops, plots."""

    type: Literal["rerun"]
    filename: str = Field("run.rrd", pattern=r"\.rrd$", description="file in the output folder")
    live: bool = Field(False, description="stream to a running viewer instead of the file")
    url: str | None = Field(None, description="viewer gRPC address (rerun's default if unset)")
    scalars_every: float | None = Field(
        None, gt=0.0, description="finer strain interval of the plotted scalars, <= every"
    )

    @model_validator(mode="after")
    def _finer(self) -> RerunObserverConfig:
        _check_finer(self.scalars_every, self.every)
        return self


class CheckpointObserverConfig(_ObserverBase):
    """Periodic atomic checkpoints in the output folder (observers.checkpoint.Checkpoint).

    ``loopdem run --resume DIR`` continues from the latest. Without one in the
    scene, ``loopdem run`` still writes a checkpoint when the run ends or stops.
    """

    type: Literal["checkpoint"]
    every: float = Field(1.0, gt=0.0, description="strain between checkpoints")
    wall_minutes: float | None = Field(
        10.0,
        gt=0.0,
        description="also write between samples once this many wall-clock minutes passed "
        "without a checkpoint (null: only every 'every' strain)",
    )


class CustomObserverConfig(_ObserverBase):
    """A user observer named by import path ``package.module:ClassName``."""

    type: Literal["custom"]
    path: str = Field(pattern=r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")
    options: dict[str, Any] = Field(default_factory=dict)


ObserverConfig = Annotated[
    RheologyObserverConfig
    | LoopsObserverConfig
    | RigidityObserverConfig
    | McapObserverConfig
    | RerunObserverConfig
    | CheckpointObserverConfig
    | CustomObserverConfig,
    Field(discriminator="type"),
]


class SceneConfig(_Strict):
    """A complete scene."""

    schema_version: Literal[1] = 1
    name: str = Field("scene", pattern=r"^[\w.-]+$", description="run name (a file-name stem)")
    seed: int = Field(0, ge=0)
    particles: ParticlesConfig
    control: ControlConfig
    models: list[ModelConfig] = Field(min_length=1)
    integrator: IntegratorConfig = IntegratorConfig()
    stress: StressConfig = StressConfig()
    run: RunConfig
    observers: list[ObserverConfig] = Field(default_factory=list)

    @model_validator(mode="after")
    def _consistent(self) -> SceneConfig:
        kinds = [m.type for m in self.models]
        for kind in set(kinds):
            if kinds.count(kind) > 1:
                raise ValueError(f"model {kind!r} is listed twice")
        if "stokes_drag" not in kinds:
            raise ValueError("models must include 'stokes_drag' (it makes R_FU positive definite)")
        if "lubrication" in kinds and "linear_spring_contact" not in kinds:
            raise ValueError(
                "lubrication without linear_spring_contact lets particles overlap freely; "
                "add a linear_spring_contact model"
            )
        return self


def key_path(loc: tuple[int | str, ...], data: Any) -> str:
    """The dotted key of a pydantic error location in ``data``, without the union tags.

    Pydantic puts the ``type`` of a tagged-union entry into the location
    (``control.stress.stress`` for the ``stress`` of ``control: {type: stress}``);
    walking the data drops it, so the path is the one the user wrote and ``--set``
    takes.

    Examples
    --------
    >>> key_path(("control", "stress", "stress"), {"control": {"type": "stress", "stress": -1}})
    'control.stress'
    >>> key_path(("models", 0, "lubrication", "mode"), {"models": [{"type": "lubrication"}]})
    'models.0.mode'
    """
    parts: list[str] = []
    node = data
    tag_seen = False  # the tag of ``node`` dropped already
    for part in loc:
        if isinstance(node, dict) and not tag_seen and node.get("type") == part:
            tag_seen = True
            continue
        parts.append(str(part))
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        else:
            node = None
        tag_seen = False
    return ".".join(parts)


def _origin(location: str, overrides: dict[str, str], source: str) -> tuple[str | None, str]:
    """Who set the key at ``location``: an override's label (with the key left to say), or None."""
    for path, label in overrides.items():
        if location == path:
            return label, ""
        if location.startswith(path + "."):
            return label, location
        if location and path.startswith(location + "."):
            return f"{source} with {label}", location
    return None, location


def format_validation_errors(
    error: ValidationError,
    source: str,
    what: str = "scene",
    data: Any = None,
    overrides: dict[str, str] | None = None,
) -> str:
    """A pydantic validation error in one line: the source, then each dotted key and problem.

    Parameters
    ----------
    error : ValidationError
        What pydantic raised.
    source : str
        The file (or label) validated, first in the line.
    what : str
        What kind of file it is (``"scene"``, ``"sweep"``).
    data : Any, optional
        The data validated: the union tags pydantic puts into error locations are
        dropped from the keys (:func:`key_path`).
    overrides : dict[str, str], optional
        Keys set on the command line (list entries by index) -> how the user gave
        them (``"--set control.stress"``): a problem at, below or above such a key is
        blamed on that, not on ``source``.
    """
    items = []
    origins = []
    for item in error.errors():
        origin, location = _origin(key_path(tuple(item["loc"]), data), overrides or {}, source)
        origins.append(origin)
        value = item.get("input")
        shown = ""
        if not isinstance(value, dict | list):
            text = repr(value)
            shown = f" (got {text if len(text) <= 60 else text[:57] + '...'})"
        message = item["msg"].removeprefix("Value error, ")  # a validator's own sentence
        if origin is None:
            location = location or "(top level)"
        items.append(f"{location}: {message}{shown}" if location else f"{message}{shown}")
    if len(items) == 1:
        return f"{origins[0] or source}: {items[0]}"
    return f"{source}: {len(items)} problems in the {what}: " + "; ".join(
        f"{origin}: {text}" if origin else text for origin, text in zip(origins, items, strict=True)
    )


def parse_scene(
    data: Any, source: str = "scene", overrides: dict[str, str] | None = None
) -> SceneConfig:
    """Validate a scene given as a mapping; raise :class:`ConfigError` naming each problem.

    ``overrides`` (dotted key with list entries by index -> label) names the keys
    set on the command line, blamed for their own problems.
    """
    if data is None:
        raise ConfigError(f"{source}: the scene is empty")
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: a scene must be a YAML mapping, got {type(data).__name__}")
    reject_non_finite(data, source)
    try:
        return SceneConfig.model_validate(data)
    except ValidationError as error:
        raise ConfigError(
            format_validation_errors(error, source, data=data, overrides=overrides)
        ) from None


def load_scene(
    path: str | Path,
    overrides: dict[str, Any] | None = None,
    labels: dict[str, str] | None = None,
) -> SceneConfig:
    """Read and validate a YAML scene file (:func:`framework.safe_yaml.read_yaml_file`).

    Parameters
    ----------
    path : str or Path
        The scene file.
    overrides : dict, optional
        Dotted keys to replace before validation (:func:`framework.dotted_keys.set_key`:
        list entries by index or type), e.g. ``{"run.strain": 2.0,
        "models.linear_spring_contact.kn": 3000}``. A relative ``particles.file`` is
        resolved against the scene's folder.
    labels : dict, optional
        How the user gave each override (``{"run.strain": "--strain"}``); by default
        ``--set KEY``. A problem with an override's value names it, not the file.
    """
    path = Path(path)
    data = read_yaml_file(path, "scene")
    blamed = apply_overrides(data, str(path), overrides, labels)
    if isinstance(data, dict):
        particles = data.get("particles")
        if isinstance(particles, dict) and particles.get("file"):
            file = Path(str(particles["file"]))
            if not file.is_absolute():
                particles["file"] = str(path.parent / file)
    return parse_scene(data, str(path), blamed)


def apply_overrides(
    data: Any,
    source: str,
    overrides: dict[str, Any] | None = None,
    labels: dict[str, str] | None = None,
) -> dict[str, str]:
    """Set the dotted ``overrides`` in ``data`` (a scene mapping, changed in place).

    ``overrides`` and ``labels`` are those of :func:`load_scene`; ``source`` names
    where ``data`` came from in an error. Returns the label of each overridden path,
    for :func:`parse_scene` to name an override's bad value by it.
    """
    blamed: dict[str, str] = {}
    if isinstance(data, dict):
        for key, value in (overrides or {}).items():
            label = (labels or {}).get(key, f"--set {key}")
            reject_non_finite({key: value}, label)
            try:
                set_key(data, key, value)
            except ConfigError as error:
                raise ConfigError(f"{source}: override {error}") from None
            blamed[index_path(data, key)] = label
    return blamed


def dump_scene(scene: SceneConfig) -> str:
    """The fully resolved scene (defaults filled in) as YAML."""
    return yaml.safe_dump(scene.model_dump(mode="json"), sort_keys=False)


#: Scene keys added after sweep results and checkpoints were first written, each with
#: the default that keeps a scene's identity: a scene that leaves the key at this
#: default hashes as it did before the key existed (sweep point ids, the committed
#: results tables, old checkpoints); any other value gives a new identity. In a list
#: (``observers``, ``models``) a path part selects the entries of that ``type``.
IDENTITY_NEUTRAL_DEFAULTS: dict[tuple[str, ...], Any] = {
    ("integrator", "springs"): "explicit",
    ("integrator", "error_tolerance"): None,
    ("integrator", "step_rule"): "displacement",
    ("integrator", "relative_tolerance"): 0.1,
    ("integrator", "reversal_floor"): None,
    ("run", "jam_viscosity"): 1e7,
    ("run", "jam_strain"): 0.01,
    ("run", "jam_test"): "viscosity",
    ("run", "jam_window"): None,
    ("run", "jam_still_strain"): 1e-5,
    ("run", "jam_still_displacement"): 1e-3,
    ("run", "jam_still_cycle"): 4,
    ("run", "budget_steps"): None,
    ("run", "budget_cpu_minutes"): None,
    ("observers", "rerun", "scalars_every"): None,
    ("run", "checkpoints"): {"strain_fraction": 0.1, "wall_minutes": 10.0},
    ("observers", "checkpoint", "wall_minutes"): 10.0,
}


def _drop_default(node: Any, path: tuple[str, ...], default: Any) -> None:
    """Delete the key at ``path`` below ``node`` where it holds ``default``."""
    if isinstance(node, list):
        for entry in node:
            if isinstance(entry, dict) and entry.get("type") == path[0]:
                _drop_default(entry, path[1:], default)
    elif isinstance(node, dict) and path[0] in node:
        if len(path) == 1:
            if node[path[0]] == default:
                del node[path[0]]
        else:
            _drop_default(node[path[0]], path[1:], default)


def scene_identity(scene: SceneConfig) -> dict[str, Any]:
    """The resolved scene as plain data, without keys at an identity-neutral default.

    Every hash of a scene (sweep point ids, checkpoint matching) is taken of this,
    so that adding a key with a default (:data:`IDENTITY_NEUTRAL_DEFAULTS`) changes
    no existing identity.
    """
    data = scene.model_dump(mode="json")
    for path, default in IDENTITY_NEUTRAL_DEFAULTS.items():
        _drop_default(data, path, default)
    return data


def identity_text(scene: SceneConfig) -> str:
    """:func:`scene_identity` as YAML (equal to :func:`dump_scene` without such keys)."""
    return yaml.safe_dump(scene_identity(scene), sort_keys=False)
