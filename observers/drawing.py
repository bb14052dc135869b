"""What a recording draws, as plain arrays: contacts, loops, meshes and colours.

Pure functions of a configuration (particle centres, the Lees–Edwards box as
``(lx, ly, offset)`` [a]) and its contact network or loops, with no rerun in them:
:class:`observers.rerun_log.RunRecording` logs what they return, and
:mod:`workflows.movie` paints the same segments, polygons and colours with
matplotlib, so the recording, its replay and the movie show the same thing.

Contents
--------
- :func:`contact_segments` — a contact as a segment between centres, or as two
  halves (each from a particle towards its partner's minimal image) when it crosses
  the periodic boundary.
- :func:`loop_polygons` — each loop's corners unwrapped along the minimal images of
  its sides, drawn whole at the image that puts its centroid in the box.
- :func:`triangulate`, :func:`polygon_mesh`, :func:`segment_quads`,
  :func:`plane_vertices` — filled polygons and thick lines as triangle meshes (rerun
  has no 2D mesh: the loop view draws ``Mesh3D`` through a pinhole).
- :func:`cluster_bonds` — the contacts inside rigid clusters.
- :func:`size_classes` — the size class of each particle (also the exported type).
- Colours: size classes, loop orders (viridis), rigid clusters (tab20), the contact
  colours, and WCAG contrast (:func:`contrast_ratio`, :func:`readable_on_dark`).
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps

from framework.box import LeesEdwardsBox
from observers.drawing_kernels import ear_clipping

__all__ = [
    "BOX_COLOUR",
    "FRICTIONAL_COLOUR",
    "LABEL_COLOUR",
    "NETWORK_COLOUR",
    "OTHER_CONTACT_COLOUR",
    "PLOT_BACKGROUND",
    "PLOT_CONTRAST",
    "SIZE_CLASS_PALETTE",
    "cluster_bonds",
    "contact_segments",
    "contrast_ratio",
    "loop_order_colours",
    "loop_polygons",
    "plane_vertices",
    "polygon_mesh",
    "readable_on_dark",
    "rigid_cluster_colours",
    "segment_quads",
    "size_class_colours",
    "size_classes",
    "triangulate",
]

#: Colours of the particle size classes, smallest radius first (RGBA).
SIZE_CLASS_PALETTE = np.array(
    [[196, 206, 218, 255], [142, 160, 184, 255], [222, 203, 172, 255], [170, 190, 160, 255]],
    dtype=np.uint8,
)
FRICTIONAL_COLOUR = (214, 39, 40, 255)
OTHER_CONTACT_COLOUR = (70, 70, 70, 255)
NETWORK_COLOUR = (30, 30, 30, 255)
BOX_COLOUR = (0, 0, 0, 255)
LABEL_COLOUR = (0, 0, 0, 255)
#: Background of rerun's time series plots (measured on its screenshots) and the
#: least contrast a series colour must have against it (WCAG's 4.5:1 for text).
PLOT_BACKGROUND = (13, 16, 17)
PLOT_CONTRAST = 4.5


def size_classes(radii: np.ndarray) -> np.ndarray:
    """Size class of each particle: the rank of its radius among the distinct radii.

    Radii equal to 9 decimals are one class.

    Parameters
    ----------
    radii : (N,) float
        Radii [a].

    Returns
    -------
    (N,) int64
        0 for the smallest radius, 1 for the next, ...

    Examples
    --------
    >>> size_classes(np.array([1.4, 1.0, 1.4])).tolist()
    [1, 0, 1]
    """
    _, size_class = np.unique(np.round(radii, 9), return_inverse=True)
    return size_class.astype(np.int64)


def size_class_colours(radii: np.ndarray) -> np.ndarray:
    """Colour of each particle by size class (:func:`size_classes`, smallest first).

    Parameters
    ----------
    radii : (N,) float
        Radii [a].

    Returns
    -------
    (N, 4) uint8
        RGBA colours from :data:`SIZE_CLASS_PALETTE` (cycled beyond four classes).
    """
    return SIZE_CLASS_PALETTE[size_classes(radii) % len(SIZE_CLASS_PALETTE)]


def loop_order_colours(orders: np.ndarray) -> np.ndarray:
    """Colours of loop orders, purple (smallest) to yellow (largest), viridis.

    Parameters
    ----------
    orders : (K,) int
        Loop orders, ascending (e.g. 3 .. 8).

    Returns
    -------
    (K, 4) uint8
        RGBA colours.
    """
    position = np.linspace(0.0, 1.0, len(orders)) if len(orders) > 1 else np.zeros(1)
    return np.round(colormaps["viridis"](position) * 255).astype(np.uint8)


def rigid_cluster_colours(labels: np.ndarray) -> np.ndarray:
    """Colour of each rigid-cluster label (tab20, cycled; the largest cluster first).

    Parameters
    ----------
    labels : (K,) int
        Cluster labels, >= 0 (:attr:`analysis.rigidity.RigidityDecomposition.particle_label`).

    Returns
    -------
    (K, 4) uint8
        RGBA colours.
    """
    palette = np.round(colormaps["tab20"](np.arange(20)) * 255).astype(np.uint8)
    return palette[np.asarray(labels, dtype=np.int64) % len(palette)]


def cluster_bonds(contacts: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """The contacts inside rigid clusters: frictional, both particles with one label.

    Parameters
    ----------
    contacts : ndarray of CONTACT_DTYPE
        The contacts.
    labels : (N,) int
        Cluster label of each particle (-1: none).

    Returns
    -------
    (B,) int64
        Rows of ``contacts``.
    """
    first, second = labels[contacts["i"]], labels[contacts["j"]]
    return np.flatnonzero(contacts["frictional"] & (first >= 0) & (first == second))


def _relative_luminance(rgb: np.ndarray) -> np.ndarray:
    """WCAG relative luminance of sRGB colours (0 black .. 1 white)."""
    channel = np.asarray(rgb, dtype=float)[..., :3] / 255.0
    linear = np.where(channel <= 0.04045, channel / 12.92, ((channel + 0.055) / 1.055) ** 2.4)
    return np.asarray(linear @ np.array([0.2126, 0.7152, 0.0722]))


def contrast_ratio(colours: np.ndarray, background: tuple[int, int, int]) -> np.ndarray:
    """WCAG contrast ratio ``(L_light + 0.05) / (L_dark + 0.05)`` of colours against a background.

    Parameters
    ----------
    colours : (K, 3 or 4) uint8
        Colours (alpha ignored).
    background : (r, g, b)
        Background colour.

    Returns
    -------
    (K,) float
        Ratios from 1 (no contrast) to 21 (black on white).
    """
    luminance = _relative_luminance(colours)
    ground = float(_relative_luminance(np.array(background)))
    return (np.maximum(luminance, ground) + 0.05) / (np.minimum(luminance, ground) + 0.05)


def readable_on_dark(
    colours: np.ndarray,
    background: tuple[int, int, int] = PLOT_BACKGROUND,
    contrast: float = PLOT_CONTRAST,
) -> np.ndarray:
    """The colours mixed with white just enough to reach a contrast on a dark background.

    Parameters
    ----------
    colours : (K, 4) uint8
        RGBA colours.
    background : (r, g, b)
        The dark background.
    contrast : float
        Required contrast ratio (:func:`contrast_ratio`).

    Returns
    -------
    (K, 4) uint8
        The same hues, lightened where needed (alpha kept).
    """
    out = np.array(colours, dtype=np.uint8, copy=True)
    for k, colour in enumerate(out):
        original = colour[:3].astype(float)
        for share in np.linspace(0.0, 1.0, 101):  # smallest share of white that suffices
            mixed = np.round(original + share * (255.0 - original)).astype(np.uint8)
            if contrast_ratio(mixed[None], background)[0] >= contrast:
                out[k, :3] = mixed
                break
    return out


def contact_segments(
    positions: np.ndarray, contacts: np.ndarray, box: tuple[float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """Segments that draw the contacts; a contact across the boundary gives two halves.

    Parameters
    ----------
    positions : (N, 2) float
        Particle centres in the box [a].
    contacts : ndarray of CONTACT_DTYPE
        The contacts (``i``, ``j`` and the minimal-image ``separation`` are used).
    box : (lx, ly, offset)
        The Lees–Edwards box [a].

    Returns
    -------
    segments : (S, 2, 2) float
        Segment end points [a]: ``x_i -> x_j`` when ``x_i + r`` is ``x_j`` (no
        crossing), else ``x_i -> x_i + r/2`` and ``x_j -> x_j - r/2``.
    contact : (S,) int64
        The contact each segment belongs to.
    """
    start = positions[contacts["i"]]
    end = positions[contacts["j"]]
    separation = contacts["separation"]
    crossing = np.hypot(*(start + separation - end).T) > 1e-9 * max(box[0], box[1])
    whole = np.flatnonzero(~crossing)
    split = np.flatnonzero(crossing)
    half = 0.5 * separation[split]
    segments = np.concatenate(
        [
            np.stack([start[whole], end[whole]], axis=1),
            np.stack([start[split], start[split] + half], axis=1),
            np.stack([end[split], end[split] - half], axis=1),
        ]
    )
    return segments, np.concatenate([whole, split, split])


def loop_polygons(
    positions: np.ndarray, cycles: np.ndarray, box: tuple[float, float, float]
) -> dict[int, np.ndarray]:
    """Corner coordinates of each loop, unwrapped across the periodic boundary.

    Parameters
    ----------
    positions : (N, 2) float
        Particle centres in the box [a].
    cycles : ndarray of cycle_dtype
        One row per loop (order and padded node cycle).
    box : (lx, ly, offset)
        The Lees–Edwards box [a].

    Returns
    -------
    dict[int, (n, l, 2) float]
        For each order ``l`` present, the polygons' corners [a] in cyclic order,
        following the minimal images of their sides, shifted by a box period so
        that each centroid lies in the box.
    """
    lees_edwards = LeesEdwardsBox(*box)
    polygons = {}
    for order in np.unique(cycles["order"]):
        nodes = cycles["nodes"][cycles["order"] == order, :order]
        raw = positions[nodes[:, 1:]] - positions[nodes[:, :-1]]
        sides, _ = lees_edwards.minimal_image(raw.reshape(-1, 2))
        corners = np.concatenate(
            [
                positions[nodes[:, :1]],
                positions[nodes[:, :1]] + np.cumsum(sides.reshape(raw.shape), axis=1),
            ],
            axis=1,
        )
        centroid = corners.mean(axis=1)
        inside = centroid.copy()
        lees_edwards.wrap(inside)
        polygons[int(order)] = corners + (inside - centroid)[:, None, :]
    return polygons


def triangulate(polygons: np.ndarray) -> np.ndarray:
    """Triangulate simple polygons (convex or not) by ear clipping.

    Parameters
    ----------
    polygons : (n, l, 2) float
        ``n`` polygons of ``l >= 3`` corners each, in cyclic order (either sense).

    Returns
    -------
    (n, l - 2, 3) int64
        Corner indices (``0 .. l - 1``) of each polygon's triangles, each
        counter-clockwise; together they cover the polygon exactly once.

    Examples
    --------
    An L-shaped hexagon, which a fan from corner 0 would cover wrongly:

    >>> ell = np.array([[[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]], dtype=float)
    >>> triangulate(ell).shape
    (1, 4, 3)
    """
    return ear_clipping(np.ascontiguousarray(polygons, dtype=np.float64))


def plane_vertices(xy: np.ndarray, depth: float) -> np.ndarray:
    """3D points at ``depth`` that the loop view's pinhole maps onto box coordinates ``xy``.

    The pinhole at ``/loops/camera`` (focal length 1, looking along +z) sends
    ``(x, y, z)`` to ``(x / z, y / z)``; scaling by the depth makes a layer in
    front of another (smaller depth) project exactly onto the same place.

    Parameters
    ----------
    xy : (..., 2) float
        Box coordinates [a].
    depth : float
        Distance from the pinhole, > 0 (:data:`observers.rerun_log.LOOP_PLANE`).

    Returns
    -------
    (..., 3) float32
        ``(depth x, depth y, depth)``.

    Examples
    --------
    >>> plane_vertices(np.array([[2.0, 3.0]]), 0.5)
    array([[1. , 1.5, 0.5]], dtype=float32)
    """
    xy = np.asarray(xy, dtype=float)
    return np.concatenate([depth * xy, np.full((*xy.shape[:-1], 1), depth)], axis=-1).astype(
        np.float32
    )


def polygon_mesh(polygons: np.ndarray, depth: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """One triangle mesh for polygons of one order, in a plane of constant depth.

    Parameters
    ----------
    polygons : (n, l, 2) float
        Polygon corners [a].
    depth : float
        Where the plane is: 0 gives the plane ``z = 0`` itself; a positive depth
        places it in the loop view (:func:`plane_vertices`).

    Returns
    -------
    vertices : (n l, 3) float32
        Corner positions.
    triangles : (n (l - 2), 3) uint32
        Vertex indices of the triangles.
    """
    n, order = polygons.shape[:2]
    flat = polygons.reshape(-1, 2)
    if depth > 0:
        vertices = plane_vertices(flat, depth)
    else:
        vertices = np.zeros((n * order, 3), dtype=np.float32)
        vertices[:, :2] = flat
    local = triangulate(polygons)
    triangles = local + (order * np.arange(n))[:, None, None]
    return vertices, triangles.reshape(-1, 3).astype(np.uint32)


def segment_quads(segments: np.ndarray, half_width: float) -> np.ndarray:
    """Rectangles of a given half-width around segments (thick lines as polygons).

    Parameters
    ----------
    segments : (S, 2, 2) float
        End points [a].
    half_width : float
        Half the line width [a].

    Returns
    -------
    (S, 4, 2) float
        The corners of each rectangle, counter-clockwise (a zero-length segment
        gives a degenerate rectangle).

    Examples
    --------
    >>> segment_quads(np.array([[[0.0, 0.0], [2.0, 0.0]]]), 0.5)[0].tolist()
    [[0.0, -0.5], [2.0, -0.5], [2.0, 0.5], [0.0, 0.5]]
    """
    start, end = segments[:, 0], segments[:, 1]
    along = end - start
    length = np.maximum(np.hypot(along[:, 0], along[:, 1]), 1e-300)
    normal = np.stack([-along[:, 1], along[:, 0]], axis=1) * (half_width / length)[:, None]
    return np.stack([start - normal, end - normal, end + normal, start + normal], axis=1)
