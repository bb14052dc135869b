"""``loopdem plot RUN``: the time series of a run, or the flow curve of a sweep, as a PNG.

For a run (an ``.mcap`` log, a run folder or a sweep point's folder) one figure
against strain: the relative viscosity, instantaneous and its running steady value
(:func:`framework.statistics.running_viscosity`, sigma~ / <gd~>_t under imposed
stress), the coordination numbers Z and Z_mu, the loop numbers n_3 .. n_8, the
largest overlap (against the 3 % target), the step size and the shear rate. The
start-up strain that the sweep analysis discards (``analysis.transient`` of the
sweep a point belongs to, or ``--transient``) is shaded, and the steady viscosity
after it is drawn as a line.

The series come from the MCAP log (``/rheology/fine`` when written, else
``/rheology``; loops from ``/loops``), which is flushed at every sample: a killed
run, or one still running, is plotted up to its last complete sample. Without a
log, a finished point's ``series.npz`` or a finished run's ``rheology.csv`` is read.

For a sweep folder (``results.csv``) the flow curve eta_r(sigma~) with Z_mu(sigma~),
drawn by :func:`workflows.figures.plots.figure_flow_curves` from the table as it stands
(it is rewritten whenever a point finishes).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from framework.config import SceneConfig, parse_scene
from framework.errors import ConfigError
from framework.statistics import running_viscosity
from observers.log_reader import read_run, run_segments

__all__ = ["RunSeries", "load_series", "plot", "plot_run", "plot_sweep", "sweep_transient"]

#: The overlap the contact stiffness should keep below (guide/models.md, PHYSICS.md §8.5) [a_bar].
OVERLAP_TARGET = 0.03


@dataclass
class RunSeries:
    """The time series of one run, as far as its files go.

    Attributes
    ----------
    source : str
        What was read, and in what state (complete, recovered, ...).
    scalars : dict[str, ndarray]
        Per scalar sample: ``strain``, ``time``, ``eta_r``, ``Z``, ``Z_mu``,
        ``max_overlap``, ``dt``, ``shear_rate`` (the keys of
        :data:`framework.observables.SCALAR_COLUMNS` that were written).
    loops : dict[str, ndarray]
        Per loop sample: ``strain`` and ``n_3 ..`` (empty without loops).
    scene : SceneConfig or None
        The run's scene (for the title and the imposed stress).
    transient : float or None
        Strain discarded by the analysis (None: none known).
    """

    source: str
    scalars: dict[str, np.ndarray]
    loops: dict[str, np.ndarray] = field(default_factory=dict)
    scene: SceneConfig | None = None
    transient: float | None = None

    @property
    def imposed_stress(self) -> float | None:
        """sigma~ [sigma0] under stress control, else None."""
        control = self.scene.control if self.scene is not None else None
        return float(control.stress) if control is not None and control.type == "stress" else None


def sweep_transient(folder: Path) -> float | None:
    """``analysis.transient`` of the sweep a point folder (``DIR/points/<id>``) belongs to."""
    record = folder.resolve().parent.parent / "sweep.yaml"
    if folder.resolve().parent.name != "points" or not record.is_file():
        return None
    data = yaml.safe_load(record.read_text()) or {}
    value = data.get("sweep", {}).get("analysis", {}).get("transient")
    return float(value) if value is not None else None


def _finite_loops(strain: np.ndarray, loops: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    keys = sorted((k for k in loops if k.startswith("n_")), key=lambda k: int(k[2:]))
    if not keys:
        return {}
    present = np.isfinite(loops[keys[0]])
    if not present.any():
        return {}
    return {"strain": strain[present], **{k: loops[k][present] for k in keys}}


def _from_log(path: Path) -> RunSeries:
    run = read_run(path)
    scalars = run.fine if len(run.fine.get("strain", ())) else run.rheology
    if not len(scalars.get("strain", ())):
        raise ConfigError(f"{path}: the run log has no complete sample yet")
    if run.complete:
        state = f"complete, run {run.status or 'status unknown'}"
    else:
        state = "not finished (a running or killed run): read up to its last complete sample"
    kind = "/rheology/fine" if scalars is run.fine else "/rheology"
    source = f"{path} ({kind}, {len(scalars['strain'])} samples; {state})"
    header = run.header
    return RunSeries(
        source,
        dict(scalars),
        _finite_loops(run.strain, run.loops),
        header.scene if header is not None else None,
    )


def _scene_of(folder: Path) -> SceneConfig | None:
    for name in ("scene.resolved.yaml", "scene.yaml"):
        if (folder / name).is_file():
            return parse_scene(yaml.safe_load((folder / name).read_text()), str(folder / name))
    return None


def _from_series_file(folder: Path) -> RunSeries:
    with np.load(folder / "series.npz") as stored:
        series = {key: stored[key] for key in stored.files}
    scalars = {k.split("/", 1)[1]: v for k, v in series.items() if k.startswith("rheology/")}
    loops = {k.split("/", 1)[1]: v for k, v in series.items() if k.startswith("loops/")}
    if "strain" in loops:
        loops = _finite_loops(loops["strain"], loops)
    source = f"{folder / 'series.npz'} ({len(scalars.get('strain', ()))} samples; finished point)"
    return RunSeries(source, scalars, loops, _scene_of(folder))


def _from_csv(folder: Path) -> RunSeries:
    with open(folder / "rheology.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    scalars = {key: np.array([float(r[key]) for r in rows]) for key in (rows[0] if rows else {})}
    source = f"{folder / 'rheology.csv'} ({len(rows)} samples; no loops without a run log)"
    return RunSeries(source, scalars, {}, _scene_of(folder))


def load_series(path: str | Path, transient: float | None = None) -> RunSeries:
    """Read the time series of a run from the best file it has.

    Parameters
    ----------
    path : str or Path
        An ``.mcap`` file, or a run or sweep-point folder: its MCAP log (all
        segments), else ``series.npz``, else ``rheology.csv``.
    transient : float, optional
        Strain to shade as the transient; by default the sweep's
        ``analysis.transient`` for a sweep point, else none.

    Returns
    -------
    RunSeries

    Raises
    ------
    ConfigError
        When the path holds none of these files (the message lists what it looked for).
    """
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{str(path)!r} does not exist (give RUN.mcap or a run folder)")
    if path.is_file():
        series, folder = _from_log(path), path.parent
    elif run_segments(path):
        series, folder = _from_log(path), path
    elif (path / "series.npz").is_file():
        series, folder = _from_series_file(path), path
    elif (path / "rheology.csv").is_file():
        series, folder = _from_csv(path), path
    else:
        raise ConfigError(
            f"{path}: nothing to plot: no run.mcap (an mcap observer logs a run as it goes), "
            "series.npz or rheology.csv (written when a run ends)"
        )
    series.transient = transient if transient is not None else sweep_transient(folder)
    return series


def _title(series: RunSeries) -> str:
    scene = series.scene
    if scene is None:
        return "run"
    parts = [scene.name]
    particles = scene.particles
    if particles.n is not None:
        parts.append(f"N = {particles.n}")
    if particles.area_fraction is not None:
        parts.append(f"phi = {particles.area_fraction:g}")
    stress = series.imposed_stress
    if stress is not None:
        parts.append(f"sigma~ = {stress:g}")
    else:
        parts.append(f"gd~ = {getattr(scene.control, 'shear_rate', math.nan):g}")
    return ", ".join(parts)


def _legend_above(axis: Any, columns: int = 3) -> None:
    """The axis' legend above its top edge, outside the data."""
    axis.legend(
        fontsize=7, frameon=False, loc="lower left", bbox_to_anchor=(0.0, 1.0),
        ncol=columns, borderaxespad=0.2,
    )  # fmt: skip


def draw_run(series: RunSeries) -> Any:
    """The figure of :func:`plot_run` (a matplotlib Figure; the caller closes it)."""
    import matplotlib.pyplot as plt

    scalars, loops = series.scalars, series.loops
    strain = scalars["strain"]
    fig, axes = plt.subplots(3, 2, figsize=(11, 10), sharex=True)
    eta_axis, z_axis, loop_axis, overlap_axis, dt_axis, rate_axis = axes.ravel()
    transient = series.transient
    stress = series.imposed_stress

    eta_axis.plot(strain, scalars["eta_r"], lw=0.7, color="0.6", label="eta_r (instantaneous)")
    running = running_viscosity(strain, scalars["time"], scalars["eta_r"], stress)
    label = "sigma~ / <gd~>_t (running)" if stress is not None else "running strain average"
    eta_axis.plot(strain, running, lw=1.8, color="C0", label=label)
    if transient is not None and strain[-1] > transient:
        steady = running_viscosity(strain, scalars["time"], scalars["eta_r"], stress, transient)
        eta_axis.hlines(
            steady[-1],
            transient,
            strain[-1],
            colors="C3",
            linestyles="--",
            label=f"steady after the transient: {steady[-1]:.4g}",
        )
    eta_axis.set_ylabel("eta_r [eta0]")
    _legend_above(eta_axis)

    for key, colour in (("Z", "C0"), ("Z_mu", "C3")):
        if key in scalars:
            z_axis.plot(strain, scalars[key], lw=1.0, color=colour, label=key)
    z_axis.set_ylabel("contacts per particle")
    _legend_above(z_axis)

    orders = [key for key in loops if key.startswith("n_")]
    cmap = plt.get_cmap("viridis")
    for k, key in enumerate(orders):
        shade = cmap(k / max(len(orders) - 1, 1))
        loop_axis.plot(loops["strain"], loops[key], lw=1.0, color=shade, label=key)
    if orders:
        _legend_above(loop_axis, columns=6)
    else:
        loop_axis.text(0.5, 0.5, "no loops in this log", ha="center", transform=loop_axis.transAxes)
    loop_axis.set_ylabel("n_l [loops]")

    overlap_axis.plot(strain, scalars["max_overlap"], lw=1.0, color="C1")
    overlap_axis.axhline(OVERLAP_TARGET, color="C3", lw=0.8, ls=":", label="3 % target")
    overlap_axis.set_ylabel("max overlap [a_bar]")
    _legend_above(overlap_axis)

    dt_axis.plot(strain, scalars["dt"], lw=1.0, color="C2")
    dt_axis.set_yscale("log")
    dt_axis.set_ylabel("dt [1/gd0]")

    rate_axis.plot(strain, scalars["shear_rate"], lw=1.0, color="C4")
    rate_axis.axhline(0.0, color="0.5", lw=0.6)
    rate_axis.set_ylabel("shear rate gd~ [gd0]")

    for axis in axes.ravel():
        if transient is not None and transient > 0:
            axis.axvspan(0.0, min(transient, strain[-1]), color="0.85", lw=0, zorder=0)
        axis.grid(alpha=0.3)
    for axis in axes[-1]:
        axis.set_xlabel("strain")
    shaded = (
        f"; shaded: the transient (strain < {transient:g}) the sweep analysis discards"
        if transient
        else ""
    )
    fig.suptitle(f"{_title(series)}\n{series.source}{shaded}", fontsize=8)
    fig.tight_layout()
    return fig


def plot_run(series: RunSeries, output: str | Path, show: bool = False) -> Path:
    """Draw a run's time series against strain into a PNG (module docstring).

    Parameters
    ----------
    series : RunSeries
        From :func:`load_series`.
    output : str or Path
        The PNG to write.
    show : bool
        Also open an interactive window (needs a display and a GUI backend).

    Returns
    -------
    Path
        The PNG.
    """
    import matplotlib

    if not show:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = draw_run(series)
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(output, dpi=120)
    if show:
        plt.show()
    plt.close(fig)
    return output


def plot_sweep(folder: str | Path, output: str | Path, show: bool = False) -> Path:
    """The flow curve of a sweep (its results table as it stands) into a PNG.

    Parameters
    ----------
    folder : str or Path
        The sweep's output folder (``results.parquet`` or ``results.csv``).
    output : str or Path
        The PNG to write.
    show : bool
        Also open an interactive window.

    Returns
    -------
    Path
        The PNG: eta_r(sigma~) per packing fraction (or per friction coefficient
        when the sweep varies that) beside Z_mu(sigma~).
    """
    import matplotlib

    if not show:
        matplotlib.use("Agg")
    from workflows.figures.data import load_results
    from workflows.figures.plots import figure_flow_curves

    data = load_results([folder])
    families = {kind: data.family(kind) for kind in ("phi", "mu")}
    kind = max(families, key=lambda k: (len(families[k]), k == "phi"))
    path = figure_flow_curves(data, kind, Path(output))
    if path is None:
        raise ConfigError(f"{folder}: no completed point with a stress to draw")
    if show:
        import matplotlib.pyplot as plt
        from PIL import Image

        plt.imshow(np.asarray(Image.open(path)))
        plt.axis("off")
        plt.show()
    return path


def plot(
    path: str | Path,
    output: str | Path | None = None,
    transient: float | None = None,
    show: bool = False,
) -> Path:
    """``loopdem plot``: a sweep folder's flow curve, or a run's time series.

    Parameters
    ----------
    path : str or Path
        A sweep folder (with a results table), a run or point folder, or an ``.mcap``.
    output : str or Path, optional
        The PNG (default ``DIR/flow_curve.png`` for a sweep, ``DIR/timeseries.png``
        for a run folder, ``RUN.timeseries.png`` beside an ``.mcap``).
    transient : float, optional
        Strain to shade (default: the sweep's, for a sweep point).
    show : bool
        Also open an interactive window.

    Returns
    -------
    Path
        The PNG written.
    """
    path = Path(path)
    is_sweep = path.is_dir() and any(
        (path / name).is_file() for name in ("results.parquet", "results.csv")
    )
    if output is None:
        if path.is_dir():
            output = path / ("flow_curve.png" if is_sweep else "timeseries.png")
        else:
            output = path.with_name(f"{path.stem}.timeseries.png")
    if is_sweep:
        return plot_sweep(path, output, show)
    return plot_run(load_series(path, transient), output, show)
