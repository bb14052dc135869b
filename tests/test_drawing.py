"""The drawing geometry and colours (observers.drawing), on hand-built configurations.

No rerun here: the functions are pure, and what the recording makes of them is
tested in tests/test_rerun_log.py. Exact comparisons where the geometry is exact in
floating point (sums of a few box-sized numbers: 1e-12 absolute); areas and lengths
of random shapes to 1e-9 relative (a few hundred roundings).
"""

from __future__ import annotations

import numpy as np
import pytest

from framework.box import LeesEdwardsBox
from observers.drawing import (
    FRICTIONAL_COLOUR,
    cluster_bonds,
    contact_segments,
    contrast_ratio,
    loop_order_colours,
    loop_polygons,
    plane_vertices,
    polygon_mesh,
    readable_on_dark,
    rigid_cluster_colours,
    segment_quads,
    size_class_colours,
    triangulate,
)
from observers.log_format import CONTACT_DTYPE, cycle_dtype


def polygon_area(corners):
    x, y = corners[..., 0], corners[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1)


def triangle_areas(corners, triangles):
    a, b, c = (corners[np.arange(len(corners))[:, None], triangles[..., t]] for t in range(3))
    return 0.5 * ((b - a)[..., 0] * (c - a)[..., 1] - (b - a)[..., 1] * (c - a)[..., 0])


@pytest.mark.parametrize("order", [3, 4, 6, 8])
def test_triangulation_covers_star_shaped_polygons(rng, order):
    # one corner per sector of 2 pi / order: consecutive angles less than pi apart, so the
    # origin sees every side (star-shaped, simple); random radii make most non-convex
    angles = (np.arange(order) + rng.uniform(0.1, 0.9, (200, order))) * 2 * np.pi / order
    radii = rng.uniform(0.2, 1.0, (200, order))
    corners = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=2)
    for polygons in (corners, corners[:, ::-1]):  # either orientation
        triangles = triangulate(polygons)
        assert triangles.shape == (200, order - 2, 3)
        areas = triangle_areas(polygons, triangles)
        assert (areas > -1e-12).all()  # every triangle counter-clockwise
        np.testing.assert_allclose(areas.sum(axis=1), np.abs(polygon_area(polygons)), rtol=1e-9)


def test_triangulation_of_an_l_shape_and_a_degenerate_polygon():
    ell = np.array([[[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]], dtype=float)
    areas = triangle_areas(ell, triangulate(ell))
    assert (areas > 0).all() and areas.sum() == pytest.approx(3.0)
    line = np.array([[[0, 0], [1, 0], [2, 0], [3, 0]]], dtype=float)
    assert triangulate(line).shape == (1, 2, 3)  # terminates, zero area


def contacts_of(pairs, separations):
    rows = np.zeros(len(pairs), dtype=CONTACT_DTYPE)
    rows["i"], rows["j"] = np.array(pairs).T
    rows["separation"] = separations
    return rows


def test_contact_across_the_boundary_is_two_halves():
    box = (10.0, 10.0, 3.0)
    # 0-1 inside the box; 2-3 across the top: 3's image above is shifted by the offset 3
    positions = np.array([[5.0, 5.0], [6.5, 5.0], [2.0, 9.5], [8.5, 0.5]])
    contacts = contacts_of([(0, 1), (2, 3)], [[1.5, 0.0], [-0.5, 1.0]])
    segments, contact = contact_segments(positions, contacts, box)
    assert contact.tolist() == [0, 1, 1]
    np.testing.assert_allclose(segments[0], [[5.0, 5.0], [6.5, 5.0]])
    np.testing.assert_allclose(segments[1], [[2.0, 9.5], [1.75, 10.0]])
    np.testing.assert_allclose(segments[2], [[8.5, 0.5], [8.75, 0.0]])


def test_loop_polygon_across_the_boundary_is_unwrapped_whole():
    box = (10.0, 10.0, 0.0)
    positions = np.array([[9.5, 9.5], [0.5, 9.5], [0.5, 0.5], [9.5, 0.5]])
    cycles = np.zeros(1, dtype=cycle_dtype(8))
    cycles["order"], cycles["nodes"] = 4, -1
    cycles["nodes"][0, :4] = [0, 1, 2, 3]
    (square,) = loop_polygons(positions, cycles, box)[4]
    sides = np.diff(np.vstack([square, square[:1]]), axis=0)
    np.testing.assert_allclose(np.hypot(*sides.T), 1.0)
    centroid = square.mean(axis=0)
    assert (0 <= centroid).all() and (centroid < 10).all()


def test_colours():
    colours = loop_order_colours(np.arange(3, 9))
    assert colours.shape == (6, 4) and colours.dtype == np.uint8
    assert colours[0, 2] > colours[0, 1] and colours[-1, 0] > 200 and colours[-1, 1] > 200
    by_size = size_class_colours(np.array([1.0, 1.4, 1.0, 1.4]))
    assert (by_size[0] == by_size[2]).all() and not (by_size[0] == by_size[1]).all()


def test_series_colours_are_readable_on_the_dark_plots():
    """viridis' dark end is lightened (same hue, towards white) to WCAG's 4.5:1 on the plots."""
    colours = loop_order_colours(np.arange(3, 9))
    background = (13, 16, 17)
    before = contrast_ratio(colours, background)
    assert before[0] < 2.0  # n_3's dark purple nearly vanishes on the plot background
    readable = readable_on_dark(colours, background)
    after = contrast_ratio(readable, background)
    assert (after >= 4.5).all()
    for original, lightened, ratio in zip(colours, readable, before, strict=True):
        if ratio >= 4.5:  # readable colours are left as they are
            np.testing.assert_array_equal(lightened, original)
        else:  # a mix with white: the same share of the way to 255 in every channel
            share = (lightened[:3].astype(float) - original[:3]) / (255.0 - original[:3])
            np.testing.assert_allclose(share, share[0], atol=0.01)
    # the WCAG extremes
    assert contrast_ratio(np.array([[0, 0, 0]]), (255, 255, 255))[0] == pytest.approx(21.0)
    assert contrast_ratio(np.array([[90, 90, 90]]), (90, 90, 90))[0] == pytest.approx(1.0)


def test_plane_vertices_project_onto_box_coordinates(rng):
    """The loop view's pinhole (focal length 1) maps (x, y, z) to (x/z, y/z) at any depth."""
    xy = rng.uniform(-5.0, 40.0, (50, 2))
    for depth in (1.0, 0.999, 0.3):  # the loop view's polygon and network planes, and any
        vertices = plane_vertices(xy, depth).astype(float)
        np.testing.assert_array_equal(vertices[:, 2], np.float32(depth))
        np.testing.assert_allclose(vertices[:, :2] / vertices[:, 2:], xy, rtol=1e-6)


def test_segment_quads_are_rectangles_of_the_segment(rng):
    segments = rng.uniform(0.0, 10.0, (40, 2, 2))
    quads = segment_quads(segments, 0.25)
    length = np.hypot(*(segments[:, 1] - segments[:, 0]).T)
    np.testing.assert_allclose(polygon_area(quads), 0.5 * length, rtol=1e-9)  # counter-clockwise
    centre = quads.mean(axis=1)
    np.testing.assert_allclose(centre, segments.mean(axis=1), atol=1e-12)
    widths = np.hypot(*(quads[:, 3] - quads[:, 0]).T)
    np.testing.assert_allclose(widths, 0.5, rtol=1e-12)


# --- contacts across the Lees-Edwards boundary ------------------------------------------
def lattice_steps(shift, box):
    """``(m, n)`` with ``shift = m (offset, ly) + n (lx, 0)``: integers for a lattice vector."""
    lx, ly, offset = box
    m = shift[..., 1] / ly
    return m, (shift[..., 0] - m * offset) / lx


def test_contact_across_the_sheared_top_is_drawn_towards_the_offset_image():
    # j's image above sits at x_j + offset (mod lx): with offset 3, j = (8.5, 0.4) touches
    # i = (1.0, 9.6) through the image at (1.5, 10.4); an image without the offset, at
    # (-1.5, 10.4), would be 2.7 a away
    box = (10.0, 10.0, 3.0)
    positions = np.array([[1.0, 9.6], [8.5, 0.4]])
    separation, _ = LeesEdwardsBox(*box).minimal_image(positions[[1]] - positions[[0]])
    np.testing.assert_allclose(separation, [[0.5, 0.8]], atol=1e-12)
    segments, contact = contact_segments(positions, contacts_of([(0, 1)], separation), box)
    assert contact.tolist() == [0, 0]
    np.testing.assert_allclose(segments[0], [[1.0, 9.6], [1.25, 10.0]], atol=1e-12)
    np.testing.assert_allclose(segments[1], [[8.5, 0.4], [8.25, 0.0]], atol=1e-12)
    # the two halves meet at the contact point, seen from both sides of the boundary
    m, n = lattice_steps(segments[0, 1] - segments[1, 1], box)
    assert (m, n) == (pytest.approx(1.0, abs=1e-12), pytest.approx(-1.0, abs=1e-12))


def test_contact_across_the_side_ignores_the_offset():
    box = (10.0, 10.0, 3.7)
    positions = np.array([[9.7, 5.0], [0.4, 5.2]])
    separation, _ = LeesEdwardsBox(*box).minimal_image(positions[[1]] - positions[[0]])
    np.testing.assert_allclose(separation, [[0.7, 0.2]], atol=1e-12)
    segments, _ = contact_segments(positions, contacts_of([(0, 1)], separation), box)
    np.testing.assert_allclose(segments[0], [[9.7, 5.0], [10.05, 5.1]], atol=1e-12)
    np.testing.assert_allclose(segments[1], [[0.4, 5.2], [0.05, 5.1]], atol=1e-12)


def test_every_contact_is_drawn_with_its_length_from_its_centres(rng):
    # random close pairs in a sheared box, many of them across an edge or a corner: whole
    # or in halves, a contact's segments start at its two centres, add up to |r| and (if
    # split) end at one point up to a lattice vector of the sheared box
    box = (12.0, 9.0, 4.3)
    lees_edwards = LeesEdwardsBox(*box)
    n = 400
    first = rng.uniform(0.0, 1.0, (n, 2)) * [box[0], box[1]]
    offsets = rng.uniform(-2.5, 2.5, (n, 2))
    second = first + offsets
    lees_edwards.wrap(second)
    positions = np.concatenate([first, second])
    pairs = [(k, n + k) for k in range(n)]
    separation, _ = lees_edwards.minimal_image(second - first)
    np.testing.assert_allclose(separation, offsets, atol=1e-12)
    segments, contact = contact_segments(positions, contacts_of(pairs, separation), box)
    lengths = np.hypot(*(segments[:, 1] - segments[:, 0]).T)
    np.testing.assert_allclose(
        np.bincount(contact, lengths, minlength=n), np.hypot(*offsets.T), rtol=1e-9
    )
    counts = np.bincount(contact, minlength=n)
    assert set(counts.tolist()) == {1, 2} and (counts == 2).sum() > 50  # many crossings
    # whole: x_i -> x_j; split: one half from x_i, one from x_j
    whole = counts[contact] == 1
    np.testing.assert_array_equal(segments[whole, 0], first[contact[whole]])
    np.testing.assert_array_equal(segments[whole, 1], second[contact[whole]])
    split = np.flatnonzero(counts == 2)
    for k in split:
        np.testing.assert_array_equal(segments[contact == k, 0], [first[k], second[k]])
    meet = np.array([np.subtract(*segments[contact == k, 1]) for k in split])
    m, n_steps = lattice_steps(meet, box)
    np.testing.assert_allclose(m, np.round(m), atol=1e-9)
    np.testing.assert_allclose(n_steps, np.round(n_steps), atol=1e-9)


# --- loops ---------------------------------------------------------------------------------
def wrapped_loops(rng, box, order, count):
    """``count`` loops of ``order`` corners, radius 2 a, centred anywhere; wrapped copies."""
    lees_edwards = LeesEdwardsBox(*box)
    centres = rng.uniform(0.0, 1.0, (count, 1, 2)) * [box[0], box[1]]
    angles = (np.arange(order) + rng.uniform(-0.2, 0.2, (count, order))) * 2 * np.pi / order
    corners = centres + 2.0 * np.stack([np.cos(angles), np.sin(angles)], axis=2)
    positions = corners.reshape(-1, 2).copy()
    lees_edwards.wrap(positions)
    cycles = np.zeros(count, dtype=cycle_dtype(8))
    cycles["order"], cycles["nodes"] = order, -1
    cycles["nodes"][:, :order] = np.arange(count * order).reshape(count, order)
    return corners, positions, cycles


@pytest.mark.parametrize("order", [3, 5, 8])
def test_loop_polygons_are_the_loops_moved_by_one_lattice_vector(rng, order):
    # a loop drawn across the sheared boundary is the same closed polygon as before the
    # wrap, moved whole by one vector of the Lees-Edwards lattice, its centroid in the box
    box = (20.0, 16.0, 6.3)
    corners, positions, cycles = wrapped_loops(rng, box, order, 300)
    polygons = loop_polygons(positions, cycles, box)
    assert list(polygons) == [order]
    shift = polygons[order] - corners
    np.testing.assert_allclose(shift, shift[:, :1].repeat(order, axis=1), atol=1e-9)
    m, n = lattice_steps(shift[:, 0], box)
    np.testing.assert_allclose(m, np.round(m), atol=1e-9)
    np.testing.assert_allclose(n, np.round(n), atol=1e-9)
    assert (m != 0).any() and (n != 0).any()  # some loops were moved across the boundary
    centroids = polygons[order].mean(axis=1)
    assert (centroids >= 0).all() and (centroids < [box[0], box[1]]).all()
    # closed: the last side, back to the first corner, is a minimal image too
    closing = polygons[order][:, 0] - polygons[order][:, -1]
    image, _ = LeesEdwardsBox(*box).minimal_image(
        positions[cycles["nodes"][:, 0]] - positions[cycles["nodes"][:, order - 1]]
    )
    np.testing.assert_allclose(closing, image, atol=1e-9)


def test_loops_of_several_orders_are_sorted_by_order(rng):
    box = (20.0, 16.0, 2.0)
    parts = [wrapped_loops(rng, box, order, 4) for order in (6, 3)]
    positions = np.concatenate([parts[0][1], parts[1][1]])
    cycles = np.concatenate([parts[0][2], parts[1][2]])
    cycles["nodes"][4:, :3] += len(parts[0][1])
    polygons = loop_polygons(positions, cycles, box)
    assert sorted(polygons) == [3, 6]
    assert polygons[3].shape == (4, 3, 2) and polygons[6].shape == (4, 6, 2)


def test_polygon_mesh_keeps_each_polygon_in_its_own_vertices(rng):
    box = (20.0, 16.0, 6.3)
    _, positions, cycles = wrapped_loops(rng, box, 5, 30)
    polygons = loop_polygons(positions, cycles, box)[5]
    vertices, triangles = polygon_mesh(polygons)
    assert vertices.dtype == np.float32 and triangles.dtype == np.uint32
    np.testing.assert_allclose(vertices[:, :2], polygons.reshape(-1, 2), rtol=1e-6)
    assert (vertices[:, 2] == 0).all()
    owner = triangles // 5  # vertex k belongs to polygon k // 5
    assert (owner == owner[:, :1]).all()
    np.testing.assert_array_equal(owner[:, 0], np.repeat(np.arange(30), 3))
    corners = vertices[:, :2].astype(float)[triangles]
    along, across = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    areas = 0.5 * (along[:, 0] * across[:, 1] - along[:, 1] * across[:, 0])
    np.testing.assert_allclose(
        areas.reshape(30, 3).sum(axis=1), np.abs(polygon_area(polygons)), rtol=1e-5
    )  # float32 vertices: 1e-5 relative
    deep, _ = polygon_mesh(polygons, 0.5)
    np.testing.assert_array_equal(deep, plane_vertices(polygons.reshape(-1, 2), 0.5))


# --- rigid clusters ------------------------------------------------------------------------
def test_cluster_bonds_are_the_frictional_contacts_inside_one_cluster():
    labels = np.array([0, 0, 1, 1, -1, -1])
    contacts = contacts_of([(0, 1), (2, 3), (1, 2), (4, 5), (0, 1)], np.zeros((5, 2)))
    contacts["frictional"] = [True, True, True, True, False]
    # inside cluster 0, inside 1; between clusters, between unlabelled, not frictional: no
    assert cluster_bonds(contacts, labels).tolist() == [0, 1]


def test_cluster_colours_cycle_through_twenty():
    colours = rigid_cluster_colours(np.arange(41))
    assert colours.shape == (41, 4) and colours.dtype == np.uint8
    assert len({tuple(c) for c in colours[:20]}) == 20
    np.testing.assert_array_equal(colours[20:40], colours[:20])
    assert tuple(FRICTIONAL_COLOUR[:3]) != (0, 0, 0)
