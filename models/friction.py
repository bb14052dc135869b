"""Friction laws of the linear-spring contact (PHYSICS.md §6.4).

A friction law decides, for each contact after the springs are updated, the
friction state (not frictional / static / sliding) and rescales the tangential
stretch to the Coulomb bound when the spring force exceeds it. It only sees the
spring normal force (dashpot excluded, as LF_DEM).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from framework.state import NOT_FRICTIONAL, SLIDING, STATIC


class FrictionLaw:
    """Base class: maps (normal force, stretch) to (rescaled stretch, state)."""

    name: str = "friction"

    def coulomb_bound(self, normal_force: np.ndarray, previous_state: np.ndarray) -> np.ndarray:
        """Largest tangential force per contact [F0]; negative where friction is off."""
        raise NotImplementedError

    def apply(
        self,
        normal_force: np.ndarray,
        stretch: np.ndarray,
        tangential_stiffness: np.ndarray,
        previous_state: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Apply the law to every contact.

        Parameters
        ----------
        normal_force : (M,) float
            Spring normal force ``kn a_bar d`` [F0].
        stretch : (M, 2) float
            Tangential stretch after the increment and projection [a].
        tangential_stiffness : (M,) float
            ``kt a_bar`` per contact [F0 / a].
        previous_state : (M,) int8
            Friction state after the previous step (``SLIDING`` selects the
            dynamic coefficient of :class:`Coulomb`).

        Returns
        -------
        stretch : (M, 2) float
            Stretch, zero where not frictional, at the bound where sliding [a].
        state : (M,) int8
            ``NOT_FRICTIONAL``, ``STATIC`` or ``SLIDING``.
        """
        bound = self.coulomb_bound(normal_force, previous_state)
        frictional = bound >= 0.0
        spring = tangential_stiffness * np.sqrt(np.einsum("ij,ij->i", stretch, stretch))
        sliding = frictional & (spring > bound)
        scale = np.where(sliding, bound / np.where(sliding, spring, 1.0), 1.0)
        scale = np.where(frictional, scale, 0.0)
        state = np.where(sliding, SLIDING, np.where(frictional, STATIC, NOT_FRICTIONAL))
        return stretch * scale[:, None], state.astype(np.int8)


class Coulomb(FrictionLaw):
    r"""Plain Coulomb friction: ``|F_t| <= mu F_n`` for every contact.

    Parameters
    ----------
    mu_static : float
        Static friction coefficient [dimensionless].
    mu_dynamic : float or None
        Coefficient used for a contact that slid at the previous step
        (default: equal to ``mu_static``, LF_DEM's default).
    """

    name = "coulomb"

    def __init__(self, mu_static: float, mu_dynamic: float | None = None) -> None:
        if mu_static < 0:
            raise ValueError(f"friction coefficient mu_static must be >= 0, got {mu_static}")
        self.mu_static = float(mu_static)
        self.mu_dynamic = self.mu_static if mu_dynamic is None else float(mu_dynamic)
        if self.mu_dynamic < 0:
            raise ValueError(f"friction coefficient mu_dynamic must be >= 0, got {mu_dynamic}")

    def coulomb_bound(self, normal_force: np.ndarray, previous_state: np.ndarray) -> np.ndarray:
        """``mu F_n`` with the dynamic coefficient after a sliding step [F0]."""
        mu = np.where(previous_state == SLIDING, self.mu_dynamic, self.mu_static)
        return mu * normal_force


class CriticalLoad(FrictionLaw):
    r"""Critical Load Model: friction only once ``F_n >= F0`` (PHYSICS.md §6.4).

    Below the critical load the contact is frictionless and its stretch is
    reset to zero. Above it the Coulomb bound is ``mu (F_n - F0)`` (LF_DEM,
    ``bound="mu_(Fn-F0)"``, default) or ``mu F_n`` (the seed paper's wording,
    ``bound="mu_Fn"``).

    Parameters
    ----------
    mu : float
        Friction coefficient [dimensionless].
    critical_load : float
        F0 [force unit]; 1 in loopdem's units.
    bound : {"mu_(Fn-F0)", "mu_Fn"}
        Which Coulomb bound applies above the critical load.

    Examples
    --------
    >>> import numpy as np
    >>> law = CriticalLoad(mu=1.0)
    >>> stretch, state = law.apply(np.array([100.0]), np.array([[0.03, 0.0]]),
    ...                            np.array([5000.0]), np.array([2], dtype=np.int8))
    >>> float(stretch[0, 0]), int(state[0])   # rescaled to |F_t| = 99
    (0.0198, 3)
    """

    name = "critical_load"

    def __init__(
        self,
        mu: float,
        critical_load: float = 1.0,
        bound: Literal["mu_(Fn-F0)", "mu_Fn"] = "mu_(Fn-F0)",
    ) -> None:
        if mu < 0:
            raise ValueError(f"friction coefficient mu must be >= 0, got {mu}")
        if not critical_load > 0:
            raise ValueError(f"critical_load must be > 0, got {critical_load}")
        if bound not in ("mu_(Fn-F0)", "mu_Fn"):
            raise ValueError(f"bound must be 'mu_(Fn-F0)' or 'mu_Fn', got {bound!r}")
        self.mu = float(mu)
        self.critical_load = float(critical_load)
        self.bound = bound

    def coulomb_bound(self, normal_force: np.ndarray, previous_state: np.ndarray) -> np.ndarray:
        """``mu (F_n - F0)`` or ``mu F_n`` above F0, -1 (friction off) below [F0]."""
        excess = normal_force if self.bound == "mu_Fn" else normal_force - self.critical_load
        return np.where(normal_force >= self.critical_load, self.mu * excess, -1.0)
