"""Ctrl-C during compiled work is noted and raised at a safe point (framework.interrupts).

The tests set SIGINT to Python's default handler themselves, so that they pass
whatever the disposition pytest inherited (a shell ignores SIGINT for a job it
starts with ``&``: ``bash -c 'python -m pytest tests/test_interrupts.py & wait $!'``,
as CI runs them). The last test checks what an inherited ignored SIGINT does: it
stays ignored, in the packing build and in the run loop, and SIGTERM still stops a
run.
"""

from __future__ import annotations

import os
import signal

import pytest
from helpers import tiny_scene

from framework.errors import RunInterrupted
from framework.interrupts import check_interrupt, deferred_interrupt, sigint_ignored
from framework.observer import Observer
from workflows.build import build_simulation


@pytest.fixture(autouse=True)
def sigint_as_at_a_terminal():
    """SIGINT raises KeyboardInterrupt during the test, as in an interactive Python."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def interrupt_self():
    """SIGINT to this process; Python runs its handler right after the call returns."""
    os.kill(os.getpid(), signal.SIGINT)


def test_a_ctrl_c_waits_for_the_next_check():
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_interrupt():
            interrupt_self()
            reached.append("after the signal")  # not raised where the signal landed
            check_interrupt()
            reached.append("after the check")
    assert reached == ["after the signal"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_unchecked_ctrl_c_is_raised_when_the_block_ends():
    with pytest.raises(KeyboardInterrupt):
        with deferred_interrupt():
            interrupt_self()
    with deferred_interrupt():
        check_interrupt()  # a new block starts clean


def test_a_second_ctrl_c_raises_at_once():
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_interrupt():
            interrupt_self()
            reached.append("first")
            interrupt_self()
            reached.append("second")
    assert reached == ["first"]


def test_a_callers_own_handler_is_left_alone():
    seen = []
    previous = signal.signal(signal.SIGINT, lambda number, frame: seen.append(number))
    try:
        with deferred_interrupt():
            interrupt_self()
            check_interrupt()  # the caller's handler got it, nothing is pending here
    finally:
        signal.signal(signal.SIGINT, previous)
    assert seen == [signal.SIGINT]


class SignalsToSelf(Observer):
    """Sends this process SIGINT at its first sample, SIGTERM at its second."""

    name = "signals"

    def __init__(self) -> None:
        super().__init__(every=0.01)
        self.sent: list[signal.Signals] = []

    def on_sample(self, snapshot) -> None:
        number = (signal.SIGINT, signal.SIGTERM)[min(len(self.sent), 1)]
        self.sent.append(number)
        os.kill(os.getpid(), number)


def test_an_ignored_sigint_stays_ignored_and_sigterm_still_stops_a_run(tmp_path):
    # a background job inherits SIG_IGN: the terminal's Ctrl-C is not for it. The block
    # and the run loop leave it so; the run stops at the SIGTERM, not at the SIGINT
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    assert sigint_ignored()
    with deferred_interrupt():
        interrupt_self()
        check_interrupt()  # nothing noted: the signal was ignored
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    sim = build_simulation(tiny_scene(observers=[]), tmp_path)
    sender = SignalsToSelf()
    sim.attach(sender)
    with pytest.raises(RunInterrupted, match="SIGTERM"):
        sim.run(strain=1.0, handle_signals=True)
    assert sender.sent == [signal.SIGINT, signal.SIGTERM]
    assert sim.state.strain == pytest.approx(0.02, abs=1e-3)  # stopped at the second sample
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
