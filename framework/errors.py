"""Exceptions raised by loopdem.

Every error names the problem and, where there is one, the parameter to change.
"""

from __future__ import annotations


class LoopdemError(Exception):
    """Base class of every error raised on purpose by loopdem."""


class ConfigError(LoopdemError, ValueError):
    """A scene or sweep file is malformed or physically inconsistent."""


class InstabilityError(LoopdemError, RuntimeError):
    """The integration became unstable (overlap beyond the limit, non-finite values).

    The message names the quantity that failed, its value, the limit and the
    parameter a user should change (usually ``disp_max`` or the spring constants).
    """


class SolverError(LoopdemError, RuntimeError):
    """The resistance matrix could not be factorised or the shear rate not solved."""
