"""The packing generator: random overlap-free bidisperse packings.

Everything is in units of the small radius ``a`` (PHYSICS.md §1): the small disks have
radius 1, the large ones ``size_ratio``. Positions lie in the periodic box
``[0, lx) x [0, ly)`` with x the flow and y the gradient direction; initial
configurations have Lees–Edwards offset 0 (:class:`framework.box.LeesEdwardsBox`).

Contents
--------
- :class:`Packing` — positions, radii and box of a configuration.
- :func:`bidisperse_radii` — the equal-area (or any area share) bidisperse radii.
- :func:`random_packing` — random positions relaxed until no two disks overlap.
- :func:`minimum_surface_gap` — smallest surface gap ``h = |r| - a_i - a_j``.

The files a packing is saved to and read from (loopdem's ``.npz``, LF_DEM's ``.dat``)
are :mod:`framework.configuration_files`.

Relaxation (how :func:`random_packing` removes overlaps)
--------------------------------------------------------
Uniform random centres are relaxed by FIRE (Bitzek et al., PRL 2006, with the
semi-implicit Euler step and the half-step back-off of Guénolé et al., Comput. Mater.
Sci. 2020) on the harmonic overlap energy
``E = sum_pairs (1/2) max(0, a'_i + a'_j - |r_ij|)^2`` (stiffness 1, lengths in a)
of radii ``a'`` that grow in stages up to the true radii inflated by
``1 + RELAXATION_INFLATION`` (``2e-3``):

1. quench stages at the area fractions ``QUENCH_STAGES`` (0.70, 0.75, 0.80, of the
   inflated radii; those above the target are skipped), each relaxed by FIRE;
2. above 0.80, annealed stages every ``ANNEAL_STAGE_STEP`` (0.004): FIRE, then
   ``ANNEAL_SWEEPS`` (1000) sweeps of hard-disk Monte Carlo on disks shrunk by
   ``ANNEAL_SHRINK`` (3 %), which lets the structure age before the next compression
   (plain FIRE compression jams at phi ~ 0.835-0.840 for N = 500; with the annealing
   all of 36 seeds tried reached 0.84);
3. the target stage, FIRE at the inflated radii.

A stage is relaxed once no overlap of its radii exceeds
``RELAXATION_INFLATION * min(a)`` (``2e-3 a``), so after the last stage every true
surface gap is ``h_ij >= RELAXATION_INFLATION (a_i + a_j - min a) >= 2e-3 a``: this is
the margin. A stage that jams (net forces below ``JAMMED_FORCE_RATIO`` times the
largest overlap) or hits the step limit ends the compression; the packing is still
returned if every true gap is non-negative (then the margin can be smaller),
otherwise :class:`JammingError` is raised with the largest area fraction at which
the relaxed centres are overlap-free.

Neighbours are found with a Verlet pair list (skin ``NEIGHBOUR_SKIN``) built from a
periodic cell list in numba; boxes too small for a 3 x 3 cell stencil use all pairs.
The relaxation is serial and its floating-point operations are in a fixed order, so a
seed gives a bit-identical packing on every run on a given machine and numba build.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from framework.box import LeesEdwardsBox
from framework.errors import ConfigError
from framework.interrupts import check_interrupt, deferred_interrupt
from framework.neighbours_kernels import search_pairs
from framework.packing_kernels import (
    FIRE_ALPHA_START,
    FIRE_DT_START,
    STATUS_JAMMED,
    STATUS_SEPARATED,
    STATUS_STEP_LIMIT,
    fire_steps,
    hard_disk_sweeps,
    minimum_gap_and_scale,
    overlap_forces,
    wrap_positions,
)

__all__ = [
    "ANNEAL_SHRINK",
    "ANNEAL_STAGE_STEP",
    "ANNEAL_SWEEPS",
    "MAX_AREA_FRACTION",
    "QUENCH_STAGES",
    "RELAXATION_INFLATION",
    "JammingError",
    "Packing",
    "bidisperse_radii",
    "minimum_surface_gap",
    "random_packing",
]

#: Largest area fraction :func:`random_packing` accepts (above the jamming point
#: ~0.84 of the equal-area 1:1.4 mixture, so that the jamming error can be reached).
MAX_AREA_FRACTION = 0.9
#: Relative radius inflation used during relaxation [dimensionless]; sets the margin
#: ``h_ij >= RELAXATION_INFLATION (a_i + a_j - min a) >= 2e-3 a`` of relaxed packings.
RELAXATION_INFLATION = 2e-3
#: Area fractions (of the inflated radii) of the quench stages; stages above the
#: target are skipped.
QUENCH_STAGES = (0.70, 0.75, 0.80)
#: Spacing of the annealed compression stages above the last quench stage.
ANNEAL_STAGE_STEP = 0.004
#: Hard-disk Monte Carlo sweeps after each annealed compression stage.
ANNEAL_SWEEPS = 1000
#: The Monte Carlo disks are the relaxation disks shrunk by this relative amount, so
#: that they have room to move (their area fraction is ``(1 - ANNEAL_SHRINK)^2``,
#: i.e. about 6 % lower than the stage's).
ANNEAL_SHRINK = 0.03
#: Target acceptance rate of the Monte Carlo moves (the step is adapted to it).
ANNEAL_ACCEPTANCE = 0.4
#: Verlet-list skin [a].
NEIGHBOUR_SKIN = 0.4
#: Largest displacement of any particle in one FIRE step [a].
MAX_STEP_DISPLACEMENT = 0.1
#: FIRE steps allowed per compression stage.
MAX_FIRE_STEPS = 200_000
#: A stage with larger overlaps counts as jammed once the largest net force is below
#: this fraction of the largest overlap (force balance with finite overlaps; the
#: relaxation energy has stiffness 1, so force and overlap are both in a).
JAMMED_FORCE_RATIO = 1e-7


class JammingError(ConfigError, RuntimeError):
    """The requested area fraction could not be reached without overlaps."""


# ---------------------------------------------------------------------------------
# Packing


@dataclass(eq=False)
class Packing:
    """Positions, radii and box of a 2D configuration (Lees–Edwards offset 0).

    Parameters
    ----------
    positions : (N, 2) float64 array
        Disk centres [a], in ``[0, lx) x [0, ly)``; x = flow, y = gradient.
    radii : (N,) float64 array
        Disk radii [a].
    lx, ly : float
        Box sides along x and y [a].

    Raises
    ------
    ValueError
        If the shapes disagree, a value is not finite, a radius or box side is not
        positive, or a position lies outside the box.
    """

    positions: np.ndarray
    radii: np.ndarray
    lx: float
    ly: float

    def __post_init__(self) -> None:
        self.positions = np.array(self.positions, dtype=np.float64, copy=True)
        self.radii = np.array(self.radii, dtype=np.float64, copy=True)
        self.lx = float(self.lx)
        self.ly = float(self.ly)
        if self.positions.ndim != 2 or self.positions.shape[1] != 2:
            raise ValueError(f"positions must have shape (N, 2), got {self.positions.shape}")
        if self.radii.shape != (len(self.positions),):
            raise ValueError(
                f"radii must have shape ({len(self.positions)},) to match positions, "
                f"got {self.radii.shape}"
            )
        if not (math.isfinite(self.lx) and math.isfinite(self.ly) and self.lx > 0 and self.ly > 0):
            raise ValueError(
                f"box sides must be positive and finite, got lx={self.lx}, ly={self.ly}"
            )
        bad = np.flatnonzero(~np.isfinite(self.positions).all(axis=1))
        if bad.size:
            raise ValueError(
                f"positions must be finite; particle {bad[0]} has {self.positions[bad[0]]} "
                f"({bad.size} particles affected)"
            )
        bad = np.flatnonzero(~(np.isfinite(self.radii) & (self.radii > 0)))
        if bad.size:
            raise ValueError(
                f"radii must be positive and finite; particle {bad[0]} has {self.radii[bad[0]]}"
            )
        outside = np.flatnonzero(
            (self.positions[:, 0] < 0)
            | (self.positions[:, 0] >= self.lx)
            | (self.positions[:, 1] < 0)
            | (self.positions[:, 1] >= self.ly)
        )
        if outside.size:
            raise ValueError(
                f"positions must lie in [0, lx) x [0, ly) = [0, {self.lx}) x [0, {self.ly}); "
                f"particle {outside[0]} is at {self.positions[outside[0]]}"
            )

    @property
    def n_particles(self) -> int:
        """Number of particles N."""
        return len(self.radii)

    @property
    def area_fraction(self) -> float:
        """Area fraction ``sum_i pi a_i^2 / (lx ly)`` [dimensionless] (PHYSICS.md §2)."""
        return float(np.pi * np.sum(self.radii**2) / (self.lx * self.ly))

    def box(self) -> LeesEdwardsBox:
        """The periodic box of this packing, with Lees–Edwards offset 0."""
        return LeesEdwardsBox(self.lx, self.ly)


# ---------------------------------------------------------------------------------
# Radii and input checks


def _check_range(
    name: str,
    value: float,
    low: float,
    high: float,
    low_open: bool,
    high_open: bool,
) -> None:
    """Raise ValueError naming ``name`` unless ``value`` lies in the given interval."""
    ok_low = value > low if low_open else value >= low
    ok_high = value < high if high_open else value <= high
    if not (ok_low and ok_high and math.isfinite(value)):
        interval = ("(" if low_open else "[") + f"{low}, {high}" + (")" if high_open else "]")
        raise ValueError(f"{name} must be in {interval}, got {name}={value!r}")


def _check_particle_number(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise ValueError(f"n must be an integer >= 2, got n={n!r}")
    if n < 2:
        raise ValueError(f"n must be an integer >= 2, got n={n!r}")
    return int(n)


def _check_size_ratio(size_ratio: float) -> float:
    size_ratio = float(size_ratio)
    if not (math.isfinite(size_ratio) and size_ratio >= 1.0):
        raise ValueError(f"size_ratio must be in [1, inf), got size_ratio={size_ratio!r}")
    return size_ratio


def _small_count(n: int, size_ratio: float, small_area_share: float) -> int:
    """Number of small disks whose area share is closest to ``small_area_share``.

    The real-valued solution of ``n1 / (n1 + (n - n1) r^2) = s`` is
    ``n1* = n s / (s + (1 - s) / r^2)``; the share is monotonic in ``n1`` so the best
    integer is ``floor(n1*)`` or ``ceil(n1*)``, whichever gives the closer share (ties
    go to the smaller count, as LF_DEM's round-half-down of ``n1*`` does).
    """
    r2 = size_ratio * size_ratio
    exact = n * small_area_share / (small_area_share + (1.0 - small_area_share) / r2)
    best, best_error = 0, math.inf
    for n_small in (math.floor(exact), math.floor(exact) + 1):
        if 0 <= n_small <= n:
            share = n_small / (n_small + (n - n_small) * r2)
            error = abs(share - small_area_share)
            if error < best_error:
                best, best_error = n_small, error
    return best


def bidisperse_radii(n: int, size_ratio: float = 1.4, small_area_share: float = 0.5) -> np.ndarray:
    """Radii of a bidisperse mixture, small disks first.

    The numbers of small (radius 1) and large (radius ``size_ratio``) disks are the
    integers whose small-disk share of the total disk area,
    ``n1 / (n1 + n2 size_ratio^2)``, is closest to ``small_area_share``. For equal
    areas (share 0.5) ``n1 / n2 ~ size_ratio^2`` (1.96 for 1.4), e.g. N = 500 gives
    331 small and 169 large, LF_DEM's split. LF_DEM rounds the real-valued count
    ``n1* = n s / (s + (1 - s) / r^2)`` half-down; for size ratio 1.4 and share 0.5
    the closest-share rule is the same as rounding ``n1*`` to nearest, and at exact
    ties (N = 37 mod 74, e.g. 185) it takes the smaller count, which is LF_DEM's
    intent (LF_DEM's own result at a tie depends on its floating-point rounding and
    on vf: N = 185 gives 122 at vf 0.76 and 123 at 0.78). For other mixtures the
    closest share and the nearest ``n1*`` can differ by one particle.

    Parameters
    ----------
    n : int
        Number of particles, >= 2.
    size_ratio : float
        Large-to-small radius ratio, >= 1.
    small_area_share : float
        Fraction of the total disk area held by the small disks, in (0, 1). With few
        particles one species can be empty (e.g. a share of 0.01 with n = 10).

    Returns
    -------
    (n,) float64 array
        Radii [a]: ``n1`` ones then ``n - n1`` times ``size_ratio``.

    Raises
    ------
    ValueError
        If a parameter is outside its range (the message names it).

    Examples
    --------
    >>> radii = bidisperse_radii(500)
    >>> int((radii == 1.0).sum()), int((radii == 1.4).sum())
    (331, 169)
    """
    n = _check_particle_number(n)
    size_ratio = _check_size_ratio(size_ratio)
    _check_range("small_area_share", float(small_area_share), 0.0, 1.0, True, True)
    n_small = _small_count(n, size_ratio, float(small_area_share))
    radii = np.full(n, size_ratio, dtype=np.float64)
    radii[:n_small] = 1.0
    return radii


# ---------------------------------------------------------------------------------
# FIRE relaxation in interruptible pieces (kernels in framework.packing_kernels)


#: Work of one call of a numba kernel of the packing build [particle-steps]: the
#: build returns to Python between calls, where a pending SIGINT (Ctrl-C) raises
#: KeyboardInterrupt, so the build stops within a fraction of a second.
_KERNEL_CALL_WORK = 500_000


def _interruptible(kernel: Any, *args: Any) -> Any:
    """Call a numba kernel; a Ctrl-C that arrived meanwhile is raised as KeyboardInterrupt.

    Inside :func:`framework.interrupts.deferred_interrupt` (as in :func:`random_packing`)
    SIGINT only sets a flag, checked here after the call. Outside it CPython may report
    an interrupt raised while the dispatcher ran as a ``SystemError`` caused by the
    ``KeyboardInterrupt``; this restores the latter.
    """
    try:
        result = kernel(*args)
    except SystemError as error:
        if isinstance(error.__cause__ or error.__context__, KeyboardInterrupt):
            raise KeyboardInterrupt from None
        raise
    check_interrupt()
    return result


def _fire_relax(
    positions: np.ndarray,
    radii: np.ndarray,
    lx: float,
    ly: float,
    skin: float,
    max_steps: int,
    max_step_displacement: float,
    overlap_tolerance: float,
    jammed_force_ratio: float,
) -> tuple[int, int, float, float, int]:
    """Minimise the harmonic overlap energy by FIRE, in place.

    The steps run in numba calls of about :data:`_KERNEL_CALL_WORK` particle-steps
    (:func:`fire_steps`), so that Ctrl-C stops the build between two calls.

    Parameters
    ----------
    positions : (N, 2) float64 array
        Start positions [a]; on return the relaxed positions, wrapped into the box.
    radii : (N,) float64 array
        Radii used in the energy [a] (the inflated radii).
    lx, ly : float
        Box sides [a].
    skin : float
        Verlet skin [a]; the pair list is rebuilt once a particle has moved skin/2.
    max_steps : int
        Step limit.
    max_step_displacement : float
        Largest displacement of a particle in one step [a].
    overlap_tolerance : float
        Success once the largest overlap is at most this [a].
    jammed_force_ratio : float
        A state with larger overlaps counts as jammed once the largest net force is
        below ``jammed_force_ratio`` times the largest overlap.

    Returns
    -------
    status : int
        0 overlaps at most ``overlap_tolerance``, 1 jammed, 2 step limit.
    steps : int
        FIRE steps taken.
    energy, max_overlap : float
        Final energy [k a^2] and largest overlap [a].
    rebuilds : int
        Number of pair-list builds.
    """
    n = positions.shape[0]
    velocities = np.zeros((n, 2))
    forces = np.zeros((n, 2))
    wrap_positions(positions, lx, ly)
    first, second = search_pairs(positions, radii, lx, ly, 0.0, 1.0, skin)
    reference = positions.copy()
    energy, max_overlap = overlap_forces(positions, radii, lx, ly, first, second, forces)
    reals = np.array([FIRE_DT_START, FIRE_ALPHA_START, energy, max_overlap])
    counts = np.array([0, 0, 1, -1], dtype=np.int64)
    budget = max(1, _KERNEL_CALL_WORK // max(n, 1))
    while counts[3] < 0 and counts[0] < max_steps:
        stop = min(max_steps, int(counts[0]) + budget)
        first, second = _interruptible(
            fire_steps, positions, velocities, forces, reference, first, second, radii, lx,
            ly, skin, stop, max_step_displacement, overlap_tolerance, jammed_force_ratio,
            reals, counts,
        )  # fmt: skip
    wrap_positions(positions, lx, ly)
    status = int(counts[3]) if counts[3] >= 0 else STATUS_STEP_LIMIT
    return status, int(counts[0]), float(reals[2]), float(reals[3]), int(counts[2])


# ---------------------------------------------------------------------------------
# Random packings


@dataclass(frozen=True)
class _RelaxationOutcome:
    """Result of :func:`_relax_random_positions` (for messages and benchmarks)."""

    status: int
    stage_fraction: float
    steps: int
    max_overlap: float
    fire_steps: int
    monte_carlo_sweeps: int


def _compression_stages(target_fraction: float) -> list[float]:
    """Area fractions (inflated radii) of the compression stages, ending at the target."""
    stages = [f for f in QUENCH_STAGES if f < target_fraction]
    last_quench = QUENCH_STAGES[-1]
    k = 1
    while last_quench + k * ANNEAL_STAGE_STEP < target_fraction - 1e-9:
        stages.append(last_quench + k * ANNEAL_STAGE_STEP)
        k += 1
    stages.append(target_fraction)
    return stages


def _cell_capacity(lx: float, ly: float, radii: np.ndarray) -> int:
    """Upper bound of the disks of :func:`hard_disk_sweeps` centred in one cell."""
    side = 2.0 * float(radii.max())
    side_x = lx / max(1, int(lx / side))
    side_y = ly / max(1, int(ly / side))
    a_min = float(radii.min())
    # disjoint disks of radius >= a_min centred in the cell lie in the cell grown by
    # a_min on each side, so they cannot number more than its area / (pi a_min^2)
    bound = int((side_x + 2 * a_min) * (side_y + 2 * a_min) / (np.pi * a_min**2)) + 2
    return min(len(radii), bound)


def _relax_random_positions(
    positions: np.ndarray,
    radii: np.ndarray,
    lx: float,
    ly: float,
    area_fraction: float,
    rng: np.random.Generator,
) -> _RelaxationOutcome:
    """Compress and relax ``positions`` in place (module docstring, "Relaxation").

    Parameters
    ----------
    positions : (N, 2) float64 array
        Start positions [a]; the relaxed, wrapped positions on return.
    radii : (N,) float64 array
        True radii [a].
    lx, ly : float
        Box sides [a].
    area_fraction : float
        Target area fraction of the true radii.
    rng : numpy.random.Generator
        Source of the Monte Carlo random numbers.

    Returns
    -------
    _RelaxationOutcome
        Status of the last stage (0 relaxed, 1 jammed, 2 step limit), its area
        fraction, steps and largest overlap [a], and the work done.
    """
    inflation = 1.0 + RELAXATION_INFLATION
    target_fraction = area_fraction * inflation**2
    overlap_tolerance = RELAXATION_INFLATION * float(radii.min())
    stages = _compression_stages(target_fraction)
    n = len(radii)
    mc_step = 0.1 * float(radii.min())
    fire_steps = 0
    sweeps_done = 0
    status, steps, max_overlap = STATUS_SEPARATED, 0, 0.0
    stage_fraction = stages[0]
    for index, stage_fraction in enumerate(stages):
        stage_radii = radii * math.sqrt(stage_fraction / area_fraction)
        status, steps, _, max_overlap, _ = _fire_relax(
            positions,
            stage_radii,
            lx,
            ly,
            NEIGHBOUR_SKIN,
            MAX_FIRE_STEPS,
            MAX_STEP_DISPLACEMENT,
            overlap_tolerance,
            JAMMED_FORCE_RATIO,
        )
        fire_steps += steps
        if status != STATUS_SEPARATED:
            break
        if index == len(stages) - 1 or stage_fraction < QUENCH_STAGES[-1]:
            continue
        # anneal: hard-disk Monte Carlo on slightly smaller disks
        mc_radii = stage_radii * (1.0 - ANNEAL_SHRINK)
        capacity = _cell_capacity(lx, ly, mc_radii)
        chunk = 10
        per_call = max(1, min(chunk, _KERNEL_CALL_WORK // (10 * n)))  # returns for Ctrl-C
        for _ in range(ANNEAL_SWEEPS // chunk):
            uniforms = rng.random((chunk, n, 2))
            accepted = sum(
                _interruptible(
                    hard_disk_sweeps,
                    positions,
                    mc_radii,
                    lx,
                    ly,
                    uniforms[k : k + per_call],
                    mc_step,
                    capacity,
                )  # fmt: skip
                for k in range(0, chunk, per_call)
            )
            sweeps_done += chunk
            if accepted > ANNEAL_ACCEPTANCE * chunk * n:
                mc_step = min(1.2 * mc_step, float(radii.min()))
            else:
                mc_step *= 0.8
    return _RelaxationOutcome(status, stage_fraction, steps, max_overlap, fire_steps, sweeps_done)


def minimum_surface_gap(packing: Packing) -> float:
    """Smallest surface gap ``h = |r_ij| - a_i - a_j`` over all pairs [a].

    Uses the periodic minimal image (offset 0). Close pairs come from a cell list
    (O(N)); only if no two disks are within ``NEIGHBOUR_SKIN`` of contact are all
    pairs tested (O(N^2)).

    Parameters
    ----------
    packing : Packing
        The configuration.

    Returns
    -------
    float
        Minimum gap [a]; negative if two disks overlap.
    """
    gap, _ = minimum_gap_and_scale(
        packing.positions, packing.radii, packing.lx, packing.ly, NEIGHBOUR_SKIN
    )
    return float(gap)


def random_packing(
    n: int,
    area_fraction: float,
    size_ratio: float = 1.4,
    aspect_ratio: float = 1.0,
    seed: int = 0,
    small_area_share: float = 0.5,
) -> Packing:
    """Random overlap-free bidisperse packing at an exact area fraction.

    The box has ``lx / ly = aspect_ratio`` and area ``sum pi a_i^2 / area_fraction``;
    the centres start uniform in the box from ``numpy.random.default_rng(seed)`` and
    are relaxed (see the module docstring) until no two disks overlap. Unjammed
    relaxations leave every gap ``h_ij >= RELAXATION_INFLATION (a_i + a_j - min a)``
    (``2e-3 a``); at the edge of jamming (phi ~ 0.84) the gaps can be smaller but are
    never negative. Timings on 2 cores: N = 1000 at 0.78 in 0.02 s, N = 16000 at 0.78
    in 0.6 s, N = 500 at 0.84 in 1 s, N = 16000 at 0.84 in 32 s
    (``python -m benchmarks.initial_packing``).

    Parameters
    ----------
    n : int
        Number of particles, >= 2.
    area_fraction : float
        Target area fraction ``sum pi a_i^2 / (lx ly)``, in (0, 0.9].
    size_ratio : float
        Large-to-small radius ratio, >= 1.
    aspect_ratio : float
        Box aspect ratio ``lx / ly``, > 0.
    seed : int
        Seed of ``numpy.random.default_rng``; the result is bit-identical for a seed.
    small_area_share : float
        Share of the disk area held by the small disks, in (0, 1).

    Returns
    -------
    Packing
        Radii from :func:`bidisperse_radii` (small first), positions in the box.

    Raises
    ------
    ValueError
        If a parameter is outside its range, or the box is so small that a pair could
        touch through two periodic images (minimal-image convention broken).
    JammingError
        If the relaxation jams with overlaps (area fraction above what this protocol
        reaches, about 0.84 for the 1:1.4 equal-area mixture); the message gives the
        largest area fraction at which the relaxed centres are overlap-free.

    Examples
    --------
    >>> packing = random_packing(200, 0.7, seed=1)
    >>> round(packing.area_fraction, 12), minimum_surface_gap(packing) > 0
    (0.7, True)
    """
    n = _check_particle_number(n)
    area_fraction = float(area_fraction)
    _check_range("area_fraction", area_fraction, 0.0, MAX_AREA_FRACTION, True, False)
    size_ratio = _check_size_ratio(size_ratio)
    aspect_ratio = float(aspect_ratio)
    if not (math.isfinite(aspect_ratio) and aspect_ratio > 0):
        raise ValueError(f"aspect_ratio must be in (0, inf), got aspect_ratio={aspect_ratio!r}")
    radii = bidisperse_radii(n, size_ratio, small_area_share)

    disk_area = float(np.pi * np.sum(radii**2))
    box_area = disk_area / area_fraction
    ly = math.sqrt(box_area / aspect_ratio)
    lx = aspect_ratio * ly
    inflation = 1.0 + RELAXATION_INFLATION
    largest_contact = 2.0 * radii.max() * inflation
    if largest_contact >= 0.5 * min(lx, ly):
        raise ValueError(
            f"box {lx:.4g} x {ly:.4g} a is too small for n={n} at area_fraction="
            f"{area_fraction}, aspect_ratio={aspect_ratio}: its shorter side must exceed "
            f"twice the largest contact distance {largest_contact:.4g} a (minimal image); "
            "use more particles, a lower area fraction or an aspect ratio closer to 1"
        )

    rng = np.random.default_rng(seed)
    positions = rng.random((n, 2)) * np.array([lx, ly])

    with deferred_interrupt():  # Ctrl-C stops the build between two kernel calls
        outcome = _relax_random_positions(positions, radii, lx, ly, area_fraction, rng)
        gap, ratio = _interruptible(minimum_gap_and_scale, positions, radii, lx, ly, NEIGHBOUR_SKIN)
    if gap < 0.0:
        reached = area_fraction * ratio * ratio
        reason = (
            "jammed"
            if outcome.status == STATUS_JAMMED
            else f"did not converge in {outcome.steps} steps"
        )
        raise JammingError(
            f"random_packing could not reach area_fraction={area_fraction} without overlap "
            f"(n={n}, size_ratio={size_ratio}, seed={seed}): the relaxation {reason} at "
            f"area fraction {outcome.stage_fraction:.6g} (inflated radii) with largest "
            f"overlap {outcome.max_overlap:.3g} a. The largest area fraction it reached "
            f"without overlap is {reached:.6f} (its centres with all radii scaled to touch "
            "the closest pair). The jamming point of the 1:1.4 equal-area mixture is "
            "about 0.84; ask for a lower area fraction or try another seed"
        )
    packing = Packing(positions, radii, lx, ly)
    return packing
