"""Lees–Edwards geometry and the pair search (PHYSICS.md §7)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import make_state, random_state

from framework.box import LeesEdwardsBox
from framework.control import RateControl
from framework.neighbours import find_pairs
from framework.simulation import Simulation
from models.stokes_drag import StokesDrag


def test_crossing_top_reenters_shifted_by_offset():
    # §7 wrapping: y >= ly -> y -= ly, x -= offset (mod lx)
    box = LeesEdwardsBox(10.0, 8.0, offset=3.0)
    positions = np.array([[1.0, 8.25], [9.5, -0.5], [4.0, 4.0]])
    crossed = box.wrap(positions)
    np.testing.assert_allclose(positions[0], [(1.0 - 3.0) % 10.0, 0.25], rtol=0, atol=1e-14)
    np.testing.assert_allclose(positions[1], [(9.5 + 3.0) % 10.0, 7.5], rtol=0, atol=1e-14)
    np.testing.assert_array_equal(positions[2], [4.0, 4.0])
    np.testing.assert_array_equal(crossed, [1, -1, 0])


def test_crossing_keeps_pair_vector_continuous(rng):
    # a pair straddling the top boundary has the same minimal-image vector before
    # and after one of its particles is wrapped (round-off only)
    for _ in range(50):
        lx, ly = 15.0, 12.0
        box = LeesEdwardsBox(lx, ly, offset=rng.uniform(0, lx))
        xi = rng.uniform(0, lx)
        pos = np.array([[xi, ly - 0.3], [xi + rng.uniform(-1, 1), ly + 0.4]])
        before, _ = box.minimal_image((pos[1] - pos[0])[None])
        box.wrap(pos)
        after, _ = box.minimal_image((pos[1] - pos[0])[None])
        np.testing.assert_allclose(after, before, rtol=0, atol=1e-12)


def brute_force_image(r, lx, ly, offset):
    """Shortest image of r over 3 rows x 5 columns of images (the definition)."""
    best = None
    for k in (-1, 0, 1):
        for m in range(-2, 3):
            cand = np.array([r[0] + k * offset + m * lx, r[1] + k * ly])
            if best is None or cand @ cand < best[0] @ best[0]:
                best = (cand, k)
    return best


def test_minimal_image_equals_brute_force(rng):
    # the y-first rule of §7 picks the shortest image whenever it is shorter than ly/2
    box = LeesEdwardsBox(13.0, 11.0, offset=0.0)
    checked = 0
    for _ in range(2000):
        box.offset = rng.uniform(0, box.lx)
        r = rng.uniform(-box.lx, box.lx, 2) * np.array([1.0, box.ly / box.lx])
        shortest, k = brute_force_image(r, box.lx, box.ly, box.offset)
        if np.hypot(*shortest) > 0.45 * box.ly:
            continue
        got, image = box.minimal_image(r[None])
        np.testing.assert_allclose(got[0], shortest, rtol=0, atol=1e-12)
        assert image[0] == k
        checked += 1
    assert checked > 300


def all_pairs(state, max_reduced_gap):
    n = state.n_particles
    i, j = np.triu_indices(n, 1)
    r, image = state.box.minimal_image(state.positions[j] - state.positions[i])
    reach = (state.radii[i] + state.radii[j]) * (1 + 0.5 * max_reduced_gap)
    keep = np.einsum("ij,ij->i", r, r) <= reach**2
    return i[keep], j[keep], r[keep], image[keep]


def test_tilted_cell_is_the_same_lattice_centred_at_the_origin(rng):
    # PHYSICS.md §7: the image above is shifted by the offset; HOOMD's tilted box shifts it
    # by xy ly, so xy ly must equal the offset modulo lx, reduced to [-lx/2, lx/2)
    lx, ly = 12.0, 9.0
    for offset in (0.0, 3.0, 6.0, 8.5, 11.9):
        box = LeesEdwardsBox(lx, ly, offset)
        shear = box.tilt * ly
        assert -lx / 2 <= shear < lx / 2
        assert (shear - offset) / lx == pytest.approx(round((shear - offset) / lx), abs=1e-12)
        positions = rng.uniform(0.0, 1.0, (500, 2)) * [lx, ly]
        centred = box.centred_in_tilted_cell(positions)
        shift = centred - (positions - [lx / 2, ly / 2])
        m = shift[:, 1] / ly  # shift = m (xy ly, ly) + n (lx, 0), m and n integers
        n = (shift[:, 0] - m * shear) / lx
        np.testing.assert_allclose(m, 0.0, atol=1e-12)  # y needs no period
        np.testing.assert_allclose(n, np.round(n), atol=1e-12)
        sheared_x = (centred[:, 0] - box.tilt * centred[:, 1]) / lx
        assert np.all((sheared_x >= -0.5) & (sheared_x < 0.5))
        assert np.all((centred[:, 1] >= -ly / 2) & (centred[:, 1] < ly / 2))
        assert np.any(n != 0) == (offset != 0)  # a tilted cell needs the wrap
        # pair vectors keep their minimal images
        i, j = rng.integers(0, 500, (2, 200))
        before, _ = box.minimal_image(positions[j] - positions[i])
        after, _ = box.minimal_image(centred[j] - centred[i])
        np.testing.assert_allclose(after, before, atol=1e-12)


@pytest.mark.parametrize("max_reduced_gap", [0.0, 0.5])
def test_cell_list_equals_all_pairs_at_many_offsets(rng, max_reduced_gap):
    # the 4-cell scan across the sheared boundary must find exactly the O(N^2) pairs
    for trial in range(25):
        state = random_state(rng, n=300, area_fraction=0.7)
        state.box.offset = (trial / 25) * state.box.lx if trial < 24 else 0.999999 * state.box.lx
        pairs = find_pairs(state.positions, state.radii, state.box, max_reduced_gap)
        i, j, r, image = all_pairs(state, max_reduced_gap)
        np.testing.assert_array_equal(pairs.i, i)
        np.testing.assert_array_equal(pairs.j, j)
        np.testing.assert_allclose(pairs.separation, r, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(pairs.image, image)
        assert np.all(np.diff(pairs.keys) > 0)


def test_pair_table_geometry(rng):
    state = random_state(rng, n=100)
    pairs = find_pairs(state.positions, state.radii, state.box, 0.5)
    a = state.radii
    np.testing.assert_allclose(pairs.distance, np.hypot(*pairs.separation.T), rtol=1e-14)
    np.testing.assert_allclose(pairs.gap, pairs.distance - a[pairs.i] - a[pairs.j], atol=1e-13)
    np.testing.assert_allclose(
        pairs.reduced_gap, 2 * pairs.distance / (a[pairs.i] + a[pairs.j]) - 2, atol=1e-13
    )


def test_box_too_small_is_refused():
    state = make_state([[1, 1], [3, 3]], [1.0, 1.0], lx=4.5, ly=4.5)  # range 2.5 > 4.5 / 2
    with pytest.raises(ValueError, match="too small"):
        find_pairs(state.positions, state.radii, state.box, 0.5)


def test_sheared_lattice_without_contacts_moves_affinely():
    # §11 check 12: drag only, no touching particles -> non-affine velocity 0, so
    # every particle follows x += gd y t; the LE offset keeps the lattice periodic
    side = 40.0
    grid = (np.arange(8) + 0.5) * side / 8
    positions = np.array([[x, y] for y in grid for x in grid])
    state = make_state(positions, np.ones(len(positions)), side, side)
    start = state.positions.copy()
    sim = Simulation(state, [StokesDrag()], RateControl(0.7))
    sim.run(strain=0.35)
    assert sim.state.strain == pytest.approx(0.35, rel=1e-12)
    expected = start.copy()
    expected[:, 0] += 0.35 * start[:, 1]
    expected[:, 0] %= side
    np.testing.assert_allclose(sim.state.positions, expected, rtol=0, atol=1e-10)
    np.testing.assert_allclose(sim.motion().velocity, 0.0, atol=0)
    # spin: a torque-free sphere rotates at -gd/2
    np.testing.assert_allclose(sim.state.angles, -0.5 * 0.35, rtol=1e-12)
