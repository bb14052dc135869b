"""Pairwise lubrication kernels for 2D LF-DEM (PHYSICS.md §4, §6.2).

Pure numba kernels, one pair in, numbers out: no loop over pairs lives here.
An assembly loop calls them once per active pair.

Geometry and conventions (PHYSICS.md §0):

- ``n = (n_x, n_y)`` is the unit vector pointing FROM particle i TO particle j;
  the same ``n`` is used for all four blocks 11, 12, 21, 22 of the pair
  (1 = particle i, 2 = particle j). ``t = e_z x n = (-n_y, n_x)``.
- ``xi = 2 |r| / (a_i + a_j) - 2`` is the gap reduced by the mean radius and
  ``lambda = a_j / a_i`` the size ratio.
- Per-particle unknowns are ordered ``(v_x, v_y, w_z)``: the non-affine
  velocity ``v = U - u_inf`` and angular velocity ``w = Omega - Omega_inf``.
  A pair's 6x6 block uses ``(v_x,i, v_y,i, w_i, v_x,j, v_y,j, w_j)``.
- In-plane symmetric tensors (rate of strain, stresslets) are stored as
  triples ``(xx, xy, yy)``.

Units (PHYSICS.md §1): code units with ``6 pi eta0 = 1`` and lengths in the
small radius ``a``. Resistances are in ``6 pi eta0 a^p``: ``p = 1`` for
force/velocity (A), ``p = 2`` for force/angular velocity, torque/velocity and
stresslet/velocity (B, G), ``p = 3`` for torque/angular velocity and
stresslet/strain rate (C, H, M). Forces are in ``F0``, torques and stresslets in
``F0 a``, rates in ``gd0``.

Resistance model (PHYSICS.md §4.1, §4.3): only the leading singular terms of
Jeffrey & Onishi (1984) / Jeffrey (1992) are kept, regularised with
``delta_L``::

    eps = xi + delta_L
    G1  = 1 / eps                        (X functions of A, G, M)
    GL  = ln(1 / eps) if eps < 1 else 0  (Y functions of A, B, C, G, H, M)

The ``"tangential"`` model keeps all of them; the ``"normal"`` model keeps
only XA, XG, XM (every Y function is zero). Whether a pair is lubricated at all
(``0 < xi < xi_max``, :func:`lubrication_is_active`, the one numpy function here)
is the caller's decision; in contact the pair uses the dashpot of
:func:`dashpot_coefficients` with the same block kernel.

Coefficient array layout
------------------------
The 36 scalar functions of a pair live in a float64 array of length
:data:`N_PAIR_COEFFICIENTS`, in nine families of four entries each, ordered
``11, 12, 21, 22`` inside a family::

    XA11..XA22 =  0.. 3    YA11..YA22 =  4.. 7    YB11..YB22 =  8..11
    YC11..YC22 = 12..15    XG11..XG22 = 16..19    YG11..YG22 = 20..23
    YH11..YH22 = 24..27    XM11..XM22 = 28..31    YM11..YM22 = 32..35

The module-level integer constants (``XA11``, ``YB21``, ...) give each index;
``PAIR_COEFFICIENT_NAMES[k]`` is the name of entry ``k``. Inside a family the
entry ``ab`` (a, b in {1, 2}) sits at ``first + 2 (a - 1) + (b - 1)``.

Integer flags
-------------
``lubrication_model``: :data:`LUBRICATION_NORMAL` or
:data:`LUBRICATION_TANGENTIAL`. ``rotation_stresslet``:
:data:`ROTATION_STRESSLET_JEFFREY` (YH in the rotational stresslet terms,
Jeffrey 1992, reciprocal; the default) or :data:`ROTATION_STRESSLET_LFDEM`
(YM in their place, as LF_DEM does; PHYSICS.md §4.4). The Python helpers
:func:`lubrication_model_flag` and :func:`rotation_stresslet_flag` map the
configuration strings to these flags.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

# --------------------------------------------------------------------------
# Integer flags
# --------------------------------------------------------------------------

#: Lubrication model flag: keep only XA, XG, XM (all Y functions zero).
LUBRICATION_NORMAL = 0
#: Lubrication model flag: squeeze, shear and pump modes (PHYSICS.md default).
LUBRICATION_TANGENTIAL = 1

#: Rotation stresslet flag: Jeffrey (1992) YH coefficients (loopdem default).
ROTATION_STRESSLET_JEFFREY = 0
#: Rotation stresslet flag: LF_DEM's YM coefficients in the rotational terms.
ROTATION_STRESSLET_LFDEM = 1

_LUBRICATION_MODEL_FLAGS = {"normal": LUBRICATION_NORMAL, "tangential": LUBRICATION_TANGENTIAL}
_ROTATION_STRESSLET_FLAGS = {
    "jeffrey": ROTATION_STRESSLET_JEFFREY,
    "lfdem": ROTATION_STRESSLET_LFDEM,
}

# --------------------------------------------------------------------------
# Coefficient array layout
# --------------------------------------------------------------------------

XA11, XA12, XA21, XA22 = 0, 1, 2, 3
YA11, YA12, YA21, YA22 = 4, 5, 6, 7
YB11, YB12, YB21, YB22 = 8, 9, 10, 11
YC11, YC12, YC21, YC22 = 12, 13, 14, 15
XG11, XG12, XG21, XG22 = 16, 17, 18, 19
YG11, YG12, YG21, YG22 = 20, 21, 22, 23
YH11, YH12, YH21, YH22 = 24, 25, 26, 27
XM11, XM12, XM21, XM22 = 28, 29, 30, 31
YM11, YM12, YM21, YM22 = 32, 33, 34, 35

#: Length of a pair coefficient array.
N_PAIR_COEFFICIENTS = 36

#: Name of each entry of a pair coefficient array, by index.
PAIR_COEFFICIENT_NAMES = tuple(
    family + pair
    for family in ("XA", "YA", "YB", "YC", "XG", "YG", "YH", "XM", "YM")
    for pair in ("11", "12", "21", "22")
)


def lubrication_model_flag(name: str) -> int:
    """Integer flag of a lubrication model name.

    Parameters
    ----------
    name : str
        ``"tangential"`` (PHYSICS.md default) or ``"normal"``.

    Returns
    -------
    int
        :data:`LUBRICATION_TANGENTIAL` or :data:`LUBRICATION_NORMAL`.

    Raises
    ------
    ValueError
        If the name is not one of the two models.
    """
    try:
        return _LUBRICATION_MODEL_FLAGS[name]
    except KeyError:
        raise ValueError(
            f"lubrication_model must be 'tangential' or 'normal', got {name!r}"
        ) from None


def rotation_stresslet_flag(name: str) -> int:
    """Integer flag of a ``rotation_stresslet`` option value.

    Parameters
    ----------
    name : str
        ``"jeffrey"`` (YH coefficients, default) or ``"lfdem"`` (YM coefficients).

    Returns
    -------
    int
        :data:`ROTATION_STRESSLET_JEFFREY` or :data:`ROTATION_STRESSLET_LFDEM`.

    Raises
    ------
    ValueError
        If the name is not one of the two variants.
    """
    try:
        return _ROTATION_STRESSLET_FLAGS[name]
    except KeyError:
        raise ValueError(f"rotation_stresslet must be 'jeffrey' or 'lfdem', got {name!r}") from None


# --------------------------------------------------------------------------
# Lambda-dependent coefficients (PHYSICS.md §4.2; dimensionless)
# --------------------------------------------------------------------------


@njit(cache=True)
def g1_xa(size_ratio: float) -> float:
    """Squeeze coefficient ``g1_XA = 2 l^2 / (1+l)^3`` (Jeffrey & Onishi 1984).

    Parameters
    ----------
    size_ratio : float
        ``l = a_j / a_i`` [dimensionless].

    Returns
    -------
    float
        Coefficient of ``1/xi`` in ``X^A_11`` [dimensionless].
    """
    return 2.0 * size_ratio**2 / (1.0 + size_ratio) ** 3


@njit(cache=True)
def g2_ya(size_ratio: float) -> float:
    """Shear coefficient ``g2_YA = (4/15) l (2 + l + 2 l^2) / (1+l)^3``.

    Parameters
    ----------
    size_ratio : float
        ``l = a_j / a_i`` [dimensionless].

    Returns
    -------
    float
        Coefficient of ``ln(1/xi)`` in ``Y^A_11`` [dimensionless].
    """
    lam = size_ratio
    return (4.0 / 15.0) * lam * (2.0 + lam + 2.0 * lam * lam) / (1.0 + lam) ** 3


@njit(cache=True)
def g2_yb(size_ratio: float) -> float:
    """Translation-rotation coefficient ``g2_YB = -(1/5) l (4 + l) / (1+l)^2``.

    Parameters
    ----------
    size_ratio : float
        ``l = a_j / a_i`` [dimensionless].

    Returns
    -------
    float
        Coefficient of ``ln(1/xi)`` in ``Y^B_11`` [dimensionless].
    """
    lam = size_ratio
    return -0.2 * lam * (4.0 + lam) / (1.0 + lam) ** 2


@njit(cache=True)
def g2_yc(size_ratio: float) -> float:
    """Own-rotation coefficient ``g2_YC = (2/5) l / (1+l)``.

    Parameters
    ----------
    size_ratio : float
        ``l = a_j / a_i`` [dimensionless].

    Returns
    -------
    float
        Coefficient of ``ln(1/xi)`` in ``Y^C_11`` [dimensionless].
    """
    return 0.4 * size_ratio / (1.0 + size_ratio)


@njit(cache=True)
def g4_yc(size_ratio: float) -> float:
    """Cross-rotation coefficient ``g4_YC = (4/5) l^2 / (1+l)^4``.

    Parameters
    ----------
    size_ratio : float
        ``l = a_j / a_i`` [dimensionless].

    Returns
    -------
    float
        Coefficient of ``ln(1/xi)`` in ``Y^C_12`` [dimensionless].
    """
    return 0.8 * size_ratio**2 / (1.0 + size_ratio) ** 4


@njit(cache=True)
def g1_xg(size_ratio: float) -> float:
    """Strain-force coefficient ``g1_XG = 3 l^2 / (1+l)^3``.

    Parameters
    ----------
    size_ratio : float
        ``l = a_j / a_i`` [dimensionless].

    Returns
    -------
    float
        Coefficient of ``1/xi`` in ``X^G_11`` [dimensionless].
    """
    return 3.0 * size_ratio**2 / (1.0 + size_ratio) ** 3


@njit(cache=True)
def g2_yg(size_ratio: float) -> float:
    """Strain-force coefficient ``g2_YG = (1/10) l (4 - l + 7 l^2) / (1+l)^3``.

    Parameters
    ----------
    size_ratio : float
        ``l = a_j / a_i`` [dimensionless].

    Returns
    -------
    float
        Coefficient of ``ln(1/xi)`` in ``Y^G_11`` [dimensionless].
    """
    lam = size_ratio
    return 0.1 * lam * (4.0 - lam + 7.0 * lam * lam) / (1.0 + lam) ** 3


@njit(cache=True)
def g2_yh(size_ratio: float) -> float:
    """Strain-torque coefficient ``g2_YH = (1/10) l (2 - l) / (1+l)^2``.

    Parameters
    ----------
    size_ratio : float
        ``l = a_j / a_i`` [dimensionless].

    Returns
    -------
    float
        Coefficient of ``ln(1/xi)`` in ``Y^H_11`` [dimensionless].
    """
    lam = size_ratio
    return 0.1 * lam * (2.0 - lam) / (1.0 + lam) ** 2


@njit(cache=True)
def g5_yh(size_ratio: float) -> float:
    """Strain-torque coefficient ``g5_YH = (1/20) l^2 (1 + 7 l) / (1+l)^2``.

    Parameters
    ----------
    size_ratio : float
        ``l = a_j / a_i`` [dimensionless].

    Returns
    -------
    float
        Coefficient of ``ln(1/xi)`` in ``Y^H_12`` [dimensionless].
    """
    lam = size_ratio
    return 0.05 * lam * lam * (1.0 + 7.0 * lam) / (1.0 + lam) ** 2


@njit(cache=True)
def g1_xm(size_ratio: float) -> float:
    """Stresslet coefficient ``g1_XM = (6/5) l^2 / (1+l)^3``.

    Parameters
    ----------
    size_ratio : float
        ``l = a_j / a_i`` [dimensionless].

    Returns
    -------
    float
        Coefficient of ``1/xi`` in ``X^M_11`` [dimensionless].
    """
    return 1.2 * size_ratio**2 / (1.0 + size_ratio) ** 3


@njit(cache=True)
def g4_xm(size_ratio: float) -> float:
    """Stresslet coefficient ``g4_XM = (6/5) l^3 / (1+l)^3``.

    Parameters
    ----------
    size_ratio : float
        ``l = a_j / a_i`` [dimensionless].

    Returns
    -------
    float
        Coefficient of ``1/xi`` in ``X^M_12`` [dimensionless].
    """
    return 1.2 * size_ratio**3 / (1.0 + size_ratio) ** 3


@njit(cache=True)
def g2_ym(size_ratio: float) -> float:
    """Stresslet coefficient ``g2_YM = (6/25) l (1 - l + 4 l^2) / (1+l)^3``.

    Parameters
    ----------
    size_ratio : float
        ``l = a_j / a_i`` [dimensionless].

    Returns
    -------
    float
        Coefficient of ``ln(1/xi)`` in ``Y^M_11`` [dimensionless].
    """
    lam = size_ratio
    return 0.24 * lam * (1.0 - lam + 4.0 * lam * lam) / (1.0 + lam) ** 3


@njit(cache=True)
def g5_ym(size_ratio: float) -> float:
    """Stresslet coefficient ``g5_YM = (3/50) l^2 (7 - 10 l + 7 l^2) / (1+l)^3``.

    Parameters
    ----------
    size_ratio : float
        ``l = a_j / a_i`` [dimensionless].

    Returns
    -------
    float
        Coefficient of ``ln(1/xi)`` in ``Y^M_12`` [dimensionless].
    """
    lam = size_ratio
    return 0.06 * lam * lam * (7.0 - 10.0 * lam + 7.0 * lam * lam) / (1.0 + lam) ** 3


# --------------------------------------------------------------------------
# Activation and regularisation (PHYSICS.md §4.1)
# --------------------------------------------------------------------------


def lubrication_is_active(xi: Any, xi_max: float) -> Any:
    """Whether pairs are lubricated: ``0 < xi < xi_max`` (PHYSICS.md §4.1).

    At contact (``xi <= 0``) lubrication is off and the contact dashpot
    (:func:`dashpot_coefficients`) takes its place; beyond the cutoff the
    resistance is zero (no smoothing). The one statement of the rule:
    :class:`models.lubrication.Lubrication` selects its pairs with it.

    Parameters
    ----------
    xi : float or ndarray
        Reduced gaps ``h / a_bar`` [dimensionless].
    xi_max : float
        Cutoff ``lub_max_gap`` [dimensionless], must be < 1.

    Returns
    -------
    bool or ndarray of bool
        True where the lubrication kernels apply to the pair (elementwise).

    Examples
    --------
    >>> lubrication_is_active(np.array([-0.1, 0.0, 0.2, 0.5]), 0.5).tolist()
    [False, False, True, False]
    """
    return (xi > 0.0) & (xi < xi_max)


@njit(cache=True)
def regularised_gap_factors(xi: float, delta_l: float) -> tuple[float, float]:
    """Regularised singular factors ``G1 = 1/eps``, ``GL = ln(1/eps)``.

    With ``eps = xi + delta_L``; ``GL = 0`` when ``eps >= 1`` (PHYSICS.md §4.1).

    Parameters
    ----------
    xi : float
        Reduced gap [dimensionless].
    delta_l : float
        Regularisation ``lub_reduce_parameter`` [dimensionless], >= 0.

    Returns
    -------
    inverse_gap : float
        ``G1 = 1 / (xi + delta_L)`` [dimensionless].
    log_gap : float
        ``GL = ln(1 / (xi + delta_L))`` if ``xi + delta_L < 1``, else 0.

    Raises
    ------
    ValueError
        If ``xi + delta_L <= 0`` (the factors are undefined there).
    """
    eps = xi + delta_l
    if not eps > 0.0:
        raise ValueError("lubrication: xi + delta_L must be > 0")
    inverse_gap = 1.0 / eps
    log_gap = -np.log(eps) if eps < 1.0 else 0.0
    return inverse_gap, log_gap


# --------------------------------------------------------------------------
# Scalar resistance functions (PHYSICS.md §4.3; code units)
# --------------------------------------------------------------------------


@njit(cache=True)
def _fill_scalar_functions(
    a_i: float, a_j: float, inverse_factor: float, log_factor: float, out: np.ndarray
) -> None:
    """Write all 36 scalar functions with the given singular factors."""
    size_ratio = a_j / a_i
    inverse_ratio = a_i / a_j
    a_i2 = a_i * a_i
    a_j2 = a_j * a_j
    a_i3 = a_i2 * a_i
    a_j3 = a_j2 * a_j

    # Squeeze (normal translation): X^A, momentum-conserving pattern.
    squeeze = a_i * g1_xa(size_ratio) * inverse_factor
    out[XA11] = squeeze
    out[XA12] = -squeeze
    out[XA21] = -squeeze
    out[XA22] = squeeze

    # Shear (tangential translation): Y^A.
    shear = a_i * g2_ya(size_ratio) * log_factor
    out[YA11] = shear
    out[YA12] = -shear
    out[YA21] = -shear
    out[YA22] = shear

    # Translation-rotation coupling: Y^B (odd in n).
    coupling_i = (2.0 / 3.0) * a_i2 * g2_yb(size_ratio) * log_factor
    coupling_j = -(2.0 / 3.0) * a_j2 * g2_yb(inverse_ratio) * log_factor
    out[YB11] = coupling_i
    out[YB12] = -coupling_i
    out[YB21] = -coupling_j
    out[YB22] = coupling_j

    # Rotation: Y^C (X^C has no singular part).
    rotation_cross = ((a_i + a_j) ** 3 / 6.0) * g4_yc(size_ratio) * log_factor
    out[YC11] = (4.0 / 3.0) * a_i3 * g2_yc(size_ratio) * log_factor
    out[YC12] = rotation_cross
    out[YC21] = rotation_cross
    out[YC22] = (4.0 / 3.0) * a_j3 * g2_yc(inverse_ratio) * log_factor

    # Strain force / velocity stresslet: X^G, Y^G (odd in n).
    xg_i = (2.0 / 3.0) * a_i2 * g1_xg(size_ratio) * inverse_factor
    xg_j = (2.0 / 3.0) * a_j2 * g1_xg(inverse_ratio) * inverse_factor
    out[XG11] = xg_i
    out[XG12] = -xg_i
    out[XG21] = xg_j
    out[XG22] = -xg_j
    yg_i = (2.0 / 3.0) * a_i2 * g2_yg(size_ratio) * log_factor
    yg_j = (2.0 / 3.0) * a_j2 * g2_yg(inverse_ratio) * log_factor
    out[YG11] = yg_i
    out[YG12] = -yg_i
    out[YG21] = yg_j
    out[YG22] = -yg_j

    # Strain torque / rotation stresslet: Y^H.
    out[YH11] = (4.0 / 3.0) * a_i3 * g2_yh(size_ratio) * log_factor
    out[YH12] = (4.0 / 3.0) * a_i3 * g5_yh(size_ratio) * log_factor
    out[YH21] = (4.0 / 3.0) * a_j3 * g5_yh(inverse_ratio) * log_factor
    out[YH22] = (4.0 / 3.0) * a_j3 * g2_yh(inverse_ratio) * log_factor

    # Stresslet from strain: X^M, Y^M.
    xm_cross = (10.0 / 9.0) * a_i3 * g4_xm(size_ratio) * inverse_factor
    out[XM11] = (10.0 / 9.0) * a_i3 * g1_xm(size_ratio) * inverse_factor
    out[XM12] = xm_cross
    out[XM21] = xm_cross
    out[XM22] = (10.0 / 9.0) * a_j3 * g1_xm(inverse_ratio) * inverse_factor
    ym_cross = (10.0 / 9.0) * a_i3 * g5_ym(size_ratio) * log_factor
    out[YM11] = (10.0 / 9.0) * a_i3 * g2_ym(size_ratio) * log_factor
    out[YM12] = ym_cross
    out[YM21] = ym_cross
    out[YM22] = (10.0 / 9.0) * a_j3 * g2_ym(inverse_ratio) * log_factor


@njit(cache=True)
def lubrication_coefficients(
    a_i: float,
    a_j: float,
    xi: float,
    delta_l: float,
    lubrication_model: int,
    out: np.ndarray,
) -> np.ndarray:
    """Fill the 36 lubrication scalar functions of a pair (PHYSICS.md §4.3).

    Leading singular terms only, regularised by ``delta_L`` (§4.1): the X
    functions of A, G, M carry ``G1 = 1/(xi + delta_L)``, the Y functions of
    A, B, C, G, H, M carry ``GL = ln(1/(xi + delta_L))`` (0 if
    ``xi + delta_L >= 1``). For :data:`LUBRICATION_NORMAL` every Y function is
    zero. The activation rule ``0 < xi < xi_max`` is not applied here (see
    :func:`lubrication_is_active`).

    Parameters
    ----------
    a_i, a_j : float
        Radii of particles i and j [a].
    xi : float
        Reduced gap ``2 |r| / (a_i + a_j) - 2`` [dimensionless].
    delta_l : float
        Regularisation ``delta_L`` [dimensionless].
    lubrication_model : int
        :data:`LUBRICATION_TANGENTIAL` or :data:`LUBRICATION_NORMAL`.
    out : numpy.ndarray
        Float64 array of length :data:`N_PAIR_COEFFICIENTS`, overwritten with
        the layout of the module docstring. Units ``6 pi eta0 a^p`` with
        ``p = 1`` (XA, YA), 2 (YB, XG, YG), 3 (YC, YH, XM, YM).

    Returns
    -------
    numpy.ndarray
        ``out``.

    Raises
    ------
    ValueError
        If ``xi + delta_L <= 0`` or the model flag is unknown.
    """
    inverse_gap, log_gap = regularised_gap_factors(xi, delta_l)
    if lubrication_model == LUBRICATION_NORMAL:
        log_gap = 0.0
    elif lubrication_model != LUBRICATION_TANGENTIAL:
        raise ValueError("lubrication_model flag must be LUBRICATION_NORMAL or _TANGENTIAL")
    _fill_scalar_functions(a_i, a_j, inverse_gap, log_gap, out)
    return out


#: entries of a pair coefficient array that carry ``1/eps`` (the X families); the
#: others carry ``ln(1/eps)``
_INVERSE_GAP_ENTRY = np.array(
    [k - k % 4 in (XA11, XG11, XM11) for k in range(N_PAIR_COEFFICIENTS)], dtype=np.bool_
)

#: radius pairs whose gap-free coefficients :func:`pair_prefactors` keeps (bidisperse: 4)
PREFACTOR_CACHE_SIZE = 8


@njit(cache=True)
def pair_prefactors(
    a_i: float,
    a_j: float,
    cache_radii: np.ndarray,
    cache: np.ndarray,
    cached: int,
    scratch: np.ndarray,
) -> tuple[np.ndarray, int]:
    """The 36 scalar functions of a radius pair without their gap factors, kept per pair.

    The size-ratio functions are the same for every pair of the same two radii, so a
    loop over pairs computes them once per radius pair: row ``s < cached`` of ``cache``
    holds those of ``cache_radii[s]``. A new radius pair takes the next free row; when
    all are taken (a polydisperse packing), they are computed into ``scratch``.
    :func:`scale_by_gap` of the result equals :func:`lubrication_coefficients` bit for
    bit (the same products, in the same order, with the gap factors set to 1).

    Parameters
    ----------
    a_i, a_j : float
        Radii [a].
    cache_radii : (C, 2) float array
        The radius pairs of the cached rows.
    cache : (C, 36) float array
        Their functions.
    cached : int
        Rows in use.
    scratch : (36,) float array
        Used when the cache is full.

    Returns
    -------
    (36,) float array, int
        The functions, and the rows in use now.
    """
    for row in range(cached):
        if cache_radii[row, 0] == a_i and cache_radii[row, 1] == a_j:
            return cache[row], cached
    if cached == len(cache):
        _fill_scalar_functions(a_i, a_j, 1.0, 1.0, scratch)
        return scratch, cached
    cache_radii[cached, 0] = a_i
    cache_radii[cached, 1] = a_j
    _fill_scalar_functions(a_i, a_j, 1.0, 1.0, cache[cached])
    return cache[cached], cached + 1


@njit(cache=True)
def scale_by_gap(
    prefactors: np.ndarray, xi: float, delta_l: float, lubrication_model: int, out: np.ndarray
) -> np.ndarray:
    """The coefficients of a pair at reduced gap ``xi`` from its :func:`pair_prefactors`.

    The X families times ``1/(xi + delta_L)``, the Y families times ``ln(1/(xi +
    delta_L))`` (0 for :data:`LUBRICATION_NORMAL`); the same as
    :func:`lubrication_coefficients` of the pair.

    Parameters
    ----------
    prefactors : (36,) float array
        From :func:`pair_prefactors`.
    xi, delta_l : float
        Reduced gap and regularisation [dimensionless].
    lubrication_model : int
        :data:`LUBRICATION_TANGENTIAL` or :data:`LUBRICATION_NORMAL`.
    out : (36,) float array
        Overwritten (units of :func:`lubrication_coefficients`).

    Returns
    -------
    numpy.ndarray
        ``out``.
    """
    inverse_gap, log_gap = regularised_gap_factors(xi, delta_l)
    if lubrication_model == LUBRICATION_NORMAL:
        log_gap = 0.0
    elif lubrication_model != LUBRICATION_TANGENTIAL:
        raise ValueError("lubrication_model flag must be LUBRICATION_NORMAL or _TANGENTIAL")
    for k in range(N_PAIR_COEFFICIENTS):
        out[k] = prefactors[k] * (inverse_gap if _INVERSE_GAP_ENTRY[k] else log_gap)
    return out


@njit(cache=True)
def dashpot_coefficients(
    a_i: float,
    a_j: float,
    normal_coefficient: float,
    tangential_coefficient: float,
    out: np.ndarray,
) -> np.ndarray:
    """Fill the coefficient array of a contact dashpot (PHYSICS.md §6.2).

    The dashpot has the block structure of lubrication: the XA pattern with
    ``C_n`` in place of ``G1`` and the YA, YB, YC patterns with ``C_t`` in
    place of ``GL``; every G, H and M entry is zero (a dashpot has no strain
    forcing and no stresslet of its own). Pass the result to
    :func:`pair_resistance_block`. For example ``C_n = 4 kn tau_n`` or
    ``1/delta_L`` (lubrication at contact) and ``C_t = ln(1/delta_L)``.

    Parameters
    ----------
    a_i, a_j : float
        Radii of particles i and j [a].
    normal_coefficient : float
        ``C_n`` [dimensionless, multiplies the XA pattern].
    tangential_coefficient : float
        ``C_t`` [dimensionless, multiplies the YA, YB, YC patterns].
    out : numpy.ndarray
        Float64 array of length :data:`N_PAIR_COEFFICIENTS`, overwritten.
        The normal dashpot ``beta_n = out[XA11]`` is in ``6 pi eta0 a``.

    Returns
    -------
    numpy.ndarray
        ``out``.
    """
    _fill_scalar_functions(a_i, a_j, normal_coefficient, tangential_coefficient, out)
    for index in range(XG11, N_PAIR_COEFFICIENTS):
        out[index] = 0.0
    return out


# --------------------------------------------------------------------------
# The 6x6 pair block of R_FU (PHYSICS.md §4.4, §4.5)
# --------------------------------------------------------------------------


@njit(cache=True)
def fill_pair_block(
    squeeze: np.ndarray,
    shear: np.ndarray,
    coupling: np.ndarray,
    rotation: np.ndarray,
    nx: float,
    ny: float,
    block: np.ndarray,
) -> np.ndarray:
    """Write the 6x6 pair block of R_FU from its four coefficient families.

    Generic in the coefficient families, so lubrication (G1, GL) and the
    contact dashpot (C_n, C_t) share it. With ``P = n n^T``, ``Q = I - P`` and
    ``m = (n_y, -n_x)`` the 3x3 sub-block ``ab`` (rows of particle a, columns
    of particle b; PHYSICS.md §4.5) is::

        [ X_ab P + Y^A_ab Q   |  Y^B_ba m^T ]
        [ Y^B_ab m            |  Y^C_ab     ]

    Unknown order ``(v_x,i, v_y,i, w_i, v_x,j, v_y,j, w_j)``; the block is
    symmetric. The pair force on the particles is ``-block @ velocities``.

    Parameters
    ----------
    squeeze : numpy.ndarray
        ``(X11, X12, X21, X22)``: XA-like normal coefficients
        [6 pi eta0 a].
    shear : numpy.ndarray
        ``(YA11, YA12, YA21, YA22)`` [6 pi eta0 a].
    coupling : numpy.ndarray
        ``(YB11, YB12, YB21, YB22)`` [6 pi eta0 a^2].
    rotation : numpy.ndarray
        ``(YC11, YC12, YC21, YC22)`` [6 pi eta0 a^3].
    nx, ny : float
        Unit vector from i to j.
    block : numpy.ndarray
        Float64 array of shape (6, 6), overwritten.

    Returns
    -------
    numpy.ndarray
        ``block``.
    """
    p_xx = nx * nx
    p_xy = nx * ny
    p_yy = ny * ny
    m_x = ny
    m_y = -nx
    for a in range(2):
        for b in range(2):
            ab = 2 * a + b  # index of entry "ab" inside a family
            ba = 2 * b + a
            row = 3 * a
            col = 3 * b
            normal = squeeze[ab]
            tangential = shear[ab]
            block[row, col] = normal * p_xx + tangential * (1.0 - p_xx)
            block[row, col + 1] = (normal - tangential) * p_xy
            block[row + 1, col] = (normal - tangential) * p_xy
            block[row + 1, col + 1] = normal * p_yy + tangential * (1.0 - p_yy)
            # force on a from rotation of b: transpose of torque on b from translation of a
            block[row, col + 2] = coupling[ba] * m_x
            block[row + 1, col + 2] = coupling[ba] * m_y
            # torque on a from translation of b
            block[row + 2, col] = coupling[ab] * m_x
            block[row + 2, col + 1] = coupling[ab] * m_y
            block[row + 2, col + 2] = rotation[ab]
    return block


@njit(cache=True)
def pair_resistance_block(
    coefficients: np.ndarray, nx: float, ny: float, block: np.ndarray
) -> np.ndarray:
    """Write the 6x6 R_FU pair block from a pair coefficient array.

    Takes the XA, YA, YB, YC families of ``coefficients`` (from
    :func:`lubrication_coefficients` or :func:`dashpot_coefficients`) and
    calls :func:`fill_pair_block`.

    Parameters
    ----------
    coefficients : numpy.ndarray
        Pair coefficient array (layout of the module docstring).
    nx, ny : float
        Unit vector from i to j.
    block : numpy.ndarray
        Float64 array of shape (6, 6), overwritten; units ``6 pi eta0 a^p``
        (p = 1 translation-translation, 2 mixed, 3 rotation-rotation).

    Returns
    -------
    numpy.ndarray
        ``block``.
    """
    return fill_pair_block(
        coefficients[XA11 : XA22 + 1],
        coefficients[YA11 : YA22 + 1],
        coefficients[YB11 : YB22 + 1],
        coefficients[YC11 : YC22 + 1],
        nx,
        ny,
        block,
    )


# --------------------------------------------------------------------------
# Strain forcing R_FE : E (PHYSICS.md §4.4, §4.5)
# --------------------------------------------------------------------------


@njit(cache=True)
def strain_forces_torques(
    coefficients: np.ndarray,
    nx: float,
    ny: float,
    strain_xx: float,
    strain_xy: float,
    strain_yy: float,
    out: np.ndarray,
) -> np.ndarray:
    """Strain-driven force and torque on both particles, ``R_FE : E``.

    PHYSICS.md §4.4 with ``nEn = n.E.n`` and ``En = E.n``::

        F_i = (XG11 + XG21 - 2 (YG11 + YG21)) nEn n + 2 (YG11 + YG21) En
        F_j = (XG12 + XG22 - 2 (YG12 + YG22)) nEn n + 2 (YG12 + YG22) En
        T_i = 2 (YH11 + YH21) (n x En)_z,   T_j = 2 (YH12 + YH22) (n x En)_z

    They enter the right-hand side of ``R_FU v = R_FE:E + ...`` with a PLUS
    sign (force on particles held at the affine motion). ``F_i + F_j = 0``.

    Parameters
    ----------
    coefficients : numpy.ndarray
        Lubrication coefficient array of the pair.
    nx, ny : float
        Unit vector from i to j.
    strain_xx, strain_xy, strain_yy : float
        In-plane rate of strain ``E`` [gd0]; simple shear is ``(0, gd/2, 0)``.
    out : numpy.ndarray
        Float64 array of shape (2, 3), overwritten: ``out[0] = (F_x, F_y, T_z)``
        of particle i, ``out[1]`` of particle j [F0, F0 a]; flattened it is in
        the unknown order of the pair block.

    Returns
    -------
    numpy.ndarray
        ``out``.
    """
    strain_n_x = strain_xx * nx + strain_xy * ny
    strain_n_y = strain_xy * nx + strain_yy * ny
    n_strain_n = nx * strain_n_x + ny * strain_n_y
    n_cross_strain_n = nx * strain_n_y - ny * strain_n_x
    for particle in range(2):
        # column sums over the stresslet owner: i uses 11 + 21, j uses 12 + 22
        xg = coefficients[XG11 + particle] + coefficients[XG21 + particle]
        yg = coefficients[YG11 + particle] + coefficients[YG21 + particle]
        yh = coefficients[YH11 + particle] + coefficients[YH21 + particle]
        normal_part = (xg - 2.0 * yg) * n_strain_n
        out[particle, 0] = normal_part * nx + 2.0 * yg * strain_n_x
        out[particle, 1] = normal_part * ny + 2.0 * yg * strain_n_y
        out[particle, 2] = 2.0 * yh * n_cross_strain_n
    return out


@njit(cache=True)
def shear_forces_torques(
    coefficients: np.ndarray, nx: float, ny: float, shear_rate: float, out: np.ndarray
) -> np.ndarray:
    """Strain forcing of :func:`strain_forces_torques` for simple shear.

    ``E_inf = (gd/2)(e_x e_y + e_y e_x)``, so ``nEn = gd n_x n_y`` and
    ``T_i = (YH11 + YH21) gd (n_x^2 - n_y^2)`` (PHYSICS.md §4.5).

    Parameters
    ----------
    coefficients : numpy.ndarray
        Lubrication coefficient array of the pair.
    nx, ny : float
        Unit vector from i to j.
    shear_rate : float
        ``gd`` [gd0].
    out : numpy.ndarray
        Float64 array of shape (2, 3), overwritten with ``(F_x, F_y, T_z)`` of
        i and j [F0, F0 a].

    Returns
    -------
    numpy.ndarray
        ``out``.
    """
    return strain_forces_torques(coefficients, nx, ny, 0.0, 0.5 * shear_rate, 0.0, out)


# --------------------------------------------------------------------------
# Stresslets (PHYSICS.md §4.4, §4.5)
# --------------------------------------------------------------------------


@njit(cache=True)
def strain_stresslets(
    coefficients: np.ndarray,
    nx: float,
    ny: float,
    strain_xx: float,
    strain_xy: float,
    strain_yy: float,
    out: np.ndarray,
) -> np.ndarray:
    """Stresslets from the imposed strain, ``S^ME = R_SE : E`` (PHYSICS.md §4.4).

    ::

        S_i = (3/2)(XM11 + XM12) nEn n n + (YM11 + YM12) [n En + En n - 2 nEn n n]
        S_j = (3/2)(XM21 + XM22) nEn n n + (YM21 + YM22) [n En + En n - 2 nEn n n]

    Trace terms are dropped as in LF_DEM (``n n`` instead of ``n n - I/3``):
    only the pressure is affected, never ``sigma_xy``, N1 or N2.

    Parameters
    ----------
    coefficients : numpy.ndarray
        Lubrication coefficient array of the pair.
    nx, ny : float
        Unit vector from i to j.
    strain_xx, strain_xy, strain_yy : float
        In-plane rate of strain ``E`` [gd0].
    out : numpy.ndarray
        Float64 array of shape (2, 3), overwritten: ``(S_xx, S_xy, S_yy)`` of
        particle i (row 0) and j (row 1) [F0 a].

    Returns
    -------
    numpy.ndarray
        ``out``.
    """
    strain_n_x = strain_xx * nx + strain_xy * ny
    strain_n_y = strain_xy * nx + strain_yy * ny
    n_strain_n = nx * strain_n_x + ny * strain_n_y
    for particle in range(2):
        # row sums: i uses 11 + 12, j uses 21 + 22
        xm = coefficients[XM11 + 2 * particle] + coefficients[XM12 + 2 * particle]
        ym = coefficients[YM11 + 2 * particle] + coefficients[YM12 + 2 * particle]
        normal_part = 1.5 * xm * n_strain_n - 2.0 * ym * n_strain_n
        out[particle, 0] = normal_part * nx * nx + ym * 2.0 * nx * strain_n_x
        out[particle, 1] = normal_part * nx * ny + ym * (nx * strain_n_y + ny * strain_n_x)
        out[particle, 2] = normal_part * ny * ny + ym * 2.0 * ny * strain_n_y
    return out


@njit(cache=True)
def shear_strain_stresslets(
    coefficients: np.ndarray, nx: float, ny: float, shear_rate: float, out: np.ndarray
) -> np.ndarray:
    """Stresslets :func:`strain_stresslets` for simple shear of rate ``gd``.

    Parameters
    ----------
    coefficients : numpy.ndarray
        Lubrication coefficient array of the pair.
    nx, ny : float
        Unit vector from i to j.
    shear_rate : float
        ``gd`` [gd0]; ``E_inf = (gd/2)(e_x e_y + e_y e_x)``.
    out : numpy.ndarray
        Float64 array of shape (2, 3), overwritten with ``(S_xx, S_xy, S_yy)``
        of i and j [F0 a].

    Returns
    -------
    numpy.ndarray
        ``out``.
    """
    return strain_stresslets(coefficients, nx, ny, 0.0, 0.5 * shear_rate, 0.0, out)


@njit(cache=True, inline="always")
def _rotation_family(rotation_stresslet: int) -> int:
    """First index of the coefficient family of the rotational stresslet terms (YH or YM)."""
    if rotation_stresslet == ROTATION_STRESSLET_JEFFREY:
        return YH11
    if rotation_stresslet == ROTATION_STRESSLET_LFDEM:
        return YM11
    raise ValueError("rotation_stresslet flag must be ROTATION_STRESSLET_JEFFREY or _LFDEM")


@njit(cache=True)
def velocity_stresslets(
    coefficients: np.ndarray,
    nx: float,
    ny: float,
    velocity_i: np.ndarray,
    velocity_j: np.ndarray,
    rotation_stresslet: int,
    out: np.ndarray,
) -> np.ndarray:
    """Stresslets from the non-affine motion, ``S^GU = -R_SU @ (v, w)``.

    PHYSICS.md §4.4 with ``Y(v) = n v + v n - 2 (n.v) n n`` and
    ``N(w) = w_z (n t + t n)``::

        S_i = -(XG11 n.v_i + XG12 n.v_j) n n - YG11 Y(v_i) - YG12 Y(v_j)
              - H11 N(w_i) - H12 N(w_j)
        S_j = -(XG21 n.v_i + XG22 n.v_j) n n - YG21 Y(v_i) - YG22 Y(v_j)
              - H21 N(w_i) - H22 N(w_j)

    with ``H = YH`` for :data:`ROTATION_STRESSLET_JEFFREY` (R_SU is then the
    transpose of R_FE) and ``H = YM`` for :data:`ROTATION_STRESSLET_LFDEM`
    (LF_DEM's choice; not reciprocal when ``a_i != a_j``). Same trace
    convention as :func:`strain_stresslets`.

    Parameters
    ----------
    coefficients : numpy.ndarray
        Lubrication coefficient array of the pair.
    nx, ny : float
        Unit vector from i to j.
    velocity_i, velocity_j : numpy.ndarray
        ``(v_x, v_y, w_z)`` of particles i and j: non-affine velocity
        [a gd0] and angular velocity relative to ``Omega_inf`` [gd0].
    rotation_stresslet : int
        :data:`ROTATION_STRESSLET_JEFFREY` or :data:`ROTATION_STRESSLET_LFDEM`.
    out : numpy.ndarray
        Float64 array of shape (2, 3), overwritten: ``(S_xx, S_xy, S_yy)`` of
        particle i (row 0) and j (row 1) [F0 a].

    Returns
    -------
    numpy.ndarray
        ``out``.

    Raises
    ------
    ValueError
        If the ``rotation_stresslet`` flag is unknown.
    """
    first_rotation = _rotation_family(rotation_stresslet)

    tx = -ny
    ty = nx
    # N(w) per unit w_z: n t + t n
    rotation_xx = 2.0 * nx * tx
    rotation_xy = nx * ty + tx * ny
    rotation_yy = 2.0 * ny * ty

    normal_i = nx * velocity_i[0] + ny * velocity_i[1]
    normal_j = nx * velocity_j[0] + ny * velocity_j[1]
    # Y(v) components of each particle's velocity
    shear_i_xx = 2.0 * nx * velocity_i[0] - 2.0 * normal_i * nx * nx
    shear_i_xy = nx * velocity_i[1] + ny * velocity_i[0] - 2.0 * normal_i * nx * ny
    shear_i_yy = 2.0 * ny * velocity_i[1] - 2.0 * normal_i * ny * ny
    shear_j_xx = 2.0 * nx * velocity_j[0] - 2.0 * normal_j * nx * nx
    shear_j_xy = nx * velocity_j[1] + ny * velocity_j[0] - 2.0 * normal_j * nx * ny
    shear_j_yy = 2.0 * ny * velocity_j[1] - 2.0 * normal_j * ny * ny

    for particle in range(2):
        # row "a" = particle + 1: entries a1 (from i) and a2 (from j)
        from_i = 2 * particle
        from_j = 2 * particle + 1
        xg_normal = coefficients[XG11 + from_i] * normal_i + coefficients[XG11 + from_j] * normal_j
        yg_from_i = coefficients[YG11 + from_i]
        yg_from_j = coefficients[YG11 + from_j]
        spin = (
            coefficients[first_rotation + from_i] * velocity_i[2]
            + coefficients[first_rotation + from_j] * velocity_j[2]
        )
        out[particle, 0] = (
            -(xg_normal * nx * nx + yg_from_i * shear_i_xx + yg_from_j * shear_j_xx)
            - spin * rotation_xx
        )
        out[particle, 1] = (
            -(xg_normal * nx * ny + yg_from_i * shear_i_xy + yg_from_j * shear_j_xy)
            - spin * rotation_xy
        )
        out[particle, 2] = (
            -(xg_normal * ny * ny + yg_from_i * shear_i_yy + yg_from_j * shear_j_yy)
            - spin * rotation_yy
        )
    return out


@njit(cache=True)
def velocity_stresslet_map(
    coefficients: np.ndarray,
    nx: float,
    ny: float,
    rotation_stresslet: int,
    out: np.ndarray,
) -> np.ndarray:
    """The pair's stresslet ``S_i + S_j`` of :func:`velocity_stresslets` as a linear map.

    The velocity stresslets are linear in ``(v_i, w_i, v_j, w_j)``. Summed over the
    two rows (``XG_p = XG1p + XG2p`` for p = 1, 2, likewise YG_p and the rotation
    coefficient H_p), with ``Y(v)_c = T_c . v - 2 (n.v) (nn)_c`` where
    ``T_xx = (2 n_x, 0)``, ``T_xy = (n_y, n_x)``, ``T_yy = (0, 2 n_y)``, particle p
    contributes to component c::

        -[(XG_p - 2 YG_p) (n.v_p) (nn)_c + YG_p T_c . v_p + H_p w_p N_c]

    with ``N = n t + t n``. So a stress sum over pairs of any velocity field is a
    dot product with per-particle weights accumulated once per configuration.

    Parameters
    ----------
    coefficients : numpy.ndarray
        Lubrication coefficient array of the pair.
    nx, ny : float
        Unit vector from i to j.
    rotation_stresslet : int
        :data:`ROTATION_STRESSLET_JEFFREY` or :data:`ROTATION_STRESSLET_LFDEM`.
    out : numpy.ndarray
        Float64 array of shape (6, 3), overwritten: row ``k`` holds the
        ``(S_xx, S_xy, S_yy)`` of ``S_i + S_j`` [F0 a] per unit of unknown ``k`` of
        ``(v_x,i, v_y,i, w_i, v_x,j, v_y,j, w_j)``.

    Returns
    -------
    numpy.ndarray
        ``out``.

    Raises
    ------
    ValueError
        If the ``rotation_stresslet`` flag is unknown.
    """
    first_rotation = _rotation_family(rotation_stresslet)
    tx = -ny
    ty = nx
    nn = (nx * nx, nx * ny, ny * ny)
    rotation = (2.0 * nx * tx, nx * ty + tx * ny, 2.0 * ny * ty)
    t_x = (2.0 * nx, ny, 0.0)  # x-components of T_xx, T_xy, T_yy
    t_y = (0.0, nx, 2.0 * ny)
    for p in range(2):
        # column p of the family, summed over the rows 1 and 2
        xg = coefficients[XG11 + p] + coefficients[XG21 + p]
        yg = coefficients[YG11 + p] + coefficients[YG21 + p]
        h = coefficients[first_rotation + p] + coefficients[first_rotation + 2 + p]
        squeeze = xg - 2.0 * yg
        for c in range(3):
            out[3 * p, c] = -(squeeze * nx * nn[c] + yg * t_x[c])
            out[3 * p + 1, c] = -(squeeze * ny * nn[c] + yg * t_y[c])
            out[3 * p + 2, c] = -h * rotation[c]
    return out
