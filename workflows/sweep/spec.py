"""The sweep file (``docs/sweeps.md``): its pydantic schema, validated as strictly as a scene.

A sweep names a base scene, the fields to vary (a grid, a list of points, or both),
fields derived from them (:mod:`workflows.sweep.expressions`) and how to average.
Keys are the dotted keys of :mod:`framework.dotted_keys`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from framework.config import format_validation_errors
from framework.dotted_keys import check_key
from framework.errors import ConfigError
from framework.safe_yaml import read_yaml_file, reject_non_finite
from workflows.sweep.expressions import parse_expression, placeholders


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Spacing(_Strict):
    """Evenly spaced values: ``{logspace: [start, stop, num]}`` or ``{linspace: [...]}``.

    Values are rounded to 6 significant digits, so that ids and table entries
    read as written (``logspace: [0.1, 100, 4]`` gives 0.1, 1, 10, 100).
    """

    logspace: tuple[float, float, int] | None = Field(
        None, description="[start, stop, num], geometric; start and stop > 0"
    )
    linspace: tuple[float, float, int] | None = Field(None, description="[start, stop, num]")

    @model_validator(mode="after")
    def _one(self) -> Spacing:
        given = [s for s in (self.logspace, self.linspace) if s is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of 'logspace' or 'linspace'")
        start, stop, num = given[0]
        if num < 1:
            raise ValueError(f"the number of values must be >= 1, got {num}")
        if self.logspace is not None and not (start > 0 and stop > 0):
            raise ValueError(f"logspace needs start and stop > 0, got {start}, {stop}")
        return self

    def values(self) -> list[float]:
        """The values, in order."""
        if self.logspace is not None:
            start, stop, num = self.logspace
            raw = np.geomspace(start, stop, num)
        else:
            assert self.linspace is not None
            start, stop, num = self.linspace
            raw = np.linspace(start, stop, num)
        return [float(f"{v:.6g}") for v in raw]


class TableRule(_Strict):
    """A derived field looked up by the value of another field.

    ``{of: control.stress, table: {0.1: 1000, 100: 10000}}``: numeric keys match
    within a relative 1e-9; every point must find its value in the table.
    """

    of: str = Field(description="dotted key whose value selects the entry")
    table: dict[Any, Any] = Field(min_length=1, description="value of 'of' -> value of the field")

    @field_validator("of")
    @classmethod
    def _key(cls, value: str) -> str:
        return check_key(value)


class AnalysisConfig(_Strict):
    """How the per-sample records of a point are averaged (PHYSICS.md §9 "Averages")."""

    transient: float = Field(ge=0.0, description="start-up strain discarded before averaging")
    blocks: int = Field(8, ge=2, le=1000, description="number of blocks of the standard error")


GridValues = list[Any] | Spacing


class SweepConfig(_Strict):
    """A sweep: a base scene, the points over it and the averaging (module docstring).

    Attributes
    ----------
    base : Path or None
        Scene file; relative paths are relative to the sweep file.
    scene : dict or None
        Inline scene mapping (instead of ``base``).
    set : dict
        Overrides applied to every point (dotted keys).
    grid : dict
        Dotted key -> values; the points are the Cartesian product.
    points : list of dict
        Extra points, each a mapping of dotted keys to values.
    derived : dict
        Dotted key -> expression string or :class:`TableRule`, evaluated in order.
    analysis : AnalysisConfig
        Transient strain and blocks of the averages.
    """

    schema_version: Literal[1] = 1
    name: str = Field("sweep", pattern=r"^[\w.-]+$", description="sweep name (a file-name stem)")
    base: Path | None = Field(None, description="base scene file, relative to the sweep file")
    scene: dict[str, Any] | None = Field(None, description="inline base scene")
    set: dict[str, Any] = Field(default_factory=dict, description="overrides of every point")
    grid: dict[str, GridValues] = Field(default_factory=dict, description="key -> values")
    points: list[dict[str, Any]] = Field(default_factory=list, description="explicit points")
    derived: dict[str, str | TableRule] = Field(
        default_factory=dict, description="key -> expression or table, evaluated in order"
    )
    analysis: AnalysisConfig
    store: Path | None = Field(
        None,
        description="folder of committed results (relative to the sweep file): points "
        "stored there are not run again (workflows.sweep.store)",
    )

    @field_validator("set", "grid", "derived")
    @classmethod
    def _keys(cls, value: dict[str, Any]) -> dict[str, Any]:
        for key in value:
            check_key(key)
        return value

    @field_validator("points")
    @classmethod
    def _point_keys(cls, value: list[dict[str, Any]]) -> list[dict[str, Any]]:
        for point in value:
            if not point:
                raise ValueError("a point must set at least one key")
            for key in point:
                check_key(key)
        return value

    @field_validator("grid")
    @classmethod
    def _nonempty(cls, value: dict[str, GridValues]) -> dict[str, GridValues]:
        for key, values in value.items():
            if isinstance(values, list) and not values:
                raise ValueError(f"grid key {key!r} has no values")
        return value

    @model_validator(mode="after")
    def _consistent(self) -> SweepConfig:
        if (self.base is None) == (self.scene is None):
            raise ValueError("give exactly one of 'base' (a scene file) or 'scene' (inline)")
        if not self.grid and not self.points:
            raise ValueError(
                "the sweep varies nothing: 'grid' is empty and there are no 'points'; give "
                "'grid' at least one key (or list 'points'), or run the scene with loopdem run"
            )
        varied = set(self.grid) | {k for p in self.points for k in p}
        for key in self.set:
            if key in varied:
                raise ValueError(f"key {key!r} is both fixed in 'set' and varied")
        done: list[str] = []
        for key, rule in self.derived.items():
            if key in varied or key in self.set:
                raise ValueError(f"derived key {key!r} is also set or varied; derive it or set it")
            used = placeholders(rule) if isinstance(rule, str) else [rule.of]
            if isinstance(rule, str):
                try:
                    parse_expression(rule)
                except ValueError as error:
                    raise ValueError(f"derived {key!r}: {error}") from None
            for name in used:
                if name in self.derived and name not in done:
                    raise ValueError(
                        f"derived key {key!r} uses {name!r}, which is derived after it; "
                        "list it first"
                    )
            done.append(key)
        return self


# --- loading -------------------------------------------------------------------------
def parse_sweep(data: Any, source: str = "sweep", folder: str | Path | None = None) -> SweepConfig:
    """Validate a sweep given as a mapping.

    Parameters
    ----------
    data : dict
        The sweep mapping (module docstring).
    source : str
        Name used in error messages.
    folder : str or Path, optional
        Folder that a relative ``base`` or ``store`` is resolved against (the
        sweep file's).

    Returns
    -------
    SweepConfig
        With ``base`` and ``store`` made absolute when ``folder`` is given.

    Raises
    ------
    ConfigError
        Naming each problem.
    """
    if data is None:
        raise ConfigError(f"{source}: the sweep file is empty")
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: a sweep must be a YAML mapping, got {type(data).__name__}")
    reject_non_finite(data, source)
    try:
        sweep = SweepConfig.model_validate(data)
    except ValidationError as error:
        raise ConfigError(format_validation_errors(error, source, "sweep", data)) from None
    for key in ("base", "store"):
        value = getattr(sweep, key)
        if value is not None and folder is not None and not value.is_absolute():
            sweep = sweep.model_copy(update={key: (Path(folder) / value).resolve()})
    return sweep


def load_sweep(path: str | Path) -> SweepConfig:
    """Read and validate a sweep file (a relative ``base`` is relative to its folder).

    Parameters
    ----------
    path : str or Path
        The sweep YAML file.

    Returns
    -------
    SweepConfig
        The validated sweep.
    """
    path = Path(path)
    data = read_yaml_file(path, "sweep")
    return parse_sweep(data, str(path), path.parent)
