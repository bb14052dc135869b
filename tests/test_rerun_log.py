"""rerun recordings: entities, frames, loop polygons, blueprint, replay from MCAP, geometry."""

from __future__ import annotations

import socket

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
import yaml
from rerun.chunk import RrdReader
from test_mcap_log import TINY_SCENE, tiny_scene

from framework.build import build_simulation
from framework.cli import main
from framework.io import CONTACT_DTYPE, cycle_dtype, read_run
from observers.rerun_log import (
    RerunLog,
    contact_segments,
    loop_order_colours,
    loop_polygons,
    replay,
    size_class_colours,
    triangulate,
)

ORDERS = range(3, 9)
EXPECTED_ENTITIES = {
    "/sim/box",
    "/sim/particles",
    "/sim/contacts/frictional",
    "/sim/contacts/other",
    "/loops/box",
    "/loops/network",
    "/loops/legend",
    "/plots/eta_r",
    "/plots/Z_mu",
    "/plots/loops",
} | {f"/loops/order_{order}" for order in ORDERS}


def recording_rows(path):
    """``{(entity, sample or None for static): {column: value}}`` of a recording.

    Row ids are left out; the strain timeline is kept as integer nanoseconds.
    """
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
            columns[name] = column.to_pylist()
        for k in range(chunk.num_rows):
            row = {name: values[k] for name, values in columns.items()}
            key = (chunk.entity_path, row.pop("sample", None))
            rows.setdefault(key, {}).update(row)
    return rows


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory):
    """The tiny scene run with Loops, McapLog and RerunLog (all every 0.02 strain)."""
    out = tmp_path_factory.mktemp("recorded")
    scene = tiny_scene()
    sim = build_simulation(scene, out)
    sim.run(strain=scene.run.strain)
    return out, read_run(out / "run.mcap"), recording_rows(out / "run.rrd")


def test_recording_entities_frames_and_timelines(recorded_run):
    out, run, rows = recorded_run
    reader = RrdReader(str(out / "run.rrd"))
    (recording,) = reader.recordings()
    assert recording.application_id == "loopdem" and recording.recording_id == "loopdem-tiny"
    assert {entity for entity, _ in rows} == EXPECTED_ENTITIES
    frames = sorted(
        sample for entity, sample in rows if entity == "/sim/particles" and sample is not None
    )
    assert frames == list(range(run.n_samples)) == [0, 1, 2]
    for k in frames:
        row = rows[("/sim/particles", k)]
        assert row["strain"] == round(run.strain[k] * 1e9)  # duration timeline, 1 s = strain 1
        np.testing.assert_array_equal(
            row["Points2D:positions"], run.particles[k]["position"].astype(np.float32)
        )
    timelines = {name for chunk in reader.stream().to_chunks() for name in chunk.timeline_names}
    assert timelines == {"sample", "strain"}  # no wall-clock log_time
    static = rows[("/sim/particles", None)]
    np.testing.assert_allclose(static["Points2D:radii"], run.particles[0]["radius"])


def test_polygons_per_frame_equal_the_loop_count(recorded_run):
    _, run, rows = recorded_run
    total = 0
    for k in range(run.n_samples):
        for order in ORDERS:
            row = rows[(f"/loops/order_{order}", k)]
            triangles = row["Mesh3D:triangle_indices"]
            assert len(triangles) % (order - 2) == 0
            polygons = len(triangles) // (order - 2)
            assert polygons == run.loops[f"count_{order}"][k]
            assert polygons == np.count_nonzero(run.cycles[k]["order"] == order)
            assert len(row["Mesh3D:vertex_positions"]) == polygons * order
            total += polygons
    assert total > 0  # the tiny scene forms loops
    legend = rows[("/loops/legend", None)]
    assert legend["Boxes3D:labels"] == [f"l = {order}" for order in ORDERS]
    colours = loop_order_colours(np.arange(3, 9))
    for order, colour in zip(ORDERS, colours, strict=True):
        albedo = rows[(f"/loops/order_{order}", None)]["Mesh3D:albedo_factor"]
        assert albedo == [int.from_bytes(bytes(colour), "big")]


def test_contacts_split_by_state(recorded_run):
    _, run, rows = recorded_run
    for k in range(run.n_samples):
        contacts = run.contacts[k]
        frictional = rows[("/sim/contacts/frictional", k)]["LineStrips2D:strips"]
        other = rows[("/sim/contacts/other", k)]["LineStrips2D:strips"]
        n_frictional = np.count_nonzero(contacts["frictional"])
        assert n_frictional <= len(frictional) <= 2 * n_frictional  # halves at the boundary
        assert len(contacts) - n_frictional <= len(other)
        eta = rows[("/plots/eta_r", k)]["Scalars:scalars"]
        assert eta == [run.rheology["eta_r"][k]]
        assert rows[("/plots/loops", k)]["Scalars:scalars"] == [
            run.loops[f"n_{order}"][k] for order in ORDERS
        ]


def test_default_blueprint_is_in_the_recording(recorded_run):
    out, _, _ = recorded_run
    reader = RrdReader(str(out / "run.rrd"))
    (blueprint,) = reader.blueprints()
    views = set()
    timeline = None
    for chunk in reader.stream(store=blueprint).to_chunks():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if "ViewBlueprint:class_identifier" in names:
            (kind,) = batch.column("ViewBlueprint:class_identifier").to_pylist()[0]
            (origin,) = batch.column("ViewBlueprint:space_origin").to_pylist()[0]
            views.add((kind, origin))
        if "TimePanelBlueprint:timeline" in names:
            (timeline,) = batch.column("TimePanelBlueprint:timeline").to_pylist()[0]
    assert views == {
        ("2D", "/sim"),
        ("3D", "/loops"),
        ("TimeSeries", "/plots/eta_r"),
        ("TimeSeries", "/plots/Z_mu"),
        ("TimeSeries", "/plots/loops"),
    }
    assert timeline == "strain"


def test_replay_from_mcap_gives_the_same_recording(recorded_run, tmp_path):
    out, _, live = recorded_run
    written = replay(out / "run.mcap", tmp_path / "replayed.rrd")
    assert written == tmp_path / "replayed.rrd"
    assert recording_rows(written) == live
    assert main(["replay", str(out / "run.mcap"), "-o", str(tmp_path / "cli.rrd")]) == 0
    assert recording_rows(tmp_path / "cli.rrd") == live
    assert main(["replay", str(out / "run.mcap"), "-o", str(tmp_path / "cli.rrd")]) == 2
    assert main(["replay", str(out / "run.mcap")]) == 2  # run.rrd is there already
    assert main(["replay", str(tmp_path / "missing.mcap")]) == 2


def test_samples_without_loops_clear_the_loop_view(tmp_path):
    observers = [{"type": "loops", "every": 0.04}, {"type": "rerun", "every": 0.02}]
    sim = build_simulation(tiny_scene(observers=observers), tmp_path)
    sim.run(strain=0.06)
    rows = recording_rows(tmp_path / "run.rrd")
    assert ("/loops/order_3", 0) not in rows  # nothing drawn before the first loops
    assert "Mesh3D:triangle_indices" in rows[("/loops/order_3", 1)]
    assert rows[("/loops/order_3", 2)] == {"strain": 60_000_000, "Clear:is_recursive": [False]}
    assert "Clear:is_recursive" in rows[("/loops/network", 2)]


def test_replay_of_a_recovered_file(recorded_run, tmp_path):
    out, run, live = recorded_run
    data = (out / "run.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    for size in np.linspace(0, len(data), 50).astype(int):  # a cut that keeps some samples
        cut.write_bytes(data[:size])
        partial = read_run(cut)
        if 0 < partial.n_samples < run.n_samples:
            break
    assert partial.recovered and 0 < partial.n_samples < run.n_samples
    rows = recording_rows(replay(cut))
    for (entity, sample), row in rows.items():
        assert sample is None or sample < partial.n_samples
        assert row == live[(entity, sample)]


def test_live_streaming_to_a_viewer_port(tmp_path):
    with socket.socket() as probe:  # a free local port for the stand-in viewer
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    server = rr.RecordingStream("test-viewer")
    url = server.serve_grpc(grpc_port=port)
    scene = tmp_path / "s.yaml"
    data = {**TINY_SCENE, "run": {"strain": 0.02}}
    data["observers"] = TINY_SCENE["observers"][:1] + [{"type": "rerun", "every": 0.02, "url": url}]
    scene.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    assert main(["run", str(scene), "--out", str(out), "--no-progress", "--live"]) == 0
    assert not (out / "run.rrd").exists()
    assert "live: true" in (out / "scene.resolved.yaml").read_text()
    server.disconnect()


def test_second_run_writes_a_second_recording(tmp_path):
    sim = build_simulation(tiny_scene(observers=[{"type": "rerun", "every": 0.01}]), tmp_path)
    sim.run(strain=0.01)
    sim.run(strain=0.01)
    first, second = recording_rows(tmp_path / "run.rrd"), recording_rows(tmp_path / "run.run2.rrd")
    assert ("/sim/particles", 0) in first and ("/sim/particles", 1) in second
    assert RerunLog().priority == 10


def test_resumed_run_continues_the_recording_count(tmp_path):
    """A checkpoint carries the count: a resumed run writes the next file, not run.rrd again."""
    sim = build_simulation(tiny_scene(observers=[{"type": "rerun", "every": 0.01}]), tmp_path)
    (recorder,) = [o for o in sim.observers if isinstance(o, RerunLog)]
    recorder.load_state_dict({"runs": 2})
    sim.run(strain=0.01)
    assert recorder.path == tmp_path / "run.run3.rrd" and recorder.path.is_file()
    assert not (tmp_path / "run.rrd").exists()
    assert recorder.state_dict() == {"runs": 3}


# --- geometry -------------------------------------------------------------------------
def polygon_area(corners):
    x, y = corners[..., 0], corners[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1)


def triangle_areas(corners, triangles):
    a, b, c = (corners[np.arange(len(corners))[:, None], triangles[..., t]] for t in range(3))
    return 0.5 * ((b - a)[..., 0] * (c - a)[..., 1] - (b - a)[..., 1] * (c - a)[..., 0])


@pytest.mark.parametrize("order", [3, 4, 6, 8])
def test_triangulation_covers_star_shaped_polygons(rng, order):
    # one corner per sector of 2 pi / order: consecutive angles less than pi apart, so the
    # origin sees every side (star-shaped, simple); random radii make most non-convex
    angles = (np.arange(order) + rng.uniform(0.1, 0.9, (200, order))) * 2 * np.pi / order
    radii = rng.uniform(0.2, 1.0, (200, order))
    corners = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=2)
    for polygons in (corners, corners[:, ::-1]):  # either orientation
        triangles = triangulate(polygons)
        assert triangles.shape == (200, order - 2, 3)
        areas = triangle_areas(polygons, triangles)
        assert (areas > -1e-12).all()  # every triangle counter-clockwise
        np.testing.assert_allclose(areas.sum(axis=1), np.abs(polygon_area(polygons)), rtol=1e-9)


def test_triangulation_of_an_l_shape_and_a_degenerate_polygon():
    ell = np.array([[[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]], dtype=float)
    areas = triangle_areas(ell, triangulate(ell))
    assert (areas > 0).all() and areas.sum() == pytest.approx(3.0)
    line = np.array([[[0, 0], [1, 0], [2, 0], [3, 0]]], dtype=float)
    assert triangulate(line).shape == (1, 2, 3)  # terminates, zero area


def contacts_of(pairs, separations):
    rows = np.zeros(len(pairs), dtype=CONTACT_DTYPE)
    rows["i"], rows["j"] = np.array(pairs).T
    rows["separation"] = separations
    return rows


def test_contact_across_the_boundary_is_two_halves():
    box = (10.0, 10.0, 3.0)
    # 0-1 inside the box; 2-3 across the top: 3's image above is shifted by the offset 3
    positions = np.array([[5.0, 5.0], [6.5, 5.0], [2.0, 9.5], [8.5, 0.5]])
    contacts = contacts_of([(0, 1), (2, 3)], [[1.5, 0.0], [-0.5, 1.0]])
    segments, contact = contact_segments(positions, contacts, box)
    assert contact.tolist() == [0, 1, 1]
    np.testing.assert_allclose(segments[0], [[5.0, 5.0], [6.5, 5.0]])
    np.testing.assert_allclose(segments[1], [[2.0, 9.5], [1.75, 10.0]])
    np.testing.assert_allclose(segments[2], [[8.5, 0.5], [8.75, 0.0]])


def test_loop_polygon_across_the_boundary_is_unwrapped_whole():
    box = (10.0, 10.0, 0.0)
    positions = np.array([[9.5, 9.5], [0.5, 9.5], [0.5, 0.5], [9.5, 0.5]])
    cycles = np.zeros(1, dtype=cycle_dtype(8))
    cycles["order"], cycles["nodes"] = 4, -1
    cycles["nodes"][0, :4] = [0, 1, 2, 3]
    (square,) = loop_polygons(positions, cycles, box)[4]
    sides = np.diff(np.vstack([square, square[:1]]), axis=0)
    np.testing.assert_allclose(np.hypot(*sides.T), 1.0)
    centroid = square.mean(axis=0)
    assert (0 <= centroid).all() and (centroid < 10).all()


def test_colours():
    colours = loop_order_colours(np.arange(3, 9))
    assert colours.shape == (6, 4) and colours.dtype == np.uint8
    assert colours[0, 2] > colours[0, 1] and colours[-1, 0] > 200 and colours[-1, 1] > 200
    by_size = size_class_colours(np.array([1.0, 1.4, 1.0, 1.4]))
    assert (by_size[0] == by_size[2]).all() and not (by_size[0] == by_size[1]).all()
