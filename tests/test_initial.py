"""Tests of framework.initial: bidisperse radii, random packings, configuration files.

Overlap checks are independent of the module: every pair, periodic minimal image in
plain numpy (the box has no Lees–Edwards offset for initial configurations).
"""

from __future__ import annotations

import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from framework.initial import (
    LOOPDEM_FORMAT_TAG,
    LOOPDEM_FORMAT_VERSION,
    RELAXATION_INFLATION,
    ConfigurationFileError,
    JammingError,
    Packing,
    bidisperse_radii,
    configuration_size,
    load_configuration,
    load_packing,
    minimum_surface_gap,
    random_packing,
    read_lfdem_configuration,
    save_packing,
    write_lfdem_configuration,
)

# LF_DEM's initial configuration of the reference run (a copy of shared/reference/)
REFERENCE = Path(__file__).parent / "data" / "lfdem_phi076" / "D2N500VF0.76Bidi1.4_0.5Square_1_.dat"
REFERENCE_SIDE = 52.3209769609579


def brute_force_gaps(packing: Packing) -> np.ndarray:
    """Surface gaps of every pair i < j at the periodic minimal image [a]."""
    i, j = np.triu_indices(packing.n_particles, k=1)
    box = np.array([packing.lx, packing.ly])
    separation = packing.positions[j] - packing.positions[i]
    separation -= box * np.round(separation / box)
    return np.hypot(separation[:, 0], separation[:, 1]) - packing.radii[i] - packing.radii[j]


@pytest.fixture(scope="module")
def packing_078() -> Packing:
    return random_packing(400, 0.78, seed=3)


@pytest.fixture(scope="module")
def packing_084() -> Packing:
    return random_packing(500, 0.84, seed=0)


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


# ---------------------------------------------------------------- LF_DEM's format


def test_reference_lfdem_configuration_is_read_exactly():
    packing = read_lfdem_configuration(REFERENCE)
    # counts and radii: exact (integers, values printed exactly)
    assert packing.n_particles == 500
    np.testing.assert_array_equal(packing.radii, bidisperse_radii(500))
    # box: lx and LF_DEM's lz (loopdem's ly), read as printed
    assert packing.lx == REFERENCE_SIDE and packing.ly == REFERENCE_SIDE
    # vf printed as 0.76; the side has 15 significant digits -> 1e-13 relative
    assert packing.area_fraction == pytest.approx(0.76, rel=1e-13)
    # loopdem's y is LF_DEM's z (third column), taken verbatim from the text
    table = np.loadtxt(REFERENCE, skiprows=2)
    np.testing.assert_array_equal(packing.positions, table[:, [0, 2]])
    assert np.all(table[:, 1] == 0)
    # the README says no overlaps (LF_DEM's generator leaves gaps of ~0.01 a)
    assert brute_force_gaps(packing).min() > 0


def test_lfdem_round_trip_is_exact(tmp_path):
    # written with 17 significant digits, so the doubles come back unchanged
    packing = read_lfdem_configuration(REFERENCE)
    path = tmp_path / "copy.dat"
    write_lfdem_configuration(path, packing)
    again = read_lfdem_configuration(path)
    np.testing.assert_array_equal(again.positions, packing.positions)
    np.testing.assert_array_equal(again.radii, packing.radii)
    assert (again.lx, again.ly) == (packing.lx, packing.ly)
    lines = path.read_text().splitlines()
    assert lines[0] == "# np1 np2 vf lx ly lz vf1 vf2 disp"
    fields = lines[1].split()
    assert fields[0] == "#" and fields[1:3] == ["331", "169"] and fields[5] == "0"


def test_lfdem_round_trip_of_a_random_packing(tmp_path, packing_078):
    path = tmp_path / "random.dat"
    write_lfdem_configuration(path, packing_078)
    again = load_configuration(path)
    np.testing.assert_array_equal(again.positions, packing_078.positions)
    np.testing.assert_array_equal(again.radii, packing_078.radii)


def write_text(path: Path, header_values: str, rows: list[str]) -> Path:
    path.write_text("# np1 np2 vf lx ly lz vf1 vf2 disp\n# " + header_values + "\n")
    with open(path, "a") as out:
        out.write("\n".join(rows) + "\n")
    return path


def small_lfdem_values(vf: float | None = None) -> tuple[str, list[str]]:
    side = 10.0
    area = np.pi * (1.0 + 1.96)
    vf = area / side**2 if vf is None else vf
    header = f"1 1 {vf!r} {side} 0 {side} 0.1 0.1 0"
    return header, ["1 0 2 1", "5 0 6 1.4"]


@pytest.mark.parametrize("counts", ["1.5 0.5", "-1 3", "2 0.25"])
def test_lfdem_species_counts_must_be_counts(tmp_path, counts):
    # both the header-only size and the full read refuse np1 / np2 that are not
    # non-negative integers, with the same message
    header, rows = small_lfdem_values()
    path = write_text(tmp_path / "counts.dat", counts + header[3:], rows)
    for read in (configuration_size, read_lfdem_configuration):
        with pytest.raises(ConfigurationFileError, match="are not counts"):
            read(path)


def test_configuration_size_reads_the_header_alone(tmp_path, packing_078):
    lfdem = tmp_path / "p.dat"
    write_lfdem_configuration(lfdem, packing_078)
    native = tmp_path / "p.npz"
    save_packing(native, packing_078)
    n = len(packing_078.radii)
    assert configuration_size(lfdem) == configuration_size(native) == n
    # a table cut short still has its header's size (the table is not read)
    text = lfdem.read_text().splitlines()
    lfdem.write_text("\n".join(text[:5]) + "\n")
    assert configuration_size(lfdem) == n
    with pytest.raises(ConfigurationFileError, match="not found"):
        configuration_size(tmp_path / "missing.dat")


def test_lfdem_3d_file_is_refused(tmp_path):
    path = write_text(
        tmp_path / "d3.dat", "1 1 0.05 10 10 10 0.025 0.025 0", ["1 2 3 1", "5 5 5 1.4"]
    )
    with pytest.raises(ConfigurationFileError, match="3D"):
        read_lfdem_configuration(path)


def test_lfdem_nan_position_is_refused(tmp_path):
    header, rows = small_lfdem_values()
    path = write_text(tmp_path / "nan.dat", header, ["nan 0 2 1", rows[1]])
    with pytest.raises(ConfigurationFileError, match="particle 0 has non-finite"):
        load_configuration(path)


def test_lfdem_row_count_must_match_header(tmp_path):
    header, rows = small_lfdem_values()
    path = write_text(tmp_path / "short.dat", header, rows[:1])
    with pytest.raises(ConfigurationFileError, match="np1 \\+ np2 = 1 \\+ 1 = 2"):
        read_lfdem_configuration(path)


def test_lfdem_radii_must_match_header_blocks(tmp_path):
    # np1 = 2, np2 = 1 but the second particle is large: the np1 block is mixed
    side = 10.0
    vf = np.pi * (1.0 + 1.96 + 1.0) / side**2
    path = write_text(
        tmp_path / "mixed.dat", f"2 1 {vf!r} 10 0 10 0 0 0", ["1 0 1 1", "4 0 4 1.4", "7 0 7 1"]
    )
    with pytest.raises(ConfigurationFileError, match="np1 block should share one radius"):
        read_lfdem_configuration(path)


def test_lfdem_vf_must_match_disks_and_box(tmp_path):
    header, rows = small_lfdem_values(vf=0.5)
    path = write_text(tmp_path / "vf.dat", header, rows)
    with pytest.raises(ConfigurationFileError, match="header vf = 0.5"):
        read_lfdem_configuration(path)


def test_lfdem_good_small_file_reads(tmp_path):
    header, rows = small_lfdem_values()
    packing = read_lfdem_configuration(write_text(tmp_path / "ok.dat", header, rows))
    np.testing.assert_array_equal(packing.positions, [[1.0, 2.0], [5.0, 6.0]])


def test_write_lfdem_refuses_three_species(tmp_path):
    packing = Packing(np.array([[1.0, 1.0], [4.0, 4.0], [7.0, 7.0]]), [1.0, 1.4, 2.0], 10, 10)
    with pytest.raises(ValueError, match="two species"):
        write_lfdem_configuration(tmp_path / "x.dat", packing)


# ---------------------------------------------------------------- loopdem's format


def test_npz_round_trip_is_exact(tmp_path, packing_084):
    path = tmp_path / "packing.npz"
    save_packing(path, packing_084)
    again = load_packing(path)
    np.testing.assert_array_equal(again.positions, packing_084.positions)
    np.testing.assert_array_equal(again.radii, packing_084.radii)
    assert (again.lx, again.ly) == (packing_084.lx, packing_084.ly)
    with np.load(path) as data:
        assert str(data["format"]) == LOOPDEM_FORMAT_TAG
        assert int(data["format_version"]) == LOOPDEM_FORMAT_VERSION
    dispatched = load_configuration(path)
    np.testing.assert_array_equal(dispatched.positions, packing_084.positions)


def test_npz_with_wrong_tag_is_refused(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, format=np.array("something.else"), positions=np.zeros((1, 2)))
    with pytest.raises(ConfigurationFileError, match="format entry"):
        load_configuration(path)


def test_npz_with_nan_positions_is_refused(tmp_path):
    path = tmp_path / "nan.npz"
    np.savez(
        path,
        format=np.array(LOOPDEM_FORMAT_TAG),
        format_version=np.array(LOOPDEM_FORMAT_VERSION),
        positions=np.array([[1.0, np.nan], [2.0, 2.0]]),
        radii=np.ones(2),
        lx=np.array(10.0),
        ly=np.array(10.0),
    )
    with pytest.raises(ConfigurationFileError, match="positions must be finite; particle 0"):
        load_configuration(path)


def test_missing_file_error_names_the_path(tmp_path):
    for suffix in (".npz", ".dat"):
        path = tmp_path / f"absent{suffix}"
        with pytest.raises(FileNotFoundError, match=str(path)):
            load_configuration(path)


def test_unrecognised_text_file_is_refused(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("hello\n")
    with pytest.raises(ConfigurationFileError, match="unrecognised configuration format"):
        load_configuration(path)
