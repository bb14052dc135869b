"""``loopdem figures`` on a small sweep: what a reader sees at once must be legible.

Drawn from two points of the committed table (phi 0.76, mu 1, sigma~ 0.1 and 0.3: a
log axis spanning half a decade, a divergence fit with too few points), every
figure is checked on its matplotlib objects after layout: no "nan" in any text, at
least two labelled ticks on every log axis, no two labels overlapping, and every
legend outside its axes (so over no data) and inside the figure.
"""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib
import pytest

from workflows.figures import plots

matplotlib.use("Agg")

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def small_sweep_figures(tmp_path_factory):
    """The figures of a 2-point sweep, laid out as saved (kept open for inspection)."""
    folder = tmp_path_factory.mktemp("two_points")
    lines = (DATA / "sweep_results_small.csv").read_text().splitlines()
    (folder / "results.csv").write_text("\n".join(lines[:3]) + "\n")
    figures = {}

    def keep(fig, path):
        figures[Path(path).name] = fig
        plots._lay_out(fig)  # what _save does before it saves and closes
        fig.savefig(path, dpi=130)
        fig.canvas.draw()  # at the figure's own dpi, which the boxes below are measured at
        return path

    patch = pytest.MonkeyPatch()
    patch.setattr(plots, "_save", keep)
    written = plots.draw_figures(folder, out_dir=folder / "figures")
    patch.undo()
    assert {p.name for p in written} - {"fits.json"} == set(figures)
    assert len(figures) >= 8
    yield figures
    import matplotlib.pyplot as plt

    for fig in figures.values():
        plt.close(fig)


def visible_texts(fig):
    """Every non-empty text drawn in a figure: titles, axis labels, tick labels, legends."""
    texts = []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        texts += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]
        for axis in (ax.xaxis, ax.yaxis):
            texts += labelled_ticks(ax, axis)
        legend = ax.get_legend()
        if legend is not None:
            texts += legend.get_texts()
    texts += [text for legend in fig.legends for text in legend.get_texts()]
    texts += fig.texts
    return [t for t in texts if t.get_visible() and t.get_text().strip()]


def labelled_ticks(ax, axis):
    """Tick labels with text on ticks inside the axis's view interval (major and minor)."""
    low, high = sorted(axis.get_view_interval())
    labels = []
    for tick in axis.get_major_ticks() + axis.get_minor_ticks():
        label = tick.label1
        inside = low * (1 - 1e-9) <= tick.get_loc() <= high * (1 + 1e-9)
        if inside and label.get_visible() and label.get_text().strip():
            labels.append(label)
    return labels


def test_no_nan_in_any_text(small_sweep_figures):
    for name, fig in small_sweep_figures.items():
        for text in visible_texts(fig):
            assert not re.search(r"\bnan\b", text.get_text(), re.IGNORECASE), (
                name,
                text.get_text(),
            )


def test_every_log_axis_has_two_labelled_ticks(small_sweep_figures):
    checked = 0
    for name, fig in small_sweep_figures.items():
        for ax in fig.axes:
            if not ax.get_visible() or not ax.has_data():
                continue
            for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
                if scale == "log":
                    checked += 1
                    labels = {t.get_text() for t in labelled_ticks(ax, axis)}
                    assert len(labels) >= 2, (name, axis.axis_name, labels)
    assert checked >= 10


def test_no_two_labels_overlap(small_sweep_figures):
    for name, fig in small_sweep_figures.items():
        renderer = fig.canvas.get_renderer()
        boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in visible_texts(fig)]
        for k, (text, box) in enumerate(boxes):
            for other, other_box in boxes[k + 1 :]:
                # a pixel of slack: touching boxes of adjacent labels are fine
                shrunk = box.padded(-1.0)
                assert not shrunk.overlaps(other_box.padded(-1.0)), (name, text, other)


def test_every_legend_sits_outside_its_axes(small_sweep_figures):
    legends = 0
    for name, fig in small_sweep_figures.items():
        renderer = fig.canvas.get_renderer()
        figure_box = fig.bbox.padded(1.0)
        for ax in fig.axes:
            legend = ax.get_legend()
            if legend is None or not ax.get_visible():
                continue
            legends += 1
            box = legend.get_window_extent(renderer)
            assert not box.overlaps(ax.get_window_extent(renderer)), (name, ax.get_title())
            assert figure_box.contains(box.x0, box.y0) and figure_box.contains(box.x1, box.y1)
    assert legends >= 8
