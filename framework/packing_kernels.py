"""Numba kernels of the packing build (:mod:`framework.packing`): overlaps, FIRE, hard disks.

Everything in units of the small radius ``a``, positions in the periodic box
``[0, lx) x [0, ly)`` with offset 0. :func:`framework.packing.random_packing`
calls them in pieces (so that Ctrl-C stops the build between two calls).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from framework.box import minimal_image_pair
from framework.neighbours_kernels import search_pairs

#: FIRE parameters (Bitzek et al. 2006; Guénolé et al. 2020), time in sqrt(m/k), m = k = 1.
FIRE_DT_START = 0.02
FIRE_DT_MAX = 0.2
FIRE_DT_MIN = 1e-4
FIRE_DELAY_STEPS = 5
FIRE_DT_GROW = 1.1
FIRE_DT_SHRINK = 0.5
FIRE_ALPHA_START = 0.1
FIRE_ALPHA_SHRINK = 0.99

#: Exit codes of :func:`fire_steps`: separated, jammed, step limit reached.
STATUS_SEPARATED = 0
STATUS_JAMMED = 1
STATUS_STEP_LIMIT = 2


@njit(cache=True)
def wrap_positions(positions: np.ndarray, lx: float, ly: float) -> None:
    """Wrap positions into ``[0, lx) x [0, ly)`` in place (offset 0)."""
    for i in range(positions.shape[0]):
        x = positions[i, 0] - lx * np.floor(positions[i, 0] / lx)
        y = positions[i, 1] - ly * np.floor(positions[i, 1] / ly)
        # x - lx*floor(x/lx) can round to lx for tiny negative x
        if x >= lx or x < 0.0:
            x = 0.0
        if y >= ly or y < 0.0:
            y = 0.0
        positions[i, 0] = x
        positions[i, 1] = y


@njit(cache=True)
def overlap_forces(
    positions: np.ndarray,
    radii: np.ndarray,
    lx: float,
    ly: float,
    first: np.ndarray,
    second: np.ndarray,
    forces: np.ndarray,
) -> tuple[float, float]:
    """Harmonic overlap forces (stiffness 1) into ``forces``; return energy, max overlap.

    A pair overlapping at zero distance (coincident centres) is pushed apart along x.
    """
    forces[:] = 0.0
    energy = 0.0
    max_overlap = 0.0
    for p in range(first.shape[0]):
        i = first[p]
        j = second[p]
        rx, ry, _ = minimal_image_pair(
            positions[j, 0] - positions[i, 0],
            positions[j, 1] - positions[i, 1],
            lx,
            ly,
            0.0,
        )
        contact = radii[i] + radii[j]
        r2 = rx * rx + ry * ry
        if r2 < contact * contact:
            r = np.sqrt(r2)
            overlap = contact - r
            energy += 0.5 * overlap * overlap
            max_overlap = max(max_overlap, overlap)
            if r > 0.0:
                fx = overlap * rx / r
                fy = overlap * ry / r
            else:
                fx = overlap
                fy = 0.0
            forces[i, 0] -= fx
            forces[i, 1] -= fy
            forces[j, 0] += fx
            forces[j, 1] += fy
    return energy, max_overlap


@njit(cache=True)
def fire_steps(
    positions: np.ndarray,
    velocities: np.ndarray,
    forces: np.ndarray,
    reference: np.ndarray,
    first: np.ndarray,
    second: np.ndarray,
    radii: np.ndarray,
    lx: float,
    ly: float,
    skin: float,
    stop_step: int,
    max_step_displacement: float,
    overlap_tolerance: float,
    jammed_force_ratio: float,
    reals: np.ndarray,
    counts: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """FIRE steps up to step ``stop_step``, carrying the whole state (``initial._fire_relax``).

    ``reals`` holds ``dt, alpha, energy, max_overlap``; ``counts`` holds ``step,
    positive_steps, rebuilds, status`` (status -1 while undecided). Both, the
    arrays and the returned pair list ``(first, second)`` are the state passed to
    the next call, so the steps are those of one uninterrupted loop.
    """
    n = positions.shape[0]
    dt, alpha, energy, max_overlap = reals[0], reals[1], reals[2], reals[3]
    step, positive_steps, rebuilds = counts[0], counts[1], counts[2]
    status = -1
    half_skin2 = 0.25 * skin * skin
    while step < stop_step:
        if max_overlap <= overlap_tolerance:
            status = STATUS_SEPARATED
            break
        power = 0.0
        force_max2 = 0.0
        for i in range(n):
            power += forces[i, 0] * velocities[i, 0] + forces[i, 1] * velocities[i, 1]
            f2 = forces[i, 0] * forces[i, 0] + forces[i, 1] * forces[i, 1]
            force_max2 = max(force_max2, f2)
        force_limit = jammed_force_ratio * max_overlap
        if force_max2 < force_limit * force_limit:
            status = STATUS_JAMMED
            break
        if power > 0.0:
            positive_steps += 1
            if positive_steps > FIRE_DELAY_STEPS:
                dt = min(dt * FIRE_DT_GROW, FIRE_DT_MAX)
                alpha *= FIRE_ALPHA_SHRINK
        else:
            positive_steps = 0
            dt = max(dt * FIRE_DT_SHRINK, FIRE_DT_MIN)
            alpha = FIRE_ALPHA_START
            for i in range(n):
                positions[i, 0] -= 0.5 * dt * velocities[i, 0]
                positions[i, 1] -= 0.5 * dt * velocities[i, 1]
                velocities[i, 0] = 0.0
                velocities[i, 1] = 0.0
        # semi-implicit Euler (unit mass), then FIRE's velocity mixing
        v_norm2 = 0.0
        f_norm2 = 0.0
        for i in range(n):
            velocities[i, 0] += dt * forces[i, 0]
            velocities[i, 1] += dt * forces[i, 1]
            v_norm2 += velocities[i, 0] * velocities[i, 0] + velocities[i, 1] * velocities[i, 1]
            f_norm2 += forces[i, 0] * forces[i, 0] + forces[i, 1] * forces[i, 1]
        mix = alpha * np.sqrt(v_norm2 / f_norm2) if f_norm2 > 0.0 else 0.0
        step_max2 = 0.0
        for i in range(n):
            velocities[i, 0] = (1.0 - alpha) * velocities[i, 0] + mix * forces[i, 0]
            velocities[i, 1] = (1.0 - alpha) * velocities[i, 1] + mix * forces[i, 1]
            s2 = velocities[i, 0] * velocities[i, 0] + velocities[i, 1] * velocities[i, 1]
            step_max2 = max(step_max2, s2)
        step_max = dt * np.sqrt(step_max2)
        scale = dt
        if step_max > max_step_displacement:
            scale = dt * max_step_displacement / step_max
        displacement_max2 = 0.0
        for i in range(n):
            positions[i, 0] += scale * velocities[i, 0]
            positions[i, 1] += scale * velocities[i, 1]
            dx = positions[i, 0] - reference[i, 0]
            dy = positions[i, 1] - reference[i, 1]
            displacement_max2 = max(displacement_max2, dx * dx + dy * dy)
        if displacement_max2 > half_skin2:
            wrap_positions(positions, lx, ly)
            first, second = search_pairs(positions, radii, lx, ly, 0.0, 1.0, skin)
            reference[:] = positions
            rebuilds += 1
        energy, max_overlap = overlap_forces(positions, radii, lx, ly, first, second, forces)
        step += 1
    reals[0], reals[1], reals[2], reals[3] = dt, alpha, energy, max_overlap
    counts[0], counts[1], counts[2], counts[3] = step, positive_steps, rebuilds, status
    return first, second


@njit(cache=True)
def minimum_gap_and_scale_all_pairs(
    positions: np.ndarray, radii: np.ndarray, lx: float, ly: float
) -> tuple[float, float]:
    """Smallest surface gap [a] and ``|r| / (a_i + a_j)`` over every pair, O(N^2)."""
    n = positions.shape[0]
    gap_min = np.inf
    ratio_min = np.inf
    for i in range(n):
        for j in range(i + 1, n):
            rx, ry, _ = minimal_image_pair(
                positions[j, 0] - positions[i, 0],
                positions[j, 1] - positions[i, 1],
                lx,
                ly,
                0.0,
            )
            r = np.sqrt(rx * rx + ry * ry)
            contact = radii[i] + radii[j]
            gap_min = min(gap_min, r - contact)
            ratio_min = min(ratio_min, r / contact)
    return gap_min, ratio_min


@njit(cache=True)
def minimum_gap_and_scale(
    positions: np.ndarray, radii: np.ndarray, lx: float, ly: float, skin: float
) -> tuple[float, float]:
    """Smallest surface gap [a] and smallest ``|r| / (a_i + a_j)`` over all pairs.

    Searches the pairs with gap below ``skin`` [a] (cell list); pairs outside
    that list have larger gaps and ratios above ``1 + skin / (2 max a)``, so the list
    minimum is exact whenever it is below those bounds, otherwise every pair is tested.
    """
    wrapped = positions.copy()
    wrap_positions(wrapped, lx, ly)
    first, second = search_pairs(wrapped, radii, lx, ly, 0.0, 1.0, skin)
    gap_min = np.inf
    ratio_min = np.inf
    for p in range(first.shape[0]):
        i = first[p]
        j = second[p]
        rx, ry, _ = minimal_image_pair(
            wrapped[j, 0] - wrapped[i, 0], wrapped[j, 1] - wrapped[i, 1], lx, ly, 0.0
        )
        r = np.sqrt(rx * rx + ry * ry)
        contact = radii[i] + radii[j]
        gap_min = min(gap_min, r - contact)
        ratio_min = min(ratio_min, r / contact)
    if gap_min < skin and ratio_min < 1.0 + skin / (2.0 * radii.max()):
        return gap_min, ratio_min
    return minimum_gap_and_scale_all_pairs(wrapped, radii, lx, ly)


@njit(cache=True)
def hard_disk_sweeps(
    positions: np.ndarray,
    radii: np.ndarray,
    lx: float,
    ly: float,
    uniforms: np.ndarray,
    step: float,
    cell_capacity: int,
) -> int:
    """Hard-disk Metropolis sweeps at fixed radii, in place; return accepted moves.

    Particle ``i`` (in index order, every sweep) tries the displacement
    ``step * (2 u - 1)`` per axis with ``u = uniforms[sweep, i]``; the move is
    accepted unless the disk would overlap another. Neighbours come from a periodic
    cell list of cells at least ``2 max(a)`` wide (with fewer than 3 cells per side
    some cells are visited twice, which the overlap test does not mind).

    Parameters
    ----------
    positions : (N, 2) float64 array
        Positions [a], wrapped into the box; updated in place.
    radii : (N,) float64 array
        Hard-disk radii [a].
    lx, ly : float
        Box sides [a].
    uniforms : (S, N, 2) float64 array
        Uniform [0, 1) numbers for S sweeps.
    step : float
        Largest displacement per axis [a].
    cell_capacity : int
        Upper bound of the number of disks in one cell.

    Returns
    -------
    int
        Number of accepted moves.
    """
    n = positions.shape[0]
    cell_side = 2.0 * radii.max()
    cells_x = max(1, int(lx / cell_side))
    cells_y = max(1, int(ly / cell_side))
    members = np.full((cells_x * cells_y, cell_capacity), -1, dtype=np.int64)
    counts = np.zeros(cells_x * cells_y, dtype=np.int64)
    cell_of = np.empty(n, dtype=np.int64)
    slot_of = np.empty(n, dtype=np.int64)
    for i in range(n):
        cx = min(int(positions[i, 0] / lx * cells_x), cells_x - 1)
        cy = min(int(positions[i, 1] / ly * cells_y), cells_y - 1)
        cell = cx + cells_x * cy
        members[cell, counts[cell]] = i
        cell_of[i] = cell
        slot_of[i] = counts[cell]
        counts[cell] += 1
    accepted = 0
    for sweep in range(uniforms.shape[0]):
        for i in range(n):
            x = positions[i, 0] + step * (2.0 * uniforms[sweep, i, 0] - 1.0)
            y = positions[i, 1] + step * (2.0 * uniforms[sweep, i, 1] - 1.0)
            x -= lx * np.floor(x / lx)
            y -= ly * np.floor(y / ly)
            if x >= lx or x < 0.0:
                x = 0.0
            if y >= ly or y < 0.0:
                y = 0.0
            cx = min(int(x / lx * cells_x), cells_x - 1)
            cy = min(int(y / ly * cells_y), cells_y - 1)
            free = True
            for dy in range(-1, 2):
                for dx in range(-1, 2):
                    cell = (cx + dx) % cells_x + cells_x * ((cy + dy) % cells_y)
                    for k in range(counts[cell]):
                        j = members[cell, k]
                        if j == i:
                            continue
                        rx, ry, _ = minimal_image_pair(
                            positions[j, 0] - x, positions[j, 1] - y, lx, ly, 0.0
                        )
                        contact = radii[i] + radii[j]
                        if rx * rx + ry * ry < contact * contact:
                            free = False
                            break
                    if not free:
                        break
                if not free:
                    break
            if not free:
                continue
            accepted += 1
            positions[i, 0] = x
            positions[i, 1] = y
            new_cell = cx + cells_x * cy
            old_cell = cell_of[i]
            if new_cell != old_cell:
                last = members[old_cell, counts[old_cell] - 1]
                members[old_cell, slot_of[i]] = last
                slot_of[last] = slot_of[i]
                counts[old_cell] -= 1
                members[old_cell, counts[old_cell]] = -1
                members[new_cell, counts[new_cell]] = i
                slot_of[i] = counts[new_cell]
                cell_of[i] = new_cell
                counts[new_cell] += 1
    return accepted
