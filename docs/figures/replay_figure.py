"""Draw ``docs/figures/replay.png``: one sample of an MCAP run log as the replay shows it.

No rerun viewer can run here, so the "screenshot" is drawn with matplotlib from
the same data and the same geometry as :func:`workflows.replay.replay`: the
sample read back by :func:`observers.log_reader.read_run`, contacts split at the periodic
boundary by :func:`~observers.drawing.contact_segments`, loop polygons from
:func:`~observers.drawing.loop_polygons`, triangulated by
:func:`~observers.drawing.polygon_mesh`, coloured by
:func:`~observers.drawing.loop_order_colours`.

Run ``python docs/figures/replay_figure.py [RUN.mcap]``. Without a run log it first
runs the quickstart scene made denser (400 disks at phi = 0.80 under sigma~ = 10,
0.3 strain; about half a minute) with a loop observer and an MCAP log, and draws
its last sample.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection, PatchCollection, PolyCollection
from matplotlib.patches import Circle, Patch

from framework.config import load_scene
from observers.drawing import (
    FRICTIONAL_COLOUR,
    NETWORK_COLOUR,
    OTHER_CONTACT_COLOUR,
    contact_segments,
    loop_order_colours,
    loop_polygons,
    polygon_mesh,
    size_class_colours,
)
from observers.log_format import Sample
from observers.log_reader import read_run
from workflows.build import build_simulation

ROOT = Path(__file__).resolve().parents[2]
FIGURE = ROOT / "docs" / "figures" / "replay.png"
DENSE_QUICKSTART = {
    "particles.n": 400,
    "particles.area_fraction": 0.80,
    "control.stress": 10.0,
    "run.strain": 0.3,
    "observers": [
        {"type": "loops", "every": 0.1},
        {"type": "mcap", "every": 0.1},
    ],
}


def record_dense_quickstart(folder: Path) -> Path:
    """Run the denser quickstart scene with an MCAP log; return the log's path."""
    scene = load_scene(ROOT / "configs" / "quickstart.yaml", DENSE_QUICKSTART)
    sim = build_simulation(scene, folder)
    sim.run(strain=scene.run.strain)
    return folder / "run.mcap"


def _rgba(colour: np.ndarray | tuple[int, ...]) -> np.ndarray:
    return np.asarray(colour, dtype=float) / 255.0


def draw(sample: Sample, path: Path) -> None:
    """Draw the particle view and the loop view of one sample side by side.

    Parameters
    ----------
    sample : Sample
        The sample (from :meth:`observers.log_reader.RunLog.sample`).
    path : Path
        The PNG to write.
    """
    lx, ly, _ = sample.box
    positions = sample.particles["position"]
    radii = sample.particles["radius"]
    segments, contact = contact_segments(positions, sample.contacts, sample.box)
    frictional = sample.contacts["frictional"][contact]
    figure, (particles_axis, loops_axis) = plt.subplots(1, 2, figsize=(12, 6.2))
    circles = PatchCollection(
        [Circle(xy, r) for xy, r in zip(positions, radii, strict=True)],
        facecolors=_rgba(size_class_colours(radii)),
        edgecolors="none",
    )
    particles_axis.add_collection(circles)
    particles_axis.add_collection(
        LineCollection(segments[~frictional], colors=[_rgba(OTHER_CONTACT_COLOUR)], linewidths=0.8)
    )
    particles_axis.add_collection(
        LineCollection(segments[frictional], colors=[_rgba(FRICTIONAL_COLOUR)], linewidths=2.0)
    )
    particles_axis.set_title("particles and contacts (frictional in red)")
    assert sample.cycles is not None and sample.loops is not None
    max_order = sample.cycles.dtype["nodes"].shape[0]
    orders = np.arange(3, max_order + 1)
    colours = loop_order_colours(orders)
    polygons = loop_polygons(positions, sample.cycles, sample.box)
    for order, colour in zip(orders, colours, strict=True):
        if int(order) not in polygons:
            continue
        vertices, triangles = polygon_mesh(polygons[int(order)])
        loops_axis.add_collection(
            PolyCollection(
                vertices[triangles][..., :2],
                facecolors=[_rgba(colour)],
                edgecolors="face",
                linewidths=0.2,
            )
        )
    loops_axis.add_collection(
        LineCollection(segments[frictional], colors=[_rgba(NETWORK_COLOUR)], linewidths=1.0)
    )
    loops_axis.legend(
        handles=[
            Patch(
                color=_rgba(colour),
                label=f"l = {order}  (n = {sample.loops[f'count_{order}']:.0f})",
            )
            for order, colour in zip(orders, colours, strict=True)
        ],
        loc="upper left",
        bbox_to_anchor=(1.0, 1.0),
        frameon=False,
    )
    loops_axis.set_title("loops by order over the frictional network")
    for axis in (particles_axis, loops_axis):
        axis.plot([0, lx, lx, 0, 0], [0, 0, ly, ly, 0], color="black", linewidth=0.8)
        axis.set_xlim(-0.05 * lx, 1.05 * lx)
        axis.set_ylim(-0.05 * ly, 1.05 * ly)
        axis.set_aspect("equal")
        axis.set_xticks([])
        axis.set_yticks([])
    figure.suptitle(
        f"sample {sample.index}, strain {sample.strain:.2f}: {len(radii)} particles, "
        f"{len(sample.contacts)} contacts, {len(sample.cycles)} loops"
    )
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def main() -> None:
    """Draw the figure from the given run log, or from a fresh denser quickstart run."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("log", nargs="?", help="RUN.mcap (default: run the dense quickstart)")
    parser.add_argument("-o", "--output", default=str(FIGURE))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        log = Path(args.log) if args.log else record_dense_quickstart(Path(folder))
        run = read_run(log)
        with_loops = [k for k, cycles in enumerate(run.cycles) if cycles is not None]
        draw(run.sample(with_loops[-1]), Path(args.output))
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
