"""The recording as a user sees it: the real rerun viewer's window at its first open.

A tiny run is recorded, opened in the rerun viewer under a virtual display
(workflows.viewer_screenshot: Xvfb, Mesa's software Vulkan, a fresh viewer state),
its window is read once it has settled and measured (workflows.screenshot_analysis)
against what the recording holds. Skipped, with the reason, where the viewer
cannot start (no Xvfb, no lavapipe driver, ...).
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import tiny_scene

from observers.drawing import FRICTIONAL_COLOUR, PLOT_CONTRAST, contact_segments, loop_order_colours
from observers.log_reader import read_run
from observers.rerun_log import BOX_RADIUS, FRICTIONAL_RADIUS, ViewFrame
from workflows.build import build_simulation
from workflows.screenshot_analysis import (
    Region,
    box_outline,
    colour_mask,
    read_screenshot,
    spatial_panels,
    swatches,
    tag_contrast,
    tick_rows,
)
from workflows.viewer_screenshot import take_screenshot, viewer_unavailable

REASON = viewer_unavailable()
pytestmark = [
    pytest.mark.viewer,
    pytest.mark.skipif(REASON is not None, reason=f"rerun viewer cannot start: {REASON}"),
]


@pytest.fixture(scope="module")
def first_open(tmp_path_factory):
    """The tiny scene to strain 0.1 (frames every 0.02, scalars every 0.01) and its screenshot."""
    out = tmp_path_factory.mktemp("viewer")
    scene = tiny_scene(run={"strain": 0.1})
    build_simulation(scene, out).run(strain=0.1)
    shot = take_screenshot(out / "run.rrd", out / "first_open.png")
    image = read_screenshot(shot)
    particles, loops = spatial_panels(image)
    return read_run(out / "run.mcap"), image, particles, loops


def test_the_two_views_frame_the_box_alike_and_whole(first_open):
    run, image, particles, loops = first_open
    box, loop_box = box_outline(image, particles), box_outline(image, loops)
    # the loop view is framed exactly like the particle view: same box, same place
    assert abs(box.width - loop_box.width) <= 2 and abs(box.height - loop_box.height) <= 2
    assert abs(box.x0 - loop_box.x0) <= 2
    assert abs((box.y0 - particles.y0) - (loop_box.y0 - loops.y0)) <= 2
    # the box is square on screen like the simulation's (1 % for the line widths)
    lx, ly = run.header.box_lx, run.header.box_ly
    assert box.width / box.height == pytest.approx(lx / ly, rel=0.01)
    # nothing is clipped at the panel edge: a margin of more than a disk radius around the box
    scale = box.width / (lx + 2 * BOX_RADIUS)
    radius = float(run.particles[-1]["radius"].max())
    assert box.x0 - particles.x0 > radius * scale and particles.y1 - box.y1 > radius * scale
    assert box.y0 - particles.y0 > radius * scale
    edge = np.concatenate(
        [
            particles.crop(image)[:3].reshape(-1, 3),
            particles.crop(image)[-3:].reshape(-1, 3),
            particles.crop(image)[:, :3].reshape(-1, 3),
        ]
    )
    assert (edge >= 250).all()  # only background on the top, bottom and left edges


def test_frictional_contacts_are_seen_over_the_disks(first_open):
    """The red pixels cover the drawn frictional segments' area (contacts were under the disks)."""
    run, image, particles, _ = first_open
    box = box_outline(image, particles)
    scale = box.width / (run.header.box_lx + 2 * BOX_RADIUS)  # px per a
    last = run.sample(run.n_samples - 1)  # the first open shows the last frame
    segments, contact = contact_segments(last.particles["position"], last.contacts, last.box)
    frictional = segments[last.contacts["frictional"][contact]]
    length = np.hypot(*(frictional[:, 1] - frictional[:, 0]).T).sum()
    assert length > 50.0  # the tiny scene is a dense frictional network
    drawn = length * 2 * FRICTIONAL_RADIUS * scale**2
    red = np.count_nonzero(colour_mask(particles.crop(image), FRICTIONAL_COLOUR))
    # overlaps where segments meet and antialiased edges (outside the colour tolerance)
    # remove a few tenths; round caps and the legend's sample add less than a tenth. With
    # the disks drawn over the contacts, only stubs at the boundary were red (311 pixels in
    # the quickstart's particle view, under 1 % of the segments' area).
    assert 0.6 * drawn < red < 1.2 * drawn


def test_the_loop_legend_is_inside_the_loop_view_and_readable(first_open):
    run, image, _, loops = first_open
    box = box_outline(image, loops)
    frame = ViewFrame.of_box(run.header.box_lx, run.header.box_ly, 1.4)
    scale = box.width / (run.header.box_lx + 2 * BOX_RADIUS)
    colours = loop_order_colours(np.arange(3, 9))
    found = swatches(image, loops, box, colours, side=frame.swatch * scale)
    assert all(swatch is not None for swatch in found), found
    assert all(loops.contains(swatch) for swatch in found)
    assert all(swatch.x0 > box.x1 for swatch in found)  # beside the box, over no loop
    tops = [swatch.y0 for swatch in found]
    assert tops == sorted(tops)  # l = 3 at the top ... l = 8 at the bottom
    for swatch in found:
        contrast, glyphs = tag_contrast(image, swatch, int(1.6 * swatch.height))
        # black text on the viewer's grey tag: WCAG's 4.5:1 for text (the text was in the
        # swatch's colour, 1.0:1 to 5.1:1 on this tag)
        assert contrast >= PLOT_CONTRAST and glyphs > 15


def test_the_plots_have_labelled_strain_ticks(first_open):
    """Each plot's x axis has a row of evenly spaced tick labels (#0 #10 ... #90)."""
    run, image, particles, loops = first_open
    plots = Region(max(particles.x1, loops.x1), particles.y0, image.shape[1], loops.y1)
    rows = tick_rows(image, plots)
    assert len(rows) == 3  # eta_r, Z, n_l
    # the strain axis runs from 0 to the last strain, 100 ticks of 1e-3 strain: the
    # labelled ticks every 10 (0.01 strain) give 10 labels, #100 at the edge clipped
    last = round(run.strain[-1] * 1000)
    for row in rows:
        assert len(row) >= last // 10 - 1
        assert row[-1] - row[0] > 0.6 * plots.width  # spread along the axis, not bunched
