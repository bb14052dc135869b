"""The rigidity observer in a run: its records, the MCAP channels, the sweep row, the figure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import TINY_SCENE

from analysis.rigidity import contact_network, rigid_clusters
from framework.config import parse_scene
from framework.errors import ConfigError
from observers.log_format import RIGIDITY_LABEL_DTYPE
from observers.log_reader import read_run
from workflows.build import build_simulation
from workflows.figures.plots import draw_figures
from workflows.sweep.table import RIGIDITY_KEYS, point_row, read_table, write_table
from workflows.sweep.worker import _series

DATA = Path(__file__).parent / "data"

#: The tiny dense frictional scene of tests/test_mcap_log.py (80 disks at phi = 0.82
#: under sigma~ = 10): rigid clusters form in a few hundredths of strain.
SCENE = {
    **TINY_SCENE,
    "name": "tiny_rigid",
    "observers": [
        {"type": "rheology", "every": 0.01},
        {"type": "loops", "every": 0.02},
        {"type": "rigidity", "every": 0.02, "model": "bodies"},
        {"type": "rigidity", "every": 0.02},
        {"type": "mcap", "every": 0.02},
    ],
}


@pytest.fixture(scope="module")
def rigid_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rigid")
    scene = parse_scene(SCENE)
    sim = build_simulation(scene, out)
    sim.run(strain=scene.run.strain)
    return sim, scene, read_run(out / "run.mcap")


def test_records_are_the_decomposition_of_the_logged_frictional_network(rigid_run):
    sim, _, run = rigid_run
    bodies, disks = [o for o in sim.observers if o.name == "rigidity"]
    assert len(disks.records) == run.n_samples == 3
    for k, record in enumerate(disks.records):
        rows = run.contacts[k]
        selected, sticking = contact_network(rows["frictional"], rows["sliding"])
        edges = np.column_stack([rows["i"][selected], rows["j"][selected]])
        again = rigid_clusters(80, edges, sticking)
        assert record["strain"] == pytest.approx(run.strain[k], abs=1e-12)
        for key, value in again.record().items():
            assert record[key] == value
        # the network is the loops' one: its frictional coordination number
        assert 2 * len(edges) / 80 == pytest.approx(run.loops["z_mu"][k], abs=1e-12)
        # Henkes's bodies hold no more free rotation than the disks: never fewer
        # independent constraints, never more floppy modes
        assert bodies.records[k]["rigid_independent"] >= record["rigid_independent"]
    # the dense frictional state did hold rigid clusters
    assert max(r["rigid_clusters"] for r in disks.records) > 0


def test_mcap_carries_the_statistics_and_labels_of_the_last_rigidity_observer(rigid_run):
    sim, _, run = rigid_run
    disks = [o for o in sim.observers if o.name == "rigidity"][-1]
    assert len(run.rigidity_labels) == run.n_samples
    for k, record in enumerate(disks.records):
        labels = run.rigidity_labels[k]
        assert labels is not None and labels.dtype == RIGIDITY_LABEL_DTYPE and len(labels) == 80
        for key in ("rigid_clusters", "rigid_largest_fraction", "rigid_fraction", "floppy_modes"):
            assert run.rigidity[key][k] == record[key]
        sizes = np.bincount(labels["cluster"][labels["cluster"] >= 0])
        if record["rigid_clusters"]:
            # label 0 is the largest cluster; a hinge particle carries it once
            assert sizes[0] <= record["rigid_largest_fraction"] * 80 + 1e-9
        sample = run.sample(k)
        assert sample.rigidity is not None and sample.rigidity_labels is not None
    # the loop channels are untouched
    assert all(c is not None for c in run.cycles)


def test_rigidity_observer_options_are_validated():
    bad = {**SCENE, "observers": [{"type": "rigidity", "model": "springs"}]}
    with pytest.raises(ConfigError, match=r"observers\.0\.model: "):
        parse_scene(bad)
    bad = {**SCENE, "observers": [{"type": "rigidity", "min_size": 1}]}
    with pytest.raises(ConfigError, match="min_size"):
        parse_scene(bad)


def test_sweep_row_gains_the_rigidity_columns_only_with_the_observer(rigid_run):
    sim, scene, _ = rigid_run
    series = _series(sim)
    row = point_row(series, scene, transient=0.0, blocks=2)
    disks = sim.observers[[o.name for o in sim.observers].index("rigidity")]
    values = disks.as_arrays()
    for key in RIGIDITY_KEYS:
        assert row[f"{key}_mean"] == pytest.approx(values[key].mean())
        assert f"{key}_err" in row
    without = {k: v for k, v in series.items() if not k.startswith("rigidity/")}
    plain = point_row(without, scene, transient=0.0, blocks=2)
    assert not any(key.startswith("rigid") for key in plain)


def test_figures_draw_eta_against_the_largest_cluster_with_the_collapse_measures(tmp_path):
    # a synthetic largest-cluster fraction that follows eta = A (x_J - x)^(-alpha)
    # exactly on the stored points: the same fit must find x_J and alpha again
    table = read_table(DATA / "sweep_results_small.csv")
    eta = table["eta_steady_mean"]
    x_j, alpha, prefactor = 0.9, 1.5, 5.0
    fraction = x_j - (eta / prefactor) ** (-1.0 / alpha)
    rows = [
        {
            key: (values[k] if values.dtype != object else str(values[k]))
            for key, values in table.items()
        }
        | {"rigid_largest_fraction_mean": fraction[k], "rigid_largest_fraction_err": 1e-4}
        for k in range(len(eta))
    ]
    write_table(rows, tmp_path)
    written = {p.name for p in draw_figures(tmp_path, out_dir=tmp_path / "figures")}
    assert "fig_rigidity_collapse.png" in written
    fits = json.loads((tmp_path / "figures" / "fits.json").read_text())["collapse"]
    entry = fits["rigid_largest_fraction"]
    assert entry["x_j"] == pytest.approx(x_j, abs=1e-3)
    assert entry["alpha"] == pytest.approx(alpha, rel=1e-2)
    assert entry["rms_dex"] < 1e-3
    # without the columns the figure is not drawn: test_sweep's
    # test_figures_from_a_stored_table draws the same table without them


def test_rerun_draws_the_cluster_bonds_coloured_by_cluster(rigid_run, tmp_path):
    from helpers import frame_rows, recording_rows

    from observers.drawing import (
        cluster_bonds,
        contact_segments,
        plane_vertices,
        rigid_cluster_colours,
        segment_quads,
    )
    from observers.rerun_log import CLUSTER_RADIUS, LOOP_PLANE
    from workflows.replay import replay

    _, _, run = rigid_run
    rows = frame_rows(
        recording_rows(replay(run.path, tmp_path / "replay.rrd")), "/loops/rigid_clusters"
    )
    drawn = 0
    for k in range(run.n_samples):
        labels = run.rigidity_labels[k]["cluster"].astype(np.int64)
        inside = run.contacts[k][cluster_bonds(run.contacts[k], labels)]
        segments, contact = contact_segments(
            run.particles[k]["position"], inside, run.sample(k).box
        )
        row = rows[k]
        # one quad (4 vertices) per bond segment, in the clusters' plane of the loop view
        quads = plane_vertices(segment_quads(segments, CLUSTER_RADIUS), LOOP_PLANE["clusters"])
        np.testing.assert_allclose(
            np.array(row["Mesh3D:vertex_positions"]).reshape(-1, 3), quads.reshape(-1, 3),
            rtol=1e-6, atol=1e-5,
        )  # fmt: skip
        expected = np.repeat(rigid_cluster_colours(labels[inside["i"][contact]]), 4, axis=0)
        assert row["Mesh3D:vertex_colors"] == [int.from_bytes(bytes(c), "big") for c in expected]
        # every bond drawn joins two particles of one cluster of the logged labels
        assert (labels[inside["i"]] == labels[inside["j"]]).all()
        drawn += len(segments)
    assert drawn > 0


def test_records_survive_a_checkpoint(rigid_run):
    """What a checkpoint keeps of the observer (JSON) restores the same records."""
    import json

    from observers.rigidity import Rigidity

    observer = next(o for o in rigid_run[0].observers if isinstance(o, Rigidity))
    restored = Rigidity(every=observer.every)
    restored.load_state_dict(json.loads(json.dumps(observer.state_dict())))
    assert restored.records == observer.records and len(restored.records) > 0
