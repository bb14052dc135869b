"""Reliability of runs from the command line: resume, kill, SIGTERM, no half-written runs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers import clm_models

from framework.checkpoint import read_checkpoint
from observers.checkpoint_writer import CheckpointWriter
from observers.log_reader import read_run
from workflows.cli import main

SCENE = {
    "name": "reliable",
    "seed": 5,
    "particles": {"n": 40, "area_fraction": 0.75},
    "control": {"type": "stress", "stress": 5.0},
    "models": clm_models(kn=1000.0, lubricated=True),
    "run": {"strain": 0.06},
    "observers": [
        {"type": "rheology", "every": 0.005},
        {"type": "mcap", "every": 0.005},
        {"type": "checkpoint", "every": 0.01},
    ],
}


def write_scene(tmp_path, **changes):
    scene = {**SCENE, **changes}
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(scene))
    return path


def final_state(folder):
    checkpoint = read_checkpoint(folder)
    return checkpoint, np.genfromtxt(folder / "rheology.csv", delimiter=",", names=True)


def test_walltime_stop_then_resume_is_bit_identical(tmp_path):
    scene = write_scene(tmp_path, run={"strain": 0.3})
    whole, split = tmp_path / "whole", tmp_path / "split"
    assert main(["run", str(scene), "--out", str(whole), "--no-progress"]) == 0
    assert (
        main(["run", str(scene), "--out", str(split), "--no-progress", "--walltime", "0.3"]) == 75
    )
    stopped = read_checkpoint(split)
    assert stopped.header["status"] == "interrupted" and stopped.strain < 0.3
    assert main(["run", "--resume", str(split), "--no-progress"]) == 0
    (a, rheology_a), (b, rheology_b) = final_state(whole), final_state(split)
    assert a.step == b.step
    for key in ("positions", "angles", "contact_keys", "contact_stretch", "clocks"):
        np.testing.assert_array_equal(a.arrays[key], b.arrays[key], err_msg=key)
    for key in rheology_a.dtype.names:
        np.testing.assert_array_equal(rheology_a[key], rheology_b[key], err_msg=key)
    # the log continues in a second segment; joined, it equals the uninterrupted log
    log_a, log_b = read_run(whole), read_run(split)
    assert (split / "run.run2.mcap").is_file()
    np.testing.assert_array_equal(log_a.rheology["eta_r"], log_b.rheology["eta_r"])
    np.testing.assert_array_equal(log_a.rheology["step"], log_b.rheology["step"])
    assert main(["run", "--resume", str(split), "--no-progress"]) == 0  # nothing left to do


def loopdem(*args):
    return [sys.executable, "-m", "workflows.cli", *args]


def wait_for(path, timeout):
    deadline = time.monotonic() + timeout
    while not path.exists():
        if time.monotonic() > deadline:
            raise TimeoutError(f"{path} did not appear within {timeout} s")
        time.sleep(0.05)


@pytest.mark.parametrize(
    "delay",
    [0.0, pytest.param(0.4, marks=pytest.mark.slow), pytest.param(1.0, marks=pytest.mark.slow)],
)
def test_sigkill_then_resume_finishes_the_run(tmp_path, delay):
    # kill the writer at a random-ish moment after its first checkpoint; the log up to the
    # last flush is intact, the resume finishes the run, and the joined log has no
    # duplicated sample
    scene = write_scene(tmp_path, run={"strain": 0.2})
    out = tmp_path / "run"
    process = subprocess.Popen(loopdem("run", str(scene), "--out", str(out), "--no-progress"),
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        wait_for(out / "checkpoint.npz", timeout=120)
        time.sleep(delay)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
    finally:
        process.kill()
    recovered = read_run(out / "run.mcap")
    assert recovered.n_samples >= 1 and np.all(np.diff(recovered.rheology["strain"]) > 0)
    checkpoint = read_checkpoint(out)
    finished = subprocess.run(loopdem("run", "--resume", str(out), "--no-progress"),
                              capture_output=True, text=True, timeout=300)  # fmt: skip
    assert finished.returncode == 0, finished.stderr
    joined = read_run(out)
    strain = joined.rheology["strain"]
    np.testing.assert_allclose(strain, 0.005 * np.arange(1, 41), rtol=0, atol=1e-12)
    assert joined.superseded_samples == max(
        0, recovered.n_samples - round(checkpoint.strain / 0.005)
    )


def test_sigterm_writes_a_checkpoint_and_a_complete_log(tmp_path):
    scene = write_scene(tmp_path, run={"strain": 5.0})
    out = tmp_path / "run"
    command = loopdem("run", str(scene), "--out", str(out), "--no-progress")
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(out / "checkpoint.npz", timeout=120)
        process.send_signal(signal.SIGTERM)
        stdout, _ = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 143
    assert "loopdem run --resume" in stdout
    assert read_checkpoint(out).header["status"] == "interrupted"
    log = read_run(out / "run.mcap")
    assert log.complete and log.status == "interrupted"


@pytest.mark.parametrize(
    "change",
    [
        {"particles": {"n": 40, "area_fraction": 0.99}},
        {"models": [{"type": "stokes_drag"}, {"type": "lubrication"}]},
        {"observers": [{"type": "custom", "path": "no_such_module:Watcher"}]},
        {"particles": {"file": "missing.npz"}},
    ],
)
def test_bad_input_leaves_no_run_folder(tmp_path, change, capsys):
    scene = write_scene(tmp_path, **change)
    out = tmp_path / "out"
    assert main(["run", str(scene), "--out", str(out), "--no-progress"]) == 2
    assert not out.exists()
    assert "error" in capsys.readouterr().err


def test_unwritable_output_folder_is_named(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    scene = write_scene(tmp_path)
    assert main(["run", str(scene), "--out", str(blocker / "run"), "--no-progress"]) == 2
    assert "a_file" in capsys.readouterr().err


def test_resume_needs_a_run_folder(tmp_path, capsys):
    assert main(["run", "--resume", str(tmp_path)]) == 2
    assert "not a loopdem run folder" in capsys.readouterr().err
    os.makedirs(tmp_path / "x")
    assert main(["run", str(write_scene(tmp_path)), "--resume", str(tmp_path / "x")]) == 2


def test_periodic_checkpoints_by_default_leave_the_steps_unchanged(tmp_path, capsys):
    # a scene without a checkpoint observer checkpoints every tenth of its strain, at the
    # samples of its observers: the run is bit-identical to one with checkpoints off
    observers = [{"type": "rheology", "every": 0.005}]
    default = write_scene(tmp_path, observers=observers, run={"strain": 0.05})
    off = tmp_path / "off.yaml"
    off.write_text(yaml.safe_dump({**yaml.safe_load(default.read_text()),
                                   "run": {"strain": 0.05, "checkpoints": False}}))  # fmt: skip
    writes = []
    original = CheckpointWriter._write

    def counting(self, status):
        writes.append((round(self._sim.state.strain, 9), status))
        original(self, status)

    CheckpointWriter._write = counting
    try:
        assert main(["run", str(default), "--out", str(tmp_path / "a"), "--no-progress"]) == 0
        periodic, writes[:] = list(writes), []
        assert main(["run", str(off), "--out", str(tmp_path / "b"), "--no-progress"]) == 0
    finally:
        CheckpointWriter._write = original
    assert periodic == [(0.005 * k, "running") for k in range(1, 11)] + [(0.05, "completed")]
    assert writes == [(0.05, "completed")]
    (a, rows_a), (b, rows_b) = final_state(tmp_path / "a"), final_state(tmp_path / "b")
    assert a.step == b.step
    np.testing.assert_array_equal(a.arrays["positions"], b.arrays["positions"])
    for key in rows_a.dtype.names:
        np.testing.assert_array_equal(rows_a[key], rows_b[key], err_msg=key)


def test_rheology_rows_are_on_disk_while_the_run_goes(tmp_path):
    from observers.rheology import Rheology

    scene = write_scene(tmp_path, run={"strain": 0.03})
    out = tmp_path / "run"
    seen = []
    original = Rheology.on_sample

    def watching(self, snapshot):
        original(self, snapshot)
        seen.append((self.csv_path.read_text().count("\n"), len(self.records)))

    Rheology.on_sample = watching
    try:
        assert main(["run", str(scene), "--out", str(out), "--no-progress"]) == 0
    finally:
        Rheology.on_sample = original
    assert seen == [(k + 1, k) for k in range(1, 7)]  # the header and every row so far
    text = (out / "rheology.csv").read_text().splitlines()
    header, first = text[0].split(","), text[1].split(",")
    for count in ("step", "n_pairs", "n_contacts", "n_frictional", "n_sliding"):
        assert first[header.index(count)].isdigit(), count  # integers, not 12.0
    assert "." in first[header.index("strain")]


QUICK = yaml.safe_load((Path(__file__).parents[1] / "configs" / "quickstart.yaml").read_text())


@pytest.fixture(scope="module")
def small_quickstart(tmp_path_factory):
    """The quickstart's observers (rheology, loops, mcap, rerun) on 40 particles, run whole."""
    folder = tmp_path_factory.mktemp("quickstart")
    scene = folder / "quick.yaml"
    scene.write_text(yaml.safe_dump({**QUICK, "particles": {"n": 40, "area_fraction": 0.78},
                                     "run": {"strain": 0.2}}))  # fmt: skip
    assert main(["run", str(scene), "--out", str(folder / "whole"), "--no-progress"]) == 0
    return scene, folder / "whole"


@pytest.mark.parametrize(
    "moment",
    [
        # before any checkpoint: --resume starts again from the scene (the fast suite has
        # this path in test_cli_errors.py::test_warnings_are_one_line)
        pytest.param("scene written", marks=pytest.mark.slow),
        pytest.param("first rows", marks=pytest.mark.slow),
        "first checkpoint",
        pytest.param("late", marks=pytest.mark.slow),
    ],
)
def test_the_quickstart_killed_at_any_moment_finishes_with_resume(
    tmp_path, small_quickstart, moment
):
    # killed with SIGKILL at a moment of its life, then --resume: the rows and the joined
    # log equal those of the uninterrupted run
    scene, whole = small_quickstart
    out = tmp_path / "run"
    process = subprocess.Popen(loopdem("run", str(scene), "--out", str(out), "--no-progress"),
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        marker = {"scene written": "scene.resolved.yaml", "first rows": "rheology.csv"}
        wait_for(out / marker.get(moment, "checkpoint.npz"), timeout=120)
        if moment == "late":
            time.sleep(1.0)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
    finally:
        process.kill()
    finished = subprocess.run(loopdem("run", "--resume", str(out), "--no-progress"),
                              capture_output=True, text=True, timeout=300)  # fmt: skip
    assert finished.returncode == 0, finished.stderr
    rows = np.genfromtxt(out / "rheology.csv", delimiter=",", names=True)
    expected = np.genfromtxt(whole / "rheology.csv", delimiter=",", names=True)
    for key in expected.dtype.names:
        np.testing.assert_array_equal(rows[key], expected[key], err_msg=key)
    joined = read_run(out)
    np.testing.assert_array_equal(joined.rheology["strain"], read_run(whole).rheology["strain"])


def default_sigint() -> None:
    """A child's SIGINT back to the default before its exec, as at a terminal.

    A shell ignores SIGINT for a job it starts with ``&``, the child inherits that, and
    loopdem then leaves Ctrl-C ignored (framework.interrupts); the Ctrl-C test needs a
    child that takes it whatever the disposition pytest inherited.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_stops_the_packing_build(tmp_path):
    # 16000 disks at phi = 0.84 take tens of seconds to pack; Ctrl-C one second into the
    # build ends the command with exit code 130, long before the build would have ended
    scene = write_scene(tmp_path, particles={"n": 16000, "area_fraction": 0.84})
    process = subprocess.Popen(loopdem("validate", str(scene)), stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True,
                               preexec_fn=default_sigint)  # fmt: skip
    try:
        assert "building 16000 particles" in process.stderr.readline()
        time.sleep(1.0)
        sent = time.monotonic()
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=60)
        elapsed = time.monotonic() - sent
    finally:
        process.kill()
    assert process.returncode == 130 and "loopdem: interrupted" in stderr
    assert elapsed < 15.0  # generous for a loaded machine; the build takes over 30 s


def test_rheology_csv_has_lf_lines_and_the_sample_strains_as_written(tmp_path):
    # the csv module ends rows with CRLF by default, and 3 * 0.05 prints as
    # 0.15000000000000002: the file has "\n" line ends and the strain column reads 0.15;
    # the records (what the run log and checkpoints hold) keep the exact doubles
    from types import SimpleNamespace

    from observers.rheology import Rheology

    rheology = Rheology(every=0.05)
    rheology.on_start(SimpleNamespace(output_dir=tmp_path))
    strains = [k * 0.05 for k in range(1, 4)]
    assert repr(strains[-1]) == "0.15000000000000002"
    for k, strain in enumerate(strains):
        scalars = {"step": 10 * k, "strain": strain, "eta_r": 0.1}
        rheology.on_sample(SimpleNamespace(scalars=scalars))
    rheology._close()
    data = (tmp_path / "rheology.csv").read_bytes()
    assert b"\r" not in data
    assert data.decode().splitlines()[1:] == ["0,0.05,0.1", "10,0.1,0.1", "20,0.15,0.1"]
    assert rheology.records[-1]["strain"] == strains[-1]  # the exact value kept
