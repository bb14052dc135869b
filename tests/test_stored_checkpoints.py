"""A point continued from a sweep store's checkpoint file, without its run folder.

The jam diagnostics (``benchmarks/jam_*.py``, ``benchmarks/reversal_bound.py``) take a
point folder or a stored ``<id>.checkpoint.npz`` (:func:`benchmarks.common.checkpointed_point`):
the file's header carries the scene, so a fresh clone continues a stored point.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import yaml
from helpers import small_contact_scene

from benchmarks.common import checkpointed_point
from framework.checkpoint import checkpointed_scene, read_checkpoint
from framework.config import scene_identity
from framework.errors import ConfigError
from workflows.build import build_simulation
from workflows.cli import main

POINT = "n40_seed3_stress5-0123abcd"


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A 0.01-strain run folder and a copy of its checkpoint named as a store keeps it."""
    root = tmp_path_factory.mktemp("stored")
    scene = small_contact_scene(name="stored", seed=3, run={"strain": 0.01})
    (root / "scene.yaml").write_text(yaml.safe_dump(scene))
    folder = root / POINT
    assert main(["run", str(root / "scene.yaml"), "--out", str(folder), "--no-progress"]) == 0
    stored = root / "points" / f"{POINT}.checkpoint.npz"
    stored.parent.mkdir()
    shutil.copyfile(folder / "checkpoint.npz", stored)
    return folder, stored


def test_a_stored_checkpoint_gives_the_point_folders_scene_and_state(finished_run):
    folder, stored = finished_run
    overrides = {"observers": [], "run.strain": 0.02}
    from_folder = checkpointed_point(folder, overrides)
    from_file = checkpointed_point(stored, overrides)
    assert from_folder[0] == from_file[0] == POINT
    assert scene_identity(from_file[1]) == scene_identity(from_folder[1])
    assert from_file[1].run.strain == 0.02 and from_file[1].observers == []
    arrays_a, arrays_b = from_folder[2].arrays, from_file[2].arrays
    assert arrays_a.keys() == arrays_b.keys()
    for key in arrays_a:
        assert np.array_equal(arrays_a[key], arrays_b[key]), key


def test_continued_from_the_stored_file_it_runs_as_from_the_folder(finished_run):
    folder, stored = finished_run
    ends = []
    for point in (folder, stored):
        _, scene, checkpoint = checkpointed_point(point, {"observers": []})
        sim = build_simulation(scene)
        sim.load_state_dict(checkpoint.arrays)
        for _ in range(20):
            sim.step()
        ends.append(sim.state.positions.copy())
    assert np.array_equal(ends[0], ends[1])


def test_an_override_of_a_stored_scene_is_checked_and_named(finished_run):
    _, stored = finished_run
    checkpoint = read_checkpoint(stored)
    with pytest.raises(ConfigError, match="--set integrator.reversal_floor"):
        checkpointed_scene(checkpoint, {"integrator.reversal_floor": -1.0})
