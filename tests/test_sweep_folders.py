"""One sweep per output folder (issue 27 item 1): the lock of ``--out``.

A second ``loopdem sweep`` on a folder a live sweep holds is refused at once (exit 2,
naming the holder's PID, host and start time) and changes nothing there; the first
one finishes with a true table.
"""

from __future__ import annotations

import socket
import time

import pytest
import yaml
from helpers import local_cluster, small_contact_scene

import workflows.sweep.driver as driver
from workflows.cli import main, make_parser
from workflows.run_folder import LOCK_NAME
from workflows.sweep.driver import run_sweep

SWEEP = {
    "name": "held",
    "scene": small_contact_scene(name="held", run={"strain": 0.004}),
    "grid": {"control.stress": [3.0, 5.0]},
    "analysis": {"transient": 0.001, "blocks": 2},
}


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    with local_cluster(1) as cluster, distributed.Client(cluster) as connected:
        yield connected


def test_a_second_sweep_on_a_held_folder_is_refused_and_the_first_finishes(
    tmp_path, client, capsys, monkeypatch
):
    sweep_file = tmp_path / "sweep.yaml"
    sweep_file.write_text(yaml.safe_dump(SWEEP))
    out = tmp_path / "out"
    second = {}
    real_write_table = driver.write_table

    def write_table(rows, folder, *args, **kwargs):  # after the first finished point
        if not second and folder == out:
            # the first sweep's files (its points' folders are being written by its worker)
            listing = [(p.name, p.stat().st_mtime_ns) for p in sorted(out.iterdir())]
            started = time.monotonic()
            second["code"] = main(["sweep", str(sweep_file), "--out", str(out), "--no-progress"])
            second["seconds"] = time.monotonic() - started
            second["message"] = capsys.readouterr().err
            second["unchanged"] = [(p.name, p.stat().st_mtime_ns) for p in sorted(out.iterdir())]
            second["unchanged"] = second["unchanged"] == listing
        return real_write_table(rows, folder, *args, **kwargs)

    monkeypatch.setattr(driver, "write_table", write_table)
    result = run_sweep(sweep_file, out, client=client, progress=False)
    assert second["code"] == 2 and second["seconds"] < 5 and second["unchanged"]
    message = second["message"]
    assert f"sweep folder {str(out)!r} is being written by PID " in message, message
    assert f"on host {socket.gethostname()} (since 20" in message
    assert "wait for that sweep to end, stop it, or choose another --out" in message
    # the first sweep finished unharmed: every point done, none marked failed
    assert not result.failed and len(result.completed) == 2
    assert {row["status"] for row in result.rows} == {"completed"}
    assert not (out / LOCK_NAME).exists()


def test_the_dask_dashboard_is_off_unless_asked_for(monkeypatch):
    distributed = pytest.importorskip("distributed")
    made = []

    class Cluster:
        dashboard_link = "http://127.0.0.1:8787/status"

        def __init__(self, **options):
            made.append(options)

    monkeypatch.setattr(distributed, "LocalCluster", Cluster)
    monkeypatch.setattr(distributed, "Client", type("Client", (), {"__init__": lambda s, c: None}))
    driver._connect(None, 1, None)
    driver._connect(None, 1, None, dashboard=True)
    assert [options["dashboard_address"] for options in made] == [None, ":8787"]
    parser = make_parser()
    assert not parser.parse_args(["sweep", "s.yaml"]).dashboard
    assert parser.parse_args(["sweep", "s.yaml", "--dashboard"]).dashboard
