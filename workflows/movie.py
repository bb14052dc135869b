"""Movies of a run from its MCAP log (``loopdem movie RUN --out movie.mp4``).

Each logged sample becomes one frame, drawn with matplotlib (Agg) from the same
:class:`observers.log_format.Sample` the rerun recordings are drawn from, and encoded with
imageio: ``.mp4`` through the ffmpeg that imageio-ffmpeg ships (H.264, yuv420p),
``.gif`` through Pillow. No viewer is needed.

Layers (any subset, in this drawing order):

``particles``
    Disks at their true radius, coloured by size class; the periodic images that
    reach into the frame's margin are drawn too, so the picture tiles.
``clusters``
    Disks in rigid clusters filled with their cluster's colour (the largest
    cluster's label per particle, :mod:`analysis.rigidity`). From the log's
    ``/rigidity/labels`` when the run had a rigidity observer, else computed from
    the logged frictional contacts (``disks`` model).
``loops``
    Loops as filled polygons coloured by order (viridis, as in the rerun
    recording), with a legend ``l = 3 .. 8``.
``contacts``
    Frictional contacts as red bonds between centres (halves at the boundary).
``box``
    The Lees–Edwards box and, in the margins, where the image cells above and
    below start (shifted by the current offset).
``caption``
    Run name, strain and eta_r.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from analysis.rigidity import contact_network, rigid_clusters
from observers.drawing import (
    FRICTIONAL_COLOUR,
    contact_segments,
    loop_order_colours,
    loop_polygons,
    rigid_cluster_colours,
    size_class_colours,
)
from observers.log_format import Sample
from observers.log_reader import RunLog, read_run

__all__ = ["DEFAULT_LAYERS", "LAYERS", "FrameRenderer", "render_movie", "select_samples"]

#: Every layer a frame can show, in drawing order.
LAYERS = ("particles", "clusters", "loops", "contacts", "box", "caption")
#: The layers drawn unless asked otherwise.
DEFAULT_LAYERS = ("particles", "loops", "contacts", "box", "caption")
#: Movie formats by file suffix.
FORMATS = (".mp4", ".gif")
#: Frame margin around the box, as a fraction of its larger side.
MARGIN = 0.04
#: Pixel sizes are rounded to multiples of this (the H.264 macro block).
BLOCK = 16


def select_samples(
    run: RunLog, strain_min: float | None = None, strain_max: float | None = None
) -> np.ndarray:
    """Indices of the samples with ``strain_min <= strain <= strain_max``.

    Parameters
    ----------
    run : RunLog
        The run log.
    strain_min, strain_max : float, optional
        Strain range (open ends when None).

    Returns
    -------
    (F,) int64
        Sample indices in order.
    """
    strain = run.strain
    keep = np.ones(len(strain), dtype=bool)
    if strain_min is not None:
        keep &= strain >= strain_min - 1e-9
    if strain_max is not None:
        keep &= strain <= strain_max + 1e-9
    return np.flatnonzero(keep)


def _rgb(colours: np.ndarray) -> np.ndarray:
    """uint8 RGBA rows as matplotlib floats."""
    return np.asarray(colours, dtype=np.float64) / 255.0


class FrameRenderer:
    """Draws samples of one run into RGB frames of a fixed pixel size.

    Parameters
    ----------
    box_lx, box_ly : float
        Box sides [a] (the frame is laid out for them).
    width : int
        Frame width [px], rounded up to a multiple of 16; the height follows
        from the box's aspect ratio.
    layers : sequence of str
        Layers to draw (:data:`LAYERS`).
    title : str
        Run name for the caption.
    orders : sequence of int
        Loop orders of the legend (3 .. 8 by default).
    """

    def __init__(
        self,
        box_lx: float,
        box_ly: float,
        width: int = 800,
        layers: Sequence[str] = DEFAULT_LAYERS,
        title: str = "",
        orders: Sequence[int] = tuple(range(3, 9)),
    ) -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        unknown = sorted(set(layers) - set(LAYERS))
        if unknown:
            raise ValueError(f"unknown layer(s) {unknown}; choose from {list(LAYERS)}")
        if width < 64:
            raise ValueError(f"width must be at least 64 px, got {width}")
        self.layers = tuple(layer for layer in LAYERS if layer in layers)
        self.title = title
        self.orders = np.asarray(orders, dtype=np.int64)
        self.lx, self.ly = float(box_lx), float(box_ly)
        legend_share = 0.16 if "loops" in self.layers else 0.0
        caption_share = 0.07 if "caption" in self.layers else 0.0
        self.width = BLOCK * int(np.ceil(width / BLOCK))
        plot_width = self.width * (1.0 - legend_share)
        height = plot_width * self.ly / self.lx / (1.0 - caption_share)
        self.height = BLOCK * int(np.ceil(height / BLOCK))
        dpi = 100.0
        self.figure = plt.figure(figsize=(self.width / dpi, self.height / dpi), dpi=dpi)
        self.axes = self.figure.add_axes((0.0, 0.0, 1.0 - legend_share, 1.0 - caption_share))
        self._legend_axes = (
            self.figure.add_axes((1.0 - legend_share, 0.0, legend_share, 1.0 - caption_share))
            if legend_share
            else None
        )

    def close(self) -> None:
        """Release the figure."""
        import matplotlib.pyplot as plt

        plt.close(self.figure)

    def pixel(self, points: np.ndarray) -> np.ndarray:
        """Pixel (row, column) of points in box coordinates [a], in the last frame.

        Parameters
        ----------
        points : (P, 2) float
            Positions [a].

        Returns
        -------
        (P, 2) int64
            Row (from the top) and column of each point.
        """
        xy = self.axes.transData.transform(np.asarray(points, dtype=np.float64).reshape(-1, 2))
        return np.column_stack([self.height - 1 - np.floor(xy[:, 1]), np.floor(xy[:, 0])]).astype(
            np.int64
        )

    def _images(
        self, positions: np.ndarray, radii: np.ndarray, box: tuple[float, float, float]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Periodic images reaching into the frame: their centres and particle indices."""
        lx, ly, offset = box
        reach = radii.max(initial=0.0) + MARGIN * max(lx, ly)
        centres, owners = [positions], [np.arange(len(positions))]
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dx == dy == 0:
                    continue
                shifted = positions + np.array([dx * lx + dy * offset, dy * ly])
                near = (
                    (shifted[:, 0] > -reach)
                    & (shifted[:, 0] < lx + reach)
                    & (shifted[:, 1] > -reach)
                    & (shifted[:, 1] < ly + reach)
                )
                centres.append(shifted[near])
                owners.append(np.flatnonzero(near))
        return np.concatenate(centres), np.concatenate(owners)

    def _cluster_labels(self, sample: Sample) -> np.ndarray:
        if sample.rigidity_labels is not None:
            return sample.rigidity_labels["cluster"].astype(np.int64)
        contacts = sample.contacts
        selected, sticking = contact_network(contacts["frictional"], contacts["sliding"])
        edges = np.column_stack([contacts["i"][selected], contacts["j"][selected]])
        return rigid_clusters(len(sample.particles), edges, sticking).particle_label

    def draw(self, sample: Sample) -> np.ndarray:
        """Draw one sample.

        Parameters
        ----------
        sample : Sample
            The sample (:meth:`observers.log_reader.RunLog.sample`).

        Returns
        -------
        (height, width, 3) uint8
            The frame.
        """
        from matplotlib.collections import EllipseCollection, LineCollection, PolyCollection
        from matplotlib.patches import Patch

        ax = self.axes
        ax.cla()
        ax.set_axis_off()
        box = sample.box
        lx, ly, offset = box
        margin = MARGIN * max(lx, ly)
        ax.set_xlim(-margin, lx + margin)
        ax.set_ylim(-margin, ly + margin)
        ax.set_aspect("equal", adjustable="box", anchor="C")
        positions = sample.particles["position"]
        radii = sample.particles["radius"]
        if "particles" in self.layers or "clusters" in self.layers:
            fill = _rgb(size_class_colours(radii))
            if "particles" not in self.layers:
                fill[:] = (1.0, 1.0, 1.0, 1.0)
            if "clusters" in self.layers:
                labels = self._cluster_labels(sample)
                held = labels >= 0
                fill[held] = _rgb(rigid_cluster_colours(labels[held]))
            centres, owner = self._images(positions, radii, box)
            ax.add_collection(
                EllipseCollection(
                    2 * radii[owner],
                    2 * radii[owner],
                    np.zeros(len(owner)),
                    units="xy",
                    offsets=centres,
                    offset_transform=ax.transData,
                    facecolors=fill[owner],
                    edgecolors=(0.35, 0.35, 0.35, 1.0),
                    linewidths=0.3,
                )
            )
        if "loops" in self.layers and sample.cycles is not None:
            colours = _rgb(loop_order_colours(self.orders))
            for order, polygons in loop_polygons(positions, sample.cycles, box).items():
                colour = colours[int(order) - int(self.orders[0])]
                ax.add_collection(
                    PolyCollection(list(polygons), facecolors=colour, edgecolors="none",
                                   alpha=0.55 if "clusters" in self.layers else 0.85)
                )  # fmt: skip
        if "contacts" in self.layers:
            frictional = sample.contacts[sample.contacts["frictional"]]
            segments, _ = contact_segments(positions, frictional, box)
            width_pt = max(0.6, 0.16 * self._points_per_length())
            ax.add_collection(
                LineCollection(
                    list(segments), colors=_rgb(np.array(FRICTIONAL_COLOUR)), linewidths=width_pt
                )
            )
        if "box" in self.layers:
            ax.plot([0, lx, lx, 0, 0], [0, 0, ly, ly, 0], color="black", lw=1.2)
            for y0, y1, x in ((ly, ly + margin, offset % lx), (-margin, 0.0, (-offset) % lx)):
                ax.plot([x, x], [y0, y1], color="black", lw=1.2, ls="--")
        if "caption" in self.layers:
            self.figure.texts.clear()
            eta = sample.rheology.get("eta_r", float("nan"))
            self.figure.text(
                0.01,
                0.985,
                f"{self.title}   strain {sample.strain:.2f}   eta_r {eta:.3g}".strip(),
                ha="left",
                va="top",
                fontsize=max(7.0, self.width / 80),
            )
        if self._legend_axes is not None:
            legend = self._legend_axes
            legend.cla()
            legend.set_axis_off()
            colours = _rgb(loop_order_colours(self.orders))
            handles = [
                Patch(facecolor=c, label=f"l = {o}")
                for o, c in zip(self.orders, colours, strict=True)
            ]
            legend.legend(
                handles=handles,
                loc="center left",
                frameon=False,
                fontsize=max(6.0, self.width / 90),
            )
        self.figure.canvas.draw()
        buffer = np.asarray(self.figure.canvas.buffer_rgba())  # type: ignore[attr-defined]
        return buffer[..., :3].copy()

    def _points_per_length(self) -> float:
        """Typographic points per length unit [pt/a] of the box axes."""
        x0, x1 = self.axes.get_xlim()
        width_inches = self.axes.get_position().width * self.figure.get_figwidth()
        return 72.0 * width_inches / (x1 - x0)


def _writer(path: Path, fps: float) -> Any:
    if path.suffix == ".gif":
        import imageio.v3 as iio

        return iio.imopen(path, "w", plugin="pillow")
    import imageio.v2 as iio2

    return iio2.get_writer(
        path, fps=fps, codec="libx264", pixelformat="yuv420p", macro_block_size=BLOCK
    )


def render_movie(
    source: str | Path,
    out: str | Path,
    strain_min: float | None = None,
    strain_max: float | None = None,
    fps: float = 10.0,
    width: int = 800,
    layers: Sequence[str] = DEFAULT_LAYERS,
    progress: bool = True,
) -> Path:
    """Render the samples of a run log into a movie.

    Parameters
    ----------
    source : str or Path
        ``run.mcap`` or a run folder (its segments are joined,
        :func:`observers.log_reader.read_run`).
    out : str or Path
        ``.mp4`` or ``.gif`` file to write.
    strain_min, strain_max : float, optional
        Strain range of the frames.
    fps : float
        Frames per second.
    width : int
        Frame width [px] (a multiple of 16; the height follows the box).
    layers : sequence of str
        Layers to draw (:data:`LAYERS`; module docstring).
    progress : bool
        Show a progress bar (tqdm) while rendering.

    Returns
    -------
    Path
        The movie written.

    Raises
    ------
    ValueError
        For an unknown format or layer, a bad frame rate, a log without a
        ``/run`` record, or a strain range without samples.
    """
    from tqdm import tqdm

    target = Path(out)
    if target.suffix not in FORMATS:
        raise ValueError(f"movie file must end in {' or '.join(FORMATS)}, got {str(target)!r}")
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    run = read_run(source)
    if run.header is None:
        raise ValueError(f"{source}: no /run record, nothing to draw")
    frames = select_samples(run, strain_min, strain_max)
    if len(frames) == 0:
        raise ValueError(
            f"{source}: no samples with strain in [{strain_min}, {strain_max}] "
            f"(the log holds {run.strain.min(initial=np.nan):.4g} .. "
            f"{run.strain.max(initial=np.nan):.4g})"
        )
    title = run.header.scene.name if run.header.scene is not None else ""
    renderer = FrameRenderer(run.header.box_lx, run.header.box_ly, width, layers, title)
    target.parent.mkdir(parents=True, exist_ok=True)
    writer = _writer(target, fps)
    try:
        for k in tqdm(frames, desc=f"movie {target.name}", unit="frame", disable=not progress):
            frame = renderer.draw(run.sample(int(k)))
            if target.suffix == ".gif":
                writer.write(frame, duration=1000.0 / fps, loop=0)
            else:
                writer.append_data(frame)
    finally:
        writer.close()
        renderer.close()
    return target
