"""A sweep run again with a raised ``run.strain`` continues its points (issue 27 item 3).

The points of the longer sweep have new ids (the id hashes the end strain too); each
continues from the point of the shorter run in the same ``--out`` (workflows.sweep.extend).
The old end (0.02) lies on the sample grid (every 0.002), so the extended points equal
those of a fresh sweep to 0.04: their rows, series.npz and rheology.csv.
"""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from helpers import clm_models, local_cluster

from observers.log_reader import read_run
from workflows.sweep.driver import run_sweep
from workflows.sweep.spec import parse_sweep
from workflows.sweep.table import UNDECIDED

SCENE = {
    "name": "tiny",
    "seed": 2,
    "particles": {"n": 30, "area_fraction": 0.78},
    "control": {"type": "stress", "stress": 10.0},
    "models": clm_models(kn=2000.0),
    "run": {"strain": 0.02},
    "observers": [
        {"type": "rheology", "every": 0.002},
        {"type": "loops", "every": 0.002},
        {"type": "mcap", "every": 0.01},
    ],
}
#: the columns of a row that are the cost of its segments (or the counters of the last
#: one, workflows.sweep.worker), not its physics
COST = {"wall_s", "cpu_s", "cpu_steps", "loopdem_version", "point_id"}
COUNTERS = ("redone_for_", "set_by_", "stick_slip_flips", "critical_load_flips", "rate_sign")
#: a threshold just above the solvent's eta_r = 1: the point jams after one window
JAMMING = {"jam_viscosity": 1.01, "jam_strain": 0.005}


def sweep(strain, scene=SCENE, **changes):
    data = {
        "schema_version": 1,
        "name": "tiny",
        "scene": {**scene, "run": {**scene["run"], "strain": strain}},
        "grid": {"control.stress": [3.0, 30.0]},
        "analysis": {"transient": 0.004, "blocks": 2},
    }
    data.update(changes)
    return parse_sweep(data)


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    with local_cluster(2) as cluster, distributed.Client(cluster) as connected:
        yield connected


def digests(folder: Path) -> dict[str, str]:
    """SHA-256 of every file under ``folder`` (the old point folders must stay as they were)."""
    return {
        str(path.relative_to(folder)): hashlib.sha256(path.read_bytes()).hexdigest()
        for path in sorted(folder.rglob("*"))
        if path.is_file() and path.name != "lock"
    }


def physics(row):
    """A row without its cost and its segment's counters (equal NaNs compare equal)."""
    return {
        k: "nan" if isinstance(v, float) and np.isnan(v) else v
        for k, v in row.items()
        if k not in COST and not k.startswith(COUNTERS)
    }


def assert_same_point(folder, fresh):
    assert (folder / "rheology.csv").read_bytes() == (fresh / "rheology.csv").read_bytes()
    with np.load(folder / "series.npz") as one, np.load(fresh / "series.npz") as other:
        assert one.files == other.files
        for key in one.files:
            assert np.array_equal(one[key], other[key]), key


def test_a_raised_strain_continues_every_point_bit_identically(tmp_path, client, capsys):
    out, fresh = tmp_path / "sweep", tmp_path / "fresh"
    short = run_sweep(sweep(0.02), out, client=client, progress=False)
    old = {point_id: digests(out / "points" / point_id) for point_id in short.completed}
    capsys.readouterr()
    longer = run_sweep(sweep(0.04), out, client=client, progress_interval=60.0)
    said = capsys.readouterr().out
    assert "2 to run (2 continue from a shorter run)" in said
    for point_id in short.completed:
        assert f"continues from {point_id}: extending the finished run from strain 0.02" in said
    assert "bit-identical to a fresh run to 0.04" in said
    reference = run_sweep(sweep(0.04), fresh, client=client, progress=False)
    assert sorted(longer.completed) == sorted(reference.completed)
    assert not set(longer.completed) & set(short.completed)  # new ids, new folders
    rows = {row["point_id"]: row for row in longer.rows}
    spent = {row["point_id"]: row["wall_s"] for row in short.rows}
    for row in reference.rows:
        point_id = row["point_id"]
        folder = out / "points" / point_id
        assert_same_point(folder, fresh / "points" / point_id)
        assert physics(rows[point_id]) == physics(row)
        done = json.loads((folder / "done.json").read_text())
        assert done["extended_from"] in short.completed
        assert rows[point_id]["wall_s"] > spent[done["extended_from"]]  # both sweeps' seconds
        assert done["resumed_from_strain"] == pytest.approx(0.02)
        assert done["steps"] == row["steps"]
        # the shorter run's log was copied: joined with the extension's, it is the whole run
        log, whole = read_run(folder), read_run(fresh / "points" / point_id)
        assert (folder / "run.run2.mcap").is_file() and log.n_samples == whole.n_samples == 4
        assert np.array_equal(log.rheology["eta_r"], whole.rheology["eta_r"])
    # the shorter run's folders were only read, and its ids stand: it is still finished
    assert {point_id: digests(out / "points" / point_id) for point_id in old} == old
    again = run_sweep(sweep(0.02), out, client=client, progress=False)
    assert sorted(again.skipped) == sorted(short.completed) and not again.completed


@pytest.mark.parametrize(
    ("status", "stop", "said"),
    [
        ("jammed", JAMMING, "JAMMED at strain"),
        ("undecided", {"budget_steps": 20}, "UNDECIDED (creeping, budget spent) at strain"),
    ],
)
def test_a_point_that_stopped_early_takes_the_shorter_runs_result(
    tmp_path, client, capsys, status, stop, said
):
    """A jam (a spent budget) does not depend on the end strain: not run on, as a fresh run."""
    scene = copy.deepcopy(SCENE)
    scene["run"].update(stop)
    grid = {"control.stress": [5.0]}
    short = run_sweep(sweep(0.02, scene, grid=grid), tmp_path / "sweep", client=client,
                      progress=False)  # fmt: skip
    row_status = UNDECIDED if status == "undecided" else status
    assert short.rows[0]["status"] == row_status and short.rows[0]["strain_reached"] < 0.02
    capsys.readouterr()
    longer = run_sweep(sweep(0.04, scene, grid=grid), tmp_path / "sweep", client=client)
    printed = capsys.readouterr().out
    assert f"continues from {short.completed[0]}: it ended {status}" in printed
    assert "is not run on" in printed and said in printed
    reference = run_sweep(sweep(0.04, scene, grid=grid), tmp_path / "fresh", client=client,
                          progress=False)  # fmt: skip
    row = longer.rows[0]
    assert row["status"] == row_status and row["point_id"] == reference.rows[0]["point_id"]
    assert physics(row) == physics(reference.rows[0])
    point_id = row["point_id"]
    assert_same_point(
        tmp_path / "sweep" / "points" / point_id, tmp_path / "fresh" / "points" / point_id
    )


def test_a_scene_changed_in_more_than_its_end_runs_from_its_start_and_says_why(
    tmp_path, client, capsys
):
    out = tmp_path / "sweep"
    grid = {"control.stress": [3.0]}
    short = run_sweep(sweep(0.02, grid=grid), out, client=client, progress=False)
    capsys.readouterr()
    changed = run_sweep(sweep(0.04, grid=grid, set={"seed": 3}), out, client=client)
    said = capsys.readouterr().out
    assert (
        f"stress=3 runs from its start, not continued from {short.completed[0]}: its scene "
        "differs in seed, not only in its end strain"
    ) in said
    assert "continue from a shorter run" not in said
    (point_id,) = changed.completed
    done = json.loads((out / "points" / point_id / "done.json").read_text())
    assert done["extended_from"] is None and done["resumed_from_strain"] is None
    # a lowered end strain: a run is extended, never cut back
    lowered = run_sweep(sweep(0.01, grid=grid, analysis={"transient": 0.002, "blocks": 2}), out,
                        client=client)  # fmt: skip
    said = capsys.readouterr().out
    assert "a run is extended, never cut back" in said
    done = json.loads((out / "points" / lowered.completed[0] / "done.json").read_text())
    assert done["extended_from"] is None
