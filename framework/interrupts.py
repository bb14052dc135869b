"""Ctrl-C during long compiled work: note it, then raise it where it is safe.

Python runs a signal handler only between bytecodes of the main thread, and a
``KeyboardInterrupt`` raised while a numba dispatcher is preparing or boxing a
call can be reported as a ``SystemError`` or dropped altogether (measured: a
packing build of 10^6 particles ignored Ctrl-C for minutes). Inside
:func:`deferred_interrupt`, SIGINT only sets a flag; the long loops call
:func:`check_interrupt` between their numba calls, which raises the
``KeyboardInterrupt`` there, and the context raises it on exit if nobody did.
A second Ctrl-C raises at once.

An ignored SIGINT is respected, here and in the run loop
(:meth:`framework.simulation.Simulation.run` with ``handle_signals``): a process
that inherits SIG_IGN for SIGINT -- a job a non-interactive shell starts with
``&``, or under ``nohup`` -- is not stopped by the terminal's Ctrl-C, which is not
meant for it. SIGTERM is always handled by the run loop (it finishes the step,
checkpoints and closes the logs), so ``kill PID`` stops any run cleanly:
:class:`StopRequest` is the handler the run loop holds.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

_pending: list[list[bool]] = []


@contextlib.contextmanager
def deferred_interrupt() -> Iterator[None]:
    """In the block SIGINT sets a flag; :func:`check_interrupt` raises it as KeyboardInterrupt.

    Only in the main thread and only over Python's default handler: a caller's
    own handler (e.g. the run loop's) and an ignored SIGINT (:func:`sigint_ignored`)
    are left alone; nested blocks share the outer flag.

    Examples
    --------
    >>> with deferred_interrupt():
    ...     check_interrupt()  # nothing pending: returns
    """
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield
        return
    flag = [False]

    def note(number: int, frame: Any) -> None:
        if flag[0]:  # a second Ctrl-C: at once, wherever Python is
            raise KeyboardInterrupt
        flag[0] = True

    previous = signal.signal(signal.SIGINT, note)
    _pending.append(flag)
    try:
        yield
    finally:
        _pending.remove(flag)
        signal.signal(signal.SIGINT, previous)
    if flag[0]:
        raise KeyboardInterrupt


def sigint_ignored() -> bool:
    """True if SIGINT is ignored (SIG_IGN, e.g. inherited by a background job): leave it so.

    Examples
    --------
    >>> import signal
    >>> previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    >>> sigint_ignored()
    True
    >>> _ = signal.signal(signal.SIGINT, previous)
    """
    return signal.getsignal(signal.SIGINT) is signal.SIG_IGN


def check_interrupt() -> None:
    """Raise KeyboardInterrupt if SIGINT arrived inside a :func:`deferred_interrupt` block."""
    if any(flag[0] for flag in _pending):
        raise KeyboardInterrupt


class StopRequest:
    """Turn SIGINT / SIGTERM into a stop request checked between steps.

    An ignored SIGINT is left ignored (:func:`sigint_ignored`). :meth:`Simulation.run
    <framework.simulation.Simulation.run>` holds one while it steps: ``reason`` and
    ``signal_number`` are set by the first signal, and the run stops after its step.
    """

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.reason: str | None = None
        self.signal_number: int | None = None
        self._previous: dict[int, Any] = {}

    def _handler(self, number: int, frame: Any) -> None:
        self.signal_number = number
        self.reason = f"received {signal.Signals(number).name}"

    def __enter__(self) -> StopRequest:
        if self.enabled and threading.current_thread() is threading.main_thread():
            numbers = (signal.SIGTERM,) if sigint_ignored() else (signal.SIGINT, signal.SIGTERM)
            for number in numbers:
                self._previous[number] = signal.signal(number, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        for number, handler in self._previous.items():
            signal.signal(number, handler)
        self._previous.clear()
