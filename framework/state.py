"""The mutable physical state of a run (DESIGN.md "The objects").

:class:`State` holds plain float64 arrays and the box; :class:`ContactStore`
holds the history of each contact (tangential spring stretch and friction
state). Nothing else in loopdem owns mutable physical state, so a checkpoint
is a copy of a State.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from framework.box import LeesEdwardsBox

#: Friction states of a contact (LF_DEM's numbering, PHYSICS.md §6.4).
NOT_FRICTIONAL = 1
STATIC = 2
SLIDING = 3


@dataclass
class ContactStore:
    """Per-contact history, keyed by the canonical pair key ``i * N + j`` (``i < j``).

    Attributes
    ----------
    keys : (M,) int64
        Sorted pair keys.
    stretch : (M, 2) float or None
        Tangential spring stretch ``zeta`` of j's surface relative to i's [a];
        ``None`` in scenes without friction (no tangential springs carried).
    friction_state : (M,) int8
        ``NOT_FRICTIONAL``, ``STATIC`` or ``SLIDING``.
    """

    keys: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    stretch: np.ndarray | None = None
    friction_state: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int8))

    def __len__(self) -> int:
        return len(self.keys)

    @classmethod
    def empty(cls, tangential: bool) -> ContactStore:
        """An empty store; ``tangential`` says whether stretches are carried."""
        return cls(
            keys=np.zeros(0, dtype=np.int64),
            stretch=np.zeros((0, 2)) if tangential else None,
            friction_state=np.zeros(0, dtype=np.int8),
        )

    def copy(self) -> ContactStore:
        """A deep copy."""
        return ContactStore(
            self.keys.copy(),
            None if self.stretch is None else self.stretch.copy(),
            self.friction_state.copy(),
        )


@dataclass
class State:
    """Positions, rotations, radii, box, clocks and contact history.

    Attributes
    ----------
    positions : (N, 2) float
        Centres [a] in the box.
    angles : (N,) float
        Rotation angles about z [rad] (accumulated, not wrapped).
    radii : (N,) float
        Radii [a].
    box : LeesEdwardsBox
        Box sides and shear offset.
    time : float
        Time [1/gd0].
    strain : float
        Accumulated shear strain (decreases while the shear rate is negative).
    step : int
        Steps taken since the run began (restored by a checkpoint, never reset).
    contacts : ContactStore
        Contact history.
    """

    positions: np.ndarray
    angles: np.ndarray
    radii: np.ndarray
    box: LeesEdwardsBox
    time: float = 0.0
    strain: float = 0.0
    step: int = 0
    contacts: ContactStore = field(default_factory=lambda: ContactStore.empty(False))

    def __post_init__(self) -> None:
        self.positions = np.ascontiguousarray(self.positions, dtype=np.float64)
        self.radii = np.ascontiguousarray(self.radii, dtype=np.float64)
        self.angles = np.ascontiguousarray(self.angles, dtype=np.float64)
        n = len(self.radii)
        if self.positions.shape != (n, 2):
            raise ValueError(
                f"positions must have shape ({n}, 2) to match {n} radii, got {self.positions.shape}"
            )
        if self.angles.shape != (n,):
            raise ValueError(f"angles must have shape ({n},), got {self.angles.shape}")
        if n < 2:
            raise ValueError(f"a simulation needs at least 2 particles, got {n}")
        if not np.all(np.isfinite(self.positions)):
            raise ValueError("positions contain non-finite values (NaN or inf)")
        if not np.all(self.radii > 0):
            raise ValueError("every radius must be positive")

    @property
    def n_particles(self) -> int:
        """Number of particles N."""
        return len(self.radii)

    def copy(self) -> State:
        """A deep copy (the checkpoint of this state)."""
        return State(
            self.positions.copy(),
            self.angles.copy(),
            self.radii.copy(),
            LeesEdwardsBox(self.box.lx, self.box.ly, self.box.offset),
            self.time,
            self.strain,
            self.step,
            self.contacts.copy(),
        )
