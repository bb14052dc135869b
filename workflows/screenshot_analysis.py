"""What a screenshot of the rerun viewer shows: panels, contact pixels, legends, axis ticks.

The measurements of :func:`describe` read a PNG taken by
:func:`workflows.viewer_screenshot.take_screenshot` of a recording with the
default layout of :mod:`observers.rerun_log`; ``tests/test_rerun_viewer.py``
compares them with what the recording holds. All positions are pixels of the
window; ``scale`` is the pixels per point of the viewer's UI (1 in a plain window,
2 on the viewer's own ``--screenshot-to`` pictures).

- :func:`spatial_panels`: the two white spatial views (particles above loops);
- :func:`box_outline`: the drawn simulation box in a panel (sets the scale);
- :func:`colour_mask`: pixels of one colour (frictional contacts, legend swatches);
- :func:`swatches`: the square legend swatches right of the box;
- :func:`tag_contrast`: the contrast of a label's text on its tag;
- :func:`tick_rows`: rows of evenly spaced text blobs, the labelled ticks of the plots'
  strain axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

__all__ = [
    "Region",
    "box_outline",
    "colour_mask",
    "describe",
    "read_screenshot",
    "spatial_panels",
    "swatches",
    "tag_contrast",
    "tick_rows",
]


@dataclass(frozen=True)
class Region:
    """A rectangle of pixels ``[x0, x1) x [y0, y1)``."""

    x0: int
    y0: int
    x1: int
    y1: int

    @property
    def width(self) -> int:
        """Width [px]."""
        return self.x1 - self.x0

    @property
    def height(self) -> int:
        """Height [px]."""
        return self.y1 - self.y0

    def crop(self, image: np.ndarray) -> np.ndarray:
        """The pixels of the region."""
        return image[self.y0 : self.y1, self.x0 : self.x1]

    def contains(self, other: Region) -> bool:
        """True when ``other`` lies inside this region."""
        return (
            self.x0 <= other.x0
            and other.x1 <= self.x1
            and self.y0 <= other.y0
            and other.y1 <= self.y1
        )


def read_screenshot(path: str | Path) -> np.ndarray:
    """The screenshot's RGB pixels, ``(H, W, 3)`` uint8."""
    from PIL import Image

    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))


def spatial_panels(image: np.ndarray, count: int = 2) -> list[Region]:
    """The white-background views, ordered top to bottom.

    Parameters
    ----------
    image : (H, W, 3) uint8
        The screenshot.
    count : int
        How many views to return.

    Returns
    -------
    list of Region
        The bounding rectangles of the ``count`` white regions that span the
        largest rectangles, leaving out regions inside another (the inside of an
        empty box), top first.
    """
    white = np.all(image >= 250, axis=2)
    labels, found = ndimage.label(white)
    regions = []
    for pieces in ndimage.find_objects(labels):
        if pieces is not None:
            rows, columns = pieces
            regions.append(Region(columns.start, rows.start, columns.stop, rows.stop))
    regions.sort(key=lambda region: region.width * region.height, reverse=True)
    kept: list[Region] = []
    for region in regions:
        if not any(outer.contains(region) for outer in kept):
            kept.append(region)
        if len(kept) == count:
            break
    if len(kept) < count:
        raise ValueError(f"found {len(kept)} white regions, expected at least {count}")
    return sorted(kept, key=lambda region: (region.y0, region.x0))


def colour_mask(image: np.ndarray, colour: tuple[int, ...], tolerance: int = 24) -> np.ndarray:
    """Pixels within ``tolerance`` (each channel) of an RGB(A) colour (alpha ignored)."""
    target = np.asarray(colour[:3], dtype=int)
    return np.all(np.abs(image.astype(int) - target) <= tolerance, axis=2)


def box_outline(image: np.ndarray, panel: Region, darkness: int = 60) -> Region:
    """The drawn box in a panel: the dark rows and columns crossing most of the drawing.

    Parameters
    ----------
    image : (H, W, 3) uint8
        The screenshot.
    panel : Region
        A spatial view.
    darkness : int
        A pixel of the outline has all channels below this.

    Returns
    -------
    Region
        From the outer edge of the left/top box line to that of the right/bottom one.
    """
    dark = np.all(panel.crop(image) < darkness, axis=2)
    rows = np.flatnonzero(dark.sum(axis=1) > 0.35 * panel.width)
    columns = np.flatnonzero(dark.sum(axis=0) > 0.35 * panel.height)
    if len(rows) < 2 or len(columns) < 2:
        raise ValueError("no box outline in the panel")
    return Region(
        panel.x0 + int(columns[0]),
        panel.y0 + int(rows[0]),
        panel.x0 + int(columns[-1]) + 1,
        panel.y0 + int(rows[-1]) + 1,
    )


def swatches(
    image: np.ndarray,
    panel: Region,
    box: Region,
    colours: np.ndarray,
    side: float,
    tolerance: int = 10,
) -> list[Region | None]:
    """The legend swatch of each colour: a solid square right of the box.

    Parameters
    ----------
    image : (H, W, 3) uint8
        The screenshot.
    panel, box : Region
        The view and the box drawn in it (:func:`box_outline`).
    colours : (K, 3 or 4) uint8
        The swatch colours.
    side : float
        Expected side of a swatch [px].
    tolerance : int
        Colour tolerance per channel.

    Returns
    -------
    list of Region or None
        For each colour, the connected region of that colour right of the box whose
        size is within 25 % of ``side`` in both directions (None when there is none).
    """
    beyond = Region(box.x1, panel.y0, panel.x1, panel.y1)
    crop = beyond.crop(image)
    found: list[Region | None] = []
    for colour in colours:
        labels, count = ndimage.label(colour_mask(crop, tuple(colour), tolerance))
        best = None
        for index, pieces in enumerate(ndimage.find_objects(labels), start=1):
            if pieces is None:
                continue
            height, width = pieces[0].stop - pieces[0].start, pieces[1].stop - pieces[1].start
            solid = np.count_nonzero(labels[pieces] == index) > 0.8 * height * width
            if solid and abs(width - side) < 0.25 * side and abs(height - side) < 0.25 * side:
                best = Region(
                    beyond.x0 + pieces[1].start,
                    beyond.y0 + pieces[0].start,
                    beyond.x0 + pieces[1].stop,
                    beyond.y0 + pieces[0].stop,
                )
        found.append(best)
    return found


def tag_contrast(image: np.ndarray, below: Region, height: int) -> tuple[float, int]:
    """Contrast of the label text on the tag under a legend item.

    Parameters
    ----------
    image : (H, W, 3) uint8
        The screenshot.
    below : Region
        The item the label belongs to (a swatch); the tag is searched in the
        ``height`` pixels under it, twice its width either side.
    height : int
        How far below to look [px].

    Returns
    -------
    contrast : float
        WCAG contrast ratio of the glyphs' colour (the median of their quarter of
        pixels farthest from the tag's, which antialiasing blends least) against the
        tag's commonest colour (1 when there is no tag or no text).
    text_pixels : int
        Glyph pixels: grey pixels more than 40 levels from the tag colour.
    """
    from observers.drawing import contrast_ratio

    half = 2 * below.width
    region = Region(
        max(below.x0 - half, 0), below.y1, below.x1 + half, min(below.y1 + height, image.shape[0])
    )
    pixels = region.crop(image).reshape(-1, 3)
    grey = pixels[(np.ptp(pixels.astype(int), axis=1) < 8) & (pixels.min(axis=1) < 245)]
    if len(grey) == 0:
        return 1.0, 0
    values, counts = np.unique(grey, axis=0, return_counts=True)
    tag = values[np.argmax(counts)].astype(float)
    distance = np.abs(grey.astype(float).mean(axis=1) - tag.mean())
    strokes = grey[distance > 40.0]  # the glyphs
    if len(strokes) == 0:
        return 1.0, 0
    core = distance[distance > 40.0] >= np.quantile(distance[distance > 40.0], 0.75)
    text = np.median(strokes[core], axis=0)  # the quarter of their pixels least antialiased
    contrast = float(contrast_ratio(np.round(text)[None].astype(np.uint8), tuple(tag))[0])
    return contrast, len(strokes)


def tick_rows(
    image: np.ndarray,
    region: Region,
    min_labels: int = 6,
    regularity: float = 0.12,
    scale: float = 1.0,
) -> list[list[float]]:
    """Rows of evenly spaced light-grey text blobs: the labelled ticks of plot axes.

    Parameters
    ----------
    image : (H, W, 3) uint8
        The screenshot.
    region : Region
        Where to look (the plots).
    min_labels : int
        Fewest blobs a row must have.
    regularity : float
        Largest spread of the gaps between blobs, relative to their median.
    scale : float
        Pixels per point of the UI.

    Returns
    -------
    list of list of float
        For each qualifying row (top to bottom), the x centres of its blobs [px].
    """
    crop = region.crop(image).astype(int)
    text = (np.ptp(crop, axis=2) < 16) & (crop.mean(axis=2) > 110)
    # text lines: runs of rows with text 6 to 20 points high
    labels, _ = ndimage.label(text.any(axis=1))
    found = []
    for pieces in ndimage.find_objects(labels):
        band = pieces[0]
        if not 6 * scale <= band.stop - band.start <= 20 * scale:
            continue
        columns = text[band].any(axis=0)
        # blobs: runs of text columns with gaps of at most 4 points (inside one label)
        closing = np.ones(int(round(4 * scale)) + 1, dtype=bool)
        blobs, count = ndimage.label(ndimage.binary_closing(columns, structure=closing))
        if count < min_labels:
            continue
        centres = np.array(
            [
                region.x0 + 0.5 * (piece[0].start + piece[0].stop)
                for piece in ndimage.find_objects(blobs)
            ]
        )
        gaps = np.diff(centres)
        inner = gaps[1:-1] if len(gaps) > 3 else gaps  # the end labels may be clipped
        if np.ptp(inner) <= regularity * np.median(inner):
            found.append(centres.tolist())
    return found


def describe(path: str | Path, scale: float = 1.0) -> list[str]:
    """What the screenshot of a recording's first open shows, one finding per line.

    Parameters
    ----------
    path : str or Path
        The PNG.
    scale : float
        Pixels per point of the UI (2 for the viewer's own screenshots).
    """
    from observers.drawing import FRICTIONAL_COLOUR, loop_order_colours

    image = read_screenshot(path)
    lines = [f"screenshot {image.shape[1]} x {image.shape[0]} px"]
    particles, loops = spatial_panels(image)
    for name, panel in (("particle", particles), ("loop", loops)):
        lines.append(f"{name} view  {panel.width} x {panel.height} px at ({panel.x0}, {panel.y0})")
    red = int(np.count_nonzero(colour_mask(particles.crop(image), FRICTIONAL_COLOUR)))
    lines.append(f"frictional-contact pixels in the particle view: {red}")
    try:
        box = box_outline(image, loops)
    except ValueError as error:
        lines.append(f"loop view: {error}")
    else:
        lines.append(f"box in the loop view: {box.width} x {box.height} px")
        side = 0.045 * max(box.width, box.height)
        found = swatches(image, loops, box, loop_order_colours(np.arange(3, 9)), side)
        inside = sum(s is not None and loops.contains(s) for s in found)
        lines.append(f"legend swatches l = 3..8 inside the loop view: {inside} of {len(found)}")
        for order, swatch in zip(range(3, 9), found, strict=True):
            if swatch is not None:
                contrast, _ = tag_contrast(image, swatch, int(1.6 * swatch.height))
                lines.append(f"  l = {order}: label contrast {contrast:.1f}:1")
    plots = Region(max(particles.x1, loops.x1), particles.y0, image.shape[1], loops.y1)
    rows = tick_rows(image, plots, scale=scale)
    for row in rows:
        lines.append(f"tick row: {len(row)} labels every {np.median(np.diff(row)):.0f} px")
    if not rows:
        lines.append("no row of evenly spaced tick labels right of the views")
    return lines
