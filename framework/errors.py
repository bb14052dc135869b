"""Exceptions raised by loopdem.

Every error names the problem and, where there is one, the parameter to change.
"""

from __future__ import annotations


class LoopdemError(Exception):
    """Base class of every error raised on purpose by loopdem."""


class LoopdemWarning(UserWarning):
    """Something a user should know that does not stop the command (the CLI prints one line)."""


class ConfigError(LoopdemError, ValueError):
    """A scene or sweep file is malformed or physically inconsistent."""


class InstabilityError(LoopdemError, RuntimeError):
    """The integration became unstable (overlap beyond the limit, non-finite values).

    The message names the quantity that failed, its value, the limit and the
    parameter a user should change (usually ``disp_max`` or the spring constants).
    """


class SolverError(LoopdemError, RuntimeError):
    """The resistance matrix could not be factorised or the shear rate not solved."""


class ObserverError(LoopdemError, RuntimeError):
    """An observer raised: the run stopped cleanly (every observer closed, a final checkpoint).

    The message names the observer, the hook (``on_start``, ``on_sample``,
    ``on_end``) and the original error, which is kept as ``__cause__``.

    Parameters
    ----------
    message : str
        What failed.
    observer : str
        The observer's class name.
    """

    def __init__(self, message: str, observer: str = "") -> None:
        super().__init__(message)
        self.observer = observer


class WriteError(LoopdemError):
    """A file could not be written while a command ran (a full disk, read-only, a quota).

    The message names the folder, the file and the cause in words
    (:func:`framework.atomic_files.write_failure`); the command exits with 74.

    Parameters
    ----------
    message : str
        What failed.
    folder : str
        The folder being written.
    code : int or None
        The ``errno`` of the failed write.
    fix : str
        What to do about it (``"free some space"``).
    """

    def __init__(
        self, message: str, folder: str = "", code: int | None = None, fix: str = "fix the cause"
    ) -> None:
        super().__init__(message)
        self.folder = folder
        self.code = code
        self.fix = fix


class RunInterrupted(LoopdemError):
    """A run stopped early on request (SIGINT, SIGTERM or its wall-clock limit).

    The current step was finished and every observer's ``on_end`` was called, so
    logs are closed and a CheckpointWriter has written the state to resume from.
    """

    def __init__(self, reason: str, signal_number: int | None = None) -> None:
        super().__init__(reason)
        self.signal_number = signal_number
