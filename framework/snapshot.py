"""Read-only views of a run handed to observers.

A :class:`Snapshot` is built once per sample (PHYSICS.md units throughout:
length in the small radius ``a``, time in ``1/gd0``, stress in ``sigma0``).
Its arrays are copies marked read-only, so an observer cannot change the run.
Results an observer wants to share with the observers after it in the same
sample go into :attr:`Snapshot.results` (see :meth:`framework.observer.Observer.publish`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


def frozen(array: np.ndarray) -> np.ndarray:
    """Return a read-only copy of ``array``."""
    out = np.array(array, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class BoxView:
    """Box geometry at a sample.

    Attributes
    ----------
    lx, ly : float
        Box sides [a].
    offset : float
        Lees–Edwards offset of the image above [a].
    """

    lx: float
    ly: float
    offset: float


@dataclass(frozen=True)
class ContactView:
    """The contacts (pairs with surface gap ``h <= 0``) at a sample.

    Attributes
    ----------
    i, j : (M,) int64
        Particle indices, ``i < j``.
    separation : (M, 2) float
        ``r = x_j - x_i`` at the minimal Lees–Edwards image [a].
    image : (M,) int64
        Image index of j (PHYSICS.md §7).
    overlap : (M,) float
        ``d = a_i + a_j - |r|`` [a], non-negative.
    normal_force : (M,) float
        Spring normal force magnitude ``F_n = kn a_bar d`` [F0] (repulsive).
    force : (M, 2) float
        Total contact force on i from j (springs + dashpot) [F0]; j feels the opposite.
    tangential_force : (M, 2) float
        Tangential spring force on i from j [F0] (zero when not frictional).
    frictional : (M,) bool
        Frictional state (CLM: spring ``F_n >= F0``); the seed's edge criterion.
    sliding : (M,) bool
        Tangential force at the Coulomb bound after the last update.
    """

    i: np.ndarray
    j: np.ndarray
    separation: np.ndarray
    image: np.ndarray
    overlap: np.ndarray
    normal_force: np.ndarray
    force: np.ndarray
    tangential_force: np.ndarray
    frictional: np.ndarray
    sliding: np.ndarray

    def __len__(self) -> int:
        return len(self.i)

    @classmethod
    def empty(cls) -> ContactView:
        """The contacts of a scene without a contact model."""
        index, vectors, flags = np.zeros(0, dtype=np.int64), np.zeros((0, 2)), np.zeros(0, bool)
        return cls(index, index, vectors, index, np.zeros(0), np.zeros(0), vectors, vectors,
                   flags, flags)  # fmt: skip


@dataclass(frozen=True)
class Snapshot:
    """Everything an observer may read at one sample.

    Attributes
    ----------
    step : int
        Number of steps taken since the run began.
    time, strain, shear_rate, dt : float
        Time [1/gd0], accumulated strain, current shear rate [gd0] and the last
        step size [1/gd0].
    box : BoxView
        Box sides and Lees–Edwards offset [a].
    stress_volume : float
        Volume V that normalises stresses: ``lx * ly * thickness`` [a^3].
    positions : (N, 2) float
        Centres [a], wrapped into the box.
    angles : (N,) float
        Rotation angles about z [rad].
    radii : (N,) float
        Radii [a].
    velocities : (N, 2) float
        Total translational velocities [a gd0].
    angular_velocities : (N,) float
        Total angular velocities about z [gd0].
    stress : dict[str, (2, 2) float]
        In-plane stress tensor [sigma0] by part (``"solvent"``, ``"contact"``, ...)
        and ``"total"``.
    contacts : ContactView
        Contacts and their forces.
    scalars : dict[str, float]
        Per-sample scalars (eta_r and its parts, N1, N2, pressures, Z, Z_mu,
        max overlap, dt, step, ...); the keys are documented in
        :mod:`framework.observables`.
    results : dict[str, Any]
        Results published by observers earlier in the same sample.
    """

    step: int
    time: float
    strain: float
    shear_rate: float
    dt: float
    box: BoxView
    stress_volume: float
    positions: np.ndarray
    angles: np.ndarray
    radii: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    stress: dict[str, np.ndarray]
    contacts: ContactView
    scalars: dict[str, float]
    results: dict[str, Any] = field(default_factory=dict)

    @property
    def n_particles(self) -> int:
        """Number of particles."""
        return len(self.radii)
