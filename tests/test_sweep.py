"""Sweeps (workflows.sweep) on a Dask LocalCluster, and the seed figures (workflows.figures.plots).

The scenes are tiny (40 particles, contact-only, 0.02 strain in 10 samples), so a
point takes about a second; what is checked is the machinery: expansion and
validation of sweep files, the end-to-end run on Dask, resume, failure isolation,
the columns of the results table, the identity of a sweep point with a plain run
of its scene, and the figures drawn from a stored table.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers import clm_models, local_cluster

from framework.checkpoint import read_checkpoint
from framework.config import load_scene
from framework.errors import ConfigError
from framework.scene_hash import checkpoint_hash
from workflows.build import build_simulation
from workflows.cli import main
from workflows.figures.data import load_results
from workflows.figures.fits import ALPHA_MAX, fit_divergence
from workflows.figures.plots import figure_snapshots
from workflows.sweep.driver import run_sweep
from workflows.sweep.expressions import evaluate_expression
from workflows.sweep.points import expand
from workflows.sweep.spec import load_sweep, parse_sweep
from workflows.sweep.table import point_row, read_table, row_from_records

DATA = Path(__file__).parent / "data"

TINY_SCENE = {
    "name": "tiny",
    "seed": 2,
    "particles": {"n": 40, "area_fraction": 0.78},
    "control": {"type": "stress", "stress": 10.0},
    "models": clm_models(kn=2000.0),
    "run": {"strain": 0.02},
    "observers": [{"type": "rheology", "every": 0.002}, {"type": "loops", "every": 0.002}],
}


def tiny_sweep(**changes):
    data = {
        "schema_version": 1,
        "name": "tiny",
        "scene": TINY_SCENE,
        "grid": {"control.stress": [3.0, 30.0]},
        "derived": {
            "models.linear_spring_contact.kn": "max(1e3, 100 * {control.stress})",
            "models.linear_spring_contact.kt": "{models.linear_spring_contact.kn} / 2",
        },
        "analysis": {"transient": 0.004, "blocks": 2},
    }
    data.update(changes)
    return parse_sweep(data)


@pytest.fixture(scope="module")
def cluster():
    with local_cluster(2) as local:
        yield local


@pytest.fixture(scope="module")
def client(cluster):
    from distributed import Client

    with Client(cluster) as connected:
        yield connected


# --- the sweep file -------------------------------------------------------------------
def test_expansion_grid_points_derived_and_stable_ids():
    sweep = tiny_sweep(
        grid={
            "particles.area_fraction": [0.76, 0.78],
            "control.stress": {"logspace": [1.0, 100.0, 3]},
        },
        points=[{"particles.area_fraction": 0.8, "control.stress": 5.0}],
    )
    points = expand(sweep)
    assert len(points) == 2 * 3 + 1
    # the first grid key varies slowest; logspace values read as written
    assert [p.values["control.stress"] for p in points[:3]] == [1.0, 10.0, 100.0]
    assert points[-1].values == {"particles.area_fraction": 0.8, "control.stress": 5.0}
    # derived fields follow the stress (the kn rule of docs/guide/models.md), kt from the derived kn
    contact = {p.values["control.stress"]: p.scene.models[1] for p in points}
    assert contact[1.0].kn == 1000.0 and contact[100.0].kn == 10000.0
    assert contact[100.0].kt == 5000.0
    # ids: unique, the scene's name, reproducible, and named by the values
    ids = [p.id for p in points]
    assert len(set(ids)) == len(ids)
    assert all(p.scene.name == p.id for p in points)
    assert ids == [p.id for p in expand(sweep)]
    assert ids[0].startswith("area_fraction0.76_stress1-")
    # a change to the run makes different points: every id changes
    longer = expand(tiny_sweep(set={"run.strain": 0.04}))
    assert {p.id for p in longer}.isdisjoint(p.id for p in expand(tiny_sweep()))


def test_table_rule_and_models_by_index():
    sweep = tiny_sweep(
        derived={"models.1.kn": {"of": "control.stress", "table": {3.0: 1500.0, 30.0: 4000.0}}}
    )
    assert [p.scene.models[1].kn for p in expand(sweep)] == [1500.0, 4000.0]
    missing = tiny_sweep(derived={"models.1.kn": {"of": "control.stress", "table": {3.0: 1.0}}})
    with pytest.raises(ConfigError, match="no entry for control.stress = 30"):
        expand(missing)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"grid": {"control.strss": [1.0]}}, "strss"),
        ({"grid": {"models.coulomb.mu": [1.0]}}, "0 entries of type 'coulomb'"),
        ({"set": {"control.stress": 1.0}}, "both fixed in 'set' and varied"),
        ({"derived": {"models.1.kn": "__import__('os')"}}, "'models.1.kn': .*only the functions"),
        ({"derived": {"models.1.kn": "{control.stress}.real"}}, "not allowed"),
        ({"derived": {"models.1.kn": "open({control.stress})"}}, "only the functions"),
        ({"derived": {"models.1.kn": "1 +"}}, "not valid"),
        (
            {"derived": {"models.1.kt": "{models.1.kn} / 2", "models.1.kn": "100"}},
            "derived after it",
        ),
        ({"analysis": {"transient": 0.02}}, "must be shorter than run.strain"),
        ({"grid": {"control.stress": [-1.0]}}, "greater than 0"),
        ({"unknown": 1}, "Extra inputs are not permitted"),
        ({"grid": {"control.stress": {"logspace": [0.0, 1.0, 3]}}}, "start and stop > 0"),
        ({"grid": {}}, "the sweep varies nothing: 'grid' is empty and there are no 'points'"),
        ({"grid": {"control.stress": [float("nan")]}}, "grid.control.stress.0: nan is not"),
    ],
)
def test_invalid_sweeps_are_refused_with_the_key(changes, message):
    with pytest.raises(ConfigError, match=message):
        expand(tiny_sweep(**changes))


def test_analysis_is_required_and_said_so(tmp_path, capsys):
    data = {"name": "s", "scene": TINY_SCENE, "grid": {"control.stress": [1.0]}}
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["sweep", str(path), "--dry-run"]) == 2
    assert capsys.readouterr().err.strip().endswith("analysis: Field required")


def test_scene_without_rheology_is_refused():
    scene = dict(TINY_SCENE, observers=[{"type": "loops", "every": 0.002}])
    with pytest.raises(ConfigError, match="no rheology observer"):
        expand(tiny_sweep(scene=scene))


def test_expressions_are_arithmetic_only():
    values = {"a": 4.0, "b.c": 0.5}.get
    assert evaluate_expression("{a} ** 2 / {b.c} - 1", values) == 31.0
    assert evaluate_expression("sqrt({a}) if {a} > 1 else -1", values) == 2.0
    assert evaluate_expression("round(log10(100 * {a}), 3)", values) == round(math.log10(400), 3)
    assert math.isclose(evaluate_expression("2 * pi * {b.c}", values), math.pi)
    for bad in ("[1, 2]", "lambda: 1", "{a}.__class__", "x", "max(key=1)"):
        with pytest.raises(ValueError):
            evaluate_expression(bad, values)
    with pytest.raises(ConfigError, match="failed"):
        evaluate_expression("1 / ({a} - 4)", values)


def test_sweep_files_shipped_with_the_project_expand():
    folder = Path(__file__).parents[1] / "configs" / "sweeps"
    sizes = {}
    for path in sorted(folder.glob("*.yaml")):
        points = expand(parse_sweep(yaml.safe_load(path.read_text()), str(path), folder))
        sizes[path.stem] = len(points)
        for point in points:
            contact = point.scene.models[2]
            stress = point.scene.control.stress
            assert contact.kn == max(1e3, 100 * stress) and contact.kt == contact.kn / 2
    assert sizes == {
        "jamming-line": 43,
        "seed_mu": 60,
        "seed_mu-n500": 40,
        "seed_mu-n2000": 40,
        "seed_mu-small": 24,
        "seed_phi": 48,
        "seed_phi-n500": 32,
        "seed_phi-n2000": 32,
        "seed_phi-small": 32,
        "seed_mu-small-implicit": 3,
        "seed_phi-small-implicit": 5,
    }


def test_the_n500_sweeps_lower_the_jam_threshold_only_at_the_jamming_line():
    """1e5 at phi = 0.79 and at mu = 10 for sigma~ >= 30; elsewhere the default 1e7 (ids kept)."""
    folder = Path(__file__).parents[1] / "configs" / "sweeps"
    lowered = set()
    for name in ("seed_phi-n500", "seed_mu-n500"):
        for point in expand(load_sweep(folder / f"{name}.yaml")):
            if point.scene.run.jam_viscosity != 1e7:
                assert point.scene.run.jam_viscosity == 1e5
                lowered.add(point.id.rsplit("-", 1)[0])
    assert lowered == {
        "area_fraction0.79_stress30",
        "area_fraction0.79_stress100",
        "mu10_stress30",
        "mu10_stress100",
    }


@pytest.mark.parametrize(
    ("name", "table"),
    [
        ("seed_phi-small", "docs/figures/seed_phi-small_results.csv"),
        ("seed_mu-small", "docs/figures/seed_mu-small_results.csv"),
        ("seed_phi-n500", "docs/sweeps/seed-n500/seed_phi-n500.csv"),
        ("seed_mu-n500", "docs/sweeps/seed-n500/seed_mu-n500.csv"),
    ],
)
def test_point_ids_match_the_committed_results_table(name, table):
    """The committed tables are keyed by point id: scene keys added later must not move them."""
    root = Path(__file__).parents[1]
    points = expand(load_sweep(root / "configs" / "sweeps" / f"{name}.yaml"))
    rows = read_table(root / table)
    assert sorted(p.id for p in points) == sorted(str(v) for v in rows["point_id"])


# --- averages ---------------------------------------------------------------------------
def test_steady_viscosity_is_sigma_over_the_mean_rate():
    """eta_steady = sigma~ Δt/Δγ over the kept window (PHYSICS.md §9), next to <eta_r(t)>."""
    strain = np.arange(1, 21) * 0.1
    rate = np.where(np.arange(20) % 2 == 0, 1.0, 3.0)  # alternating rates between samples
    time = np.cumsum(0.1 / rate)
    sigma = 6.0
    series = {
        "n_particles": np.array(40),
        "rheology/strain": strain,
        "rheology/time": time,
        "rheology/eta_r": sigma / rate,
        "rheology/shear_rate": rate,
    }
    scene = expand(tiny_sweep(grid={"control.stress": [sigma]}))[0].scene
    row = point_row(series, scene, transient=0.0, blocks=4)
    assert math.isclose(row["eta_steady_mean"], sigma * time[-1] / strain[-1], rel_tol=1e-12)
    assert math.isclose(row["shear_rate_steady"], strain[-1] / time[-1], rel_tol=1e-12)
    assert math.isclose(row["eta_r_mean"], np.mean(sigma / rate), rel_tol=1e-12)
    assert row["eta_steady_mean"] != row["eta_r_mean"]  # 1/<gd> is not <1/gd>
    assert math.isnan(row["n_3_mean"])  # no loop records: missing, not zero


def test_an_undecided_row_carries_the_last_numbers():
    """mark_undecided: the status and the final sample's numbers, the last interval's eta."""
    from workflows.sweep.table import UNDECIDED, mark_undecided

    row = {"sigma": 30.0}
    series = {
        "rheology/strain": np.array([0.30, 0.31]),
        "rheology/time": np.array([100.0, 300.0]),
        "rheology/eta_r": np.array([1e5, 2e5]),
        "rheology/Z_mu": np.array([2.5, 2.6]),
        "loops/n_3": np.array([30.0, 31.0]),
    }
    mark_undecided(row, 0.31, series)
    assert row["status"] == UNDECIDED and "0.31" in row["error"]
    assert (row["last_strain"], row["last_eta_r"], row["last_Z_mu"], row["last_n_3"]) == (
        0.31,
        2e5,
        2.6,
        31.0,
    )
    assert row["last_interval_eta_r"] == pytest.approx(30.0 * 200.0 / 0.01)


def test_a_row_from_stored_records_keeps_the_done_marker_and_the_jam(tmp_path):
    """A finished point's row is recomputed from series.npz; the marker adds steps and the jam."""
    strain = np.arange(1, 11) * 0.1
    series = {
        "n_particles": np.array(40),
        "rheology/strain": strain,
        "rheology/time": 2.0 * strain,
        "rheology/eta_r": np.full(10, 3.0),
    }
    np.savez(tmp_path / "series.npz", **series)
    scene = expand(tiny_sweep(grid={"control.stress": [1.5]}))[0].scene
    done = {"steps": 123, "wall_s": 4.5, "truncated": False, "jammed": True, "strain": 1.0}
    row = row_from_records(tmp_path / "series.npz", done, scene, 0.0, 2, {"x": 1}, "p-1")
    averaged = point_row(series, scene, 0.0, 2, values={"x": 1}, point_id="p-1")
    for key, value in averaged.items():
        if key not in ("status", "error"):
            assert row[key] == value or (math.isnan(value) and math.isnan(row[key])), key
    assert (row["steps"], row["wall_s"], row["truncated"]) == (123, 4.5, 0)
    assert (row["status"], row["error"]) == ("jammed", "jammed at strain 1")
    # sigma~ dt / dgamma = 1.5 * 2: the steady viscosity of a run that flowed until it jammed
    assert math.isclose(row["eta_steady_mean"], 3.0, rel_tol=1e-12)
    flowing = row_from_records(tmp_path / "series.npz", {**done, "jammed": False}, scene, 0.0, 2,
                               {}, "p-1")  # fmt: skip
    assert flowing["status"] == "completed" and flowing["error"] == ""


# --- running on Dask --------------------------------------------------------------------
REQUIRED_COLUMNS = [
    "point_id",
    "status",
    "control.stress",
    "n_particles",
    "phi",
    "sigma",
    "mu",
    "eta_steady_mean",
    "eta_steady_err",
    "shear_rate_steady",
    *[
        f"{name}_{kind}"
        for name in ("eta_r", "shear_rate", "N1", "N2", "pressure", "Z", "Z_mu")
        for kind in ("mean", "err")
    ],
    *[
        f"{name}{scale}_{kind}"
        for name in ["isolated", "connected"] + [f"n_{order}" for order in range(3, 9)]
        for scale in ("", "_per_particle")
        for kind in ("mean", "err")
    ],
    *[
        f"stress_{name}_{kind}"
        for name in [str(order) for order in range(3, 9)] + ["connected", "isolated"]
        for kind in ("mean", "err")
    ],
]


def test_points_start_in_the_order_of_the_sweep_file(tmp_path, client, monkeypatch):
    # a sweep file lists its decisive points first (configs/sweeps/jamming-line.yaml):
    # the driver hands Dask a point only when a worker thread is free, so no point
    # waits in a busy worker's queue while a later one starts on a free worker
    submitted: list[tuple[float, int]] = []
    futures = []
    submit = client.submit
    threads = sum(client.nthreads().values())

    def recording(function, task, **kwargs):
        busy = sum(not future.done() for future in futures)
        submitted.append((task.values["control.stress"], busy))
        futures.append(submit(function, task, **kwargs))
        return futures[-1]

    monkeypatch.setattr(client, "submit", recording)
    stresses = [30.0, 3.0, 10.0, 1.0, 0.3]
    sweep = tiny_sweep(grid={"control.stress": stresses})
    result = run_sweep(sweep, tmp_path / "out", client=client, progress=False)
    assert len(result.completed) == len(stresses)
    assert [stress for stress, _ in submitted] == stresses
    assert threads == 2 and all(busy < threads for _, busy in submitted)


def test_two_point_sweep_end_to_end_then_resume(tmp_path, client, cluster):
    out = tmp_path / "sweep"
    result = run_sweep(tiny_sweep(), out, client=client, progress_interval=0.5)
    assert sorted(result.completed) == sorted(p.id for p in expand(tiny_sweep()))
    assert not result.failed and not result.skipped
    for point_id in result.completed:
        folder = out / "points" / point_id
        for name in ("scene.yaml", "rheology.csv", "series.npz", "snapshot.npz", "done.json"):
            assert (folder / name).is_file(), name
        assert load_scene(folder / "scene.yaml").name == point_id
    for table_file in ("results.csv", "results.parquet"):
        table = read_table(out / table_file)
        missing = [c for c in REQUIRED_COLUMNS if c not in table]
        assert not missing, missing
        assert list(table["control.stress"]) == [3.0, 30.0]
        assert list(table["status"]) == ["completed", "completed"]
        assert np.all(table["eta_steady_mean"] > 1.0)  # the solvent alone gives 1
        assert np.all(table["samples"] == 8)  # 10 samples, 2 in the transient
        # which code and which step rule made each row, and what set its steps
        assert set(table["integrator.step_rule"]) == {"displacement"}
        assert len(set(table["loopdem_version"])) == 1
        assert np.all(table["set_by_speed"] + table.get("set_by_strain", 0) > 0)
    # resume through the scheduler's address: nothing runs again, same table
    before = (out / "results.csv").read_text()
    marker = out / "points" / result.completed[0] / "done.json"
    stamp = marker.stat().st_mtime_ns
    again = run_sweep(tiny_sweep(), out, client=cluster.scheduler_address, progress=False)
    assert sorted(again.skipped) == sorted(result.completed) and not again.completed
    assert marker.stat().st_mtime_ns == stamp
    assert (out / "results.csv").read_text() == before
    # a new analysis section recomputes the rows from the stored series without runs
    longer = run_sweep(
        tiny_sweep(analysis={"transient": 0.01, "blocks": 2}), out, client=client, progress=False
    )
    assert not longer.completed
    assert list(read_table(out)["samples"]) == [5, 5]


def test_committed_store_lets_a_fresh_folder_skip_the_finished_points(tmp_path, client):
    """Points in the store (workflows.sweep.store) are not run again from a new run folder."""
    store = tmp_path / "docs" / "sweeps" / "tiny"
    first = run_sweep(tiny_sweep(store=str(store)), tmp_path / "one", client=client, progress=False)
    assert len(first.completed) == 2
    stored = read_table(store / "tiny.csv")
    assert sorted(stored["point_id"]) == sorted(first.completed)
    for point_id in first.completed:
        for suffix in (".json", ".series.npz", ".snapshot.npz"):
            assert (store / "points" / f"{point_id}{suffix}").is_file(), suffix
        record = json.loads((store / "points" / f"{point_id}.json").read_text())
        assert record["done"]["scene_hash"] == point_id.rsplit("-", 1)[1]
    # a fresh run folder (a new clone): nothing runs, the rows come from the store
    second = run_sweep(
        tiny_sweep(store=str(store)), tmp_path / "two", client=client, progress=False
    )
    assert not second.completed and sorted(second.skipped) == sorted(first.completed)
    np.testing.assert_allclose(
        read_table(tmp_path / "two")["eta_steady_mean"],
        read_table(tmp_path / "one")["eta_steady_mean"],
    )
    assert not (tmp_path / "two" / "points" / first.completed[0]).exists()
    # the figures read the store directly, final networks included
    data = load_results([store / "tiny.csv"])
    assert len(data) == 2 and all(path is not None for path in data.snapshots)
    # a new analysis recomputes the rows from the stored records; a changed scene runs anew
    third = run_sweep(
        tiny_sweep(store=str(store), analysis={"transient": 0.01, "blocks": 2}),
        tmp_path / "three", client=client, progress=False,
    )  # fmt: skip
    assert not third.completed and list(read_table(tmp_path / "three")["samples"]) == [5, 5]
    changed = run_sweep(
        tiny_sweep(store=str(store), grid={"control.stress": [3.0, 31.0]}),
        tmp_path / "four", client=client, progress=False,
    )  # fmt: skip
    assert len(changed.completed) == 1 and len(changed.skipped) == 1
    assert len(read_table(store / "tiny.csv")["point_id"]) == 2  # this sweep's points only
    # another sweep naming the same scene differently (its id's slug) finds it by its hash
    other = run_sweep(
        tiny_sweep(name="other", store=str(store), grid={"seed": [2], "control.stress": [3.0]}),
        tmp_path / "five", client=client, progress=False,
    )  # fmt: skip
    assert not other.completed and other.skipped[0].startswith("seed2_stress3-")
    assert (store / "other.csv").is_file()


def test_a_point_stored_by_another_sweep_meanwhile_is_not_run_again(tmp_path, client, monkeypatch):
    """Two sweeps that share points and a store (the phi and mu sweeps share mu = 1).

    The second sweep starts before the first has stored the shared point: its start-up
    lookup misses it (patched here in the driver process only), and the task, when a
    worker takes it up, finds it in the store by its scene hash and returns the stored
    row under its own id instead of running the point again.
    """
    import workflows.sweep.driver as driver

    store = tmp_path / "store"
    first = run_sweep(
        tiny_sweep(store=str(store), grid={"control.stress": [3.0]}), tmp_path / "one",
        client=client, progress=False,
    )  # fmt: skip
    assert len(first.completed) == 1
    monkeypatch.setattr(driver.sweep_store, "lookup", lambda *args, **kwargs: None)
    other = run_sweep(
        tiny_sweep(name="other", store=str(store), grid={"seed": [2], "control.stress": [3.0]}),
        tmp_path / "two", client=client, progress=False,
    )  # fmt: skip
    assert not other.completed and other.skipped == [f"seed2_stress3-{first.completed[0][-8:]}"]
    folder = tmp_path / "two" / "points" / other.skipped[0]
    assert not (folder / "series.npz").exists()  # not run
    row = read_table(tmp_path / "two")
    assert list(row["point_id"]) == other.skipped
    assert row["eta_steady_mean"][0] == read_table(tmp_path / "one")["eta_steady_mean"][0]
    # and not copied into the store a second time under the other id
    assert not (store / "points" / f"{other.skipped[0]}.json").exists()


def test_implicit_spring_points_report_progress_through_dask(tmp_path, client, capsys):
    # a point with implicit springs runs through the Dask workers with progress events
    # (their clocks are plain floats: tests/test_implicit_springs.py)
    sweep = tiny_sweep(set={"integrator.springs": "implicit"}, grid={"control.stress": [30.0]})
    result = run_sweep(sweep, tmp_path / "sweep", client=client, progress_interval=0.2)
    assert not result.failed, result.errors
    assert "done" in capsys.readouterr().out


def test_sweep_point_is_the_run_of_its_scene(tmp_path, client):
    """A sweep point runs its scene.yaml exactly: the progress reporter adds no steps."""
    out = tmp_path / "sweep"
    result = run_sweep(tiny_sweep(grid={"control.stress": [30.0]}), out, client=client)
    folder = out / "points" / result.completed[0]
    sim = build_simulation(load_scene(folder / "scene.yaml"))
    summary = sim.run(strain=0.02)
    with np.load(folder / "series.npz") as stored:
        np.testing.assert_array_equal(stored["rheology/eta_r"], sim.observers[0].columns()["eta_r"])
        np.testing.assert_array_equal(stored["loops/n_3"], sim.observers[1].as_arrays()["n_3"])
    assert json.loads((folder / "done.json").read_text())["steps"] == summary.steps


def test_failing_point_is_reported_and_the_others_finish(tmp_path, capsys, client):
    """An overlap limit no step can meet makes one point fail (InstabilityError).

    The first run uses the default embedded LocalCluster.
    """
    sweep = tiny_sweep(
        grid={},
        points=[
            {"control.stress": 3.0},
            {"control.stress": 30.0, "run.overlap_limit": 1e-9},
            {"control.stress": 10.0},
        ],
    )
    out = tmp_path / "sweep"
    result = run_sweep(sweep, out, client=None, workers=2, progress_interval=0.5)
    assert len(result.completed) == 2 and len(result.failed) == 1
    failed = result.failed[0]
    assert "InstabilityError" in result.errors[failed] and "overlap" in result.errors[failed]
    folder = out / "points" / failed
    assert (folder / "error.txt").is_file() and not (folder / "done.json").exists()
    table = read_table(out / "results.csv")
    assert list(table["status"]) == ["completed", "failed", "completed"]
    assert "InstabilityError" in table["error"][1]
    assert math.isnan(table["eta_steady_mean"][1])
    printed = capsys.readouterr().out
    assert "FAILED" in printed and "[3/3]" in printed and "overall:" in printed
    # a rerun retries only the failed point
    again = run_sweep(sweep, out, client=client, progress=False)
    assert len(again.skipped) == 2 and again.failed == [failed]


def test_cli_sweep_dry_run_and_errors(tmp_path, capsys):
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(tiny_sweep().model_dump(mode="json")))
    assert main(["sweep", str(path), "--dry-run"]) == 0
    printed = capsys.readouterr().out
    assert "stress3-" in printed and "kn=1000" in printed and "# 2 point(s)" in printed
    path.write_text("name: broken\nanalysis: {transient: -1}\n")
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "transient" in capsys.readouterr().err


# --- figures ------------------------------------------------------------------------------
def test_figures_from_a_stored_table(tmp_path, capsys):
    """Every figure but the snapshots (which need point folders) from a committed table."""
    table = tmp_path / "results.csv"
    shutil.copy(DATA / "sweep_results_small.csv", table)
    assert main(["figures", str(tmp_path), "--out", str(tmp_path / "figures")]) == 0
    names = {p.name for p in (tmp_path / "figures").iterdir()}
    expected = {
        "fig3_flow_curves_phi.png",
        "fig5_edges_phi.png",
        "fig6_n3_n4_phi.png",
        "fig7_flow_curves_mu.png",
        "fig8_n3_n4_mu.png",
        "fig9_collapse.png",
        "figS1_stress_per_loop_order.png",
        "figS2_loops_vs_order.png",
        "figS5_n5_n8_phi.png",
        "figS6_edges_mu.png",
        "figS7_eta_vs_n4.png",
        "fits.json",
    }
    assert expected <= names
    assert "fig4_snapshots.png" not in names
    assert "fig_rigidity_collapse.png" not in names  # the table has no rigidity columns

    def strict(constant):
        raise AssertionError(f"fits.json holds {constant}, which is not JSON")

    text = (tmp_path / "figures" / "fits.json").read_text()
    fits = json.loads(text, parse_constant=strict)["collapse"]
    assert fits["n_3"]["x_j"] > fits["n_3"]["x_max"] and fits["n_3"]["alpha"] > 0
    assert fits["points_fitted"] >= 4
    assert "wrote" in capsys.readouterr().out


def test_a_jammed_point_does_not_stretch_the_collapse_axes(tmp_path, monkeypatch):
    """Fig. 9 leaves a jammed point out, so its viscosity must not set the eta_r axis."""
    from workflows.figures import plots
    from workflows.figures.fits import collapse_measures

    rows = list(csv.DictReader((DATA / "sweep_results_small.csv").open()))
    rows[-1].update(status="jammed", eta_steady_mean="1.2e6")
    with (tmp_path / "results.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    data = load_results([tmp_path])
    flowing = max(float(r["eta_steady_mean"]) for r in rows[:-1])
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    plots.figure_collapse(data, collapse_measures(data), tmp_path / "fig9.png")
    for ax in figures[0].axes[:2]:
        assert ax.get_ylim()[1] == pytest.approx(1.5 * flowing)


def test_fits_that_cannot_be_made_are_null_in_fits_json(tmp_path):
    """A table too small to fit a divergence: fits.json is still JSON, with null entries."""
    from workflows.figures.fits import collapse_measures, write_fits

    lines = (DATA / "sweep_results_small.csv").read_text().splitlines()
    (tmp_path / "results.csv").write_text("\n".join(lines[:4]) + "\n")
    data = load_results([tmp_path])
    measures = collapse_measures(data)
    assert any(isinstance(v, float) and math.isnan(v) for v in json_leaves(measures))
    text = write_fits(data, measures, tmp_path / "fits.json").read_text()
    assert "NaN" not in text and "null" in text
    json.loads(text)


def json_leaves(value):
    if isinstance(value, dict):
        return [leaf for item in value.values() for leaf in json_leaves(item)]
    if isinstance(value, list | tuple):
        return [leaf for item in value for leaf in json_leaves(item)]
    return [value]


def test_snapshot_figure_from_point_folders(tmp_path, client):
    out = tmp_path / "sweep"
    run_sweep(tiny_sweep(), out, client=client, progress=False)
    data = load_results([out])
    assert data.snapshots[0] == out / "points" / data.columns["point_id"][0] / "snapshot.npz"
    path = figure_snapshots(data, tmp_path / "fig4.png")
    assert path is not None and path.stat().st_size > 10_000


def test_point_with_checkpoints_resumes_mid_run(tmp_path, client):
    """A point whose worker died after a checkpoint continues from it, bit-identically."""
    observers = TINY_SCENE["observers"] + [{"type": "checkpoint", "every": 0.008}]
    sweep = tiny_sweep(scene=dict(TINY_SCENE, observers=observers), grid={"control.stress": [30.0]})
    out = tmp_path / "sweep"
    first = run_sweep(sweep, out, client=client, progress=False)
    folder = out / "points" / first.completed[0]
    with np.load(folder / "series.npz") as stored:
        reference = {k: stored[k] for k in stored.files}
    steps = json.loads((folder / "done.json").read_text())["steps"]
    # killed after the periodic checkpoint at strain 0.016, before the end: no marker
    shutil.copy(folder / "checkpoint.prev.npz", folder / "checkpoint.npz")
    (folder / "done.json").unlink()
    (folder / "wall_spent.json").write_text('{"wall_s": 1000.0}')  # the killed segment's
    again = run_sweep(sweep, out, client=client, progress=False)
    assert again.completed == first.completed
    marker = json.loads((folder / "done.json").read_text())
    assert 0 < marker["resumed_from_strain"] < 0.02 - 1e-9
    assert marker["steps"] == steps
    # the cost of the point counts both segments
    assert 1000.0 < marker["wall_s"] < 1000.0 + again.wall_s
    assert again.rows[0]["wall_s"] == marker["wall_s"]
    with np.load(folder / "series.npz") as stored:
        for key in ("rheology/strain", "rheology/eta_r", "loops/n_3", "loops/connected"):
            np.testing.assert_array_equal(stored[key], reference[key])


def test_points_write_the_logs_of_their_scene(tmp_path, client):
    """An mcap observer in the base scene gives every point its own run.mcap."""
    from observers.log_reader import read_run

    observers = TINY_SCENE["observers"] + [{"type": "mcap", "every": 0.01}]
    sweep = tiny_sweep(scene=dict(TINY_SCENE, observers=observers))
    out = tmp_path / "sweep"
    result = run_sweep(sweep, out, client=client, progress=False)
    for point_id in result.completed:
        log = read_run(out / "points" / point_id / "run.mcap")
        assert log.complete and log.n_samples == 2
        assert log.header.scene.name == point_id


def test_point_walltime_truncates_and_averages_what_was_reached(tmp_path, client):
    """A point stopped by its wall-clock limit keeps its samples and says so."""
    sweep = tiny_sweep(
        grid={"control.stress": [30.0]},
        set={"run.strain": 5.0},  # far more than 1.5 s of work
        analysis={"transient": 0.0, "blocks": 2},
    )
    out = tmp_path / "sweep"
    result = run_sweep(sweep, out, client=client, progress=False, point_walltime=1.5)
    assert len(result.completed) == 1 and not result.failed
    row = result.rows[0]
    assert row["truncated"] == 1 and 0 < row["strain_reached"] < 5.0
    assert row["samples"] >= 1 and np.isfinite(row["eta_r_mean"])
    marker = json.loads((out / "points" / result.completed[0] / "done.json").read_text())
    assert marker["truncated"] and marker["walltime"] == 1.5
    # the same limit: finished; no limit would run it again (not run here: it is long)
    again = run_sweep(sweep, out, client=client, progress=False, point_walltime=1.5)
    assert again.skipped == result.completed
    assert read_table(out)["truncated"][0] == 1


# --- the divergence fit of Fig. 9 ------------------------------------------------------------
def synthetic_divergence(alpha, x_j=150.0, noise_dex=0.02, seed=0):
    """eta = 3 (x_J - x)^-alpha at 12 points below x_J, with log-normal noise of noise_dex."""
    rng = np.random.default_rng(seed)
    x = np.linspace(20.0, 135.0, 12)
    eta = 3.0 * (x_j - x) ** (-alpha) * 10 ** (noise_dex * rng.standard_normal(x.size))
    return x, eta * 1e4, np.full(x.size, 1e-9)


def test_divergence_fit_recovers_the_exponent_and_the_divergence():
    x, eta, err = synthetic_divergence(alpha=2.0)
    fit = fit_divergence(x, eta, err)
    assert fit is not None and fit.converged
    # the generating values lie within 3 standard errors (errors from the 0.02-dex noise)
    assert abs(fit.alpha - 2.0) < 3 * fit.alpha_err and fit.alpha_err < 0.5
    assert abs(fit.x_j - 150.0) < 3 * fit.x_j_err and fit.x_j_err < 10.0
    assert fit.rms_dex < 0.03
    fixed = fit_divergence(x, eta, err, alpha=2.0)
    assert fixed is not None and fixed.alpha == 2.0 and fixed.alpha_err == 0.0
    assert abs(fixed.x_j - 150.0) < 3 * fixed.x_j_err and fixed.x_j_err < fit.x_j_err


def test_divergence_fit_flags_data_without_a_finite_divergence():
    """An exponential has no x_J: the fit runs to the exponent bound and says so."""
    x = np.linspace(0.0, 6.0, 12)
    fit = fit_divergence(x, 50.0 * np.exp(0.8 * x))
    assert fit is not None and not fit.converged
    assert fit.alpha > 0.99 * ALPHA_MAX


def test_the_slurm_example_of_the_sweeps_guide_builds_its_workers_job_script():
    """The dask-jobqueue example of the sweeps guide, as far as it runs without SLURM."""
    dask_jobqueue = pytest.importorskip("dask_jobqueue")
    guide = (Path(__file__).resolve().parent.parent / "docs" / "guide" / "sweeps.md").read_text()
    example = " ".join(guide.split("cluster = SLURMCluster(", 1)[1].split(")", 1)[0].split())
    assert example == (  # the page shows what this test builds
        'queue="normal", cores=1, processes=1, memory="2GB", walltime="04:00:00", '
        'job_script_prologue=["export NUMBA_CACHE_DIR=$TMPDIR/numba-cache"]'
    )
    cluster = dask_jobqueue.SLURMCluster(
        queue="normal", cores=1, processes=1, memory="2GB", walltime="04:00:00",
        job_script_prologue=["export NUMBA_CACHE_DIR=$TMPDIR/numba-cache"],
        scheduler_options={"dashboard_address": None},
    )  # fmt: skip
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    assert "#SBATCH -p normal" in script and "#SBATCH -t 04:00:00" in script
    assert "export NUMBA_CACHE_DIR=$TMPDIR/numba-cache" in script
    assert "distributed.cli.dask_worker" in script and "--nthreads 1" in script


def test_a_recomputed_point_keeps_its_row_and_wall_time(tmp_path):
    """Dask recomputes a task whose result was lost with its worker: the stored row returns."""
    from workflows.sweep.worker import PointTask, run_point

    point = expand(tiny_sweep(grid={"control.stress": [30.0]}))[0]
    folder = tmp_path / point.id
    task = PointTask(point.id, point.label, str(folder), point.scene.model_dump(mode="json"),
                     0.004, 2, values={**point.values, **point.derived})  # fmt: skip
    first = run_point(task)
    marker = (folder / "done.json").read_text()
    again = run_point(task)
    assert again["status"] == "completed" and again["wall_s"] == first["wall_s"]
    assert again["row"]["eta_steady_mean"] == first["row"]["eta_steady_mean"]
    assert (folder / "done.json").read_text() == marker


def test_progress_lines_name_the_steady_viscosity(tmp_path, client):
    import io

    stream = io.StringIO()
    run_sweep(tiny_sweep(grid={"control.stress": [30.0]}), tmp_path / "sweep", client=client,
              stream=stream)  # fmt: skip
    done = [line for line in stream.getvalue().splitlines() if "] done" in line]
    assert len(done) == 1 and " eta_steady " in done[0] and " eta_r " not in done[0]


def test_ctrl_c_cancels_the_points_on_an_external_scheduler(tmp_path, cluster, monkeypatch):
    """KeyboardInterrupt in the client: queued points are cancelled, running ones stop."""
    import distributed

    sweep = tiny_sweep(grid={"control.stress": [3.0, 10.0, 30.0]}, set={"run.strain": 3.0})
    out = tmp_path / "sweep"
    real_wait = distributed.wait

    def interrupted_wait(*args, **kwargs):
        if any((folder / "rheology.csv").exists() for folder in (out / "points").iterdir()):
            raise KeyboardInterrupt
        return real_wait(*args, **kwargs)

    monkeypatch.setattr(distributed, "wait", interrupted_wait)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, out, client=cluster.scheduler_address, progress_interval=0.2,
                  progress=False)  # fmt: skip
    started = [f for f in (out / "points").iterdir() if (f / "rheology.csv").exists()]
    deadline = time.monotonic() + 60
    while cluster.scheduler.tasks and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not cluster.scheduler.tasks  # nothing queued or running is left on the scheduler
    assert started
    for folder in started:  # the running points stop within seconds, with a checkpoint
        while time.monotonic() < deadline:
            final = folder / "checkpoint.npz"
            if final.exists() and read_checkpoint(final).header["status"] != "running":
                break
            time.sleep(0.2)
        checkpoint = read_checkpoint(folder)
        assert checkpoint.header["status"] == "interrupted" and checkpoint.strain < 3.0
        assert not (folder / "done.json").exists()


def test_sigterm_stops_a_sweep_like_ctrl_c_with_exit_143(tmp_path, cluster, monkeypatch, capsys):
    """A batch system's SIGTERM to ``loopdem sweep``: the points are cancelled, exit 143."""
    import os
    import signal

    import distributed

    from workflows.cli import main

    path = tmp_path / "sweep.yaml"
    sweep = tiny_sweep(grid={"control.stress": [3.0, 10.0]}, set={"run.strain": 3.0})
    path.write_text(yaml.safe_dump(sweep.model_dump(mode="json")))
    out = tmp_path / "sweep"
    real_wait = distributed.wait

    def terminated_wait(*args, **kwargs):
        if any((folder / "rheology.csv").exists() for folder in (out / "points").iterdir()):
            os.kill(os.getpid(), signal.SIGTERM)  # the handler raises here
        return real_wait(*args, **kwargs)

    monkeypatch.setattr(distributed, "wait", terminated_wait)
    before = signal.getsignal(signal.SIGTERM)
    code = main(["sweep", str(path), "--out", str(out), "--scheduler",
                 cluster.scheduler_address, "--no-progress"])  # fmt: skip
    assert code == 143
    assert "sweep terminated (SIGTERM)" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) is before  # the handler is the command's only
    assert not any((folder / "done.json").exists() for folder in (out / "points").iterdir())
    deadline = time.monotonic() + 60
    while cluster.scheduler.tasks and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not cluster.scheduler.tasks  # nothing queued or running is left


def test_local_workers_share_out_the_solver_threads(monkeypatch):
    # PARDISO threads from N = 8000 on: two workers on this machine's cores must not
    # each take all of them; a user's MKL_NUM_THREADS wins
    import os

    from workflows.sweep.driver import _connect, solver_thread_environment

    monkeypatch.delenv("MKL_NUM_THREADS", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 8)
    assert solver_thread_environment(2) == {"MKL_NUM_THREADS": "4"}
    assert solver_thread_environment(16) == {"MKL_NUM_THREADS": "1"}
    monkeypatch.setenv("MKL_NUM_THREADS", "3")
    assert solver_thread_environment(2) == {"MKL_NUM_THREADS": "3"}
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.delenv("MKL_NUM_THREADS")
    client, cluster = _connect(None, 2, None)
    try:
        seen = client.run(lambda: os.environ.get("MKL_NUM_THREADS"))
    finally:
        client.close()
        cluster.close()
    assert sorted(seen.values()) == ["1", "1"]


def test_a_point_stopped_in_another_clone_continues_from_the_store(tmp_path, client):
    """An unfinished point's checkpoint in the store (in-progress/) is continued, not rerun.

    A finished run's previous checkpoint (strain 0.018 of 0.02, checkpoints every 0.006)
    stands for the checkpoint a stopped sweep left in the store; a fresh run folder
    continues from it
    and gives the row of the uninterrupted run (resume is bit-identical).
    """
    from workflows.sweep import store as sweep_store

    checkpoints = {"strain": 0.02, "checkpoints": {"strain_fraction": 0.3}}  # 0.006, ...
    scene = {**TINY_SCENE, "run": checkpoints}
    sweep = tiny_sweep(scene=scene, grid={"control.stress": [3.0]})
    whole = run_sweep(sweep, tmp_path / "whole", client=client, progress=False)
    (point_id,) = whole.completed
    folder = tmp_path / "whole" / "points" / point_id
    store = tmp_path / "store"
    assert sweep_store.save_progress(store, point_id, folder)
    assert not sweep_store.save_progress(store, point_id, folder)  # not further along
    progress = store / "in-progress" / f"{point_id}.checkpoint.npz"
    # the run's checkpoint before its end (strain 0.018) stands for a stopped point's
    (folder / "checkpoint.prev.npz").replace(progress)
    digest = checkpoint_hash(expand(sweep)[0].scene)
    assert sweep_store.progress_checkpoint(store, point_id, digest) == progress
    assert sweep_store.progress_checkpoint(store, point_id, "another scene") is None
    stored = tiny_sweep(scene=scene, grid={"control.stress": [3.0]}, store=str(store))
    again = run_sweep(stored, tmp_path / "clone", client=client, progress=False)
    assert again.completed == [point_id]
    done = json.loads((tmp_path / "clone" / "points" / point_id / "done.json").read_text())
    assert done["resumed_from_strain"] == pytest.approx(0.018)
    keys = [k for k in whole.rows[0] if k.endswith(("_mean", "_err"))]
    assert {k: again.rows[0][k] for k in keys} == {k: whole.rows[0][k] for k in keys}
    assert not progress.exists()  # finished: stored, the in-progress copy dropped
    assert (store / "points" / f"{point_id}.json").is_file()
    assert not (store / "points" / f"{point_id}.checkpoint.npz").exists()  # it completed


def test_an_undecided_point_keeps_its_last_checkpoint_with_its_row(tmp_path, client):
    # an undecided (creeping) point has its result: the store keeps its row and records,
    # and its checkpoint not as one to continue (a clone would rerun nothing) but beside
    # the row, where it can be continued past the budget or judged again
    run = {"strain": 0.02, "jam_test": "standstill", "budget_steps": 20}
    scene = {**TINY_SCENE, "run": run}
    stored = tiny_sweep(scene=scene, grid={"control.stress": [3.0]}, store=str(tmp_path / "s"))
    result = run_sweep(stored, tmp_path / "out", client=client, progress=False)
    (row,) = result.rows
    assert row["status"] == "undecided (creeping)"
    assert (tmp_path / "s" / "points" / f"{row['point_id']}.json").is_file()
    assert not list((tmp_path / "s").glob("in-progress/*.npz"))
    kept = read_checkpoint(tmp_path / "s" / "points" / f"{row['point_id']}.checkpoint.npz")
    last = read_checkpoint(tmp_path / "out" / "points" / row["point_id"])
    assert kept.step == last.step and kept.step > 0
