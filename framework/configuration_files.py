"""Configuration files: loopdem's ``.npz`` and LF_DEM's ``.dat``, read, written and checked.

A configuration is a :class:`framework.packing.Packing` (positions, radii and box, in
units of the small radius ``a``, Lees–Edwards offset 0). Reading a file checks it
against its own header and refuses what a :class:`Packing` cannot hold (3D, a sheared
box, NaN, positions outside the box), naming the file and the line or entry.

Contents
--------
- :func:`save_packing` / :func:`load_packing` — loopdem's ``.npz`` format.
- :func:`read_lfdem_configuration` / :func:`write_lfdem_configuration` — LF_DEM's
  text format (2D: x–z plane, loopdem's y is LF_DEM's z, PHYSICS.md §0).
- :func:`load_configuration` — either format, chosen from the file.
- :func:`configuration_size` — N of either format, from its header alone.
"""

from __future__ import annotations

import math
import os
import warnings
import zipfile
from pathlib import Path

import numpy as np

from framework.errors import ConfigError
from framework.packing import Packing

__all__ = [
    "LOOPDEM_FORMAT_TAG",
    "LOOPDEM_FORMAT_VERSION",
    "ConfigurationFileError",
    "configuration_size",
    "load_configuration",
    "load_packing",
    "read_lfdem_configuration",
    "save_packing",
    "write_lfdem_configuration",
]

#: ``format`` entry of loopdem's ``.npz`` packing files.
LOOPDEM_FORMAT_TAG = "loopdem.packing"
#: ``format_version`` entry of loopdem's ``.npz`` packing files.
LOOPDEM_FORMAT_VERSION = 1

_LFDEM_HEADER_NAMES = "np1 np2 vf lx ly lz vf1 vf2 disp"


class ConfigurationFileError(ConfigError):
    """A configuration file is malformed or inconsistent with its own header."""


# ---------------------------------------------------------------------------------
# loopdem's .npz format


def save_packing(path: str | os.PathLike[str], packing: Packing) -> None:
    """Write a packing in loopdem's ``.npz`` format (binary, exact).

    Entries: ``format`` (``"loopdem.packing"``), ``format_version`` (1),
    ``positions`` (N, 2), ``radii`` (N,), ``lx``, ``ly`` [a].

    Parameters
    ----------
    path : path-like
        Output file; numpy appends ``.npz`` if the name lacks it.
    packing : Packing
        The configuration.
    """
    np.savez(
        path,
        format=np.array(LOOPDEM_FORMAT_TAG),
        format_version=np.array(LOOPDEM_FORMAT_VERSION, dtype=np.int64),
        positions=packing.positions,
        radii=packing.radii,
        lx=np.array(packing.lx, dtype=np.float64),
        ly=np.array(packing.ly, dtype=np.float64),
    )


def load_packing(path: str | os.PathLike[str]) -> Packing:
    """Read a packing written by :func:`save_packing`.

    Parameters
    ----------
    path : path-like
        A ``.npz`` file in loopdem's packing format.

    Returns
    -------
    Packing

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ConfigurationFileError
        If the file is not a loopdem packing, has an unknown version, lacks an entry,
        or its contents are inconsistent (shapes, NaN, positions outside the box).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"configuration file not found: {path}")
    try:
        with np.load(path, allow_pickle=False) as data:
            entries = {key: data[key] for key in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as error:
        raise ConfigurationFileError(f"{path}: not a readable .npz file ({error})") from error
    tag = str(entries.get("format", ""))
    if tag != LOOPDEM_FORMAT_TAG:
        raise ConfigurationFileError(
            f"{path}: format entry is {tag!r}, expected {LOOPDEM_FORMAT_TAG!r}"
        )
    version = int(entries.get("format_version", -1))
    if version != LOOPDEM_FORMAT_VERSION:
        raise ConfigurationFileError(
            f"{path}: format_version {version} is not supported (this loopdem reads "
            f"version {LOOPDEM_FORMAT_VERSION})"
        )
    missing = [key for key in ("positions", "radii", "lx", "ly") if key not in entries]
    if missing:
        raise ConfigurationFileError(f"{path}: missing entries {missing}")
    try:
        return Packing(entries["positions"], entries["radii"], entries["lx"], entries["ly"])
    except ValueError as error:
        raise ConfigurationFileError(f"{path}: {error}") from error


# ---------------------------------------------------------------------------------
# LF_DEM's text format


def _species_counts(radii: np.ndarray) -> tuple[int, int]:
    """``(np1, np2)``: leading run of ``radii[0]`` and the rest (all one radius)."""
    different = np.flatnonzero(radii != radii[0])
    n_first = int(different[0]) if different.size else len(radii)
    rest = radii[n_first:]
    if rest.size and np.any(rest != rest[0]):
        raise ValueError(
            "LF_DEM's configuration header holds two species: the radii must be one "
            "value for the first np1 particles and one other value for the rest, got "
            f"{np.unique(radii).size} distinct radii"
        )
    return n_first, len(radii) - n_first


def write_lfdem_configuration(path: str | os.PathLike[str], packing: Packing) -> None:
    """Write a packing in LF_DEM's 2D configuration format.

    Two header lines, ``# np1 np2 vf lx ly lz vf1 vf2 disp`` and their values (with
    ``ly = 0``: 2D; LF_DEM's ``lz`` is loopdem's ``ly``; ``vf1, vf2`` the area
    fractions of the two species; ``disp = 0``), then ``x y z radius`` per particle
    with ``y = 0`` and ``z`` = loopdem's y (PHYSICS.md §0). Floats are written with
    17 significant digits, so reading the file back gives the same doubles.

    Parameters
    ----------
    path : path-like
        Output text file.
    packing : Packing
        The configuration; its radii must be one value for a leading block of
        particles and one other value for the rest (LF_DEM's ``np1``, ``np2``).

    Raises
    ------
    ValueError
        If the packing has more than two species, or they are not in two blocks.
    """
    radii = packing.radii
    n_first, n_second = _species_counts(radii)
    box_area = packing.lx * packing.ly
    vf_first = float(np.pi * np.sum(radii[:n_first] ** 2) / box_area)
    vf_second = float(np.pi * np.sum(radii[n_first:] ** 2) / box_area)
    values = [
        str(n_first),
        str(n_second),
        f"{packing.area_fraction:.17g}",
        f"{packing.lx:.17g}",
        "0",
        f"{packing.ly:.17g}",
        f"{vf_first:.17g}",
        f"{vf_second:.17g}",
        "0",
    ]
    table = np.column_stack(
        [packing.positions[:, 0], np.zeros(len(radii)), packing.positions[:, 1], radii]
    )
    with open(path, "w", encoding="ascii") as out:
        out.write(f"# {_LFDEM_HEADER_NAMES}\n")
        out.write("# " + " ".join(values) + "\n")
        np.savetxt(out, table, fmt="%.17g")


def _parse_lfdem_header(path: Path, names_line: str, values_line: str) -> dict[str, float]:
    if not names_line.startswith("#") or not values_line.startswith("#"):
        raise ConfigurationFileError(
            f"{path}: LF_DEM configuration must start with two '#' header lines "
            f"('# {_LFDEM_HEADER_NAMES}' and its values)"
        )
    names = names_line[1:].split()
    fields = values_line[1:].split()
    if len(fields) != len(names):
        raise ConfigurationFileError(
            f"{path}: header names {names} and values {fields} differ in number"
        )
    try:
        header = {name: float(value) for name, value in zip(names, fields, strict=True)}
    except ValueError as error:
        raise ConfigurationFileError(f"{path}: header value is not a number ({error})") from None
    missing = [key for key in ("np1", "np2", "lx", "ly", "lz") if key not in header]
    if missing:
        raise ConfigurationFileError(f"{path}: header lacks {missing} (names: {names})")
    infinite = [key for key, value in header.items() if not math.isfinite(value)]
    if infinite:
        raise ConfigurationFileError(f"{path}: header values {infinite} are not finite numbers")
    return header


def _species_sizes(path: Path, header: dict[str, float]) -> tuple[int, int]:
    """``np1`` and ``np2`` of an LF_DEM header [particles]; refused unless they are counts."""
    counts = (header["np1"], header["np2"])
    if any(not math.isfinite(c) or c != int(c) or c < 0 for c in counts):
        raise ConfigurationFileError(f"{path}: np1 = {counts[0]}, np2 = {counts[1]} are not counts")
    return int(counts[0]), int(counts[1])


def _table_problem(path: Path) -> str:
    """Where and why the particle table of an LF_DEM file cannot be read (the first bad line)."""
    with open(path, encoding="ascii", errors="replace") as source:
        lines = source.read().splitlines()
    width = None
    for number, line in enumerate(lines[2:], start=3):
        fields = line.split("#", 1)[0].split()
        if not fields:
            continue
        try:
            [float(f) for f in fields]
        except ValueError:
            return f"{path}: line {number} of the particle table is not numbers: {line[:60]!r}"
        if width is None:
            width = len(fields)
        elif len(fields) != width:
            cut = " (the file may be cut short)" if number == len(lines) else ""
            return (
                f"{path}: line {number} of the particle table has {len(fields)} values, the "
                f"lines before it {width} ('x y z radius'){cut}"
            )
    return f"{path}: the particle table cannot be read"


def configuration_size(path: str | os.PathLike[str]) -> int:
    """The number of particles of a configuration file, from its header alone.

    Reads the ``np1 np2`` header of an LF_DEM file, or the shape of the radii of a
    loopdem ``.npz``, without reading the particle table.

    Parameters
    ----------
    path : path-like
        The configuration file.

    Returns
    -------
    int
        N.

    Raises
    ------
    ConfigurationFileError
        If the file is missing, of an unknown format or its header is malformed.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigurationFileError(
            f"particles.file: initial configuration {str(path)!r} not found"
        )
    lines = _configuration_start(path)
    if lines is None:
        try:
            with np.load(path, allow_pickle=False) as data:
                if "radii" not in data.files:
                    raise ConfigurationFileError(f"{path}: no 'radii' entry (not a packing)")
                return int(np.shape(data["radii"])[0])
        except (OSError, ValueError, IndexError, zipfile.BadZipFile) as error:
            raise ConfigurationFileError(f"{path}: not a readable .npz file ({error})") from None
    header = _parse_lfdem_header(path, lines[0], lines[1] if len(lines) > 1 else "")
    return sum(_species_sizes(path, header))


def read_lfdem_configuration(path: str | os.PathLike[str]) -> Packing:
    """Read an LF_DEM 2D configuration file (as written by LF_DEM's generator).

    The header ``# np1 np2 vf lx ly lz vf1 vf2 disp`` (any further fields, e.g.
    ``dispx dispy``, are allowed) is followed by ``x y z radius`` per particle. LF_DEM's
    2D systems have ``ly = 0`` and lie in the x–z plane with z the gradient
    direction, so loopdem's position is ``(x, z)`` and its box ``lx x lz``
    (PHYSICS.md §0). Positions exactly on the upper box edge are wrapped to 0.

    Parameters
    ----------
    path : path-like
        The configuration file.

    Returns
    -------
    Packing

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ConfigurationFileError
        If the header is malformed, the file is 3D (``ly != 0``), a Lees–Edwards
        displacement is non-zero, a particle has ``y != 0``, the number of rows or
        the radii disagree with ``np1``/``np2``, a value is not finite, or the
        header's ``vf`` disagrees with the disks and box (relative 1e-9).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"configuration file not found: {path}")
    with open(path, encoding="ascii", errors="replace") as source:
        names_line = source.readline()
        values_line = source.readline()
        header = _parse_lfdem_header(path, names_line, values_line)
        try:
            with warnings.catch_warnings():  # an empty table is reported below
                warnings.filterwarnings("ignore", message="loadtxt: input contained no data")
                table = np.loadtxt(source, ndmin=2)
        except ValueError:
            raise ConfigurationFileError(_table_problem(path)) from None
    if header["ly"] != 0:
        raise ConfigurationFileError(
            f"{path}: ly = {header['ly']} is not 0, so this is a 3D LF_DEM configuration; "
            "loopdem is 2D and reads only 2D files (ly = 0, particles in the x-z plane)"
        )
    for key in ("disp", "dispx", "dispy", "dispz"):
        if header.get(key, 0.0) != 0.0:
            raise ConfigurationFileError(
                f"{path}: Lees-Edwards displacement {key} = {header[key]} is not 0; a "
                "Packing is an unsheared box (offset 0)"
            )
    n_first, n_second = _species_sizes(path, header)
    n = n_first + n_second
    if table.shape[0] != n or (n > 0 and table.shape[1] < 4):
        raise ConfigurationFileError(
            f"{path}: header says np1 + np2 = {n_first} + {n_second} = {n} particles, "
            f"found a table of shape {table.shape} (need {n} rows of 'x y z radius')"
        )
    if not np.isfinite(table[:, :4]).all():
        row = int(np.flatnonzero(~np.isfinite(table[:, :4]).all(axis=1))[0])
        raise ConfigurationFileError(
            f"{path}: particle {row} has non-finite values {table[row, :4]}"
        )
    if np.any(table[:, 1] != 0):
        row = int(np.flatnonzero(table[:, 1] != 0)[0])
        raise ConfigurationFileError(
            f"{path}: particle {row} has y = {table[row, 1]}, but a 2D LF_DEM file has "
            "every particle at y = 0"
        )
    radii = table[:, 3].copy()
    blocks = [("np1", radii[:n_first]), ("np2", radii[n_first:])]
    for name, block in blocks:
        if block.size and np.any(block != block[0]):
            raise ConfigurationFileError(
                f"{path}: the {block.size} particles of the {name} block should share one "
                f"radius, found radii from {block.min()} to {block.max()}"
            )
    lx, ly = header["lx"], header["lz"]
    positions = np.column_stack([table[:, 0], table[:, 2]])
    # LF_DEM writes positions in [0, L]; fold the edge (and round-off) into [0, L)
    positions[:, 0] = np.where(positions[:, 0] == lx, 0.0, positions[:, 0])
    positions[:, 1] = np.where(positions[:, 1] == ly, 0.0, positions[:, 1])
    try:
        packing = Packing(positions, radii, lx, ly)
    except ValueError as error:
        raise ConfigurationFileError(f"{path}: {error}") from error
    if "vf" in header:
        vf = header["vf"]
        if abs(packing.area_fraction - vf) > 1e-9 * vf:
            raise ConfigurationFileError(
                f"{path}: header vf = {vf} but the disks fill {packing.area_fraction:.15g} "
                f"of the {lx} x {ly} box"
            )
    return packing


def load_configuration(path: str | os.PathLike[str]) -> Packing:
    """Read a configuration in loopdem's ``.npz`` or LF_DEM's text format.

    The format is taken from the content: a zip archive (``.npz``) is read by
    :func:`load_packing`, a text file whose first line is LF_DEM's ``# np1 np2 ...``
    header by :func:`read_lfdem_configuration`.

    Parameters
    ----------
    path : path-like
        The configuration file.

    Returns
    -------
    Packing

    Raises
    ------
    FileNotFoundError
        If the file does not exist (the message names the path).
    ConfigurationFileError
        If the format is not recognised or the file is inconsistent.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"configuration file not found: {path}")
    if _configuration_start(path) is None:
        return load_packing(path)
    return read_lfdem_configuration(path)


def _configuration_start(path: Path) -> list[str] | None:
    """None for a loopdem ``.npz``, else the first lines of an LF_DEM file (format checked)."""
    with open(path, "rb") as source:
        start = source.read(4096)
    if start.startswith(b"PK") or path.suffix == ".npz":
        return None
    lines = start.decode("ascii", errors="replace").splitlines() or [""]
    if not (lines[0].startswith("#") and lines[0][1:].split()[:2] == ["np1", "np2"]):
        raise ConfigurationFileError(
            f"{path}: unrecognised configuration format (expected loopdem's .npz or an LF_DEM "
            f"file starting with '# {_LFDEM_HEADER_NAMES}'); first line: {lines[0][:80]!r}"
        )
    return lines
