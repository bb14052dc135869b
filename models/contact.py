"""Linear-spring contacts with friction (PHYSICS.md §6.1, §6.3–6.5).

A contact exists while the surface gap ``h <= 0``; it is created with zero
stretch and broken (its history discarded) as soon as ``h > 0``. With
``a_bar = (a_i + a_j) / 2`` and overlap ``d = -h``:

- normal spring   ``F_{i<-j} = -kn a_bar d n`` (pushes i away from j);
- tangential      ``F_{i<-j} = +kt a_bar zeta`` while frictional;
- torques         ``T_i = a_i n x F^t``, ``T_j = a_j n x F^t`` (same sign).

The stretch ``zeta`` grows by the relative tangential surface velocity times
dt (before the pair vector is recomputed), is then projected onto the new
tangent plane and handed to the friction law.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from framework.forces import Evaluation, ForceModel, Source
from framework.neighbours import Pairs
from framework.state import NOT_FRICTIONAL, SLIDING, ContactStore, State
from models.friction import FrictionLaw


@njit(cache=True)
def spring_pair_force(
    normal_x: float,
    normal_y: float,
    overlap: float,
    mean_radius: float,
    kn: float,
    kt: float,
    stretch_x: float,
    stretch_y: float,
) -> tuple[float, float, float, float]:
    """Spring force on i from j for one contact (pure pair kernel).

    Parameters
    ----------
    normal_x, normal_y : float
        Unit vector from i to j.
    overlap : float
        ``d = a_i + a_j - |r|`` [a], >= 0.
    mean_radius : float
        ``a_bar`` [a].
    kn, kt : float
        Spring constants [F0 / a] (multiplied by ``a_bar``).
    stretch_x, stretch_y : float
        Tangential stretch [a] (zero when not frictional).

    Returns
    -------
    force_x, force_y : float
        Total spring force on i from j [F0].
    normal_force : float
        ``kn a_bar d`` [F0].
    torque_arm_force : float
        ``(n x F^t)_z`` [F0]; the torque on i is ``a_i`` times it, on j ``a_j`` times it.
    """
    normal_force = kn * mean_radius * overlap
    tangential_x = kt * mean_radius * stretch_x
    tangential_y = kt * mean_radius * stretch_y
    force_x = -normal_force * normal_x + tangential_x
    force_y = -normal_force * normal_y + tangential_y
    return force_x, force_y, normal_force, normal_x * tangential_y - normal_y * tangential_x


@njit(cache=True)
def _spring_forces(i, j, normal, separation, overlap, radii, kn, kt, stretch, n_particles):
    m = len(i)
    generalized = np.zeros((n_particles, 3))
    force_on_i = np.empty((m, 2))
    normal_force = np.empty(m)
    stress = np.zeros((2, 2))
    has_stretch = stretch.shape[0] == m
    for c in range(m):
        a, b = i[c], j[c]
        zx = stretch[c, 0] if has_stretch else 0.0
        zy = stretch[c, 1] if has_stretch else 0.0
        fx, fy, fn, arm = spring_pair_force(
            normal[c, 0], normal[c, 1], overlap[c], 0.5 * (radii[a] + radii[b]), kn, kt, zx, zy
        )
        force_on_i[c, 0] = fx
        force_on_i[c, 1] = fy
        normal_force[c] = fn
        generalized[a, 0] += fx
        generalized[a, 1] += fy
        generalized[a, 2] += radii[a] * arm
        generalized[b, 0] -= fx
        generalized[b, 1] -= fy
        generalized[b, 2] += radii[b] * arm
        rx, ry = separation[c, 0], separation[c, 1]
        stress[0, 0] += rx * fx
        stress[0, 1] += 0.5 * (rx * fy + ry * fx)
        stress[1, 1] += ry * fy
    stress[1, 0] = stress[0, 1]
    return generalized, force_on_i, normal_force, stress


@njit(cache=True)
def _tangential_velocity(i, j, normal, separation, radii, velocity, shear_rate):
    m = len(i)
    out = np.empty((m, 2))
    for c in range(m):
        a, b = i[c], j[c]
        nx, ny = normal[c, 0], normal[c, 1]
        # total angular velocities: non-affine + Omega_inf = -gd/2
        spin = radii[a] * (velocity[a, 2] - 0.5 * shear_rate) + radii[b] * (
            velocity[b, 2] - 0.5 * shear_rate
        )
        # relative surface velocity of j's image w.r.t. i: non-affine + gd r_y e_x - spin t
        ux = velocity[b, 0] - velocity[a, 0] + shear_rate * separation[c, 1] + spin * ny
        uy = velocity[b, 1] - velocity[a, 1] - spin * nx
        un = ux * nx + uy * ny
        out[c, 0] = ux - un * nx
        out[c, 1] = uy - un * ny
    return out


@dataclass(frozen=True)
class ContactForces:
    """Per-evaluation contact products (aligned with the contact store).

    Attributes
    ----------
    pair_index : (M,) int64
        Rows of the evaluation's pair table that are contacts.
    force_on_i : (M, 2) float
        Spring force on i from j [F0].
    normal_force : (M,) float
        Spring normal force ``kn a_bar d`` [F0].
    tangential_force : (M, 2) float
        Tangential spring force on i from j [F0].
    """

    pair_index: np.ndarray
    force_on_i: np.ndarray
    normal_force: np.ndarray
    tangential_force: np.ndarray


class LinearSpringContact(ForceModel):
    r"""Linear normal and tangential springs with a friction law.

    Parameters
    ----------
    kn : float
        Normal stiffness [F0 / a]; the pair stiffness is ``kn a_bar``.
    kt : float
        Tangential stiffness [F0 / a] (LF_DEM default ``0.5 kn``).
    friction : FrictionLaw or None
        :class:`~models.friction.CriticalLoad` or :class:`~models.friction.Coulomb`;
        ``None`` for frictionless contacts (no tangential springs are carried).

    Examples
    --------
    >>> from models.friction import CriticalLoad
    >>> contact = LinearSpringContact(kn=1e4, kt=5e3, friction=CriticalLoad(mu=1.0))
    >>> contact.tangential
    True
    """

    name = "contact"
    reduced_gap_range = 0.0

    def __init__(self, kn: float, kt: float = 0.0, friction: FrictionLaw | None = None) -> None:
        if not kn > 0:
            raise ValueError(f"contact stiffness kn must be > 0, got {kn}")
        if friction is not None and not kt > 0:
            raise ValueError(f"with friction the tangential stiffness kt must be > 0, got {kt}")
        if kt < 0:
            raise ValueError(f"contact stiffness kt must be >= 0, got {kt}")
        self.kn = float(kn)
        self.kt = float(kt)
        self.friction = friction

    @property
    def tangential(self) -> bool:
        """Whether tangential springs (and their stretch history) exist."""
        return self.friction is not None

    def empty_store(self) -> ContactStore:
        """The contact store of a state with no contacts yet."""
        return ContactStore.empty(self.tangential)

    # --- forces -----------------------------------------------------------------
    def contribute(self, evaluation: Evaluation) -> None:
        """Add the spring forces (rate-independent source ``"contact"``)."""
        pairs, state = evaluation.pairs, evaluation.state
        index = np.flatnonzero(pairs.gap <= 0.0)
        store = state.contacts
        if len(store) != len(index) or not np.array_equal(store.keys, pairs.keys[index]):
            raise RuntimeError(
                "contact store out of date with the pair table; call update_contacts after a move"
            )
        stretch = store.stretch if store.stretch is not None else np.zeros((0, 2))
        generalized, force_on_i, normal_force, stress = _spring_forces(
            pairs.i[index],
            pairs.j[index],
            pairs.normal[index],
            pairs.separation[index],
            -pairs.gap[index],
            state.radii,
            self.kn,
            self.kt,
            stretch,
            state.n_particles,
        )
        if store.stretch is not None:
            a_bar = 0.5 * (state.radii[pairs.i[index]] + state.radii[pairs.j[index]])
            tangential = self.kt * a_bar[:, None] * store.stretch
        else:
            tangential = np.zeros((len(index), 2))
        evaluation.products[self.name] = ContactForces(index, force_on_i, normal_force, tangential)
        evaluation.add_source(
            "contact", Source(generalized, stress, rate_proportional=False)
        )

    def forces(self, evaluation: Evaluation) -> ContactForces:
        """The contact products of an evaluation this model contributed to."""
        products = evaluation.products[self.name]
        assert isinstance(products, ContactForces)
        return products

    # --- history ----------------------------------------------------------------
    def tangential_velocity(
        self, evaluation: Evaluation, velocity: np.ndarray, shear_rate: float
    ) -> np.ndarray:
        """Relative tangential surface velocity ``u_t`` of each contact (§6.3).

        Parameters
        ----------
        evaluation : Evaluation
            The evaluation the velocities were solved at (old geometry).
        velocity : (N, 3) float
            Non-affine generalised velocities [a gd0, gd0].
        shear_rate : float
            Shear rate [gd0].

        Returns
        -------
        (M, 2) float
            ``u_t`` of j's surface relative to i's at the contact point [a gd0].
        """
        pairs = evaluation.pairs
        index = self.forces(evaluation).pair_index
        return _tangential_velocity(
            pairs.i[index],
            pairs.j[index],
            pairs.normal[index],
            pairs.separation[index],
            evaluation.state.radii,
            velocity,
            shear_rate,
        )

    def update_contacts(self, state: State, pairs: Pairs) -> None:
        """Create, keep and break contacts for a new pair table (§6.5), then apply friction.

        The stretch of a kept contact (already incremented by ``u_t dt``) is
        projected onto the new tangent plane and passed to the friction law;
        a new contact starts with zero stretch.
        """
        index = np.flatnonzero(pairs.gap <= 0.0)
        keys = pairs.keys[index]
        old = state.contacts
        position, found = old.lookup(keys)
        previous_state = np.full(len(keys), NOT_FRICTIONAL, dtype=np.int8)
        previous_state[found] = old.friction_state[position[found]]
        if self.friction is None or old.stretch is None:
            state.contacts = ContactStore(keys, None, previous_state * 0 + NOT_FRICTIONAL)
            return
        stretch = np.zeros((len(keys), 2))
        stretch[found] = old.stretch[position[found]]
        normal = pairs.normal[index]
        stretch -= np.einsum("ij,ij->i", stretch, normal)[:, None] * normal
        a_bar = 0.5 * (state.radii[pairs.i[index]] + state.radii[pairs.j[index]])
        normal_force = self.kn * a_bar * (-pairs.gap[index])
        stretch, friction_state = self.friction.apply(
            normal_force, stretch, self.kt * a_bar, previous_state
        )
        state.contacts = ContactStore(keys, stretch, friction_state)

    def is_frictional(self, state: State) -> np.ndarray:
        """Boolean mask of frictional contacts (state static or sliding)."""
        return state.contacts.friction_state >= 2

    def is_sliding(self, state: State) -> np.ndarray:
        """Boolean mask of sliding contacts."""
        return state.contacts.friction_state == SLIDING

    def total_force_on_i(self, evaluation: Evaluation, motion: object) -> np.ndarray:
        """Total contact force on i from j (springs, plus the dashpot when present) [F0]."""
        return self.forces(evaluation).force_on_i.copy()
