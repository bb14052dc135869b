"""``loopdem plot``: a run's time series from its log (also a killed one), a sweep's flow curve."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers import TINY_SCENE, tiny_scene

from framework.errors import ConfigError
from framework.statistics import running_viscosity
from observers.log_reader import read_run
from workflows.build import build_simulation
from workflows.cli import main
from workflows.plot import draw_run, load_series, plot

ROOT = Path(__file__).resolve().parents[1]
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    """The tiny scene run with `loopdem run` (MCAP with fine scalars, loops) and its summary."""
    folder = tmp_path_factory.mktemp("plot")
    scene = folder / "tiny.yaml"
    observers = [{"type": "rheology", "every": 0.01}, *TINY_SCENE["observers"]]
    scene.write_text(
        yaml.safe_dump({**TINY_SCENE, "run": {"strain": 0.06}, "observers": observers})
    )
    out = folder / "run"
    return out, scene


def test_plot_of_a_finished_run_and_the_steady_viscosity_the_cli_prints(logged, capsys):
    out, scene = logged
    assert main(["run", str(scene), "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    series = load_series(out)
    run = read_run(out)
    np.testing.assert_array_equal(series.scalars["eta_r"], run.fine["eta_r"])  # the fine rate
    assert len(series.scalars["strain"]) == 6 and "complete" in series.source
    assert series.loops["strain"].tolist() == run.strain.tolist()  # loops every 0.02
    np.testing.assert_array_equal(series.loops["n_4"], run.loops["n_4"])
    # the running steady viscosity ends at sigma~ t / gamma, the value `loopdem run` prints
    running = running_viscosity(
        series.scalars["strain"], series.scalars["time"], series.scalars["eta_r"], 10.0
    )
    (value,) = re.findall(r"eta_r = sigma~ / <gd~>_t = ([0-9.eE+-]+)", printed)
    assert float(value) == pytest.approx(running[-1], rel=1e-4)  # printed to 5 digits
    assert main(["plot", str(out)]) == 0
    assert (out / "timeseries.png").read_bytes()[:8] == PNG
    assert (
        main(["plot", str(out / "run.mcap"), "-o", str(out / "x.png"), "--transient", "0.02"]) == 0
    )
    assert (out / "x.png").read_bytes()[:8] == PNG


def test_the_legends_of_the_time_series_sit_outside_the_data(logged):
    """Every legend lies above its axes (none over a curve) and inside the figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out, scene = logged
    if not (out / "run.mcap").exists():
        assert main(["run", str(scene), "--out", str(out), "--no-progress"]) == 0
    fig = draw_run(load_series(out))
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        legends = [(ax, ax.get_legend()) for ax in fig.axes if ax.get_legend() is not None]
        assert len(legends) == 4  # eta_r, contacts, loops, overlap
        figure_box = fig.bbox
        for ax, legend in legends:
            box, frame = legend.get_window_extent(renderer), ax.get_window_extent(renderer)
            assert box.y0 >= frame.y1 - 1.0, ax.get_ylabel()  # above the axes' top edge
            assert box.y1 <= figure_box.y1 and box.x0 >= figure_box.x0, ax.get_ylabel()
    finally:
        plt.close(fig)


def test_plot_of_a_killed_run_reads_what_was_flushed(logged, tmp_path):
    """A log cut mid-write (a killed run, or one still being written) plots its complete samples."""
    out, _ = logged
    data = (out / "run.mcap").read_bytes()
    cut = tmp_path / "run.mcap"
    for size in np.linspace(0, len(data), 60).astype(int)[1:]:  # the first cut with samples
        cut.write_bytes(data[:size])
        if read_run(cut).n_samples:
            break
    series = load_series(cut)
    assert "not finished" in series.source
    assert 0 < len(series.scalars["strain"]) < 6
    assert plot(cut).read_bytes()[:8] == PNG
    assert (tmp_path / "run.timeseries.png").is_file()
    cut.write_bytes(data[:400])  # the header only: nothing to plot yet, said plainly
    with pytest.raises(ConfigError, match="no complete sample yet"):
        load_series(cut)


def test_a_sweep_point_shades_the_sweeps_transient(logged, tmp_path):
    out, _ = logged
    point = tmp_path / "points" / "p-1"
    shutil.copytree(out, point)
    (tmp_path / "sweep.yaml").write_text(
        yaml.safe_dump({"sweep": {"analysis": {"transient": 0.03}}})
    )
    assert load_series(point).transient == 0.03
    assert load_series(point, transient=0.01).transient == 0.01  # --transient wins
    assert load_series(out).transient is None  # a plain run: nothing known to shade


def test_without_a_log_the_end_of_run_files_are_read(tmp_path):
    sim = build_simulation(tiny_scene(observers=[{"type": "rheology", "every": 0.02}]), tmp_path)
    sim.run(strain=0.04)
    series = load_series(tmp_path)
    assert "rheology.csv" in series.source and series.loops == {}
    np.testing.assert_allclose(series.scalars["strain"], [0.02, 0.04])
    assert plot(tmp_path).read_bytes()[:8] == PNG
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ConfigError, match="nothing to plot"):
        load_series(empty)
    assert main(["plot", str(empty)]) == 2
    assert main(["plot", str(tmp_path / "missing")]) == 2


def test_a_sweep_folder_gives_its_flow_curve(tmp_path):
    shutil.copy(ROOT / "docs" / "figures" / "seed_phi-small_results.csv", tmp_path / "results.csv")
    assert main(["plot", str(tmp_path)]) == 0
    assert (tmp_path / "flow_curve.png").read_bytes()[:8] == PNG
