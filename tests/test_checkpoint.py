"""Checkpoints and exact resumes (framework.checkpoint, observers.checkpoint_writer)."""

from __future__ import annotations

import itertools
import json
import os
import signal
import threading
import time

import numpy as np
import pytest
from helpers import make_state

from framework.checkpoint import checksum, read_checkpoint, restore
from framework.control import StressControl
from framework.errors import ConfigError, InstabilityError, LoopdemWarning, RunInterrupted
from framework.integrators import StepRule
from framework.packing import random_packing
from framework.simulation import Simulation
from models.contact import ContactDashpot, LinearSpringContact
from models.friction import CriticalLoad
from models.lubrication import Lubrication
from models.stokes_drag import StokesDrag
from observers.checkpoint_writer import CheckpointWriter
from observers.loops import Loops
from observers.rheology import Rheology


def make_sim(directory, every=0.01, step_rule=None, wall_minutes=None):
    packing = random_packing(60, 0.78, seed=11)
    state = make_state(packing.positions, packing.radii, packing.lx, packing.ly)
    contact = LinearSpringContact(kn=1e3, kt=5e2, friction=CriticalLoad(1.0),
                                  dashpot=ContactDashpot(relaxation_time=1e-3))  # fmt: skip
    return Simulation(
        state,
        [StokesDrag(), Lubrication(), contact],
        StressControl(5.0),
        step_rule=step_rule,
        observers=[
            Rheology(every=0.005),
            Loops(every=0.01),
            CheckpointWriter(every=every, directory=directory, wall_minutes=wall_minutes),
        ],
    )


def assert_same_run(a, b):
    """Positions, contacts (stretch and state), step counts and every logged scalar equal."""
    assert a.state.step == b.state.step
    assert np.array_equal(a.state.positions, b.state.positions)
    assert np.array_equal(a.state.angles, b.state.angles)
    assert np.array_equal(a.state.contacts.keys, b.state.contacts.keys)
    assert np.array_equal(a.state.contacts.stretch, b.state.contacts.stretch)
    assert np.array_equal(a.state.contacts.friction_state, b.state.contacts.friction_state)
    rheology = a.observers[0].columns(), b.observers[0].columns()
    loops = a.observers[1].as_arrays(), b.observers[1].as_arrays()
    for columns_a, columns_b in (rheology, loops):
        assert columns_a.keys() == columns_b.keys()
        for key in columns_a:
            np.testing.assert_array_equal(columns_a[key], columns_b[key], err_msg=key)


def test_resume_is_bit_identical(tmp_path):
    # 0.04 strain in one go against 0.02 + resume from the checkpoint + 0.02: positions,
    # contacts (stretch and state), step counts and every logged scalar are identical
    whole = make_sim(tmp_path / "whole")
    whole.run(strain=0.04)
    first = make_sim(tmp_path / "split")
    first.run(strain=0.02)
    checkpoint = read_checkpoint(tmp_path / "split")
    assert checkpoint.header["status"] == "completed" and checkpoint.strain == pytest.approx(0.02)
    resumed = make_sim(tmp_path / "split")
    restore(resumed, checkpoint)
    resumed.run(strain=0.02)
    assert_same_run(resumed, whole)
    assert len(whole.observers[0].columns()["strain"]) == 8
    assert len(whole.observers[1].as_arrays()["strain"]) == 4


def test_a_crawling_run_checkpoints_by_wall_clock_between_samples(tmp_path, monkeypatch):
    # a state near jamming can need hours per sample: with wall_minutes the writer also
    # saves between samples (here it samples once per strain unit and the clock runs 10 s
    # per reading), and a resume from such a checkpoint is bit-identical
    whole = make_sim(tmp_path / "whole")
    whole.run(strain=0.02)
    readings = itertools.count()
    monkeypatch.setattr(time, "monotonic", lambda: 10.0 * next(readings))
    crawl = make_sim(tmp_path / "crawl", every=1.0, wall_minutes=1.0)
    crawl.run(strain=0.013)
    assert crawl.observers[-1].written >= 3  # the one at the end and two or more before it
    between = read_checkpoint(tmp_path / "crawl" / "checkpoint.prev.npz")
    assert between.header["status"] == "running" and 0 < between.strain < 0.013
    samples = between.strain / 0.005
    assert abs(samples - round(samples)) > 1e-6  # taken between two samples
    resumed = make_sim(tmp_path / "resumed", every=1.0)
    restore(resumed, between)
    resumed.run(until_strain=0.02)
    assert_same_run(resumed, whole)


def rounds_below(current, ends):
    """The first of ``ends`` that ``current + (end - current)`` misses by rounding below."""
    return next((end for end in ends if current + (end - current) < end), None)


def test_a_resume_lands_on_the_end_strain_exactly(tmp_path):
    # stopped where current + (end - current) rounds below the end, a resume told the strain
    # left ends a rounding error short of the uninterrupted run (its last step shortened
    # to that target, its last sample at that strain); told the end itself it is identical
    ends = [0.02 + 0.005 * k for k in range(13)]
    split = make_sim(tmp_path / "split")
    while rounds_below(split.state.strain, ends) is None and split.state.strain < 0.01:
        split.run(max_steps=1)  # each call ends with a checkpoint
    end = rounds_below(split.state.strain, ends)
    assert end is not None, "no stop before strain 0.01 rounds off an end"
    whole = make_sim(tmp_path / "whole")
    whole.run(strain=end)
    stopped = read_checkpoint(tmp_path / "split")
    assert stopped.step == split.state.step
    resumed = make_sim(tmp_path / "resumed")
    restore(resumed, stopped)
    resumed.run(until_strain=end)
    assert_same_run(resumed, whole)
    with pytest.raises(ValueError, match="either strain or until_strain"):
        resumed.run(strain=0.01, until_strain=0.05)


def test_without_wall_minutes_a_writer_saves_only_at_its_samples(tmp_path, monkeypatch):
    readings = itertools.count()
    monkeypatch.setattr(time, "monotonic", lambda: 10.0 * next(readings))
    sim = make_sim(tmp_path, every=1.0)
    sim.run(strain=0.013)
    assert sim.observers[-1].written == 1  # the one at the end


def test_checkpoint_keeps_the_previous_one_and_is_atomic(tmp_path):
    sim = make_sim(tmp_path, every=0.01)
    sim.run(strain=0.03)
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == ["checkpoint.npz", "checkpoint.prev.npz"]  # no temporary left behind
    assert read_checkpoint(tmp_path / "checkpoint.prev.npz").strain == pytest.approx(0.03)
    assert sim.observers[2].written == 4  # three periodic + one at the end


def test_restore_refuses_other_observers(tmp_path):
    sim = make_sim(tmp_path)
    sim.run(strain=0.01)
    other = make_sim(tmp_path)
    other.observers.pop(1)
    with pytest.raises(ConfigError, match="observers differ"):
        restore(other, read_checkpoint(tmp_path))
    with pytest.raises(ConfigError, match="no checkpoint"):
        read_checkpoint(tmp_path / "elsewhere")


def rewrite_header(path, edit):
    """Apply ``edit`` to the JSON header of the checkpoint at ``path`` (checksum renewed)."""
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if k != "checksum"}
    header = json.loads(str(arrays["header"]))
    edit(header)
    arrays["header"] = np.array(json.dumps(header))
    arrays["checksum"] = np.array(checksum(arrays))
    np.savez(path, **arrays)


def test_a_checkpoint_of_the_old_observer_name_resumes(tmp_path):
    # checkpoints written before the observer was renamed list it as "Checkpoint"
    # (framework.checkpoint.RENAMED_OBSERVERS): they resume, to the same state
    first = make_sim(tmp_path)
    first.run(strain=0.01)
    path = tmp_path / "checkpoint.npz"

    def rename(to):
        def edit(header):
            assert header["observers"][-1]["class"] in ("CheckpointWriter", "Checkpoint")
            header["observers"][-1]["class"] = to

        return edit

    rewrite_header(path, rename("Checkpoint"))
    resumed = make_sim(tmp_path / "again")
    restore(resumed, read_checkpoint(path))
    assert np.array_equal(resumed.state.positions, first.state.positions)
    rewrite_header(path, rename("Checkpointer"))  # any other name is refused
    with pytest.raises(ConfigError, match="observers differ"):
        restore(make_sim(tmp_path / "third"), read_checkpoint(path))


def test_loop_records_of_an_older_checkpoint_resume_to_the_end(tmp_path):
    # loop records written before count_<l> and cycle_rank existed (loopdem before the
    # layered tree): the resumed run finishes, its arrays NaN where the keys were missing
    first = make_sim(tmp_path)
    first.run(strain=0.02)
    path = tmp_path / "checkpoint.npz"
    dropped = {"cycle_rank"} | {f"count_{order}" for order in range(3, 9)}
    old = []

    def drop_keys(header):
        loops = next(o for o in header["observers"] if o["class"] == "Loops")
        for record in loops["state"]["records"]:
            old.append({k: v for k, v in record.items() if k not in dropped})
        loops["state"]["records"] = old

    rewrite_header(path, drop_keys)
    resumed = make_sim(tmp_path / "again")
    restore(resumed, read_checkpoint(path))
    resumed.run(strain=0.02)  # two more samples
    columns = next(o for o in resumed.observers if isinstance(o, Loops)).as_arrays()
    assert len(old) == 2 and len(columns["strain"]) == 4
    assert columns["count_3"].dtype == np.float64 and columns["step"].dtype == np.int64
    assert np.isnan(columns["count_3"][:2]).all() and np.isfinite(columns["count_3"][2:]).all()
    assert np.array_equal(columns["n_3"][:2], [r["n_3"] for r in old])


def test_sigterm_finishes_the_step_and_checkpoints(tmp_path):
    sim = make_sim(tmp_path, every=1.0)
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGTERM))
    timer.start()
    try:
        with pytest.raises(RunInterrupted, match="SIGTERM"):
            sim.run(strain=10.0, handle_signals=True)
    finally:
        timer.cancel()
    checkpoint = read_checkpoint(tmp_path)
    assert checkpoint.header["status"] == "interrupted"
    assert checkpoint.step == sim.state.step > 0
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # handler restored


def test_walltime_limit_stops_like_an_interrupt(tmp_path):
    sim = make_sim(tmp_path, every=1.0)
    with pytest.raises(RunInterrupted, match="wall-clock"):
        sim.run(strain=10.0, walltime=0.5)
    assert read_checkpoint(tmp_path).header["status"] == "interrupted"


def test_numerical_failure_writes_a_failed_checkpoint(tmp_path):
    sim = make_sim(tmp_path, every=1.0, step_rule=StepRule(fixed_dt=0.05))
    with pytest.raises(InstabilityError):
        sim.run(strain=5.0)
    failed = read_checkpoint(tmp_path / "checkpoint.failed.npz")
    assert failed.header["status"] == "failed"
    assert not (tmp_path / "checkpoint.npz").exists()  # no good state was ever saved


class Broken(Rheology):
    """An observer whose on_end fails."""

    def on_end(self, summary):
        raise OSError("disk full")


class Closing(Rheology):
    def on_end(self, summary):
        self.closed_with = summary.status


def test_every_observer_is_closed_whatever_fails(tmp_path):
    # an unexpected exception inside the run still reaches every on_end, and one failing
    # on_end does not stop the others from closing
    sim = make_sim(tmp_path)
    closing = Closing(every=0.005)
    sim.observers = []
    sim.attach(Broken(every=0.005))
    sim.attach(closing)

    def explode(*args):
        raise ZeroDivisionError("a bug in a model")

    sim.models[1].contribute = explode
    sim._motion = None
    with pytest.raises(ZeroDivisionError):
        sim.run(strain=0.01)
    assert closing.closed_with == "failed"


def damage(path, how):
    data = bytearray(path.read_bytes())
    if how == "truncate":
        data = data[: len(data) // 2]
    elif how == "flip":
        data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))


def rewrite_with_other_positions(path):
    # a well-formed archive whose contents no longer match the stored checksum
    with np.load(path) as stored:
        arrays = {k: stored[k] for k in stored.files}
    arrays["positions"] = arrays["positions"] + 1e-12
    np.savez(path, **arrays)


@pytest.mark.parametrize("how", ["truncate", "flip", "contents"])
def test_a_damaged_checkpoint_falls_back_to_the_previous_one(tmp_path, how):
    sim = make_sim(tmp_path, every=0.01)
    sim.run(strain=0.03)
    previous = read_checkpoint(tmp_path / "checkpoint.prev.npz")
    latest = tmp_path / "checkpoint.npz"
    if how == "contents":
        rewrite_with_other_positions(latest)
    else:
        damage(latest, how)
    with pytest.warns(LoopdemWarning, match="checkpoint.npz.*continuing from the previous"):
        found = read_checkpoint(tmp_path)
    assert found.path.name == "checkpoint.prev.npz" and found.step == previous.step
    with pytest.raises(ConfigError, match="checkpoint.npz"):
        read_checkpoint(latest)


def test_both_checkpoints_damaged_names_both(tmp_path):
    sim = make_sim(tmp_path, every=0.01)
    sim.run(strain=0.02)
    damage(tmp_path / "checkpoint.npz", "truncate")
    rewrite_with_other_positions(tmp_path / "checkpoint.prev.npz")
    with pytest.raises(ConfigError) as error:
        read_checkpoint(tmp_path)
    message = str(error.value)
    assert "checkpoint.npz: unreadable" in message
    assert "checkpoint.prev.npz: its checksum does not match" in message


def test_checksum_covers_every_entry():
    arrays = {"a": np.arange(4.0), "header": np.array("{}")}
    reference = checksum(arrays)
    assert checksum({**arrays, "checksum": np.array("x")}) == reference  # itself excluded
    for changed in (
        {"a": np.arange(4.0) + 1e-300},
        {"a": np.arange(4.0).astype(np.float32)},
        {"a": np.arange(4.0).reshape(2, 2)},
        {"b": np.arange(4.0)},
    ):
        other = {"header": arrays["header"], **changed}
        assert checksum(other) != reference, changed


@pytest.mark.parametrize(
    "content, found",
    [
        (bytes(range(256)) * 4, "a file of another kind"),
        (b"step,strain\n1,0.1\n", "a text file"),
        (b"", "an empty file"),
        ("npy", "a single numpy array"),
        ("npz", "without the header entry"),
    ],
)
def test_a_file_that_is_no_checkpoint_is_named_with_what_was_expected(tmp_path, content, found):
    # a user points loopdem at the wrong file: the message names it and what a checkpoint
    # is, never numpy's hint about unpickling (allow_pickle) or a bare KeyError
    path = tmp_path / "checkpoint.npz"
    if content == "npy":
        with open(path, "wb") as handle:
            np.save(handle, np.arange(3))
    elif content == "npz":
        with open(path, "wb") as handle:
            np.savez(handle, positions=np.arange(3.0))
    else:
        path.write_bytes(content)
    with pytest.raises(ConfigError) as error:
        read_checkpoint(path)
    message = str(error.value)
    assert f"not a loopdem checkpoint ({path})" in message
    assert found in message
    assert "pickle" not in message and "KeyError" not in message
