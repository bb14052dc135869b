"""Tests of framework.configuration_files: LF_DEM's .dat and loopdem's .npz, read and refused.

Overlap checks are independent of the modules: every pair, periodic minimal image in
plain numpy (``helpers.brute_force_gaps``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import REFERENCE_CONFIGURATION, REFERENCE_SIDE, brute_force_gaps

from framework.configuration_files import (
    LOOPDEM_FORMAT_TAG,
    LOOPDEM_FORMAT_VERSION,
    ConfigurationFileError,
    configuration_size,
    load_configuration,
    load_packing,
    read_lfdem_configuration,
    save_packing,
    write_lfdem_configuration,
)
from framework.packing import Packing, bidisperse_radii

# ---------------------------------------------------------------- LF_DEM's format


def test_reference_lfdem_configuration_is_read_exactly():
    packing = read_lfdem_configuration(REFERENCE_CONFIGURATION)
    # counts and radii: exact (integers, values printed exactly)
    assert packing.n_particles == 500
    np.testing.assert_array_equal(packing.radii, bidisperse_radii(500))
    # box: lx and LF_DEM's lz (loopdem's ly), read as printed
    assert packing.lx == REFERENCE_SIDE and packing.ly == REFERENCE_SIDE
    # vf printed as 0.76; the side has 15 significant digits -> 1e-13 relative
    assert packing.area_fraction == pytest.approx(0.76, rel=1e-13)
    # loopdem's y is LF_DEM's z (third column), taken verbatim from the text
    table = np.loadtxt(REFERENCE_CONFIGURATION, skiprows=2)
    np.testing.assert_array_equal(packing.positions, table[:, [0, 2]])
    assert np.all(table[:, 1] == 0)
    # the README says no overlaps (LF_DEM's generator leaves gaps of ~0.01 a)
    assert brute_force_gaps(packing).min() > 0


def test_lfdem_round_trip_is_exact(tmp_path):
    # written with 17 significant digits, so the doubles come back unchanged
    packing = read_lfdem_configuration(REFERENCE_CONFIGURATION)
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
