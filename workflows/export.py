"""``loopdem export``: a run log as a GSD or extended-XYZ trajectory.

GSD (HOOMD-blue's format) and extended XYZ are what OVITO, freud, ASE and HOOMD
read natively. Every logged sample of the MCAP log (:func:`observers.log_reader.read_run`)
becomes one frame:

- the box: the Lees–Edwards box ``[0, lx) x [0, ly)`` with offset ``offset`` is the
  tilted 2D box ``[lx, ly, 0, xy, 0, 0]`` with ``xy = offset / ly``, the offset
  reduced to ``[-lx/2, lx/2)`` (:attr:`framework.box.LeesEdwardsBox.tilt`): its
  image above is displaced by ``(xy ly, ly)``, the same lattice;
- the particles: centres shifted by ``-(lx/2, ly/2)`` and wrapped into HOOMD's
  origin-centred tilted cell (:meth:`~framework.box.LeesEdwardsBox.centred_in_tilted_cell`),
  ``z = 0``; diameters ``2 a_i``; type ``small`` or ``large`` (the size class,
  :func:`observers.drawing.size_classes`); the logged total velocity (the affine
  part is ``gd y`` with ``y`` measured from the box's lower edge, ``y + ly/2`` in
  the exported frame); the rotation angle as a quaternion about z;
- the contacts: GSD bonds of type ``frictional`` or ``frictionless``; a contact's
  image is the minimal image of the tilted box, which is the Lees–Edwards minimal
  image;
- the frame's log: every ``/rheology`` key as ``loopdem/rheology/<key>`` and, for
  samples with loops, every ``/loops`` key (loop counts ``count_<l>``, ``n_<l>``,
  ...) as ``loopdem/loops/<key>`` (NaN in frames without loops).

Extended XYZ carries the same box (``Lattice`` with the tilted vectors, ``Origin``
the cell's lower-left corner, ``pbc="T T F"``), the columns ``type``, ``pos``,
``radius``, ``velo``, and the frame's log as ``key=value`` pairs (loop keys
prefixed ``loops_``); it has no bonds.

GSD needs the ``gsd`` package (``pip install 'loopdem[export]'``); extended XYZ
needs nothing beyond loopdem. Both keep every float to the last bit (GSD in double
precision, XYZ numbers written with ``repr``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import IO, Any

import numpy as np

from framework.box import LeesEdwardsBox
from framework.errors import ConfigError
from observers.drawing import size_classes
from observers.log_format import Sample
from observers.log_reader import read_run

__all__ = [
    "BOND_TYPES",
    "FORMATS",
    "default_destination",
    "export_run",
    "gsd_frame",
    "particle_types",
    "write_extxyz",
    "write_gsd",
]

#: Export formats and their file suffixes.
FORMATS = {"gsd": ".gsd", "extxyz": ".xyz"}
#: GSD bond types of the contacts (typeid 0 and 1).
BOND_TYPES = ("frictional", "frictionless")
#: Type names of the size classes of a bidisperse run, smallest first.
SIZE_NAMES = ("small", "large")


def particle_types(radii: np.ndarray) -> tuple[list[str], np.ndarray]:
    """Type names and type of each particle, by size class.

    Parameters
    ----------
    radii : (N,) float
        Radii [a].

    Returns
    -------
    types : list of str
        ``["small", "large"]`` for a bidisperse run (``["small"]`` for one size;
        with more than two sizes, ``size0``, ``size1``, ... smallest first).
    typeid : (N,) int64
        Index into ``types`` of each particle.

    Examples
    --------
    >>> particle_types(np.array([1.0, 1.4, 1.0]))
    (['small', 'large'], array([0, 1, 0]))
    """
    typeid = size_classes(radii)
    n_classes = int(typeid.max()) + 1 if len(typeid) else 0
    if n_classes <= len(SIZE_NAMES):
        return list(SIZE_NAMES[:n_classes]), typeid
    return [f"size{k}" for k in range(n_classes)], typeid


def _box(sample: Sample) -> LeesEdwardsBox:
    return LeesEdwardsBox(*sample.box)


def _log_values(sample: Sample) -> dict[str, float]:
    """The frame's log: ``/rheology`` keys, then ``/loops`` keys (``loops/`` prefix)."""
    values = {f"rheology/{key}": float(value) for key, value in sample.rheology.items()}
    if sample.loops is not None:
        values.update({f"loops/{key}": float(value) for key, value in sample.loops.items()})
    return values


def gsd_frame(sample: Sample) -> Any:
    """One sample as a ``gsd.hoomd.Frame`` (2D, tilted box, contacts as bonds).

    Parameters
    ----------
    sample : Sample
        A logged sample (:meth:`observers.log_reader.RunLog.sample`).

    Returns
    -------
    gsd.hoomd.Frame
        Lengths in units of the small radius ``a``, velocities in ``a gd0``; the
        log holds ``loopdem/rheology/<key>`` and ``loopdem/loops/<key>``.

    Raises
    ------
    ConfigError
        When the ``gsd`` package is not installed.
    """
    gsd_hoomd = _gsd_hoomd()
    box = _box(sample)
    particles = sample.particles
    n = len(particles)
    frame = gsd_hoomd.Frame()
    frame.configuration.step = int(sample.rheology["step"])
    frame.configuration.dimensions = 2
    frame.configuration.box = [box.lx, box.ly, 0.0, box.tilt, 0.0, 0.0]
    types, typeid = particle_types(particles["radius"])
    frame.particles.N = n
    frame.particles.types = types
    frame.particles.typeid = typeid.astype(np.uint32)
    frame.particles.position = _in_plane(box.centred_in_tilted_cell(particles["position"]))
    frame.particles.diameter = 2.0 * particles["radius"]
    frame.particles.velocity = _in_plane(particles["velocity"])
    half_angle = 0.5 * particles["angle"]
    orientation = np.zeros((n, 4))
    orientation[:, 0], orientation[:, 3] = np.cos(half_angle), np.sin(half_angle)
    frame.particles.orientation = orientation
    contacts = sample.contacts
    frame.bonds.N = len(contacts)
    frame.bonds.types = list(BOND_TYPES)
    frame.bonds.typeid = np.where(contacts["frictional"], 0, 1).astype(np.uint32)
    frame.bonds.group = np.stack([contacts["i"], contacts["j"]], axis=1).astype(np.uint32)
    frame.log = {f"loopdem/{key}": np.array([value]) for key, value in _log_values(sample).items()}
    return frame


def _in_plane(xy: np.ndarray) -> np.ndarray:
    """(N, 2) vectors as (N, 3) with z = 0."""
    return np.concatenate([xy, np.zeros((len(xy), 1))], axis=1)


def _gsd_hoomd() -> Any:
    try:
        import gsd.hoomd
    except ImportError:
        raise ConfigError(
            "the gsd format needs the gsd package: pip install 'loopdem[export]' "
            "(or pip install gsd), or export --format extxyz"
        ) from None
    return gsd.hoomd


def write_gsd(samples: Iterable[Sample], path: str | Path) -> Path:
    """Write samples as the frames of a GSD file (:func:`gsd_frame`).

    Floats are written in double precision (GSD's ``precision="double"``), so the
    centres come back to the last bit. Every frame's log holds the keys of all
    frames: a key a frame lacks (a sample without loops) is written as NaN there,
    since a GSD reader fills a missing chunk from frame 0.

    Parameters
    ----------
    samples : iterable of Sample
        The frames, in order.
    path : str or Path
        The ``.gsd`` file to write (replaced if it exists).

    Returns
    -------
    Path
        ``path``.
    """
    gsd_hoomd = _gsd_hoomd()
    path = Path(path)
    frames = [gsd_frame(sample) for sample in samples]
    keys = {key for frame in frames for key in frame.log}
    with gsd_hoomd.open(path, mode="w", precision="double") as trajectory:
        for frame in frames:
            for key in keys - set(frame.log):
                frame.log[key] = np.array([math.nan])
            trajectory.append(frame)
    return path


def _number(value: float) -> str:
    """A float written so that it reads back to the same bits (shortest repr)."""
    return repr(float(value))


def _extxyz_frame(sample: Sample, stream: IO[str]) -> None:
    """Write one sample as an extended-XYZ frame."""
    box = _box(sample)
    shear = box.tilt * box.ly
    lattice = " ".join(_number(v) for v in (box.lx, 0, 0, shear, box.ly, 0, 0, 0, 1))
    origin = " ".join(_number(v) for v in (-0.5 * (box.lx + shear), -0.5 * box.ly, -0.5))
    log = " ".join(
        f"{key.replace('/', '_').removeprefix('rheology_')}={_number(value)}"
        for key, value in _log_values(sample).items()
    )
    particles = sample.particles
    types, typeid = particle_types(particles["radius"])
    positions = box.centred_in_tilted_cell(particles["position"])
    stream.write(f"{len(particles)}\n")
    stream.write(
        f'Lattice="{lattice}" Origin="{origin}" pbc="T T F" '
        f"Properties=type:S:1:pos:R:3:radius:R:1:velo:R:3 {log}\n"
    )
    for kind, (x, y), radius, (vx, vy) in zip(
        typeid, positions, particles["radius"], particles["velocity"], strict=True
    ):
        values = " ".join(_number(v) for v in (x, y, 0, radius, vx, vy, 0))
        stream.write(f"{types[kind]} {values}\n")


def write_extxyz(samples: Iterable[Sample], path: str | Path) -> Path:
    """Write samples as the frames of an extended-XYZ file (full float64 precision).

    Parameters
    ----------
    samples : iterable of Sample
        The frames, in order.
    path : str or Path
        The ``.xyz`` file to write (replaced if it exists).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    with open(path, "w") as stream:
        for sample in samples:
            _extxyz_frame(sample, stream)
    return path


def default_destination(source: str | Path, format: str) -> Path:
    """Where :func:`export_run` writes by default: next to the log, the format's suffix.

    Parameters
    ----------
    source : str or Path
        ``RUN.mcap`` or a run folder.
    format : {"gsd", "extxyz"}
        The trajectory format.

    Returns
    -------
    Path
        ``RUN.gsd`` / ``RUN.xyz`` beside ``RUN.mcap``; ``DIR/run.gsd`` / ``DIR/run.xyz``
        in a run folder.
    """
    source = Path(source)
    return (source / "run" if source.is_dir() else source).with_suffix(FORMATS[format])


def export_run(
    source: str | Path, destination: str | Path | None = None, format: str = "gsd"
) -> Path:
    """Export every logged sample of a run as a GSD or extended-XYZ trajectory.

    Parameters
    ----------
    source : str or Path
        ``RUN.mcap`` (a recovered file works too) or a run folder (its segments
        are joined, :func:`observers.log_reader.read_run`).
    destination : str or Path, optional
        The file to write (:func:`default_destination` by default).
    format : {"gsd", "extxyz"}
        The trajectory format.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ConfigError
        For an unknown format, a log without samples, or GSD without the ``gsd``
        package.

    Examples
    --------
    >>> export_run("runs/quickstart", format="gsd")  # doctest: +SKIP
    PosixPath('runs/quickstart/run.gsd')
    """
    if format not in FORMATS:
        raise ConfigError(f"unknown export format {format!r}; choose one of {', '.join(FORMATS)}")
    source = Path(source)
    if destination is None:
        destination = default_destination(source, format)
    if format == "gsd":
        _gsd_hoomd()  # fail before reading the log
    run = read_run(source)
    if run.n_samples == 0:
        raise ConfigError(f"{source}: the log holds no complete sample, nothing to export")
    writer = write_gsd if format == "gsd" else write_extxyz
    return writer(run.samples(), destination)
