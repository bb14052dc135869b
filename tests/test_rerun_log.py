"""rerun recordings: entities, frames, scalars at their rate, loop polygons, blueprint, replay.

What the viewer makes of a recording is tested in tests/test_rerun_viewer.py.
"""

from __future__ import annotations

import socket

import numpy as np
import pytest
import rerun as rr
import yaml
from helpers import TINY_SCENE, frame_rows, recording_rows, scalar_rows, tiny_scene
from rerun.chunk import RrdReader

from observers.drawing import loop_order_colours, readable_on_dark
from observers.log_reader import read_run
from observers.rerun_log import (
    FRAMES_PER_SECOND,
    LOOP_PLANE,
    STRAIN_TIMELINE,
    RerunLog,
    ViewFrame,
    strain_ticks,
)
from workflows.build import build_simulation
from workflows.cli import main
from workflows.replay import replay

ORDERS = range(3, 9)
EXPECTED_ENTITIES = {
    "/sim",
    "/sim/box",
    "/sim/particles",
    "/sim/contacts/frictional",
    "/sim/contacts/other",
    "/sim/legend",
    "/sim/legend/labels",
    "/loops/camera",
    "/loops/camera/legend_labels",
    "/loops/box",
    "/loops/network",
    "/loops/legend",
    "/plots/eta_r",
    "/plots/Z",
    "/plots/loops",
} | {f"/loops/order_{order}" for order in ORDERS}


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory):
    """The tiny scene run with Loops, McapLog and RerunLog (frames every 0.02, scalars 0.01)."""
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
    assert {key[0] for key in rows} == EXPECTED_ENTITIES
    frames = frame_rows(rows, "/sim/particles")
    assert sorted(frames) == list(range(run.n_samples)) == [0, 1, 2]
    for k, row in frames.items():
        np.testing.assert_array_equal(
            row["Points2D:positions"], run.particles[k]["position"].astype(np.float32)
        )
    strains = sorted(key[2] for key in rows if key[0] == "/sim/particles" and key[1] is not None)
    assert strains == [strain_ticks(s) for s in run.strain] == [20, 40, 60]  # 1 tick = 1e-3
    timelines = {name for chunk in reader.stream().to_chunks() for name in chunk.timeline_names}
    assert timelines == {"sample", STRAIN_TIMELINE}  # no wall-clock log_time, no duration
    static = rows[("/sim/particles", None, None)]
    np.testing.assert_allclose(static["Points2D:radii"], run.particles[0]["radius"])
    # contacts are drawn over the disks, the box over both (the draw orders)
    order = {
        entity: rows[(entity, None, None)][f"{kind}:draw_order"]
        for entity, kind in (
            ("/sim/particles", "Points2D"),
            ("/sim/contacts/other", "LineStrips2D"),
            ("/sim/contacts/frictional", "LineStrips2D"),
            ("/sim/box", "LineStrips2D"),
        )
    }
    assert list(order) == sorted(order, key=lambda entity: order[entity])


def test_scalars_are_plotted_at_the_scalar_rate(recorded_run):
    """The plots hold every /rheology/fine record of the MCAP log (0.01 strain), not the frames."""
    _, run, rows = recorded_run
    fine = run.fine
    assert len(fine["strain"]) == 6
    eta = scalar_rows(rows, "/plots/eta_r")
    coordination = scalar_rows(rows, "/plots/Z")
    assert sorted(eta) == [0] + [strain_ticks(s) for s in fine["strain"]]
    assert eta[0] == ["nan"] and coordination[0] == ["nan", "nan"]  # the origin of the axis
    for k, strain in enumerate(fine["strain"]):
        assert eta[strain_ticks(strain)] == [fine["eta_r"][k]]
        assert coordination[strain_ticks(strain)] == [fine["Z"][k], fine["Z_mu"][k]]
    names = rows[("/plots/Z", None, None)]["SeriesLines:names"]
    assert names == ["Z", "Z_mu"]


def test_polygons_per_frame_equal_the_loop_count(recorded_run):
    _, run, rows = recorded_run
    total = 0
    for order in ORDERS:
        for k, row in frame_rows(rows, f"/loops/order_{order}").items():
            triangles = row["Mesh3D:triangle_indices"]
            assert len(triangles) % (order - 2) == 0
            polygons = len(triangles) // (order - 2)
            assert polygons == run.loops[f"count_{order}"][k]
            assert polygons == np.count_nonzero(run.cycles[k]["order"] == order)
            vertices = np.array(row["Mesh3D:vertex_positions"], dtype=float).reshape(-1, 3)
            assert len(vertices) == polygons * order
            np.testing.assert_array_equal(vertices[:, 2], LOOP_PLANE["polygons"])
            total += polygons
    assert total > 0  # the tiny scene forms loops
    labels = rows[("/loops/camera/legend_labels", None, None)]
    assert labels["Points2D:labels"] == [f"l = {order}" for order in ORDERS]
    assert set(labels["Points2D:colors"]) == {0x000000FF}  # black text on the viewer's grey tags
    colours = loop_order_colours(np.arange(3, 9))
    legend = rows[("/loops/legend", None, None)]
    assert legend["Mesh3D:vertex_colors"] == [
        int.from_bytes(bytes(colour), "big") for colour in np.repeat(colours, 4, axis=0)
    ]
    for order, colour in zip(ORDERS, colours, strict=True):
        albedo = rows[(f"/loops/order_{order}", None, None)]["Mesh3D:albedo_factor"]
        assert albedo == [int.from_bytes(bytes(colour), "big")]
    series = rows[("/plots/loops", None, None)]["SeriesLines:colors"]
    assert series == [int.from_bytes(bytes(c), "big") for c in readable_on_dark(colours)]


def test_contacts_split_by_state_and_the_network_quads(recorded_run):
    _, run, rows = recorded_run
    frictional_rows = frame_rows(rows, "/sim/contacts/frictional")
    network_rows = frame_rows(rows, "/loops/network")
    for k in range(run.n_samples):
        contacts = run.contacts[k]
        frictional = frictional_rows[k]["LineStrips2D:strips"]
        other = frame_rows(rows, "/sim/contacts/other")[k]["LineStrips2D:strips"]
        n_frictional = np.count_nonzero(contacts["frictional"])
        assert n_frictional <= len(frictional) <= 2 * n_frictional  # halves at the boundary
        assert len(contacts) - n_frictional <= len(other)
        # one quad (four corners, two triangles) per frictional segment in the loop view
        network = network_rows[k]
        assert len(network["Mesh3D:vertex_positions"]) == 4 * len(frictional)
        assert len(network["Mesh3D:triangle_indices"]) == 2 * len(frictional)
        assert frame_rows(rows, "/plots/loops")[k]["Scalars:scalars"] == [
            run.loops[f"n_{order}"][k] for order in ORDERS
        ]


def test_default_blueprint_is_in_the_recording(recorded_run):
    out, run, _ = recorded_run
    reader = RrdReader(str(out / "run.rrd"))
    (blueprint,) = reader.blueprints()
    views, bounds, panel = set(), [], {}
    for chunk in reader.stream(store=blueprint).to_chunks():
        batch = chunk.to_record_batch()
        names = batch.schema.names

        def value(column, batch=batch):
            return batch.column(column).to_pylist()[0]

        if "ViewBlueprint:class_identifier" in names:
            (kind,) = value("ViewBlueprint:class_identifier")
            (origin,) = value("ViewBlueprint:space_origin")
            views.add((kind, origin))
        if "VisualBounds2D:range" in names:
            bounds.append(value("VisualBounds2D:range"))
        for column in names:
            if column.startswith("TimePanelBlueprint:") or column.startswith("PanelBlueprint:"):
                panel[(chunk.entity_path, column)] = value(column)
    assert views == {
        ("2D", "/"),
        ("2D", "/loops/camera"),
        ("TimeSeries", "/plots/eta_r"),
        ("TimeSeries", "/plots/Z"),
        ("TimeSeries", "/plots/loops"),
    }
    # both spatial views show the same rectangle: the box, its margin and the legends
    assert len(bounds) == 2 and bounds[0] == bounds[1]
    frame = ViewFrame.of_box(run.header.box_lx, run.header.box_ly, 1.4)
    ((x_min, x_max), (y_min, y_max)) = bounds[0][0]["x_range"], bounds[0][0]["y_range"]
    assert x_min == pytest.approx(-frame.margin) and y_min == pytest.approx(-frame.margin)
    assert x_max == pytest.approx(frame.lx + frame.legend_width)
    assert y_max == pytest.approx(frame.ly + frame.margin)
    assert frame.margin > 1.4  # a disk crossing the box edge is seen whole
    legend = frame.legend_rows(6)
    assert (legend[:, 0] + frame.swatch / 2 < x_max).all() and (legend[:, 1] > y_min).all()
    timeline = [v for (_, c), v in panel.items() if c == "TimePanelBlueprint:timeline"]
    assert timeline == [[STRAIN_TIMELINE]]
    fps = [v for (_, c), v in panel.items() if c == "TimePanelBlueprint:fps"]
    # playback: FRAMES_PER_SECOND frames (0.02 strain = 20 ticks apart) per second
    assert fps == [[FRAMES_PER_SECOND * 20]]
    # collapsed blueprint, selection and time panels (state 2); the time cursor follows
    # the data (play state 3), so the first open shows the last frame
    states = {e: v for (e, c), v in panel.items() if c.endswith(":state")}
    assert states == {"/blueprint_panel": [2], "/selection_panel": [2], "/time_panel": [2]}
    assert panel[("/time_panel", "TimePanelBlueprint:play_state")] == [3]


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
    # a run folder is accepted: its segments are read as one log, the file goes into it
    assert main(["replay", str(out)]) == 0
    assert recording_rows(out / "replay.rrd") == live
    assert main(["replay", str(tmp_path)]) == 2  # a folder without a run log


def test_replay_of_a_resumed_run_joins_its_segments(tmp_path):
    """A second run of the same simulation writes run.run2.mcap; replaying the folder draws both."""
    observers = [{"type": "loops", "every": 0.02}, {"type": "mcap", "every": 0.02}]
    sim = build_simulation(tiny_scene(observers=observers), tmp_path)
    sim.run(strain=0.04)
    sim.run(strain=0.02)
    assert (tmp_path / "run.run2.mcap").is_file()
    rows = recording_rows(replay(tmp_path))
    frames = frame_rows(rows, "/sim/particles")
    assert sorted(frames) == [0, 1, 2]
    assert sorted(k[2] for k in rows if k[0] == "/sim/particles" and k[1] is not None) == [
        20,
        40,
        60,
    ]


def test_samples_without_loops_clear_the_loop_view(tmp_path):
    observers = [{"type": "loops", "every": 0.04}, {"type": "rerun", "every": 0.02}]
    sim = build_simulation(tiny_scene(observers=observers), tmp_path)
    sim.run(strain=0.06)
    rows = recording_rows(tmp_path / "run.rrd")
    order_3 = frame_rows(rows, "/loops/order_3")
    assert 0 not in order_3  # nothing drawn before the first loops
    assert "Mesh3D:triangle_indices" in order_3[1]
    assert order_3[2] == {"Clear:is_recursive": [False]}
    assert "Clear:is_recursive" in frame_rows(rows, "/loops/network")[2]
    # without scalars_every the plots get the frames' values
    assert sorted(scalar_rows(rows, "/plots/eta_r")) == [0, 20, 40, 60]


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
    for (entity, sample, strain), row in rows.items():
        assert sample is None or sample < partial.n_samples
        assert row == live[(entity, sample, strain)]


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
    assert 0 in frame_rows(first, "/sim/particles") and 1 in frame_rows(second, "/sim/particles")
    assert RerunLog().priority == 10


def test_resumed_run_continues_the_recording_count(tmp_path):
    """A checkpoint carries the counts: a resumed run writes the next file and frame index."""
    sim = build_simulation(tiny_scene(observers=[{"type": "rerun", "every": 0.01}]), tmp_path)
    (recorder,) = [o for o in sim.observers if isinstance(o, RerunLog)]
    recorder.load_state_dict({"runs": 2, "samples": 5})
    sim.run(strain=0.01)
    assert recorder.path == tmp_path / "run.run3.rrd" and recorder.path.is_file()
    assert not (tmp_path / "run.rrd").exists()
    assert recorder.state_dict() == {"runs": 3, "samples": 6}
    assert list(frame_rows(recording_rows(recorder.path), "/sim/particles")) == [5]


def test_scalars_every_is_checked():
    with pytest.raises(ValueError, match="scalars_every"):
        RerunLog(every=0.05, scalars_every=0.1)
    with pytest.raises(Exception, match="scalars_every"):
        tiny_scene(observers=[{"type": "rerun", "every": 0.02, "scalars_every": 0.05}])


def test_the_committed_first_open_screenshot_shows_what_a_user_must_see():
    """The viewer guide's screenshot (docs/figures/rerun_first_open.png), read by the analysis."""
    from pathlib import Path

    from workflows.screenshot_analysis import describe

    shot = Path(__file__).parents[1] / "docs" / "figures" / "rerun_first_open.png"
    lines = describe(shot, scale=1.0)
    found = {line.split(":")[0]: line for line in lines}
    assert int(found["frictional-contact pixels in the particle view"].split(": ")[1]) > 10_000
    assert "loop view" in " ".join(lines) and "particle view" in " ".join(lines)
    ticks = [line for line in lines if line.startswith("tick row")]
    assert len(ticks) == 3 and all(int(t.split(": ")[1].split()[0]) >= 5 for t in ticks)
