"""One-body Stokes drag (PHYSICS.md §3)."""

from __future__ import annotations

from framework.forces import Evaluation, ForceModel


class StokesDrag(ForceModel):
    r"""Stokes drag on each sphere, the diagonal of R_FU.

    .. math::

        F_i = -6\pi\eta_0 a_i (U_i - u^\infty(x_i)),\qquad
        T_i = -8\pi\eta_0 a_i^3 (\Omega_i - \Omega^\infty)

    In code units (6 pi eta0 = 1) the diagonal is ``coefficient * (a, a, 4 a^3 / 3)``.

    Parameters
    ----------
    coefficient : float
        LF_DEM's ``sd_coeff`` [dimensionless]; 1 for the physics of the seed.

    Examples
    --------
    >>> StokesDrag().coefficient
    1.0
    """

    name = "stokes_drag"

    def __init__(self, coefficient: float = 1.0) -> None:
        if not coefficient > 0:
            raise ValueError(f"stokes_drag coefficient must be > 0, got {coefficient}")
        self.coefficient = float(coefficient)

    def contribute(self, evaluation: Evaluation) -> None:
        """Add the drag diagonal (a, a, 4 a^3 / 3) x coefficient [6 pi eta0 a^p]."""
        a = evaluation.state.radii
        evaluation.drag[:, 0] += self.coefficient * a
        evaluation.drag[:, 1] += self.coefficient * a
        evaluation.drag[:, 2] += self.coefficient * (4.0 / 3.0) * a**3
