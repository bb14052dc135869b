"""Tests of framework.packing: bidisperse radii and random overlap-free packings.

Overlap checks are independent of the module: every pair, periodic minimal image in
plain numpy (the box has no Lees–Edwards offset for initial configurations).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from helpers import REFERENCE_SIDE, brute_force_gaps

from framework.packing import (
    RELAXATION_INFLATION,
    JammingError,
    Packing,
    bidisperse_radii,
    minimum_surface_gap,
    random_packing,
)

# --------------------------------------------------------------------------- radii


def test_equal_area_split_reproduces_lfdem_reference_counts():
    # LF_DEM's N = 500 equal-area 1:1.4 file has 331 small and 169 large, small first;
    # counts are integers, so the comparison is exact
    radii = bidisperse_radii(500, 1.4, 0.5)
    assert radii.shape == (500,) and radii.dtype == np.float64
    assert np.all(radii[:331] == 1.0) and np.all(radii[331:] == 1.4)


@pytest.mark.parametrize(
    ("n", "size_ratio", "share"),
    [(500, 1.4, 0.5), (1000, 1.4, 0.5), (37, 2.0, 0.7), (38, 1.2, 0.3), (2, 1.4, 0.5)],
)
def test_split_gives_the_closest_achievable_area_share(n, size_ratio, share):
    # "as closely as integers allow": no other integer count gets closer to the
    # requested small-disk area share (exhaustive over n1 = 0..n; ties may go either
    # way, hence <= with a 1e-15 allowance for the rounding of the share itself)
    n_small = int(np.sum(bidisperse_radii(n, size_ratio, share) == 1.0))
    counts = np.arange(n + 1)
    shares = counts / (counts + (n - counts) * size_ratio**2)
    errors = np.abs(shares - share)
    assert errors[n_small] <= errors.min() + 1e-15


def test_equal_area_split_is_lfdem_half_down_rounding_for_default_mixture():
    # LF_DEM rounds n1* = n s / (s + (1 - s) / r^2) half-down. In exact rational
    # arithmetic (no float noise at the ties n = 37 mod 74) the closest-share rule
    # must give round-half-down(n1*) for every n; counts are integers, exact compare
    for n in range(2, 3001):
        exact = Fraction(n) * Fraction(196, 296)
        half_down = math.ceil(exact - Fraction(1, 2))
        assert np.sum(bidisperse_radii(n) == 1.0) == half_down, n


def test_box_side_of_the_reference_configuration():
    # L = sqrt(sum pi a^2 / phi) for N = 500 at 0.76 is LF_DEM's printed side; it was
    # printed with 15 significant digits, hence the 1e-14 relative tolerance
    radii = bidisperse_radii(500)
    side = math.sqrt(np.pi * np.sum(radii**2) / 0.76)
    assert side == pytest.approx(REFERENCE_SIDE, rel=1e-14)


# ------------------------------------------------------------------ random packing


def test_area_fraction_is_exact_and_box_square(packing_078):
    # the box is computed from the disk area, so only float rounding (a few ulps of
    # sqrt and products) separates phi from the target: 1e-14 relative
    assert packing_078.n_particles == 400
    assert packing_078.area_fraction == pytest.approx(0.78, rel=1e-14)
    assert packing_078.lx == packing_078.ly
    np.testing.assert_array_equal(packing_078.radii, bidisperse_radii(400))


def test_positions_lie_in_the_box(packing_078):
    # Packing's contract: [0, lx) x [0, ly), exact comparisons
    x, y = packing_078.positions.T
    assert x.min() >= 0 and x.max() < packing_078.lx
    assert y.min() >= 0 and y.max() < packing_078.ly


def test_no_overlap_and_documented_margin_at_078(packing_078):
    # unjammed relaxation: every true gap is at least RELAXATION_INFLATION * min(a)
    # = 2e-3 a by construction (stop tolerance vs inflation); brute force over all pairs
    gaps = brute_force_gaps(packing_078)
    assert gaps.min() >= RELAXATION_INFLATION * 1.0 * (1 - 1e-9)


def test_no_overlap_at_jamming_area_fraction_084(packing_084):
    # at phi = 0.84 (the mixture's jamming point) the packing may be jammed at the
    # inflated radii, so only gap >= 0 is promised; brute force over all pairs
    assert packing_084.area_fraction == pytest.approx(0.84, rel=1e-14)
    assert brute_force_gaps(packing_084).min() >= 0.0


def test_minimum_surface_gap_matches_brute_force(packing_078, packing_084):
    # same pairs, same formula, different summation path: agree to 1e-12 a
    for packing in (packing_078, packing_084):
        assert minimum_surface_gap(packing) == pytest.approx(
            brute_force_gaps(packing).min(), abs=1e-12
        )


def test_same_seed_gives_bit_identical_packing(packing_078):
    # serial numba kernels in fixed order: the repeat must be identical to the bit
    again = random_packing(400, 0.78, seed=3)
    np.testing.assert_array_equal(again.positions, packing_078.positions)
    assert (again.lx, again.ly) == (packing_078.lx, packing_078.ly)


def test_same_seed_is_bit_identical_through_the_annealed_stages():
    # above 0.80 the Monte Carlo annealing also draws from the seeded generator
    first = random_packing(150, 0.81, seed=11)
    second = random_packing(150, 0.81, seed=11)
    np.testing.assert_array_equal(first.positions, second.positions)


def test_different_seeds_give_different_packings(packing_078):
    # continuous random positions: two seeds cannot agree anywhere (exact compare)
    other = random_packing(400, 0.78, seed=4)
    assert not np.any(np.all(other.positions == packing_078.positions, axis=1))


@pytest.mark.parametrize("aspect_ratio", [0.5, 2.0])
def test_aspect_ratio_is_respected(aspect_ratio):
    # lx / ly and phi from closed formulas: float rounding only, 1e-14 relative
    packing = random_packing(300, 0.78, aspect_ratio=aspect_ratio, seed=1)
    assert packing.lx / packing.ly == pytest.approx(aspect_ratio, rel=1e-14)
    assert packing.area_fraction == pytest.approx(0.78, rel=1e-14)
    assert brute_force_gaps(packing).min() >= 0.0


def test_low_area_fraction_and_two_particles():
    # smallest valid n; dilute, so the relaxation only has to separate two disks
    packing = random_packing(2, 0.05, seed=0)
    np.testing.assert_array_equal(packing.radii, [1.0, 1.4])
    assert brute_force_gaps(packing).min() >= 0.0


def test_unreachable_area_fraction_raises_jamming_error():
    # phi = 0.9 is far above jamming (~0.84): must fail loudly, naming the maximum
    with pytest.raises(JammingError, match=r"area_fraction=0\.9.*largest area fraction"):
        random_packing(100, 0.9, seed=0)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n": 1, "area_fraction": 0.5}, "n"),
        ({"n": 10.5, "area_fraction": 0.5}, "n"),
        ({"n": 100, "area_fraction": 0.0}, "area_fraction"),
        ({"n": 100, "area_fraction": 0.95}, "area_fraction"),
        ({"n": 100, "area_fraction": float("nan")}, "area_fraction"),
        ({"n": 100, "area_fraction": 0.5, "size_ratio": 0.9}, "size_ratio"),
        ({"n": 100, "area_fraction": 0.5, "aspect_ratio": 0.0}, "aspect_ratio"),
        ({"n": 100, "area_fraction": 0.5, "aspect_ratio": -1.0}, "aspect_ratio"),
        ({"n": 100, "area_fraction": 0.5, "small_area_share": 0.0}, "small_area_share"),
        ({"n": 100, "area_fraction": 0.5, "small_area_share": 1.0}, "small_area_share"),
    ],
)
def test_invalid_inputs_name_parameter_value_and_range(kwargs, name):
    # the message must say which parameter, its value and the allowed range
    with pytest.raises(ValueError, match=rf"{name} must be (an integer|in) .*{name}=") as info:
        random_packing(**kwargs)
    assert str(kwargs[name]) in str(info.value)


def test_box_too_small_for_minimal_image_is_refused():
    # n = 2 at phi = 0.8: side ~3.4 a < 2 x largest contact distance 2.8 a
    with pytest.raises(ValueError, match="too small"):
        random_packing(2, 0.8)


def test_packing_rejects_positions_outside_the_box():
    with pytest.raises(ValueError, match=r"\[0, lx\)"):
        Packing(np.array([[0.5, 0.5], [10.0, 1.0]]), np.ones(2), 10.0, 10.0)
