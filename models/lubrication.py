"""Regularised pairwise lubrication (PHYSICS.md §4): squeeze, shear and pump modes.

The model adds, for every pair with ``0 < xi < cutoff_gap``, the 6x6 block of
R_FU, the strain forcing R_FE:E (a rate-proportional source named
``"lubrication"``) and the strain stresslet R_SE:E (its direct stress); the
stresslet -R_SU.V of any velocity field is :meth:`Lubrication.induced_stress`
(of several fields at once: :meth:`Lubrication.induced_stresses`, a dot product with
per-particle weights accumulated in the same pass over the pairs as the blocks).
Pairs in contact (``xi <= 0``) carry no lubrication: the contact dashpot takes
over (§6.2). The per-pair numbers come from the pure kernels of
:mod:`models.lubrication_kernels`; this module is the loop over pairs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit

from framework.forces import Evaluation, ForceModel, Source
from models.lubrication_kernels import (
    N_PAIR_COEFFICIENTS,
    PREFACTOR_CACHE_SIZE,
    lubrication_is_active,
    lubrication_model_flag,
    pair_prefactors,
    pair_resistance_block,
    rotation_stresslet_flag,
    scale_by_gap,
    shear_forces_torques,
    shear_strain_stresslets,
    velocity_stresslet_map,
)


@njit(cache=True)
def _lubrication_system(
    i: np.ndarray,
    j: np.ndarray,
    normal: np.ndarray,
    reduced_gap: np.ndarray,
    radii: np.ndarray,
    regularization: float,
    model: int,
    rotation_stresslet: int,
    n_particles: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    m = len(i)
    coefficients = np.empty((m, N_PAIR_COEFFICIENTS))
    blocks = np.empty((m, 6, 6))
    forcing = np.zeros((n_particles, 3))
    stress = np.zeros((2, 2))
    weights = np.zeros((n_particles, 3, 3))
    pair_out = np.empty((2, 3))
    pair_map = np.empty((6, 3))
    cache_radii = np.empty((PREFACTOR_CACHE_SIZE, 2))
    cache = np.empty((PREFACTOR_CACHE_SIZE, N_PAIR_COEFFICIENTS))
    cached = 0
    scratch = np.empty(N_PAIR_COEFFICIENTS)
    for c in range(m):
        a, b = i[c], j[c]
        nx, ny = normal[c, 0], normal[c, 1]
        prefactors, cached = pair_prefactors(radii[a], radii[b], cache_radii, cache, cached,
                                             scratch)  # fmt: skip
        scale_by_gap(prefactors, reduced_gap[c], regularization, model, coefficients[c])
        pair_resistance_block(coefficients[c], nx, ny, blocks[c])
        shear_forces_torques(coefficients[c], nx, ny, 1.0, pair_out)
        for k in range(3):
            forcing[a, k] += pair_out[0, k]
            forcing[b, k] += pair_out[1, k]
        shear_strain_stresslets(coefficients[c], nx, ny, 1.0, pair_out)
        stress[0, 0] += pair_out[0, 0] + pair_out[1, 0]
        stress[0, 1] += pair_out[0, 1] + pair_out[1, 1]
        stress[1, 1] += pair_out[0, 2] + pair_out[1, 2]
        velocity_stresslet_map(coefficients[c], nx, ny, rotation_stresslet, pair_map)
        for k in range(3):
            for component in range(3):
                weights[a, k, component] += pair_map[k, component]
                weights[b, k, component] += pair_map[3 + k, component]
    stress[1, 0] = stress[0, 1]
    return coefficients, blocks, forcing, stress, weights


@dataclass(frozen=True)
class LubricationProducts:
    """Per-evaluation lubrication data.

    Attributes
    ----------
    pair_index : (K,) int
        Rows of the pair table that are lubricated.
    coefficients : (K, 36) float
        Their coefficient arrays (:mod:`models.lubrication_kernels`).
    stresslet_weights : (N, 3, 3) float
        ``W[p, k, c]``: stresslet component c (xx, xy, yy) summed over the pairs per
        unit of unknown k (v_x, v_y, w_z) of particle p [F0 a per a gd0, gd0]
        (:func:`~models.lubrication_kernels.velocity_stresslet_map` accumulated).
    """

    pair_index: np.ndarray
    coefficients: np.ndarray
    stresslet_weights: np.ndarray


class Lubrication(ForceModel):
    r"""Pairwise lubrication, leading singular terms, regularised at contact.

    With ``eps = xi + delta_L`` the X functions (squeeze) carry ``1/eps`` and
    the Y functions (shear, pump) ``ln(1/eps)``; Jeffrey & Onishi's
    lambda-dependent coefficients (PHYSICS.md §4.2–4.3). Active for
    ``0 < xi < cutoff_gap``.

    Parameters
    ----------
    regularization : float
        delta_L [dimensionless] (LF_DEM ``lub_reduce_parameter``, default 1e-3).
    cutoff_gap : float
        xi_max, the reduced gap beyond which lubrication is off (default 0.5).
    mode : {"tangential", "normal"}
        ``"tangential"``: squeeze, shear and pump modes; ``"normal"``: XA, XG, XM only.
    rotation_stresslet : {"jeffrey", "lfdem"}
        Coefficients of the rotational stresslet terms: Jeffrey's YH (default,
        reciprocal) or LF_DEM's YM (to reproduce LF_DEM numbers; §4.4).

    Examples
    --------
    >>> Lubrication().reduced_gap_range
    0.5
    """

    name = "lubrication"
    adds_pair_resistance = True

    def __init__(
        self,
        regularization: float = 1e-3,
        cutoff_gap: float = 0.5,
        mode: Literal["tangential", "normal"] = "tangential",
        rotation_stresslet: Literal["jeffrey", "lfdem"] = "jeffrey",
    ) -> None:
        if not 0 < regularization < 1:
            raise ValueError(f"lubrication regularization must be in (0, 1), got {regularization}")
        if not 0 < cutoff_gap < 1:
            raise ValueError(f"lubrication cutoff_gap must be in (0, 1), got {cutoff_gap}")
        self.regularization = float(regularization)
        self.cutoff_gap = float(cutoff_gap)
        self.reduced_gap_range = self.cutoff_gap
        self.mode = mode
        self.rotation_stresslet = rotation_stresslet
        self._mode_flag = lubrication_model_flag(mode)
        self._rotation_flag = rotation_stresslet_flag(rotation_stresslet)

    def contribute(self, evaluation: Evaluation) -> None:
        """Add pair blocks, the strain forcing and the strain stresslet of active pairs."""
        pairs = evaluation.pairs
        xi = pairs.reduced_gap
        index = np.flatnonzero(lubrication_is_active(xi, self.cutoff_gap))
        n = evaluation.state.n_particles
        coefficients, blocks, forcing, stress, weights = _lubrication_system(
            pairs.i[index],
            pairs.j[index],
            pairs.normal[index],
            xi[index],
            evaluation.state.radii,
            self.regularization,
            self._mode_flag,
            self._rotation_flag,
            n,
        )
        evaluation.products[self.name] = LubricationProducts(index, coefficients, weights)
        evaluation.add_pair_blocks(index, blocks)
        evaluation.add_source("lubrication", Source(forcing, stress, rate_proportional=True))

    def induced_stress(self, evaluation: Evaluation, velocity: np.ndarray) -> np.ndarray:
        """Stresslet sum -R_SU . V over active pairs [F0 a]."""
        return self.induced_stresses(evaluation, velocity[:, :, None])[0]

    def induced_stresses(self, evaluation: Evaluation, velocities: np.ndarray) -> np.ndarray:
        """Stresslet sums -R_SU . V_s [F0 a] of every column of ``velocities``.

        The stresslets are linear in the velocities, so each sum is the dot product
        of the field with the per-particle weights that :meth:`contribute` accumulated
        (no pass over the pairs here).
        """
        products = evaluation.products[self.name]
        assert isinstance(products, LubricationProducts)
        sums = np.einsum("pkc,pks->sc", products.stresslet_weights, velocities)
        stresses = np.empty((velocities.shape[2], 2, 2))
        stresses[:, 0, 0] = sums[:, 0]
        stresses[:, 0, 1] = stresses[:, 1, 0] = sums[:, 1]
        stresses[:, 1, 1] = sums[:, 2]
        return stresses
