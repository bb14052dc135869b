"""The relative step rule (PHYSICS.md §8.7): the step every pair can take.

The displacement rule (§8.3) lets the fastest particle set every step, whether or
not its motion changes anything another particle feels. The relative rule asks
each pair that can interact within the step how long it may go before what its
force depends on changes by a fraction ``tolerance`` of its own scale, and takes
the shortest of these steps:

- **gap** (every listed pair that is apart and closing): ``|dh| <= tol (h + delta a_bar)``,
  the change of the lubrication resistance ``1 / (h + delta a_bar)`` (§4.1) is at most
  a fraction ``tol / (1 - tol)`` of itself, and a pair cannot close from ``h > 0`` to
  an overlap beyond ``tol delta a_bar`` in one step (no contact is missed);
- **overlap** and **stretch** (contacts; the contact model's
  :meth:`~framework.forces.ContactModel.spring_force_rates`): the change of a normal
  spring force, and of a sticking contact's tangential spring force, is at most
  ``tol max(|F|, F_ref)`` with ``F_ref = kn a_bar * REFERENCE_OVERLAP a_bar``;
- **rotation** (every listed pair): the normal turns by at most
  ``tol * ROTATION_PER_TOLERANCE`` radians, so a force carried along it changes
  direction by that fraction of itself;
- **strain**: ``|gd| dt <= tol * STRAIN_PER_TOLERANCE``;
- **travel**: the neighbour list's measure of relative motion
  (:class:`framework.neighbours.NeighbourList`), ``2 v_max dt + |gd| dt reach``, is at
  most ``tol`` times its skin distance, so no pair beyond the listed ones can come
  into range within a step.

"Listed pairs" are those of the pair table: every pair within the interaction range
plus the neighbour-list skin, so pairs a step could bring into range are included.
"""

from __future__ import annotations

import numpy as np

from framework.errors import InstabilityError
from framework.neighbours import Pairs

#: the bounds of the relative rule, in the order they are reported
BOUNDS = ("gap", "overlap", "stretch", "rotation", "strain", "travel")
#: overlap [a_bar] whose spring force is the reference force of a contact,
#: F_ref = kn a_bar * REFERENCE_OVERLAP a_bar (the overlap target of §8.5 is 1-3 %):
#: a contact that carries less than that (a new one) is bounded as if it carried F_ref
REFERENCE_OVERLAP = 0.01
#: the turn of a pair's normal per step allowed per unit of tolerance [rad] (0.01 rad
#: at the default 0.1: the contact point of a rolling pair then moves 1e-2 a_bar)
ROTATION_PER_TOLERANCE = 0.1
#: the strain per step allowed per unit of tolerance (0.01 at the default 0.1, ten
#: times the displacement rule's disp_max: the affine part of every pair's motion is
#: already in its gap and rotation bounds)
STRAIN_PER_TOLERANCE = 0.1


def pair_rates(
    pairs: Pairs, velocity: np.ndarray, shear_rate: float
) -> tuple[np.ndarray, np.ndarray]:
    """How fast every listed pair closes and turns.

    Parameters
    ----------
    pairs : Pairs
        The pair table.
    velocity : (N, 3) float
        Non-affine velocities (v_x, v_y, w) [a gd0, gd0].
    shear_rate : float
        gd [gd0]; the affine velocity of j's image relative to i is ``gd r_y`` along x.

    Returns
    -------
    gap_rate : (M,) float
        ``dh/dt = n . (u_j - u_i)`` [a gd0] (negative: closing).
    turn_rate : (M,) float
        ``d theta/dt = (n x (u_j - u_i)) / |r|`` [rad gd0], the turning rate of the normal.

    Examples
    --------
    >>> import numpy as np
    >>> from framework.box import LeesEdwardsBox
    >>> from framework.neighbours import find_pairs
    >>> pairs = find_pairs(np.array([[5.0, 5.0], [5.0, 7.1]]), np.ones(2),
    ...                    LeesEdwardsBox(20.0, 20.0), 0.5)
    >>> gap_rate, turn_rate = pair_rates(pairs, np.zeros((2, 3)), 1.0)
    >>> float(gap_rate[0]), round(float(turn_rate[0]), 12)  # simple shear turns a vertical pair
    (0.0, -1.0)
    """
    relative = velocity[pairs.j, :2] - velocity[pairs.i, :2]
    relative[:, 0] += shear_rate * pairs.separation[:, 1]
    normal = pairs.normal
    gap_rate = normal[:, 0] * relative[:, 0] + normal[:, 1] * relative[:, 1]
    turn_rate = (normal[:, 0] * relative[:, 1] - normal[:, 1] * relative[:, 0]) / pairs.distance
    return gap_rate, turn_rate


def relative_step(
    tolerance: float,
    gap_floor: float,
    pairs: Pairs,
    radii: np.ndarray,
    gap_rate: np.ndarray,
    turn_rate: np.ndarray,
    force_rates: np.ndarray | None,
    shear_rate: float,
    max_speed: float,
    skin_distance: float,
    reach: float,
) -> tuple[float, str]:
    """The step [1/gd0] of the relative rule and the bound that sets it (module docstring).

    Parameters
    ----------
    tolerance : float
        The fraction ``tol`` every bound scales with.
    gap_floor : float
        ``delta``, the lubrication regularisation [reduced gap].
    pairs : Pairs
        The pair table.
    radii : (N,) float
        Radii [a].
    gap_rate, turn_rate : (M,) float
        :func:`pair_rates` of the pairs.
    force_rates : (K, 2) float or None
        Per contact, the rates of its normal and tangential spring force relative to
        the force it carries [gd0] (the contact model's ``spring_force_rates``);
        None without a contact model.
    shear_rate : float
        gd [gd0].
    max_speed : float
        Largest non-affine translational speed [a gd0].
    skin_distance, reach : float
        The neighbour list's skin distance [a] and the reach of its strain term [a].

    Returns
    -------
    (float, str)
        The step and the name of the bound (one of :data:`BOUNDS`) that sets it.

    Raises
    ------
    InstabilityError
        When nothing moves (every bound is infinite).
    """
    rates = dict.fromkeys(BOUNDS, 0.0)  # the inverse steps, tolerance / dt of each bound
    closing = (pairs.gap > 0.0) & (gap_rate < 0.0)
    if closing.any():
        a_bar = 0.5 * (radii[pairs.i[closing]] + radii[pairs.j[closing]])
        allowance = pairs.gap[closing] + gap_floor * a_bar
        rates["gap"] = float(np.max(-gap_rate[closing] / allowance))
    if len(turn_rate):
        rates["rotation"] = float(np.max(np.abs(turn_rate))) / ROTATION_PER_TOLERANCE
    if force_rates is not None and len(force_rates):
        rates["overlap"] = float(force_rates[:, 0].max())
        rates["stretch"] = float(force_rates[:, 1].max())
    rates["strain"] = abs(shear_rate) / STRAIN_PER_TOLERANCE
    if skin_distance > 0:  # (without a skin the list is rebuilt at every step)
        rates["travel"] = (2.0 * max_speed + abs(shear_rate) * reach) / skin_distance
    bound = max(BOUNDS, key=rates.__getitem__)
    if not rates[bound] > 0:
        raise InstabilityError(
            "nothing moves (zero velocities and zero shear rate): the step size is undefined"
        )
    return tolerance / rates[bound], bound
