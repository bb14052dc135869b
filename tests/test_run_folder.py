"""One writer per run folder: the lock, the manifest and --overwrite (workflows.run_folder)."""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import subprocess
import sys
import threading
import time

import pytest
import yaml
from helpers import small_contact_scene

from framework.errors import ConfigError, LoopdemWarning, WriteError
from workflows.cli import main
from workflows.run_folder import LOCK_NAME, MANIFEST_NAME, RunLock, RunManifest, live_holder
from workflows.sweep.worker import run_point

SCENE = small_contact_scene(name="folder", seed=4, observers=[{"type": "rheology", "every": 0.005}])


def write_scene(folder, **changes):
    path = folder / "scene.yaml"
    path.write_text(yaml.safe_dump({**SCENE, **changes}))
    return path


def test_a_second_writer_is_refused_naming_the_holder(tmp_path):
    with RunLock(tmp_path) as first:
        assert first.held and live_holder(tmp_path)["pid"] == os.getpid()
        with pytest.raises(ConfigError, match=rf"being written by PID {os.getpid()} on host"):
            RunLock(tmp_path).acquire()
    assert not (tmp_path / LOCK_NAME).exists() and live_holder(tmp_path) is None
    RunLock(tmp_path).acquire()  # free again (and this one is dropped with the object)


def dead_pid():
    """The PID of a process that has ended."""
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    return int(dead.stdout)


def test_a_stale_lock_is_taken_over_with_a_warning(tmp_path):
    # a lock file written on this host by a process that died (its flock went with it)
    stale = {"host": socket.gethostname(), "pid": dead_pid(), "started": "yesterday"}
    (tmp_path / LOCK_NAME).write_text(json.dumps(stale))
    with pytest.warns(LoopdemWarning, match=rf"took over the lock left by PID {stale['pid']}"):
        lock = RunLock(tmp_path)
        lock.acquire()
    assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
    lock.release()


def test_a_lock_left_on_another_host_is_taken_over_only_with_break_lock(tmp_path):
    # this host cannot see whether a process elsewhere still runs: the message says how
    stale = {"host": "elsewhere", "pid": dead_pid(), "started": "2024-05-01T10:00:00"}
    (tmp_path / LOCK_NAME).write_text(json.dumps(stale))
    with pytest.raises(ConfigError, match=r"PID \d+ on host elsewhere \(since 2024-05-01T10:00:00"
                       r"\).*on another host.*--break-lock"):  # fmt: skip
        RunLock(tmp_path, kind="sweep").acquire()
    assert json.loads((tmp_path / LOCK_NAME).read_text()) == stale  # left as it was
    with pytest.warns(LoopdemWarning, match="took over the lock left by .* as --break-lock asked"):
        lock = RunLock(tmp_path, break_lock=True)
        lock.acquire()
    lock.release()


def test_a_holder_between_its_lock_and_its_record_is_still_named(tmp_path):
    # the holder has the flock but has not written its record yet: "PID ?" was printed
    holder = os.open(tmp_path / LOCK_NAME, os.O_RDWR | os.O_CREAT)
    fcntl.flock(holder, fcntl.LOCK_EX)
    writer = threading.Timer(0.3, os.write, (holder, json.dumps(
        {"host": "h1", "pid": 4242, "started": "now"}).encode()))  # fmt: skip
    writer.start()
    try:
        with pytest.raises(ConfigError, match="being written by PID 4242 on host h1"):
            RunLock(tmp_path).acquire()
    finally:
        writer.join()
        os.close(holder)


def test_a_start_that_cannot_write_its_lock_leaves_no_lock_file(tmp_path, monkeypatch):
    real_write = os.write

    def full(descriptor, data):
        if os.fstat(descriptor).st_ino == os.stat(tmp_path / LOCK_NAME).st_ino:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(descriptor, data)

    monkeypatch.setattr(os, "write", full)
    with pytest.raises(WriteError, match=r"cannot write into .*: no space left on the device"):
        RunLock(tmp_path).acquire()
    assert not (tmp_path / LOCK_NAME).exists()


def test_two_runs_into_one_folder(tmp_path, capsys):
    # a run in another process holds the folder; a second run, --overwrite and --resume
    # into it are refused with exit code 2 naming the holder, and nothing of it changes
    scene = write_scene(tmp_path, run={"strain": 50.0})
    out = tmp_path / "run"
    command = [sys.executable, "-m", "workflows.cli", "run", str(scene), "--out", str(out),
               "--no-progress"]  # fmt: skip
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while not (out / "rheology.csv").exists():
            assert time.monotonic() < deadline and process.poll() is None
            time.sleep(0.05)
        before = (out / "scene.resolved.yaml").read_text()
        for args in (
            ["run", str(scene), "--out", str(out), "--overwrite", "--set", "seed=9"],
            ["run", "--resume", str(out)],
        ):
            assert main([*args, "--no-progress"]) == 2
            message = capsys.readouterr().err
            assert f"being written by PID {process.pid}" in message, message
        assert (out / "scene.resolved.yaml").read_text() == before
    finally:
        process.kill()
        process.wait()


def test_overwrite_removes_exactly_the_files_of_the_previous_run(tmp_path, capsys):
    out = tmp_path / "run"
    with_logs = write_scene(tmp_path, observers=[*SCENE["observers"], {"type": "mcap"}])
    assert main(["run", str(with_logs), "--out", str(out), "--no-progress"]) == 0
    (out / "notes.txt").write_text("mine")  # the user's, and a replay made from the log
    assert main(["replay", str(out / "run.mcap"), "-o", str(out / "replay.rrd")]) == 0
    listed = RunManifest.load(out).files
    assert "run.mcap" in listed and "notes.txt" not in listed and "replay.rrd" not in listed
    capsys.readouterr()
    plain = write_scene(tmp_path)  # no mcap observer now
    assert main(["run", str(plain), "--out", str(out), "--no-progress", "--overwrite"]) == 0
    wrote = [line for line in capsys.readouterr().out.splitlines() if line.startswith("wrote:")]
    assert wrote == ["wrote: checkpoint.npz, checkpoint.prev.npz, rheology.csv, "
                     "scene.resolved.yaml"]  # fmt: skip
    names = sorted(p.name for p in out.iterdir())
    assert "run.mcap" not in names and {"notes.txt", "replay.rrd", MANIFEST_NAME} <= set(names)


def test_a_sweep_point_holds_its_folder(tmp_path):
    from workflows.sweep.worker import PointTask

    folder = tmp_path / "point"
    folder.mkdir()
    task = PointTask("p-1", "p", str(folder), dict(SCENE, name="p-1"), 0.0, 2)
    with RunLock(folder):
        outcome = run_point(task)
    assert outcome["status"] == "failed" and "being written by" in outcome["error"]
    assert run_point(task)["status"] == "completed" and not (folder / LOCK_NAME).exists()


def test_the_manifest_records_the_version_and_the_integrator(tmp_path):
    """No table or figure may mix two step rules unnoticed: the manifest says which ran."""
    from workflows.run_folder import loopdem_version

    out = tmp_path / "run"
    scene = write_scene(tmp_path, integrator={"step_rule": "relative", "relative_tolerance": 0.2})
    assert main(["run", str(scene), "--out", str(out), "--no-progress"]) == 0
    record = json.loads((out / MANIFEST_NAME).read_text())["run"]
    assert record["loopdem_version"] == loopdem_version() != "unknown"
    assert record["integrator"]["step_rule"] == "relative"
    assert record["integrator"]["relative_tolerance"] == 0.2
    assert RunManifest.load(out).provenance == record  # kept when the run resumes
