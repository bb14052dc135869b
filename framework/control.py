"""Shear control: imposed rate or imposed stress (PHYSICS.md §5.3).

Everything is linear in the shear rate once positions and contact states are
fixed, so the stress is ``Sigma_0 + gd Sigma_1`` (rate-independent plus
per-unit-rate parts). Rate control fixes ``gd``; stress control solves
``Sigma_0,xy + gd Sigma_1,xy = sigma_target``.
"""

from __future__ import annotations

import math

from framework.errors import SolverError
from framework.units import STRESS_TO_SIGMA0


class Control:
    """Base class of the shear controls."""

    def shear_rate(self, rate_independent_xy: float, per_unit_rate_xy: float) -> float:
        """The shear rate [gd0] given the two parts of sigma_xy (internal units F0/a^2)."""
        raise NotImplementedError


class RateControl(Control):
    """Imposed shear rate.

    Parameters
    ----------
    shear_rate : float
        gd [gd0]; must be non-zero.
    """

    def __init__(self, shear_rate: float) -> None:
        if not math.isfinite(shear_rate) or shear_rate == 0:
            raise ValueError(f"rate control needs a finite non-zero shear_rate, got {shear_rate}")
        self.rate = float(shear_rate)

    def shear_rate(self, rate_independent_xy: float, per_unit_rate_xy: float) -> float:
        """Return the imposed rate."""
        return self.rate

    def __repr__(self) -> str:
        return f"RateControl(shear_rate={self.rate})"


class StressControl(Control):
    """Imposed shear stress (LF_DEM's algorithm, PHYSICS.md §5.3).

    Parameters
    ----------
    stress : float
        sigma~ = sigma_xy / sigma0 [sigma0]; must be positive.

    Examples
    --------
    >>> control = StressControl(stress=3.0)
    >>> round(control.shear_rate(0.0, 1.0 / (6 * 3.141592653589793)), 12)  # solvent only
    3.0
    """

    def __init__(self, stress: float) -> None:
        if not math.isfinite(stress) or not stress > 0:
            raise ValueError(f"stress control needs a positive stress (sigma0 units), got {stress}")
        self.stress = float(stress)
        self.target = self.stress / STRESS_TO_SIGMA0

    def shear_rate(self, rate_independent_xy: float, per_unit_rate_xy: float) -> float:
        """``gd = (sigma_target - Sigma_0,xy) / Sigma_1,xy``; errors if Sigma_1,xy <= 0."""
        if not per_unit_rate_xy > 0 or not math.isfinite(rate_independent_xy):
            raise SolverError(
                "stress control cannot solve the shear rate: the viscous response per unit "
                f"rate is {per_unit_rate_xy:.6g} (must be > 0) and the rate-independent stress "
                f"is {rate_independent_xy:.6g}; the configuration is probably unstable"
            )
        return (self.target - rate_independent_xy) / per_unit_rate_xy

    def __repr__(self) -> str:
        return f"StressControl(stress={self.stress})"
