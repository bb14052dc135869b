"""The results table of a sweep: the row of a point from its per-sample records, CSV/Parquet.

A row holds the point's parameters and, for each observable, its strain average
after the transient with a block standard error (:mod:`framework.statistics`);
``docs/sweeps.md`` lists the columns.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from framework.config import SceneConfig
from framework.errors import ConfigError
from framework.statistics import integrated_autocorrelation, strain_average
from workflows.sweep.points import SweepPoint

#: Rheology scalars averaged into the table (PHYSICS.md §9; keys of framework.observables).
RHEOLOGY_KEYS = ("eta_r", "shear_rate", "N1", "N2", "pressure", "Z", "Z_mu")


#: Rigidity records averaged into the table (:class:`observers.rigidity.Rigidity`).
RIGIDITY_KEYS = (
    "rigid_clusters",
    "rigid_largest_fraction",
    "rigid_fraction",
    "floppy_modes_per_particle",
)


# --- the row of one point ---------------------------------------------------------------
def _scene_parameters(scene: SceneConfig) -> dict[str, Any]:
    contact = [m for m in scene.models if m.type == "linear_spring_contact"]
    mu = 0.0
    kn = kt = float("nan")
    if contact:
        model = contact[0]
        kn = model.kn
        kt = model.kt if model.kt is not None else 0.5 * model.kn
        friction = model.friction
        if friction is not None:
            mu = friction.mu if friction.type == "critical_load" else friction.mu_static
    control = scene.control
    area_fraction = scene.particles.area_fraction
    return {
        "phi": float(area_fraction) if area_fraction is not None else float("nan"),
        "sigma": float(control.stress) if control.type == "stress" else float("nan"),
        "mu": float(mu),
        "kn": float(kn),
        "kt": float(kt),
        "strain": float(scene.run.strain or float("nan")),
    }


def _steady_viscosity(
    strain: np.ndarray, time_: np.ndarray, sigma: float, transient: float, blocks: int
) -> tuple[float, float, float]:
    """sigma~ / <gd~>_t after the transient, its block error, and <gd~>_t = Δγ/Δt.

    Between equally spaced samples ``sigma (t_k - t_{k-1}) / (γ_k - γ_{k-1})`` is the
    viscosity of the interval; their strain average is ``sigma Δt / Δγ`` over the
    kept window, and its block error is the error of the steady viscosity.
    """
    keep = strain > transient
    index = np.flatnonzero(keep)
    if len(index) < 2 or not math.isfinite(sigma):
        return float("nan"), float("nan"), float("nan")
    # the run starts at strain 0, time 0: the first interval ends at the first sample
    strain, time_ = np.r_[0.0, strain], np.r_[0.0, time_]
    first = index[0]  # the sample before the first kept one (shifted by the prepended 0)
    s, t = strain[first : index[-1] + 2], time_[first : index[-1] + 2]
    interval_eta = sigma * np.diff(t) / np.diff(s)
    average = strain_average(s[1:], interval_eta, transient=-math.inf, blocks=blocks)
    rate = float((s[-1] - s[0]) / (t[-1] - t[0]))
    return average.mean, average.error, rate


def point_row(
    series: Mapping[str, np.ndarray],
    scene: SceneConfig,
    transient: float,
    blocks: int,
    values: Mapping[str, Any] | None = None,
    point_id: str = "",
) -> dict[str, Any]:
    """The results-table row of one point from its per-sample records.

    Parameters
    ----------
    series : mapping
        ``n_particles`` and the records ``rheology/<key>`` (scalars of
        :mod:`framework.observables`), ``loops/<key>`` (:meth:`Loops.as_arrays`)
        and ``rigidity/<key>`` (:meth:`Rigidity.as_arrays`), as in ``series.npz``.
    scene : SceneConfig
        The point's scene (phi, sigma~, mu, kn are read from it).
    transient : float
        Strain discarded before averaging.
    blocks : int
        Blocks of the standard error (:func:`framework.statistics.strain_average`).
    values : mapping, optional
        Varied and derived values, copied into the row under their dotted keys.
    point_id : str
        The point id.

    Returns
    -------
    dict
        ``point_id``, ``status``, the dotted keys, ``n_particles``, ``phi``, ``sigma``
        [sigma0], ``mu``, ``kn``, ``kt`` [F0/a], ``strain``, ``transient``,
        ``samples``; for each observable X a strain average ``X_mean`` and its
        standard error ``X_err``: eta_r, shear_rate [gd0], N1, N2, pressure
        [sigma0], Z, Z_mu [contacts per particle]; isolated, connected [edges],
        n_3 .. n_<max> [loops] and the same per particle (``n_3_per_particle``);
        stress_3 .. stress_<max>, stress_connected, stress_isolated [sigma0]. Also
        ``eta_steady_mean/err`` = sigma~ / <gd~>_t, ``shear_rate_steady`` =
        Δγ/Δt [gd0], ``max_overlap_max`` [a_bar], ``eta_r_drift`` (second-half
        mean minus first-half mean of eta_r after the transient, in units of
        their combined error: a stationarity check), ``eta_r_tau_strain`` (the
        integrated autocorrelation of eta_r, in strain) and ``block_strain`` (the
        strain of one error block: the errors hold when it is several tau). With a
        rigidity observer: :data:`RIGIDITY_KEYS` (rigid clusters, largest-cluster
        fraction, fraction of particles in clusters, floppy modes per particle) the
        same way.
    """
    n = int(np.asarray(series["n_particles"]))
    row: dict[str, Any] = {"point_id": point_id, "status": "completed", "error": ""}
    for key, value in (values or {}).items():
        row[key] = value
    row["n_particles"] = n
    row.update(_scene_parameters(scene))
    row.update({f"integrator.{k}": v for k, v in scene.integrator.model_dump(mode="json").items()})
    row["transient"] = float(transient)
    strain = np.asarray(series["rheology/strain"], dtype=np.float64)
    row["strain_reached"] = float(strain[-1]) if len(strain) else float("nan")
    row["samples"] = int(np.count_nonzero(strain > transient))
    row["blocks"] = int(blocks)

    def put(name: str, samples_strain: np.ndarray, values_: np.ndarray) -> None:
        average = strain_average(samples_strain, values_, transient, blocks)
        row[f"{name}_mean"] = average.mean
        row[f"{name}_err"] = average.error

    for key in RHEOLOGY_KEYS:
        column = series.get(f"rheology/{key}")
        if column is None:
            row[f"{key}_mean"] = row[f"{key}_err"] = float("nan")
        else:
            put(key, strain, np.asarray(column, dtype=np.float64))
    eta, eta_err, rate = _steady_viscosity(
        strain, np.asarray(series["rheology/time"]), row["sigma"], transient, blocks
    )
    if not math.isfinite(row["sigma"]):  # rate control: the viscosity is the mean eta_r
        eta, eta_err = row["eta_r_mean"], row["eta_r_err"]
        rate = row["shear_rate_mean"]
    row["eta_steady_mean"], row["eta_steady_err"], row["shear_rate_steady"] = eta, eta_err, rate
    overlap = series.get("rheology/max_overlap")
    kept = strain > transient
    row["max_overlap_max"] = (
        float(np.max(overlap[kept])) if overlap is not None and kept.any() else float("nan")
    )
    row["eta_r_drift"] = _drift(strain, np.asarray(series["rheology/eta_r"]), transient)
    # blocks must outlast the correlation of the samples for the errors to hold
    spacing = float(np.median(np.diff(strain[kept]))) if kept.sum() > 1 else float("nan")
    eta_kept = np.asarray(series["rheology/eta_r"], dtype=np.float64)[kept]
    row["eta_r_tau_strain"] = integrated_autocorrelation(eta_kept) * spacing
    row["block_strain"] = int(kept.sum()) * spacing / blocks
    loop_strain = series.get("loops/strain")
    orders = sorted(
        int(k.split("_")[1]) for k in series if re.fullmatch(r"loops/n_\d+", k)
    ) or list(range(3, 9))
    names = ["isolated", "connected"] + [f"n_{order}" for order in orders]
    stresses = [f"stress_{order}" for order in orders] + ["stress_connected", "stress_isolated"]
    for key in names + stresses:
        column = series.get(f"loops/{key}")
        if column is None or loop_strain is None:
            row[f"{key}_mean"] = row[f"{key}_err"] = float("nan")
            if key in names:
                row[f"{key}_per_particle_mean"] = row[f"{key}_per_particle_err"] = float("nan")
            continue
        column = np.asarray(column, dtype=np.float64)
        put(key, np.asarray(loop_strain), column)
        if key in names:
            put(f"{key}_per_particle", np.asarray(loop_strain), column / n)
    rigidity_strain = series.get("rigidity/strain")
    if rigidity_strain is not None:
        for key in RIGIDITY_KEYS:
            put(key, np.asarray(rigidity_strain), np.asarray(series[f"rigidity/{key}"], float))
    return row


def _drift(strain: np.ndarray, values: np.ndarray, transient: float) -> float:
    kept = np.asarray(values, dtype=np.float64)[strain > transient]
    kept = kept[np.isfinite(kept)]
    if len(kept) < 8:
        return float("nan")
    first, second = np.array_split(kept, 2)
    a = strain_average(np.arange(len(first)), first, -1.0, blocks=4)
    b = strain_average(np.arange(len(second)), second, -1.0, blocks=4)
    spread = math.hypot(a.error, b.error)
    return float((b.mean - a.mean) / spread) if spread > 0 else float("nan")


def failed_row(point: SweepPoint, error: str) -> dict[str, Any]:
    """The row of a failed point: its parameters, status ``failed`` and the error.

    Parameters
    ----------
    point : SweepPoint
        The point.
    error : str
        The error message.

    Returns
    -------
    dict
        Parameters and ``status``/``error``; the averages are missing (NaN in the table).
    """
    row: dict[str, Any] = {"point_id": point.id, "status": "failed", "error": error}
    row.update(point.values)
    row.update(point.derived)
    row.update(_scene_parameters(point.scene))
    return row


# --- the results table ------------------------------------------------------------------
def write_table(
    rows: Sequence[Mapping[str, Any]],
    out_dir: str | Path,
    parquet: bool = True,
    stem: str = "results",
) -> tuple[Path, Path]:
    """Write ``results.csv`` and ``results.parquet`` (one row per point).

    Parameters
    ----------
    rows : sequence of mapping
        Rows. A missing entry of a float column becomes NaN (``nan`` in the CSV, as
        the averages of a point without that series); of any other column, a null
        (empty in the CSV).
    out_dir : str or Path
        Folder of the tables.
    parquet : bool
        Also write the Parquet file.
    stem : str
        File name stem of the tables.

    Returns
    -------
    (Path, Path)
        The CSV and Parquet files.
    """
    import pyarrow as pa
    import pyarrow.csv as pa_csv
    import pyarrow.parquet as pq

    columns: list[str] = []
    for row in rows:
        columns.extend(k for k in row if k not in columns)
    data: dict[str, list[Any]] = {}
    for column in columns:
        entries = [row.get(column) for row in rows]
        numeric = all(
            e is None or (isinstance(e, int | float | np.number) and not isinstance(e, bool))
            for e in entries
        )
        if numeric and any(isinstance(e, float | np.floating) for e in entries):
            entries = [float("nan") if e is None else float(e) for e in entries]
        elif not numeric:
            entries = [
                None if e is None else str(e) if not isinstance(e, bool) else e for e in entries
            ]
        data[column] = entries
    table = pa.table(data)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, parquet_path = out / f"{stem}.csv", out / f"{stem}.parquet"
    pa_csv.write_csv(table, csv_path)
    if parquet:
        pq.write_table(table, parquet_path)
    return csv_path, parquet_path


def read_table(path: str | Path) -> dict[str, np.ndarray]:
    """Read a results table (CSV or Parquet, or the folder holding one).

    Parameters
    ----------
    path : str or Path
        ``results.parquet``, ``results.csv`` or a sweep output folder.

    Returns
    -------
    dict[str, ndarray]
        One array per column: numeric columns as float64 with NaN for missing
        entries, others as object arrays of str.
    """
    import pyarrow as pa
    import pyarrow.csv as pa_csv
    import pyarrow.parquet as pq

    path = Path(path)
    if path.is_dir():
        for name in ("results.parquet", "results.csv"):
            if (path / name).is_file():
                path = path / name
                break
        else:
            raise ConfigError(f"{str(path)!r} holds no results.parquet or results.csv")
    if not path.is_file():
        raise ConfigError(f"results table {str(path)!r} does not exist")
    table = pq.read_table(path) if path.suffix == ".parquet" else pa_csv.read_csv(path)
    out: dict[str, np.ndarray] = {}
    for name in table.column_names:
        column = table.column(name)
        if pa.types.is_integer(column.type) or pa.types.is_floating(column.type):
            out[name] = np.array(
                [np.nan if v is None else v for v in column.to_pylist()], dtype=np.float64
            )
        elif pa.types.is_null(column.type):
            out[name] = np.full(len(column), np.nan)
        else:
            out[name] = np.array(
                ["" if v is None else str(v) for v in column.to_pylist()], dtype=object
            )
    return out


#: what a point's done marker records of its run besides steps and wall time: the
#: project version, the CPU seconds, the steps they cover and the integrator's counters
#: (framework.integrators.StepCounters)
RUN_RECORD_KEYS = (
    "loopdem_version",
    "cpu_s",
    "cpu_steps",
    "redone_for_speed",
    "redone_for_target",
    "stick_slip_flips",
    "critical_load_flips",
    "rate_sign_changes",
)


def run_records(done: Mapping[str, Any]) -> dict[str, Any]:
    """The :data:`RUN_RECORD_KEYS` and ``set_by_<bound>`` counts of a done marker."""
    return {k: v for k, v in done.items() if k in RUN_RECORD_KEYS or k.startswith("set_by_")}


def row_from_records(
    series_file: Path,
    done: Mapping[str, Any],
    scene: SceneConfig,
    transient: float,
    blocks: int,
    values: Mapping[str, Any],
    point_id: str,
) -> dict[str, Any]:
    """The row of a finished point from its per-sample records and its done marker."""
    with np.load(series_file) as stored:
        series = {k: stored[k] for k in stored.files}
    row = point_row(series, scene, transient, blocks, values=values, point_id=point_id)
    row.update(
        steps=done.get("steps"),
        wall_s=done.get("wall_s"),
        truncated=int(bool(done.get("truncated"))),
    )
    row.update(run_records(done))
    if done.get("jammed"):
        mark_jammed(row, float(done.get("strain", math.nan)))
    elif done.get("undecided"):
        mark_undecided(row, float(done.get("strain", math.nan)), series)
    return row


def mark_jammed(row: dict[str, Any], strain: float) -> None:
    """Status ``jammed`` (a result: the run stopped flowing at ``strain``)."""
    row.update(status="jammed", error=f"jammed at strain {strain:.6g}")


#: The status of a point that neither flowed to its strain nor passed the jam test
#: within its budget (``run.budget_steps``, ``run.budget_cpu_minutes``).
UNDECIDED = "undecided (creeping)"


def mark_undecided(row: dict[str, Any], strain: float, series: Mapping[str, Any]) -> None:
    """Status ``undecided (creeping)`` with the point's last numbers.

    The last numbers are the final sample's (taken when the budget ran out):
    ``last_strain``, ``last_eta_r`` (the instantaneous sigma~ / gd~), ``last_Z_mu``,
    ``last_n_3`` and ``last_interval_eta_r``, the mean viscosity sigma~ dt / dgamma
    between the last two samples.
    """
    row.update(status=UNDECIDED, error=f"undecided (creeping) at strain {strain:.6g}")

    def last(key: str, back: int = 1) -> float:
        values = np.asarray(series.get(key, ()), dtype=np.float64)
        return float(values[-back]) if len(values) >= back else math.nan

    strain_step = last("rheology/strain") - last("rheology/strain", 2)
    stress = row.get("sigma")
    interval = (
        float(stress) * (last("rheology/time") - last("rheology/time", 2)) / strain_step
        if stress is not None and strain_step and math.isfinite(strain_step)
        else math.nan
    )
    row.update(
        last_strain=last("rheology/strain"),
        last_eta_r=last("rheology/eta_r"),
        last_Z_mu=last("rheology/Z_mu"),
        last_n_3=last("loops/n_3"),
        last_interval_eta_r=interval,
    )
