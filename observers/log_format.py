"""Run logs: the MCAP layout that :class:`observers.mcap_log.McapLog` writes.

A run log is one MCAP file (profile ``x-dense-suspension``) with these channels:

====================  =============  =====================================================
topic                 encoding       content
====================  =============  =====================================================
``/run``              json           once, at the start: the resolved scene, versions,
                                     units and conventions (:class:`RunHeader`)
``/rheology``         json           per sample: every key of
                                     :attr:`~framework.snapshot.Snapshot.scalars`, the
                                     sample index, the box and the stress by part
                                     (:func:`rheology_record`)
``/rheology/fine``    json           the same record at a finer strain interval (optional)
``/loops``            json           per sample with loops: ``n_3 .. n_L``, loop counts,
                                     isolated, connected, ``z_mu``, cycle rank and the
                                     stress per loop order (:func:`loop_record`)
``/particles``        x-raw-ndarray  per sample: one :data:`PARTICLE_DTYPE` row per particle
``/contacts``         x-raw-ndarray  per sample: one :data:`CONTACT_DTYPE` row per contact
``/loops/cycles``     x-raw-ndarray  per sample with loops: one :func:`cycle_dtype` row per
                                     loop (its order and its node cycle, padded with -1)
``/rigidity``         json           per sample with rigid clusters: their number, the
                                     largest-cluster fraction, the fraction of particles
                                     in clusters, floppy modes (:func:`rigidity_record`)
``/rigidity/labels``  x-raw-ndarray  per sample with rigid clusters: one
                                     :data:`RIGIDITY_LABEL_DTYPE` row per particle
====================  =============  =====================================================

JSON channels carry a ``jsonschema`` generated from pydantic models; non-finite
numbers are written as ``null`` (strict JSON) and read back as NaN. A raw message is
a packed little-endian numpy structured array; its channel metadata holds ``dtype``
(numpy's ``descr`` as JSON), ``shape`` (``"[-1]"``: the row count follows from the
message length) and ``units`` (JSON, per field).

Clocks: ``log_time = publish_time = round(strain * 1e9)`` ns, so one strain unit is
one second on an MCAP player's clock (the rerun recordings' strain timeline uses the
same convention); a negative strain is logged at 0. ``sequence`` is the sample
index, counted from 0 (``/rheology/fine`` counts its own samples). Within a sample
``/rheology`` is written last and the file is flushed after it, so a sample whose
``/rheology`` message is on disk is complete.

The records of a sample (``rheology_record``, ``loop_record``, ...) are made by
:mod:`observers.log_records` and read back by :func:`observers.log_reader.read_run`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, create_model

from framework.config import SceneConfig
from framework.json_data import jsonable
from framework.observables import Column

__all__ = [
    "CHANNELS",
    "CONTACT_COLUMNS",
    "CONTACT_DTYPE",
    "CONTACT_UNITS",
    "CYCLE_COLUMNS",
    "LOOP_COLUMNS",
    "PARTICLE_COLUMNS",
    "RHEOLOGY_COLUMNS",
    "PARTICLE_DTYPE",
    "PARTICLE_UNITS",
    "PROFILE",
    "RAW_ENCODING",
    "RIGIDITY_COLUMNS",
    "RIGIDITY_LABEL_COLUMNS",
    "RIGIDITY_LABEL_DTYPE",
    "RIGIDITY_LABEL_UNITS",
    "RunHeader",
    "Sample",
    "cycle_dtype",
    "json_payload",
    "record_schema",
    "units_text",
    "run_file",
    "strain_ns",
]

#: MCAP profile of loopdem run logs.
PROFILE = "x-dense-suspension"
#: Name and version of the layout described in this module (stored in ``/run``).
FORMAT = "loopdem-run-log"
FORMAT_VERSION = 1
#: Message encoding of the packed little-endian structured arrays.
RAW_ENCODING = "x-raw-ndarray"

TOPIC_RUN = "/run"
TOPIC_RHEOLOGY = "/rheology"
TOPIC_FINE = "/rheology/fine"
TOPIC_LOOPS = "/loops"
TOPIC_PARTICLES = "/particles"
TOPIC_CONTACTS = "/contacts"
TOPIC_CYCLES = "/loops/cycles"
TOPIC_RIGIDITY = "/rigidity"
TOPIC_RIGIDITY_LABELS = "/rigidity/labels"

#: One row per particle on ``/particles``.
PARTICLE_DTYPE = np.dtype(
    [
        ("position", "<f8", (2,)),
        ("angle", "<f8"),
        ("radius", "<f8"),
        ("velocity", "<f8", (2,)),
        ("angular_velocity", "<f8"),
    ]
)
#: The fields of ``/particles``.
PARTICLE_COLUMNS = (
    Column("position", "a", "particle centre, wrapped into the box"),
    Column("angle", "rad", "rotation angle"),
    Column("radius", "a", "radius"),
    Column("velocity", "a gd0", "velocity, total (the affine part included)"),
    Column("angular_velocity", "gd0", "angular velocity, total"),
)
#: One row per contact on ``/contacts`` (the fields of :class:`~framework.snapshot.ContactView`).
CONTACT_DTYPE = np.dtype(
    [
        ("i", "<i4"),
        ("j", "<i4"),
        ("image", "<i1"),
        ("separation", "<f8", (2,)),
        ("overlap", "<f8"),
        ("normal_force", "<f8"),
        ("tangential_force", "<f8", (2,)),
        ("force", "<f8", (2,)),
        ("frictional", "?"),
        ("sliding", "?"),
    ]
)
#: The fields of ``/contacts``.
CONTACT_COLUMNS = (
    Column("i", "particle index", "first particle of the pair (i < j)"),
    Column("j", "particle index", "second particle of the pair"),
    Column("image", "-", "Lees-Edwards image of j touching i (PHYSICS.md §7)"),
    Column("separation", "a", "x_j - x_i at that image"),
    Column("overlap", "a", "overlap d = a_i + a_j - |x_j - x_i|"),
    Column("normal_force", "F0", "spring normal force F_n = kn a_bar d (repulsive)"),
    Column("tangential_force", "F0", "tangential spring force on i from j"),
    Column("force", "F0", "total contact force on i from j (springs and dashpot)"),
    Column("frictional", "bool", "frictional contact (CLM: spring F_n >= F0)"),
    Column("sliding", "bool", "at the Coulomb bound"),
)
#: The fields of ``/loops/cycles``.
CYCLE_COLUMNS = (
    Column("order", "edges", "loop order l"),
    Column("nodes", "particle indices", "the loop's particles in cyclic order, padded with -1"),
)
#: The keys of a ``/rheology`` record beyond :data:`~framework.observables.SCALAR_COLUMNS`.
RHEOLOGY_COLUMNS = (
    Column("sample", "-", "sample index, from 0 (/rheology/fine counts its own)"),
    Column("box_lx", "a", "box side along the flow"),
    Column("box_ly", "a", "box side along the gradient"),
    Column("box_offset", "a", "Lees-Edwards offset of the image above the box"),
    Column("stress_volume", "a^3", "V = lx ly thickness, the volume stresses are divided by"),
    Column("sigma_{part}_{component}", "sigma0", "{component} component of the {part} stress"),
)
#: The keys of a ``/loops`` record (:func:`~observers.log_records.loop_record`).
LOOP_COLUMNS = (
    Column(
        "n_{l}", "loops", "n_{l}: loops of order {l} with the 1/k edge attribution (the seed's)"
    ),
    Column("count_{l}", "loops", "number of loops of order {l}"),
    Column("isolated", "edges", "frictional edges on no loop whose ends both have degree 1"),
    Column("connected", "edges", "frictional edges on no loop with an end of degree > 1"),
    Column("z_mu", "contacts per particle", "2 E / N of the frictional network (edges E)"),
    Column("cycle_rank", "cycles", "E - N + c of the network (c connected components)"),
    Column(
        "stress_{l}",
        "sigma0",
        "contact shear stress carried by loops of order {l} (the seed's Fig. S1)",
    ),
    Column("stress_connected", "sigma0", "contact shear stress of the connected edges"),
    Column("stress_isolated", "sigma0", "contact shear stress of the isolated edges"),
)


#: The keys of a ``/rigidity`` record (:func:`~observers.log_records.rigidity_record`).
RIGIDITY_COLUMNS = (
    Column("rigid_clusters", "clusters", "rigid clusters of at least min_size particles"),
    Column("rigid_largest_fraction", "-", "particles of the largest rigid cluster over N"),
    Column("rigid_fraction", "-", "particles in rigid clusters of at least min_size over N"),
    Column("floppy_modes", "modes", "degrees of freedom left free by the constraints"),
    Column("floppy_modes_per_particle", "modes per particle", "floppy_modes / N"),
    Column("rigid_independent", "constraints", "independent constraints (pebble game)"),
    Column("rigid_redundant", "constraints", "redundant constraints (pebble game)"),
    Column("min_size", "particles", "the smallest cluster counted"),
)
#: The fields of a ``/rigidity/labels`` row (:data:`RIGIDITY_LABEL_DTYPE`).
RIGIDITY_LABEL_COLUMNS = (
    Column("cluster", "-", "largest rigid cluster holding the particle (0 = the largest), -1 none"),
    Column("clusters", "clusters", "number of rigid clusters holding the particle (> 1 at hinges)"),
)


def units_text(columns: tuple[Column, ...]) -> dict[str, str]:
    """``{name: "unit (meaning)"}`` of fields, as written into a raw channel's metadata."""
    return {column.name: f"{column.unit} ({column.meaning})" for column in columns}


PARTICLE_UNITS = units_text(PARTICLE_COLUMNS)
CONTACT_UNITS = units_text(CONTACT_COLUMNS)
#: What each channel holds (written into ``/run``).
CHANNELS = {
    TOPIC_RUN: "resolved scene, versions, units, conventions (once)",
    TOPIC_RHEOLOGY: "per-sample scalars, box and stress by part",
    TOPIC_FINE: "per-sample scalars at scalars_every (optional)",
    TOPIC_LOOPS: "loop numbers, counts, edge classes and stress per loop order",
    TOPIC_PARTICLES: "packed rows: position, angle, radius, velocity, angular velocity",
    TOPIC_CONTACTS: "packed rows: pair, image, separation, overlap, forces, flags",
    TOPIC_CYCLES: "packed rows: loop order and node cycle (padded with -1)",
    TOPIC_RIGIDITY: "rigid clusters: number, largest fraction, fraction in clusters, floppy modes",
    TOPIC_RIGIDITY_LABELS: "packed rows per particle: largest rigid cluster, clusters held",
}


#: One row per particle on ``/rigidity/labels``.
RIGIDITY_LABEL_DTYPE = np.dtype([("cluster", "<i4"), ("clusters", "<i2")])
RIGIDITY_LABEL_UNITS = units_text(RIGIDITY_LABEL_COLUMNS)


def cycle_dtype(max_order: int) -> np.dtype:
    """Row layout of ``/loops/cycles`` for loops of at most ``max_order`` nodes.

    Parameters
    ----------
    max_order : int
        Largest loop order [edges].

    Returns
    -------
    numpy.dtype
        ``order`` (int8) and ``nodes`` (``max_order`` int32, padded with -1).
    """
    return np.dtype([("order", "<i1"), ("nodes", "<i4", (int(max_order),))])


def strain_ns(strain: float) -> int:
    """MCAP ``log_time`` of a strain: ``round(strain * 1e9)`` ns, at least 0."""
    return max(0, round(strain * 1e9))


def run_file(directory: Path | None, filename: str | Path, run_index: int) -> Path:
    """Where a logger writes the file of one call of ``Simulation.run``.

    Parameters
    ----------
    directory : Path or None
        The simulation's output folder (the current folder when None); ignored
        for an absolute ``filename``.
    filename : str or Path
        The logger's file name, e.g. ``"run.mcap"``.
    run_index : int
        How many runs this logger has written before; the first run writes
        ``filename`` itself, later ones ``<stem>.run<k><suffix>`` (k = 2, 3, ...).

    Returns
    -------
    Path
        The file to write.
    """
    path = Path(filename)
    if not path.is_absolute():
        path = (directory if directory is not None else Path.cwd()) / path
    if run_index > 0:
        path = path.with_name(f"{path.stem}.run{run_index + 1}{path.suffix}")
    return path


class RunHeader(BaseModel):
    """The ``/run`` message: what a reader needs to interpret the rest of the file.

    Attributes
    ----------
    format, format_version : str, int
        Layout name and version (this module's).
    scene : SceneConfig or None
        The fully resolved scene (None for a simulation built in Python).
    n_particles : int
        Number of particles.
    box_lx, box_ly : float
        Box sides [a].
    every : float
        Strain interval of the samples.
    scalars_every : float or None
        Strain interval of ``/rheology/fine`` (None: not written).
    versions : dict[str, str]
        Versions of loopdem, Python and the numerical libraries.
    units : dict[str, str]
        The unit of each kind of quantity.
    conventions : dict[str, Any]
        Stress volume, friction bound, time-step rule, clocks of the file.
    channels : dict[str, str]
        What each topic holds.
    start_step, start_strain : int, float
        Step count and strain when this file was opened: 0 for a new run, the
        checkpoint's for a resumed run's segment (:func:`read_run` joins segments).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    format: str = FORMAT
    format_version: int = FORMAT_VERSION
    scene: SceneConfig | None
    n_particles: int
    box_lx: float
    box_ly: float
    every: float
    scalars_every: float | None
    versions: dict[str, str]
    units: dict[str, str]
    conventions: dict[str, Any]
    channels: dict[str, str]
    start_step: int = 0
    start_strain: float = 0.0


def record_schema(title: str, keys: list[str]) -> dict[str, Any]:
    """JSON schema of a flat record of numbers (``null`` for non-finite ones).

    Parameters
    ----------
    title : str
        Schema title, e.g. ``"loopdem.Rheology"``.
    keys : list of str
        The record's keys.

    Returns
    -------
    dict
        A ``type: object`` JSON schema generated by pydantic.
    """
    fields: dict[str, Any] = {key: (float | None, ...) for key in keys}
    model = create_model(title, **fields)
    return model.model_json_schema()


def json_payload(record: Mapping[str, Any]) -> bytes:
    """Encode a flat record as strict JSON (non-finite numbers become ``null``)."""
    return json.dumps(jsonable(record), allow_nan=False).encode()


@dataclass(frozen=True)
class Sample:
    """One sample of a run as it is logged (written, drawn and read back alike).

    Attributes
    ----------
    index : int
        Sample index (from 0).
    rheology : dict[str, float]
        The ``/rheology`` record (:func:`~observers.log_records.rheology_record`).
    particles : ndarray of PARTICLE_DTYPE
        One row per particle.
    contacts : ndarray of CONTACT_DTYPE
        One row per contact.
    loops : dict[str, float] or None
        The ``/loops`` record (:func:`~observers.log_records.loop_record`), None when
        the sample has no loop decomposition.
    cycles : ndarray of cycle_dtype or None
        One row per loop, None with ``loops``.
    rigidity : dict[str, float] or None
        The ``/rigidity`` record (:func:`~observers.log_records.rigidity_record`), None
        when the sample has no rigid-cluster decomposition.
    rigidity_labels : ndarray of RIGIDITY_LABEL_DTYPE or None
        One row per particle, None with ``rigidity``.
    """

    index: int
    rheology: dict[str, float]
    particles: np.ndarray
    contacts: np.ndarray
    loops: dict[str, float] | None = None
    cycles: np.ndarray | None = None
    rigidity: dict[str, float] | None = None
    rigidity_labels: np.ndarray | None = None

    @property
    def strain(self) -> float:
        """Accumulated strain."""
        return float(self.rheology["strain"])

    @property
    def box(self) -> tuple[float, float, float]:
        """``(lx, ly, offset)`` of the Lees–Edwards box [a]."""
        return (
            float(self.rheology["box_lx"]),
            float(self.rheology["box_ly"]),
            float(self.rheology["box_offset"]),
        )
