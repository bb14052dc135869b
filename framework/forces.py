"""The interface between the engine and the force models (DESIGN.md "Force models").

One :class:`Evaluation` is built per velocity evaluation. Each model adds what
it contributes to it:

- resistance: the Stokes drag diagonal (:attr:`Evaluation.drag`) and 6x6 pair
  blocks of R_FU (:meth:`Evaluation.add_pair_blocks`);
- forcing sources (:meth:`Evaluation.add_source`): a generalised force
  (N, 3) = (F_x, F_y, T_z) per particle, the stress the source produces
  directly, and whether it is proportional to the shear rate (given per unit
  rate) or independent of it;
- the stress induced by a non-affine velocity field through its own pair
  resistance (:meth:`ForceModel.induced_stress`, and of all the sources' fields
  at once, :meth:`ForceModel.induced_stresses`): lubrication stresslets
  R_SU·V, dashpot forces x F.

The engine solves ``R_FU V_s = F_s`` for every source s with one
factorisation; the stress of a source is its direct stress plus what its
velocity induces in every model (the seed's decomposition
sigma_C = V^-1 [X F_C - R_SU R_FU^-1 F_C], PHYSICS.md §5.2). Stresses here are
sums over pairs (force x length, code units); the engine divides by the stress
volume.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from framework.neighbours import Pairs

if TYPE_CHECKING:
    from framework.snapshot import ContactView
    from framework.state import ContactStore, State


@dataclass(frozen=True)
class Motion:
    """Velocities and stresses at one configuration.

    Attributes
    ----------
    shear_rate : float
        gd [gd0].
    velocity : (N, 3) float
        Non-affine (v_x, v_y, w_z) [a gd0, gd0]; total velocity is
        ``velocity + gd (y, 0, -1/2)``.
    stress : dict[str, (2, 2) float]
        Stress by part [F0 / a^2] at this shear rate (``"solvent"``,
        ``"einstein"`` if on, and one entry per forcing source).
    rate_independent : (2, 2) float
        Sigma_0 [F0 / a^2].
    per_unit_rate : (2, 2) float
        Sigma_1 [F0 / a^2 per gd0].
    """

    shear_rate: float
    velocity: np.ndarray
    stress: dict[str, np.ndarray]
    rate_independent: np.ndarray
    per_unit_rate: np.ndarray

    @property
    def total_stress(self) -> np.ndarray:
        """Sigma_0 + gd Sigma_1 [F0 / a^2]."""
        return self.rate_independent + self.shear_rate * self.per_unit_rate

    def total_velocity(self, positions: np.ndarray) -> np.ndarray:
        """Translational velocities with the affine part, ``v + gd (y, 0)`` [a gd0].

        Parameters
        ----------
        positions : (N, 2) float
            Where the particles are [a] (the affine velocity is ``gd y`` along x).
        """
        velocity = self.velocity[:, :2].copy()
        velocity[:, 0] += self.shear_rate * positions[:, 1]
        return velocity

    @property
    def total_angular_velocity(self) -> np.ndarray:
        """Angular velocities with the affine part, ``w - gd / 2`` [gd0]."""
        return self.velocity[:, 2] - 0.5 * self.shear_rate

    @property
    def max_speed(self) -> float:
        """Largest non-affine translational speed [a gd0]."""
        v = self.velocity
        return float(np.sqrt(np.max(v[:, 0] ** 2 + v[:, 1] ** 2)))


@dataclass
class Source:
    """One forcing source of the linear system.

    Attributes
    ----------
    force : (N, 3) float
        Generalised force (F_x, F_y, T_z) [F0, F0 a]; per unit shear rate when
        ``rate_proportional``.
    direct_stress : (2, 2) float
        Stress sum the source produces directly [F0 a] (per unit rate when
        ``rate_proportional``).
    rate_proportional : bool
        True for sources proportional to the shear rate (strain forcing,
        affine dashpot forcing), False for rate-independent ones (springs).
    """

    force: np.ndarray
    direct_stress: np.ndarray
    rate_proportional: bool


@dataclass
class Evaluation:
    """Everything the models contribute at one configuration.

    Attributes
    ----------
    state : State
        The state being evaluated (read-only for models).
    pairs : Pairs
        The pair table of this configuration.
    drag : (N, 3) float
        Diagonal of R_FU [6 pi eta0 a^p]; starts at zero.
    pair_index : list of (K,) int arrays
        For each pair-block contribution, the rows of ``pairs`` it acts on.
    pair_blocks : list of (K, 6, 6) float arrays
        The 6x6 blocks (unknowns v_x,i, v_y,i, w_i, v_x,j, v_y,j, w_j).
    sources : dict[str, Source]
        Forcing sources by stress-part name.
    products : dict[str, object]
        Per-evaluation results a model keeps for later calls in the same
        evaluation (``induced_stress``, snapshots), keyed by model name.
    spring_step : float
        Step [1/gd0] over which the contact springs are integrated implicitly
        (PHYSICS.md §6.6); 0 for explicit springs.
    """

    state: State
    pairs: Pairs
    spring_step: float = 0.0
    drag: np.ndarray = field(init=False)
    pair_index: list[np.ndarray] = field(default_factory=list)
    pair_blocks: list[np.ndarray] = field(default_factory=list)
    sources: dict[str, Source] = field(default_factory=dict)
    products: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.drag = np.zeros((self.state.n_particles, 3))

    def add_pair_blocks(self, pair_index: np.ndarray, blocks: np.ndarray) -> None:
        """Add 6x6 pair blocks of R_FU for the pairs ``pairs[pair_index]``."""
        if len(pair_index):
            self.pair_index.append(np.asarray(pair_index, dtype=np.int64))
            self.pair_blocks.append(np.ascontiguousarray(blocks, dtype=np.float64))

    def add_source(self, name: str, source: Source) -> None:
        """Register a forcing source under the stress-part ``name``."""
        if name in self.sources:
            raise ValueError(f"two force models both provide the stress part {name!r}")
        self.sources[name] = source


class ForceModel:
    """Base class of the swappable force models in :mod:`models`.

    Subclasses set :attr:`name` and override :meth:`contribute`, and
    :meth:`induced_stress` when they add pair resistance.

    Attributes
    ----------
    name : str
        Unique name; also the key of the stress part the model provides.
    reduced_gap_range : float
        Largest reduced gap ``xi`` of the pairs the model acts on (0: contacts).
    adds_pair_resistance : bool
        Whether the model can add pair blocks to R_FU (decides whether the
        neighbour search keeps a skin for the sparse pattern).
    """

    name: str = "force_model"
    reduced_gap_range: float = 0.0
    adds_pair_resistance: bool = False

    def contribute(self, evaluation: Evaluation) -> None:
        """Add this model's resistance and forcing sources to ``evaluation``."""
        raise NotImplementedError

    def induced_stress(self, evaluation: Evaluation, velocity: np.ndarray) -> np.ndarray:
        """Stress sum [F0 a] induced by the non-affine generalised velocity ``velocity``.

        Parameters
        ----------
        evaluation : Evaluation
            The evaluation this model contributed to.
        velocity : (N, 3) float
            Non-affine (v_x, v_y, w_z) [a gd0, gd0] (per unit rate for
            rate-proportional sources).
        """
        return np.zeros((2, 2))

    def induced_stresses(self, evaluation: Evaluation, velocities: np.ndarray) -> np.ndarray:
        """:meth:`induced_stress` of every column of ``velocities`` [F0 a].

        The engine calls this once per evaluation with the velocities of all forcing
        sources; a model whose stress is a pass over pairs overrides it to make one
        pass for all columns, with each column's sum in the order of a pass of its own.

        Parameters
        ----------
        evaluation : Evaluation
            The evaluation this model contributed to.
        velocities : (N, 3, S) float
            S non-affine velocity fields (v_x, v_y, w_z) [a gd0, gd0].

        Returns
        -------
        (S, 2, 2) float
            One stress sum per column.
        """
        stresses = np.zeros((velocities.shape[2], 2, 2))
        for column in range(velocities.shape[2]):
            stresses[column] = self.induced_stress(evaluation, velocities[:, :, column])
        return stresses


class ContactModel(ForceModel):
    """A force model that owns the contact history (at most one per scene).

    Besides contributing forces it creates, keeps and breaks contacts after
    every move, and exposes what the integrator and the snapshot need: the
    engine makes no assumption about the force law (springs, their stiffness,
    their energy) beyond these methods.

    Attributes
    ----------
    friction : object or None
        The friction law (None: frictionless contacts); its plain public
        attributes are its parameters (written into run logs).
    """

    friction: Any = None

    @property
    def tangential(self) -> bool:
        """Whether tangential springs (stretch history) exist."""
        raise NotImplementedError

    @property
    def spring_stiffness(self) -> float:
        """Stiffness of the contact springs [F0 / a] that bounds an implicit spring step."""
        raise NotImplementedError

    def empty_store(self) -> ContactStore:
        """The contact store of a state without contacts."""
        raise NotImplementedError

    def update_contacts(self, state: State, pairs: Pairs) -> None:
        """Create, keep and break contacts for a new pair table and apply the friction law."""
        raise NotImplementedError

    def tangential_velocity(
        self, evaluation: Evaluation, velocity: np.ndarray, shear_rate: float
    ) -> np.ndarray:
        """Relative tangential surface velocity of each contact [a gd0]."""
        raise NotImplementedError

    def spring_force_rates(
        self,
        evaluation: Evaluation,
        gap_rate: np.ndarray,
        sliding: np.ndarray | None,
        reference_overlap: float,
    ) -> np.ndarray:
        """Per contact, how fast its spring forces change relative to the force it carries.

        The relative step rule (PHYSICS.md §8.7) bounds the step by these rates.

        Parameters
        ----------
        evaluation : Evaluation
            The evaluation this model contributed to.
        gap_rate : (M,) float
            ``dh/dt`` of every pair of ``evaluation.pairs`` [a gd0].
        sliding : (K, 2) float or None
            Sliding velocities of the contacts whose stretch bounds the step [a gd0]
            (zero rows for the others); None without tangential springs.
        reference_overlap : float
            The overlap [a_bar] whose force is the smallest force a rate is taken
            relative to (``F_ref``).

        Returns
        -------
        (K, 2) float
            ``|dF_n/dt| / max(|F|, F_ref)`` and ``|dF_t/dt| / max(|F|, F_ref)`` [gd0].
        """
        raise NotImplementedError

    def contact_view(
        self, evaluation: Evaluation, motion: Motion
    ) -> tuple[ContactView, dict[str, float]]:
        """The contacts as observers see them, and the contact scalars of the sample.

        Parameters
        ----------
        evaluation : Evaluation
            The evaluation this model contributed to.
        motion : Motion
            The velocities solved at it.

        Returns
        -------
        (ContactView, dict)
            The contacts with their forces [F0]; ``max_stretch`` [a] and
            ``contact_energy`` [F0 a] (:data:`framework.observables.SCALAR_COLUMNS`).
        """
        raise NotImplementedError
