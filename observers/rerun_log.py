"""The :class:`RerunLog` observer and the rerun recording it writes: entities, timelines, layout.

The drawing works on :class:`observers.log_format.Sample`, the same object the MCAP
log stores, so a live recording (:class:`RerunLog`) and one rebuilt from an MCAP log
(:func:`workflows.replay.replay`) are drawn by the same code (:class:`RunRecording`)
from the same numbers. What is drawn -- segments, polygons, meshes and colours -- is
computed by the pure functions of :mod:`observers.drawing` (tested without rerun);
this module logs it. What a user sees at the first open was checked in the real
viewer (``python -m workflows.viewer_screenshot``, ``tests/test_rerun_viewer.py``).

Timelines
---------
``strain_x1000``
    The accumulated strain times 1000, a sequence timeline (``#450`` is strain
    0.45): rerun has no dimensionless timelines, and a sequence, unlike a duration,
    is not shown as a time. One tick is 1e-3 strain (:func:`strain_ticks`); a
    logged value at 0 makes the plots' ticks fall on round strains.
``sample``
    The sample (frame) index, from 0.

rerun's automatic wall-clock ``log_time`` timeline and the recording's start-time
property are switched off, so a recording holds only simulation data.

Entities
--------
Both spatial views show the box with the gradient direction (y) up, with the same
bounds (:class:`ViewFrame`: a margin so that disks crossing the box edge are seen
whole, and room for the legends on the right), so the two line up.

``/sim``
    The particle view's space: a static transform flips y (rerun's 2D views
    point y down).
``/sim/box``, ``/sim/particles``
    The box outline; particles as filled circles at their true radius, coloured by
    size class (:func:`observers.drawing.size_class_colours`).
``/sim/contacts/frictional``, ``/sim/contacts/other``
    Contacts as segments between centres drawn over the disks, frictional ones
    red, the others grey (the seed's Fig. 1a); a contact across the periodic
    boundary is two halves, one from each particle to the contact midpoint
    (:func:`observers.drawing.contact_segments`).
``/sim/legend``
    What the two contact colours mean.
``/loops/camera``
    The loop view's origin: a pinhole looking at the plane ``z = 1``, which it
    maps one to one onto the view (:data:`LOOP_PLANE`). rerun has no 2D mesh, and
    this is how 3D triangles show in a 2D view: framed exactly like the
    particle view, which a 3D view's perspective camera cannot be.
``/loops/order_<l>``
    The loops of order ``l`` as filled polygons, one ``Mesh3D`` per order,
    coloured purple -> yellow by order (viridis,
    :func:`~observers.drawing.loop_order_colours`; the seed's Fig. 1b/c). Each
    polygon is triangulated by ear clipping (:func:`observers.drawing.triangulate`;
    a fan would break on the non-convex loops that occur) and drawn whole at the
    periodic image that puts its centroid in the box. One entity per order makes
    the orders individually switchable in the viewer.
``/loops/network``, ``/loops/box``, ``/loops/legend``
    The frictional contacts as thin quads over the polygons (so adjacent loops of
    one order stay apart), the box, and a legend of one swatch per order;
    ``/loops/camera/legend_labels`` labels the swatches ``l = 3 .. 8`` in black
    (rerun writes a label in its item's colour on a grey tag).
``/loops/rigid_clusters``
    With a rigidity observer: the frictional contacts inside rigid clusters (both
    particles carry the same cluster label) as thick quads coloured by cluster
    (:func:`observers.drawing.rigid_cluster_colours`), over the loop polygons;
    switch it off in the viewer to see the polygons alone.
``/plots/eta_r``, ``/plots/Z``, ``/plots/loops``
    Scalar plots against the timelines, at the scalar rate (``scalars_every``,
    as the MCAP log's ``/rheology/fine``): the instantaneous relative viscosity,
    the coordination numbers Z and Z_mu, and ``n_3 .. n_8`` at the loop samples
    (coloured like the polygons, lightened for the dark plot background).

Adding an entity
----------------
A new observer's drawing goes in a method of :class:`RunRecording` called from
:meth:`RunRecording.log_sample`, and in the module docstring; its geometry, as a
pure function with a test, in :mod:`observers.drawing`. In the particle view,
log 2D archetypes under ``/sim/<name>`` in box coordinates (the y flip applies),
with a ``draw_order`` that places it among :data:`DRAW_ORDER`. In the loop view,
log ``Mesh3D`` under ``/loops/<name>`` with vertices from
:func:`~observers.drawing.plane_vertices` at a depth of :data:`LOOP_PLANE` (smaller
is in front): filled polygons with :func:`~observers.drawing.polygon_mesh`, segments
with :func:`~observers.drawing.segment_quads`. rerun draws 3D lines and points
wrongly through the pinhole, so use meshes there. A new plot is a ``/plots/<name>``
entity and a ``TimeSeriesView`` in :func:`default_blueprint`.

The default blueprint saved in the recording (:func:`default_blueprint`) stacks the
particle view above the loop view on the left and the three plots on the right,
collapses the blueprint, selection and time panels, and sets the time panel on
``strain_x1000``, at the last frame, with a playback rate of :data:`FRAMES_PER_SECOND`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from datetime import timedelta
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from framework.observer import Observer, RunContext, RunSummary, SampleSchedule
from framework.snapshot import Snapshot
from observers.drawing import (
    BOX_COLOUR,
    FRICTIONAL_COLOUR,
    LABEL_COLOUR,
    NETWORK_COLOUR,
    OTHER_CONTACT_COLOUR,
    cluster_bonds,
    contact_segments,
    loop_order_colours,
    loop_polygons,
    polygon_mesh,
    readable_on_dark,
    rigid_cluster_colours,
    segment_quads,
    size_class_colours,
)
from observers.log_format import Sample, run_file
from observers.log_records import rheology_record, sample_from_snapshot

__all__ = [
    "RerunLog",
    "RunRecording",
    "ViewFrame",
    "default_blueprint",
    "open_recording",
    "strain_ticks",
]

APPLICATION_ID = "loopdem"
#: The strain timeline (a sequence) and its ticks per strain unit.
STRAIN_TIMELINE = "strain_x1000"
STRAIN_TICKS_PER_UNIT = 1000
#: Frames shown per second of playback at 1x.
FRAMES_PER_SECOND = 4.0
#: How long [s] and how much [bytes] a file recording batches rows before writing a
#: chunk (rerun's default, 0.2 s, gives one chunk per scalar row during a run, each
#: with its own schema: 2.3 times the size); a killed run loses at most this much.
FILE_FLUSH_SECONDS = 10.0
FILE_FLUSH_BYTES = 4 << 20
#: Half-widths of the drawn lines [a].
FRICTIONAL_RADIUS = 0.16
OTHER_CONTACT_RADIUS = 0.06
NETWORK_RADIUS = 0.08
BOX_RADIUS = 0.08
#: Draw order of the particle view's entities (higher is in front).
DRAW_ORDER = {"particles": 10.0, "other": 20.0, "frictional": 30.0, "box": 40.0, "legend": 50.0}
#: Depth of each layer of the loop view along the pinhole's axis (smaller is in front).
LOOP_PLANE = {
    "polygons": 1.0, "legend": 1.0, "network": 0.999, "clusters": 0.9985, "box": 0.998,
}  # fmt: skip
#: Half-width of the bonds of rigid clusters [a].
CLUSTER_RADIUS = 0.2


def strain_ticks(strain: float) -> int:
    """The ``strain_x1000`` timeline value of a strain: ``round(1000 strain)``, at least 0."""
    return max(0, round(strain * STRAIN_TICKS_PER_UNIT))


def _box_outline(lx: float, ly: float) -> np.ndarray:
    return np.array([[0.0, 0.0], [lx, 0.0], [lx, ly], [0.0, ly], [0.0, 0.0]])


@dataclass(frozen=True)
class ViewFrame:
    """The bounds shared by the particle and loop views, and where their legends go.

    Attributes
    ----------
    lx, ly : float
        Box sides [a].
    margin : float
        Room around the box [a]: disks crossing the boundary and the box line are
        seen whole.
    legend_width : float
        Room right of the box for the legends [a].
    """

    lx: float
    ly: float
    margin: float
    legend_width: float

    @classmethod
    def of_box(cls, lx: float, ly: float, max_radius: float) -> ViewFrame:
        """The frame of a box holding disks of radius up to ``max_radius`` [a]."""
        size = max(lx, ly)
        return cls(lx, ly, margin=1.2 * max_radius + 0.01 * size, legend_width=0.24 * size)

    @property
    def swatch(self) -> float:
        """Side of a legend swatch [a]."""
        return 0.045 * max(self.lx, self.ly)

    def bounds(self) -> rrb.VisualBounds2D:
        """The visual bounds of both views (y measured downwards from ``ly``, as drawn)."""
        return rrb.VisualBounds2D(
            x_range=[-self.margin, self.lx + self.legend_width],
            y_range=[-self.margin, self.ly + self.margin],
        )

    def legend_rows(self, count: int) -> np.ndarray:
        """Centres of ``count`` legend swatches right of the box, top down [a]."""
        step = 2.6 * self.swatch  # a swatch and its label below it
        x = self.lx + 0.5 * (self.margin + self.legend_width)
        y = self.ly - 0.5 * self.swatch - step * np.arange(count)
        return np.column_stack([np.full(count, x), y])

    def label_points(self, rows: np.ndarray) -> np.ndarray:
        """Anchors of the labels of the swatches at ``rows``: rerun centres a label below it."""
        return rows - [0.0, 0.6 * self.swatch]


def default_blueprint(
    lx: float, ly: float, frame_every: float, max_radius: float = 1.4
) -> rrb.Blueprint:
    """The layout saved in each recording.

    Parameters
    ----------
    lx, ly : float
        Box sides [a] (both spatial views are framed on the box, :class:`ViewFrame`).
    frame_every : float
        Strain between frames (sets the playback rate to :data:`FRAMES_PER_SECOND`).
    max_radius : float
        Largest particle radius [a] (the margin around the box).

    Returns
    -------
    rerun.blueprint.Blueprint
        On the left the particles and contacts above the loops; on the right the
        plots of eta_r, Z and Z_mu, n_l above each other, three fifths of the window
        wide (rerun labels the strain axis at powers of ten: a narrower plot shows
        one label for some strain ranges); blueprint, selection and time panels
        collapsed (the time bar stays); the time panel on ``strain_x1000``,
        following the data, so the first open shows the last frame.
    """
    bounds = ViewFrame.of_box(lx, ly, max_radius).bounds()
    white = [255, 255, 255]
    hidden = rrb.PlotLegend(visible=False)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(
                    origin="/",
                    contents="/sim/**",
                    name="particles and contacts",
                    visual_bounds=bounds,
                    background=white,
                ),
                rrb.Spatial2DView(
                    origin="/loops/camera",
                    contents="/loops/**",
                    name="loops by order",
                    visual_bounds=bounds,
                    background=white,
                ),
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(
                    origin="/plots/eta_r", name="eta_r (instantaneous)", plot_legend=hidden
                ),
                rrb.TimeSeriesView(
                    origin="/plots/Z", name="Z, Z_mu", plot_legend=rrb.PlotLegend("RightBottom")
                ),
                rrb.TimeSeriesView(
                    origin="/plots/loops", name="n_l", plot_legend=rrb.PlotLegend("LeftTop")
                ),
            ),
            column_shares=[2, 3],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(
            state="collapsed",
            timeline=STRAIN_TIMELINE,
            fps=FRAMES_PER_SECOND * frame_every * STRAIN_TICKS_PER_UNIT,
            play_state="following",
        ),
    )


#: The scalar plots: entity, series names and the record keys they show.
PLOTS = {
    "/plots/eta_r": (["eta_r"], ["eta_r"]),
    "/plots/Z": (["Z", "Z_mu"], ["Z", "Z_mu"]),
}


class RunRecording:
    """Draws :class:`~observers.log_format.Sample` objects and scalar records into a recording.

    Static entities (transforms, box, styles, legends) are logged with the first
    frame; then :meth:`log_scalars` plots a ``/rheology`` record (every call, at
    the scalar rate) and :meth:`log_sample` draws a frame (module docstring). A
    frame without a loop decomposition clears the loop view rather than leave the
    previous frame's loops on screen.

    Parameters
    ----------
    stream : rerun.RecordingStream
        An open recording with its sink set (:func:`open_recording`).
    frame : ViewFrame
        Where the legends go.
    """

    def __init__(self, stream: rr.RecordingStream, frame: ViewFrame) -> None:
        self.stream = stream
        self.frame = frame
        self._styled = False
        self._orders: np.ndarray | None = None
        self._clusters_drawn = False
        self._log_plot_styles()

    # --- static entities -------------------------------------------------------------
    def _log_plot_styles(self) -> None:
        for entity, (names, _) in PLOTS.items():
            self.stream.log(entity, rr.SeriesLines(names=names, widths=1.5), static=True)
            self._log_strain_origin(entity, len(names))

    def _log_strain_origin(self, entity: str, series: int) -> None:
        """A NaN at strain 0: a plot offsets its ticks by its first time; this makes them round."""
        self.stream.send_columns(
            entity,
            indexes=[rr.TimeColumn(STRAIN_TIMELINE, sequence=[0])],
            columns=rr.Scalars.columns(scalars=np.full((1, series), np.nan)),
        )

    def _log_static(self, sample: Sample) -> None:
        log = self.stream.log
        lx, ly, _ = sample.box
        log(
            "/sim",
            rr.Transform3D(translation=[0.0, ly, 0.0], mat3x3=np.diag([1.0, -1.0, 1.0])),
            static=True,
        )
        log(
            "/sim/box",
            rr.LineStrips2D(
                [_box_outline(lx, ly)],
                radii=BOX_RADIUS,
                colors=BOX_COLOUR,
                draw_order=DRAW_ORDER["box"],
            ),
            static=True,
        )
        radii = sample.particles["radius"]
        log(
            "/sim/particles",
            rr.Points2D.from_fields(
                radii=radii, colors=size_class_colours(radii), draw_order=DRAW_ORDER["particles"]
            ),
            static=True,
        )
        for name, radius, colour in (
            ("frictional", FRICTIONAL_RADIUS, FRICTIONAL_COLOUR),
            ("other", OTHER_CONTACT_RADIUS, OTHER_CONTACT_COLOUR),
        ):
            log(
                f"/sim/contacts/{name}",
                rr.LineStrips2D.from_fields(
                    radii=radius, colors=colour, draw_order=DRAW_ORDER[name]
                ),
                static=True,
            )
        self._log_contact_legend()
        self._log_loop_view_static(lx, ly)

    def _log_contact_legend(self) -> None:
        frame, log = self.frame, self.stream.log
        rows = frame.legend_rows(2)
        samples = np.stack([rows - [0.5 * frame.swatch, 0], rows + [0.5 * frame.swatch, 0]], 1)
        log(
            "/sim/legend",
            rr.LineStrips2D(
                samples,
                radii=[FRICTIONAL_RADIUS, OTHER_CONTACT_RADIUS],
                colors=[FRICTIONAL_COLOUR, OTHER_CONTACT_COLOUR],
                draw_order=DRAW_ORDER["legend"],
            ),
            static=True,
        )
        log(
            "/sim/legend/labels",
            rr.Points2D(
                frame.label_points(rows),
                radii=0.01,
                colors=LABEL_COLOUR,
                labels=["frictional", "other"],
                show_labels=True,
                draw_order=DRAW_ORDER["legend"],
            ),
            static=True,
        )

    def _log_loop_view_static(self, lx: float, ly: float) -> None:
        log = self.stream.log
        log(
            "/loops/camera",
            rr.Pinhole(
                focal_length=1.0,
                principal_point=[0.0, ly],
                resolution=[lx, ly],
                camera_xyz=rr.ViewCoordinates.RUF,
                line_width=0.0,
                color=[0, 0, 0, 0],
            ),
            static=True,
        )
        outline = _box_outline(lx, ly)
        sides = segment_quads(np.stack([outline[:-1], outline[1:]], axis=1), BOX_RADIUS)
        vertices, triangles = polygon_mesh(sides, LOOP_PLANE["box"])
        log(
            "/loops/box",
            rr.Mesh3D(
                vertex_positions=vertices,
                triangle_indices=triangles,
                albedo_factor=BOX_COLOUR,
                face_rendering="DoubleSided",
            ),
            static=True,
        )
        log(
            "/loops/network",
            rr.Mesh3D.from_fields(albedo_factor=NETWORK_COLOUR, face_rendering="DoubleSided"),
            static=True,
        )

    def _log_legend(self, orders: np.ndarray) -> None:
        colours = loop_order_colours(orders)
        frame, log = self.frame, self.stream.log
        rows = frame.legend_rows(len(orders))
        half = 0.5 * frame.swatch
        squares = rows[:, None, :] + np.array(
            [[-half, -half], [half, -half], [half, half], [-half, half]]
        )
        vertices, triangles = polygon_mesh(squares, LOOP_PLANE["legend"])
        log(
            "/loops/legend",
            rr.Mesh3D(
                vertex_positions=vertices,
                triangle_indices=triangles,
                vertex_colors=np.repeat(colours, 4, axis=0),
                face_rendering="DoubleSided",
            ),
            static=True,
        )
        labels = frame.label_points(rows)
        log(
            "/loops/camera/legend_labels",  # 2D, in the pinhole's image: y measured downwards
            rr.Points2D(
                np.column_stack([labels[:, 0], frame.ly - labels[:, 1]]),
                radii=0.01,
                colors=LABEL_COLOUR,
                labels=[f"l = {order}" for order in orders],
                show_labels=True,
            ),
            static=True,
        )
        for order, colour in zip(orders, colours, strict=True):
            log(
                f"/loops/order_{order}",
                rr.Mesh3D.from_fields(albedo_factor=colour, face_rendering="DoubleSided"),
                static=True,
            )
        log(
            "/plots/loops",
            rr.SeriesLines(
                names=[f"n_{order}" for order in orders],
                colors=readable_on_dark(colours),
                widths=1.5,
            ),
            static=True,
        )
        self._log_strain_origin("/plots/loops", len(orders))

    # --- per call ---------------------------------------------------------------------
    def log_scalars(self, record: dict[str, float]) -> None:
        """Plot one scalar record (``/rheology`` or ``/rheology/fine``) at its strain.

        Parameters
        ----------
        record : dict[str, float]
            Needs ``strain`` and the keys of :data:`PLOTS`.
        """
        self.stream.reset_time()
        self.stream.set_time(STRAIN_TIMELINE, sequence=strain_ticks(record["strain"]))
        for entity, (_, keys) in PLOTS.items():
            self.stream.log(entity, rr.Scalars([record[key] for key in keys]))

    def log_sample(self, sample: Sample) -> None:
        """Draw one frame at its sample index and strain (its scalars are not plotted).

        Parameters
        ----------
        sample : Sample
            The sample (from :func:`observers.log_records.sample_from_snapshot` or
            :meth:`observers.log_reader.RunLog.sample`).
        """
        if not self._styled:
            self._log_static(sample)
            self._styled = True
        stream = self.stream
        stream.set_time("sample", sequence=sample.index)
        stream.set_time(STRAIN_TIMELINE, sequence=strain_ticks(sample.strain))
        frictional = self._log_particles(sample)
        self._log_loops(sample, frictional)
        self._log_clusters(sample)

    def _log_particles(self, sample: Sample) -> np.ndarray:
        """Particles and contacts; returns the frictional contacts' segments."""
        log = self.stream.log
        positions = sample.particles["position"]
        log("/sim/particles", rr.Points2D.from_fields(positions=positions))
        segments, contact = contact_segments(positions, sample.contacts, sample.box)
        frictional = sample.contacts["frictional"][contact]
        log("/sim/contacts/frictional", rr.LineStrips2D.from_fields(strips=segments[frictional]))
        log("/sim/contacts/other", rr.LineStrips2D.from_fields(strips=segments[~frictional]))
        return np.asarray(segments[frictional])

    def _log_loops(self, sample: Sample, frictional: np.ndarray) -> None:
        log = self.stream.log
        if sample.cycles is None or sample.loops is None:
            if self._orders is not None:  # the loops drawn before are not this sample's
                for order in self._orders:
                    log(f"/loops/order_{order}", rr.Clear(recursive=False))
                log("/loops/network", rr.Clear(recursive=False))
            return
        if self._orders is None:
            max_order = sample.cycles.dtype["nodes"].shape[0]
            self._orders = np.arange(3, max_order + 1)
            self._log_legend(self._orders)
        vertices, triangles = polygon_mesh(
            segment_quads(frictional, NETWORK_RADIUS), LOOP_PLANE["network"]
        )
        log(
            "/loops/network",
            rr.Mesh3D.from_fields(vertex_positions=vertices, triangle_indices=triangles),
        )
        polygons = loop_polygons(sample.particles["position"], sample.cycles, sample.box)
        for order in self._orders:
            order_polygons = polygons.get(int(order), np.zeros((0, order, 2)))
            vertices, triangles = polygon_mesh(order_polygons, LOOP_PLANE["polygons"])
            log(
                f"/loops/order_{order}",
                rr.Mesh3D.from_fields(vertex_positions=vertices, triangle_indices=triangles),
            )
        log("/plots/loops", rr.Scalars([sample.loops[f"n_{order}"] for order in self._orders]))

    def _log_clusters(self, sample: Sample) -> None:
        """Rigid clusters over the loop polygons (``/loops/rigid_clusters``)."""
        if sample.rigidity_labels is None:
            if self._clusters_drawn:
                self.stream.log("/loops/rigid_clusters", rr.Clear(recursive=False))
            return
        labels = sample.rigidity_labels["cluster"].astype(np.int64)
        inside = sample.contacts[cluster_bonds(sample.contacts, labels)]
        segments, contact = contact_segments(sample.particles["position"], inside, sample.box)
        vertices, triangles = polygon_mesh(
            segment_quads(segments, CLUSTER_RADIUS), LOOP_PLANE["clusters"]
        )
        colours = np.repeat(rigid_cluster_colours(labels[inside["i"][contact]]), 4, axis=0)
        self.stream.log(
            "/loops/rigid_clusters",
            rr.Mesh3D(vertex_positions=vertices, triangle_indices=triangles, vertex_colors=colours),
        )
        self._clusters_drawn = True

    def close(self) -> None:
        """Flush everything and close the sink (writes the file's footer)."""
        self.stream.flush()
        self.stream.disconnect()


def open_recording(
    lx: float,
    ly: float,
    path: str | Path | None = None,
    live: bool = False,
    url: str | None = None,
    recording_id: str = "loopdem",
    frame_every: float = 0.1,
    max_radius: float = 1.4,
) -> RunRecording:
    """Open a reproducible recording (no wall-clock timeline) with the default blueprint.

    A file recording batches rows for up to :data:`FILE_FLUSH_SECONDS`; a live one
    sends them as rerun does by default (within 0.2 s).

    Parameters
    ----------
    lx, ly : float
        Box sides [a] (for the blueprint).
    path : str or Path, optional
        ``.rrd`` file to write (required unless ``live``).
    live : bool
        Stream to a running viewer at ``url`` instead of writing a file.
    url : str, optional
        gRPC address of the viewer (rerun's default when None).
    recording_id : str
        Recording id; parts of a run with the same id merge in the viewer.
    frame_every : float
        Strain between frames (playback rate).
    max_radius : float
        Largest particle radius [a] (margin of the views).

    Returns
    -------
    RunRecording
    """
    batching = None
    if not live:
        batching = rr.ChunkBatcherConfig(
            flush_tick=timedelta(seconds=FILE_FLUSH_SECONDS), flush_num_bytes=FILE_FLUSH_BYTES
        )
    stream = rr.RecordingStream(
        APPLICATION_ID, recording_id=recording_id, send_properties=False, batcher_config=batching
    )
    stream.set_log_time_enabled(False)
    blueprint = default_blueprint(lx, ly, frame_every, max_radius)
    if live:
        stream.connect_grpc(url, default_blueprint=blueprint)
    else:
        if path is None:
            raise ValueError("a recording needs a path unless it is live")
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        stream.save(path, default_blueprint=blueprint)
    return RunRecording(stream, ViewFrame.of_box(lx, ly, max_radius))


class RerunLog(Observer):
    """Record the run for the rerun viewer: particles, contacts, loops and plots.

    Each frame is turned into a :class:`~observers.log_format.Sample` (the loops come
    from ``snapshot.results["loops"]``, published by a loop observer that runs
    before) and drawn by :class:`RunRecording`; the entities, timelines and
    layout are described in the module docstring. Open the file with
    ``rerun run.rrd``.

    Parameters
    ----------
    every : float
        Strain interval of the frames.
    filename : str
        ``.rrd`` file, relative to the simulation's output folder (or the current
        folder); a second ``run`` writes ``<stem>.run2.rrd`` (same recording id, so
        the parts merge when opened together).
    live : bool
        Stream to a running viewer (``rerun`` started beforehand) instead of
        writing the file.
    url : str, optional
        The viewer's gRPC address (rerun's default, local port 9876, when None).
    scalars_every : float, optional
        A finer strain interval at which the plots get their values (as the MCAP
        log's ``scalars_every``; the engine then calls this observer at that
        interval, so choose ``every`` as a multiple of it). None: the plots get
        the frames' values.
    at_start : bool
        Also record the initial state.

    Examples
    --------
    >>> log = RerunLog(every=0.05, scalars_every=0.01)
    >>> log.every, log.frame_every, log.priority
    (0.01, 0.05, 10)
    """

    priority = 10
    name = "rerun"

    def __init__(
        self,
        every: float = 0.1,
        filename: str = "run.rrd",
        live: bool = False,
        url: str | None = None,
        scalars_every: float | None = None,
        at_start: bool = False,
    ) -> None:
        if scalars_every is not None and not 0 < scalars_every <= every:
            raise ValueError(f"scalars_every must lie in (0, every = {every}], got {scalars_every}")
        super().__init__(every=every if scalars_every is None else scalars_every, at_start=at_start)
        #: strain interval of the frames
        self.frame_every = float(every)
        self.scalars_every = None if scalars_every is None else float(scalars_every)
        self.filename = filename
        self.live = bool(live)
        self.url = url
        #: the file of the current (or last) run; None when live
        self.path: Path | None = None
        self._runs = 0
        self._samples = 0
        self._schedule = SampleSchedule(self.frame_every)
        self._recording: RunRecording | None = None

    def on_start(self, sim: RunContext) -> None:
        """Open the recording (file or viewer) with the default blueprint."""
        self.path = None if self.live else run_file(sim.output_dir, self.filename, self._runs)
        self._runs += 1
        name = sim.scene.name if sim.scene is not None else "run"
        state = sim.state
        self._recording = open_recording(
            state.box.lx,
            state.box.ly,
            self.path,
            self.live,
            self.url,
            recording_id=f"loopdem-{name}",
            frame_every=self.frame_every,
            max_radius=float(np.max(state.radii)),
        )
        self._schedule.start(state.strain, self.at_start)

    def on_sample(self, snapshot: Snapshot) -> None:
        """Plot the scalars and, when due, draw a frame."""
        assert self._recording is not None
        if self._schedule.due(snapshot.strain):
            sample = sample_from_snapshot(snapshot, self._samples)
            self._recording.log_scalars(sample.rheology)
            self._recording.log_sample(sample)
            self._samples += 1
        else:
            self._recording.log_scalars(rheology_record(snapshot, -1))

    def state_dict(self) -> dict[str, Any]:
        """The counts of recordings and frames written (a resumed run writes the next file)."""
        return {"runs": self._runs, "samples": self._samples}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue the counts of a checkpointed run."""
        self._runs = int(state["runs"])
        self._samples = int(state.get("samples", 0))

    def on_end(self, summary: RunSummary) -> None:
        """Flush and close the recording (also after an error).

        When streaming and no viewer could be reached, warn instead of raising, so
        that the observers after this one still close their files.
        """
        if self._recording is None:
            return
        try:
            self._recording.close()
        except RuntimeError as error:
            if not self.live:
                raise
            warnings.warn(
                f"rerun: nothing reached a viewer at {self.url or 'the default address'} "
                f"({error}); start `rerun` before `loopdem run --live`",
                stacklevel=2,
            )
        finally:
            self._recording = None
