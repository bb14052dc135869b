"""Helpers shared by the tests: hand-built states and the small scenes several test files run.

Import them as ``from helpers import ...`` (pytest puts ``tests/`` on the import path);
fixtures live in ``conftest.py``.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml

from framework.box import LeesEdwardsBox
from framework.config import parse_scene
from framework.packing import Packing
from framework.state import State

#: LF_DEM's initial configuration of the reference run (a copy of shared/reference/)
REFERENCE_CONFIGURATION = (
    Path(__file__).parent / "data" / "lfdem_phi076" / "D2N500VF0.76Bidi1.4_0.5Square_1_.dat"
)
#: Box side of that configuration [a], as LF_DEM printed it (15 significant digits).
REFERENCE_SIDE = 52.3209769609579


def brute_force_gaps(packing: Packing) -> np.ndarray:
    """Surface gaps of every pair i < j at the periodic minimal image [a]."""
    i, j = np.triu_indices(packing.n_particles, k=1)
    box = np.array([packing.lx, packing.ly])
    separation = packing.positions[j] - packing.positions[i]
    separation -= box * np.round(separation / box)
    return np.hypot(separation[:, 0], separation[:, 1]) - packing.radii[i] - packing.radii[j]


def make_state(positions, radii, lx=20.0, ly=20.0, offset=0.0):
    """A State from positions and radii in a box (angles zero)."""
    positions = np.array(positions, dtype=float)
    radii = np.array(radii, dtype=float)
    return State(positions, np.zeros(len(radii)), radii, LeesEdwardsBox(lx, ly, offset))


def random_state(rng, n=120, area_fraction=0.6, size_ratio=1.4):
    """Random (overlapping) bidisperse disks in a square box."""
    radii = np.where(np.arange(n) < n // 2, 1.0, size_ratio)
    side = np.sqrt(np.sum(np.pi * radii**2) / area_fraction)
    positions = rng.uniform(0.0, side, (n, 2))
    return make_state(positions, radii, side, side, offset=rng.uniform(0, side))


def clm_models(kn: float, lubricated: bool = False) -> list[dict]:
    """The ``models`` of a frictional test scene: Stokes drag and CLM springs (mu = 1).

    ``kn`` is the normal stiffness [F0/a] (kt defaults to kn/2); ``lubricated`` adds
    lubrication and a contact dashpot (relaxation time 1e-3 [1/gd0]). A new list at
    each call, so that a test may change its copy.
    """
    spring = {
        "type": "linear_spring_contact",
        "kn": kn,
        "friction": {"type": "critical_load", "mu": 1.0},
    }
    if not lubricated:
        return [{"type": "stokes_drag"}, spring]
    spring["dashpot"] = {"relaxation_time": 1e-3}
    return [{"type": "stokes_drag"}, {"type": "lubrication"}, spring]


CONTACT_ONLY = Path(__file__).resolve().parents[1] / "configs" / "tests" / "contact_only.yaml"


def small_contact_scene(**changes):
    """``configs/tests/contact_only.yaml`` on 40 particles, 0.02 strain, rheology every 0.002.

    Drag, springs and CLM friction under stress control (no sparse matrix): a scene
    that builds in milliseconds and runs in a fraction of a second.
    """
    scene = yaml.safe_load(CONTACT_ONLY.read_text())
    scene.update(
        name="small",
        particles={"n": 40, "area_fraction": 0.75},
        control={"type": "stress", "stress": 5.0},
        run={"strain": 0.02},
        observers=[{"type": "rheology", "every": 0.002}],
    )
    scene.update(changes)
    return scene


#: A tiny dense frictional scene that forms loops within a few hundredths of strain
#: (80 disks at phi = 0.82 under sigma~ = 10; about 5000 steps and 1 s per 0.06 strain).
TINY_SCENE = {
    "name": "tiny",
    "seed": 1,
    "particles": {"n": 80, "area_fraction": 0.82},
    "control": {"type": "stress", "stress": 10.0},
    "models": [
        {"type": "stokes_drag"},
        {
            "type": "linear_spring_contact",
            "kn": 2000.0,
            "kt": 1000.0,
            "friction": {"type": "critical_load", "mu": 1.0},
        },
    ],
    "run": {"strain": 0.06},
    "observers": [
        {"type": "loops", "every": 0.02},
        {"type": "mcap", "every": 0.02, "scalars_every": 0.01, "chunk_size_kib": 16},
        {"type": "rerun", "every": 0.02, "scalars_every": 0.01},
    ],
}


def tiny_scene(**changes):
    """The tiny scene with top-level keys replaced."""
    return parse_scene({**TINY_SCENE, **changes})


def recording_rows(path):
    """``{(entity, sample, strain ticks): {column: value}}`` of a recording.

    Static rows have ``(None, None)``, the scalar rows ``sample = None``; row ids
    are left out and NaN is "nan" (so that equal recordings compare equal).
    """
    import pyarrow as pa
    from rerun.chunk import RrdReader

    from observers.rerun_log import STRAIN_TIMELINE

    rows = {}
    for chunk in RrdReader(str(path)).stream().to_chunks():
        batch = chunk.to_record_batch()
        columns = {}
        for name in batch.schema.names:
            if name == "rerun.controls.RowId":
                continue
            column = batch.column(name)
            if pa.types.is_duration(column.type):
                column = column.cast(pa.int64())
            columns[name] = [without_nan(value) for value in column.to_pylist()]
        for k in range(chunk.num_rows):
            row = {name: values[k] for name, values in columns.items()}
            key = (chunk.entity_path, row.pop("sample", None), row.pop(STRAIN_TIMELINE, None))
            rows.setdefault(key, {}).update(row)
    return rows


def without_nan(value):
    if isinstance(value, float) and np.isnan(value):
        return "nan"
    if isinstance(value, list):
        return [without_nan(item) for item in value]
    return value


def frame_rows(rows, entity):
    """The rows of an entity at the frames, by sample index."""
    return {k[1]: row for k, row in rows.items() if k[0] == entity and k[1] is not None}


def scalar_rows(rows, entity):
    """The plotted values of an entity by strain ticks (NaN rows included)."""
    return {
        k[2]: row["Scalars:scalars"]
        for k, row in rows.items()
        if k[0] == entity and k[2] is not None
    }


@contextlib.contextmanager
def local_cluster(n_workers: int) -> Iterator:
    """A Dask LocalCluster of ``n_workers`` one-thread processes and no dashboard."""
    distributed = pytest.importorskip("distributed")
    with warnings.catch_warnings():  # port 8787 taken by another cluster on the machine
        warnings.filterwarnings("ignore", message="Port .* is already in use")
        cluster = distributed.LocalCluster(
            n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
    try:
        yield cluster
    finally:
        cluster.close()
