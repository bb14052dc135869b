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

from framework.forces import ContactModel, Evaluation, Motion, Source
from framework.neighbours import Pairs
from framework.snapshot import ContactView, frozen
from framework.state import NOT_FRICTIONAL, SLIDING, STATIC, ContactStore, State
from models.contact_kernels import (
    add_implicit_springs,
    carry_over_contacts,
    dashpot_blocks,
    pair_block_forces,
    pair_block_stresses,
    relative_tangential_velocity,
    spring_forces,
)
from models.friction import FrictionLaw


@dataclass(frozen=True)
class ContactDashpot:
    """Implicit contact dashpot (PHYSICS.md §6.2), part of R_FU.

    The pair blocks have the lubrication structure with the XA pattern times
    ``C_n`` and the YA, YB, YC patterns times ``C_t``:
    ``C_n = 4 kn tau_n`` for ``relaxation_time = tau_n > 0`` (for two small
    spheres the normal dashpot is then ``kn tau_n``), ``C_n = 1 / regularization``
    for ``relaxation_time <= 0`` ("lubrication at contact");
    ``C_t = ln(1 / regularization)`` (0 with ``tangential=False``).

    Parameters
    ----------
    relaxation_time : float
        tau_n [1/gd0]; <= 0 selects lubrication at contact.
    regularization : float
        delta_L [dimensionless].
    tangential : bool
        Whether the tangential (YA, YB, YC) part is present.
    """

    relaxation_time: float = 1e-3
    regularization: float = 1e-3
    tangential: bool = True

    def __post_init__(self) -> None:
        if not 0 < self.regularization < 1:
            raise ValueError(f"dashpot regularization must be in (0, 1), got {self.regularization}")

    def normal_coefficient(self, kn: float) -> float:
        """C_n [dimensionless, multiplies the XA pattern]."""
        if self.relaxation_time > 0:
            return 4.0 * kn * self.relaxation_time
        return 1.0 / self.regularization

    def tangential_coefficient(self) -> float:
        """C_t [dimensionless, multiplies the YA, YB, YC patterns]."""
        return float(np.log(1.0 / self.regularization)) if self.tangential else 0.0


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
    resistance_blocks : (M, 6, 6) float or None
        The contacts' R_FU pair blocks (dashpot plus implicit springs), when there
        are any; their force on i is part of the contact force.
    """

    pair_index: np.ndarray
    force_on_i: np.ndarray
    normal_force: np.ndarray
    tangential_force: np.ndarray
    resistance_blocks: np.ndarray | None = None


class LinearSpringContact(ContactModel):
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
    dashpot : ContactDashpot or None
        Implicit contact dashpot in R_FU (a scene with it solves a sparse
        system); ``None``: springs only, R_FU stays diagonal without lubrication.

    Examples
    --------
    >>> from models.friction import CriticalLoad
    >>> contact = LinearSpringContact(kn=1e4, kt=5e3, friction=CriticalLoad(mu=1.0))
    >>> contact.tangential
    True
    """

    name = "contact"
    reduced_gap_range = 0.0

    def __init__(
        self,
        kn: float,
        kt: float = 0.0,
        friction: FrictionLaw | None = None,
        dashpot: ContactDashpot | None = None,
    ) -> None:
        if not kn > 0:
            raise ValueError(f"contact stiffness kn must be > 0, got {kn}")
        if friction is not None and not kt > 0:
            raise ValueError(f"with friction the tangential stiffness kt must be > 0, got {kt}")
        if kt < 0:
            raise ValueError(f"contact stiffness kt must be >= 0, got {kt}")
        self.kn = float(kn)
        self.kt = float(kt)
        self.friction = friction
        self.dashpot = dashpot
        self.adds_pair_resistance = dashpot is not None

    @property
    def tangential(self) -> bool:
        """Whether tangential springs (and their stretch history) exist."""
        return self.friction is not None

    @property
    def spring_stiffness(self) -> float:
        """The normal stiffness kn [F0 / a] (it bounds an implicit spring step)."""
        return self.kn

    def empty_store(self) -> ContactStore:
        """The contact store of a state with no contacts yet."""
        return ContactStore.empty(self.tangential)

    # --- forces -----------------------------------------------------------------
    def contribute(self, evaluation: Evaluation) -> None:
        """Add the spring forces (rate-independent source ``"contact"``) and the R_FU blocks.

        With a dashpot its blocks go into R_FU and its affine forcing is the
        rate-proportional source ``"dashpot"``; with ``evaluation.spring_step > 0``
        the implicit spring blocks (§6.6) are added to the same pairs and their
        affine forcing is the source ``"implicit_springs"``.
        """
        pairs, state = evaluation.pairs, evaluation.state
        index = np.flatnonzero(pairs.gap <= 0.0)
        store = state.contacts
        if len(store) != len(index) or not np.array_equal(store.keys, pairs.keys[index]):
            raise RuntimeError(
                "contact store out of date with the pair table; call update_contacts after a move"
            )
        i, j, normal = pairs.i[index], pairs.j[index], pairs.normal[index]
        separation = pairs.separation[index]
        stretch = store.stretch if store.stretch is not None else np.zeros((0, 2))
        generalized, force_on_i, normal_force, stress = spring_forces(
            i, j, normal, separation, -pairs.gap[index], state.radii,
            self.kn, self.kt, stretch, state.n_particles,
        )  # fmt: skip
        if store.stretch is not None:
            a_bar = 0.5 * (state.radii[i] + state.radii[j])
            tangential = self.kt * a_bar[:, None] * store.stretch
        else:
            tangential = np.zeros((len(index), 2))
        evaluation.add_source("contact", Source(generalized, stress, rate_proportional=False))
        resistance = None
        n = state.n_particles
        if self.dashpot is not None and len(index):
            resistance = dashpot_blocks(
                i, j, normal, state.radii,
                self.dashpot.normal_coefficient(self.kn), self.dashpot.tangential_coefficient(),
            )  # fmt: skip
            affine_force, _, affine_stress = pair_block_forces(
                i, j, separation, resistance, np.zeros((n, 3)), 1.0, True, n
            )
            evaluation.add_source(
                "dashpot", Source(affine_force, affine_stress, rate_proportional=True)
            )
        dt = evaluation.spring_step
        if dt > 0 and len(index):
            if resistance is None:
                resistance = np.zeros((len(index), 6, 6))
            sticking = store.friction_state == STATIC
            affine_force, affine_stress = add_implicit_springs(
                resistance, i, j, normal, separation, state.radii,
                self.kn * dt, self.kt * dt, sticking, n,
            )  # fmt: skip
            evaluation.add_source(
                "implicit_springs", Source(affine_force, affine_stress, rate_proportional=True)
            )
        if resistance is not None:
            evaluation.add_pair_blocks(index, resistance)
        evaluation.products[self.name] = ContactForces(
            index, force_on_i, normal_force, tangential, resistance
        )

    def induced_stress(self, evaluation: Evaluation, velocity: np.ndarray) -> np.ndarray:
        """Stress sum x F [F0 a] of the contacts' R_FU blocks for non-affine ``velocity``."""
        return self.induced_stresses(evaluation, velocity[:, :, None])[0]

    def induced_stresses(self, evaluation: Evaluation, velocities: np.ndarray) -> np.ndarray:
        """:meth:`induced_stress` of every column of ``velocities`` [F0 a], in one pass."""
        forces = self.forces(evaluation)
        if forces.resistance_blocks is None:
            return np.zeros((velocities.shape[2], 2, 2))
        pairs, index = evaluation.pairs, forces.pair_index
        return pair_block_stresses(
            pairs.i[index],
            pairs.j[index],
            pairs.separation[index],
            forces.resistance_blocks,
            np.ascontiguousarray(velocities),
        )

    def total_force_on_i(self, evaluation: Evaluation, motion: Motion) -> np.ndarray:
        """Contact force on i from j at the full velocities [F0].

        Springs at the start of the step plus the forces of the R_FU blocks: the
        dashpot and, with implicit springs, the spring increments over the step.
        """
        forces = self.forces(evaluation)
        if forces.resistance_blocks is None:
            return forces.force_on_i.copy()
        pairs, index = evaluation.pairs, forces.pair_index
        _, dashpot_force, _ = pair_block_forces(
            pairs.i[index],
            pairs.j[index],
            pairs.separation[index],
            forces.resistance_blocks,
            motion.velocity,
            motion.shear_rate,
            True,
            evaluation.state.n_particles,
        )
        return forces.force_on_i + dashpot_force

    def contact_view(
        self, evaluation: Evaluation, motion: Motion
    ) -> tuple[ContactView, dict[str, float]]:
        """The contacts with their forces, and the spring scalars of the sample.

        Parameters
        ----------
        evaluation : Evaluation
            The evaluation this model contributed to.
        motion : Motion
            The velocities solved at it (for the dashpot and implicit spring forces).

        Returns
        -------
        (ContactView, dict)
            The contacts; ``max_stretch`` (largest ``|zeta|`` [a]) and
            ``contact_energy`` (``sum kn a_bar d^2 / 2 + kt a_bar |zeta|^2 / 2`` [F0 a]).
        """
        state, pairs = evaluation.state, evaluation.pairs
        scalars = {"max_stretch": 0.0, "contact_energy": 0.0}
        forces = self.forces(evaluation)
        index = forces.pair_index
        m = len(index)
        total = self.total_force_on_i(evaluation, motion)
        a_bar = 0.5 * (state.radii[pairs.i[index]] + state.radii[pairs.j[index]])
        overlap = -pairs.gap[index]
        energy = float(np.sum(0.5 * self.kn * a_bar * overlap**2))
        stretch = state.contacts.stretch
        if stretch is not None and m:
            stretch_sq = np.einsum("ij,ij->i", stretch, stretch)
            energy += float(np.sum(0.5 * self.kt * a_bar * stretch_sq))
            scalars["max_stretch"] = float(np.sqrt(stretch_sq.max()))
        scalars["contact_energy"] = energy
        view = ContactView(
            i=frozen(pairs.i[index]),
            j=frozen(pairs.j[index]),
            separation=frozen(pairs.separation[index]),
            image=frozen(pairs.image[index]),
            overlap=frozen(overlap),
            normal_force=frozen(forces.normal_force),
            force=frozen(total),
            tangential_force=frozen(forces.tangential_force),
            frictional=frozen(self.is_frictional(state)),
            sliding=frozen(self.is_sliding(state)),
        )
        return view, scalars

    def spring_force_rates(
        self,
        evaluation: Evaluation,
        gap_rate: np.ndarray,
        sliding: np.ndarray | None,
        reference_overlap: float,
    ) -> np.ndarray:
        """Rates of the normal and tangential spring forces relative to the carried force.

        ``kn a_bar |dh/dt|`` and ``kt a_bar |u_t|`` over ``max(|F|, kn a_bar^2 d_ref)``,
        with ``|F|`` the magnitude of the spring force (normal and tangential) and
        ``d_ref = reference_overlap`` (PHYSICS.md §8.7).

        Parameters
        ----------
        evaluation : Evaluation
            The evaluation this model contributed to.
        gap_rate : (M,) float
            ``dh/dt`` of every pair [a gd0].
        sliding : (K, 2) float or None
            Sliding velocities that bound the step [a gd0] (zero rows for the others).
        reference_overlap : float
            ``d_ref`` [a_bar].

        Returns
        -------
        (K, 2) float
            The two relative rates per contact [gd0].
        """
        forces = self.forces(evaluation)
        pairs, radii = evaluation.pairs, evaluation.state.radii
        index = forces.pair_index
        a_bar = 0.5 * (radii[pairs.i[index]] + radii[pairs.j[index]])
        tangential_sq = np.einsum("ij,ij->i", forces.tangential_force, forces.tangential_force)
        carried = np.sqrt(forces.normal_force**2 + tangential_sq)
        scale = np.maximum(carried, self.kn * a_bar**2 * reference_overlap)
        rates = np.zeros((len(index), 2))
        rates[:, 0] = self.kn * a_bar * np.abs(gap_rate[index]) / scale
        if sliding is not None and len(index):
            rates[:, 1] = self.kt * a_bar * np.sqrt(np.einsum("ij,ij->i", sliding, sliding)) / scale
        return rates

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
        return relative_tangential_velocity(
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
        if self.friction is None or old.stretch is None:
            flags = np.full(len(keys), NOT_FRICTIONAL, dtype=np.int8)
            state.contacts = ContactStore(keys, None, flags)
            return
        stretch, previous_state, normal_force, stiffness = carry_over_contacts(
            old.keys, old.stretch, old.friction_state, keys, index, pairs.i, pairs.j,
            pairs.normal, pairs.gap, state.radii, self.kn, self.kt,
        )  # fmt: skip
        stretch, friction_state = self.friction.apply(
            normal_force, stretch, stiffness, previous_state
        )
        state.contacts = ContactStore(keys, stretch, friction_state)

    def is_frictional(self, state: State) -> np.ndarray:
        """Boolean mask of frictional contacts (state static or sliding)."""
        return state.contacts.friction_state >= 2

    def is_sliding(self, state: State) -> np.ndarray:
        """Boolean mask of sliding contacts."""
        return state.contacts.friction_state == SLIDING
