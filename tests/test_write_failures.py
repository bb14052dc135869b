"""A full disk and other write failures while a command runs (issue 27 item 2).

Faults are injected where the files are written (``OSError(ENOSPC)`` from the
checkpoint writer, the CSV writer, the scene file): the command exits with 74 naming
the folder and the cause, leaves no temporary file and no lock, its manifest lists
only files that exist, and everything written before is intact and readable.
"""

from __future__ import annotations

import errno
import json

import numpy as np
import pytest
import yaml
from helpers import small_contact_scene

import observers.rheology as rheology_module
import workflows.runner as runner
from framework.atomic_files import write_failure
from framework.checkpoint import read_checkpoint
from observers.log_reader import read_run
from workflows.cli import main
from workflows.run_folder import LOCK_NAME

SCENE = small_contact_scene(
    name="full", seed=5,
    observers=[{"type": "rheology", "every": 0.002}, {"type": "mcap", "every": 0.002}],
)  # fmt: skip


def write_scene(folder):
    path = folder / "scene.yaml"
    path.write_text(yaml.safe_dump(SCENE))
    return path


def left_behind(out):
    """What a failed write must not leave: temporary files and the lock."""
    return [p.name for p in out.iterdir() if p.name.endswith(".tmp") or p.name == LOCK_NAME]


def listed_files_exist(out):
    listed = json.loads((out / "manifest.json").read_text())["files"]
    return all((out / name).exists() for name in listed)


def one_line(text):
    lines = [line for line in text.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in text, text
    return lines[0]


def test_a_full_disk_at_a_checkpoint_exits_74_and_keeps_what_was_written(
    tmp_path, capsys, monkeypatch
):
    real_savez = np.savez
    calls = []

    def savez(handle, **arrays):  # the third checkpoint fills the disk half-way through
        calls.append(1)
        if len(calls) < 3:
            return real_savez(handle, **arrays)
        handle.write(b"PK\x03\x04 half a checkpoint")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez", savez)
    out = tmp_path / "run"
    assert main(["run", str(write_scene(tmp_path)), "--out", str(out), "--no-progress"]) == 74
    line = one_line(capsys.readouterr().err)
    assert f"cannot write into {out}: no space left on the device (ENOSPC, writing" in line, line
    assert "free some space, then loopdem run --resume" in line and "observer" not in line
    assert left_behind(out) == [] and listed_files_exist(out)
    kept = read_checkpoint(out)  # the last checkpoint before the failure, intact
    assert kept.strain == pytest.approx(0.004)
    rows = np.genfromtxt(out / "rheology.csv", delimiter=",", names=True)
    log = read_run(out / "run.mcap")  # the crash-safe reader
    assert log.n_samples == len(rows) and log.strain[-1] == rows["strain"][-1]
    monkeypatch.setattr(np, "savez", real_savez)  # space freed: the run goes on from there
    assert main(["run", "--resume", str(out), "--no-progress"]) == 0
    assert read_checkpoint(out).strain == pytest.approx(SCENE["run"]["strain"])


def test_a_full_disk_mid_row_leaves_the_csv_at_its_last_whole_row(tmp_path, capsys, monkeypatch):
    real_writer = rheology_module.csv.writer
    rows_written = []

    class FillingWriter:
        """Writes five rows, then half of the sixth before the disk is full."""

        def __init__(self, handle, **options):
            self.handle, self.inner = handle, real_writer(handle, **options)

        def writerow(self, row):
            rows_written.append(row)
            if len(rows_written) > 5:
                self.handle.write(",".join(row)[:7])
                self.handle.flush()
                raise OSError(errno.ENOSPC, "No space left on device")
            return self.inner.writerow(row)

        def writerows(self, rows):
            return self.inner.writerows(rows)

    monkeypatch.setattr(rheology_module.csv, "writer", FillingWriter)
    out = tmp_path / "run"
    assert main(["run", str(write_scene(tmp_path)), "--out", str(out), "--no-progress"]) == 74
    line = one_line(capsys.readouterr().err)
    assert f"cannot write into {out}: no space left on the device" in line
    text = (out / "rheology.csv").read_text()
    assert text.endswith("\n")
    header, *lines = text.splitlines()
    assert len(lines) == 5 and {line.count(",") for line in lines} == {header.count(",")}
    assert left_behind(out) == [] and listed_files_exist(out)
    assert read_run(out / "run.mcap").complete  # the other logs are closed as they were


@pytest.mark.parametrize(
    ("code", "words"),
    [
        (errno.EROFS, "the file system is read-only (EROFS, writing scene.resolved.yaml); make it"),
        (errno.EDQUOT, "the disk quota is exceeded (EDQUOT, writing scene.resolved.yaml); free"),
    ],
)
def test_a_write_failure_at_the_start_names_the_folder_and_its_cause(
    tmp_path, capsys, monkeypatch, code, words
):
    def refuse(path, text):
        raise OSError(code, "refused", str(path))

    monkeypatch.setattr(runner, "atomic_write_text", refuse)
    out = tmp_path / "run"
    assert main(["run", str(write_scene(tmp_path)), "--out", str(out), "--no-progress"]) == 74
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"loopdem: error: cannot write into {out}: {words}"), line
    assert left_behind(out) == [] and listed_files_exist(out)


def test_write_failures_are_said_in_words():
    failure = write_failure("runs/a", OSError(errno.ENOSPC, "No space", "runs/a/checkpoint.npz"))
    assert str(failure) == (
        "cannot write into runs/a: no space left on the device (ENOSPC, writing checkpoint.npz)"
    )
    assert failure.fix == "free some space" and failure.code == errno.ENOSPC
