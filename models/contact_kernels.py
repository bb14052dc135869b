"""Numba kernels of the linear-spring contact model (PHYSICS.md §6.1–6.6).

Loops over the contacts of one evaluation: spring forces and their stress, the
relative tangential velocity, the dashpot and implicit-spring pair blocks of
R_FU and the forces they give, and the carry-over of the stretch history from
one pair table to the next. :class:`models.contact.LinearSpringContact` calls them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from framework.state import NOT_FRICTIONAL
from models.lubrication_kernels import (
    N_PAIR_COEFFICIENTS,
    dashpot_coefficients,
    pair_resistance_block,
)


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
def spring_forces(
    i: np.ndarray,
    j: np.ndarray,
    normal: np.ndarray,
    separation: np.ndarray,
    overlap: np.ndarray,
    radii: np.ndarray,
    kn: float,
    kt: float,
    stretch: np.ndarray,
    n_particles: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Spring forces of every contact (:func:`spring_pair_force`) and what they add up to.

    Parameters
    ----------
    i, j : (M,) int arrays
        The contacts' particles.
    normal, separation : (M, 2) float
        Unit vectors from i to j and minimal-image vectors r = x_j - x_i [a].
    overlap : (M,) float
        ``d`` [a].
    radii : (N,) float
        Radii [a].
    kn, kt : float
        Spring constants [F0 / a].
    stretch : (M, 2) float
        Tangential stretches [a]; an array with another row count means none.
    n_particles : int
        N.

    Returns
    -------
    generalized : (N, 3) float
        Force and torque on each particle [F0, F0 a].
    force_on_i : (M, 2) float
        Spring force on i from j [F0].
    normal_force : (M,) float
        ``kn a_bar d`` [F0].
    stress : (2, 2) float
        The x F stress sum [F0 a].
    """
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
def relative_tangential_velocity(
    i: np.ndarray,
    j: np.ndarray,
    normal: np.ndarray,
    separation: np.ndarray,
    radii: np.ndarray,
    velocity: np.ndarray,
    shear_rate: float,
) -> np.ndarray:
    """Tangential velocity u_t of j's surface relative to i's at each contact (§6.3) [a gd0].

    ``u_rel = V_j - V_i + gd r_y e_x - (a_i Omega_i + a_j Omega_j) t`` with the
    non-affine (v_x, v_y, w_z) in ``velocity``, total spins ``Omega = w - gd / 2``
    and ``t = (-n_y, n_x)``; ``u_t = u_rel - (u_rel . n) n``. Pure rolling gives 0.
    """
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


@njit(cache=True)
def dashpot_blocks(
    i: np.ndarray,
    j: np.ndarray,
    normal: np.ndarray,
    radii: np.ndarray,
    normal_coefficient: float,
    tangential_coefficient: float,
) -> np.ndarray:
    """The dashpot's R_FU pair blocks (PHYSICS.md §6.2), (M, 6, 6) [6 pi eta0 a^p].

    ``normal_coefficient`` and ``tangential_coefficient`` are ``C_n`` and ``C_t`` of
    :class:`models.contact.ContactDashpot`; ``normal`` holds the unit vectors from
    i to j and ``radii`` the radii [a].
    """
    m = len(i)
    blocks = np.empty((m, 6, 6))
    coefficients = np.empty(N_PAIR_COEFFICIENTS)
    for c in range(m):
        dashpot_coefficients(
            radii[i[c]], radii[j[c]], normal_coefficient, tangential_coefficient, coefficients
        )
        pair_resistance_block(coefficients, normal[c, 0], normal[c, 1], blocks[c])
    return blocks


@njit(cache=True)
def add_implicit_springs(
    blocks: np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
    normal: np.ndarray,
    separation: np.ndarray,
    radii: np.ndarray,
    normal_stiffness_step: float,
    tangential_stiffness_step: float,
    sticking: np.ndarray,
    n_particles: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Add the implicit spring blocks (PHYSICS.md §6.6) to ``blocks``; return their affine forcing.

    ``B = a_bar (kn dt h h^T + kt dt s g g^T)`` with ``h = (n, 0, -n, 0)``,
    ``g = (t, a_i, -t, a_j)``, ``t = (-n_y, n_x)`` and ``s = 1`` for a sticking
    contact, 0 otherwise, in the unknown order (v_x,i, v_y,i, w_i, v_x,j, v_y,j, w_j),
    [6 pi eta0 a^p]. The affine forcing ``-B w_inf`` at unit shear rate, with
    ``w_inf = (0, 0, -1/2, r_y, 0, -1/2)``, follows from the two rank-one terms.

    Parameters
    ----------
    blocks : (M, 6, 6) float
        Pair blocks of the contacts, added to in place.
    i, j : (M,) int arrays
        The contacts' particles.
    normal, separation : (M, 2) float
        Unit vectors and minimal-image vectors r = x_j - x_i [a].
    radii : (N,) float
        Radii [a].
    normal_stiffness_step, tangential_stiffness_step : float
        ``kn dt`` and ``kt dt`` [F0 / (a gd0)].
    sticking : (M,) bool
        Contacts that carry tangential stiffness (static friction state).
    n_particles : int
        N.

    Returns
    -------
    generalized : (N, 3) float
        Affine forcing per unit shear rate [F0, F0 a].
    stress : (2, 2) float
        Its x F stress sum [F0 a].
    """
    generalized = np.zeros((n_particles, 3))
    stress = np.zeros((2, 2))
    h = np.zeros(6)
    g = np.zeros(6)
    for c in range(len(i)):
        a, b = i[c], j[c]
        a_bar = 0.5 * (radii[a] + radii[b])
        nx, ny = normal[c, 0], normal[c, 1]
        h[0], h[1], h[3], h[4] = nx, ny, -nx, -ny
        g[0], g[1], g[2], g[3], g[4], g[5] = -ny, nx, radii[a], ny, -nx, radii[b]
        beta_n = normal_stiffness_step * a_bar
        beta_t = tangential_stiffness_step * a_bar if sticking[c] else 0.0
        for row in range(6):
            for col in range(6):
                blocks[c, row, col] += beta_n * h[row] * h[col] + beta_t * g[row] * g[col]
        ry = separation[c, 1]
        h_affine = h[3] * ry  # h . w_inf (h has no rotation entries)
        g_affine = -0.5 * g[2] + g[3] * ry - 0.5 * g[5]
        for row in range(6):
            f = -(beta_n * h_affine * h[row] + beta_t * g_affine * g[row])
            if row < 3:
                generalized[a, row] += f
            else:
                generalized[b, row - 3] += f
        fx = -(beta_n * h_affine * h[0] + beta_t * g_affine * g[0])
        fy = -(beta_n * h_affine * h[1] + beta_t * g_affine * g[1])
        rx = separation[c, 0]
        stress[0, 0] += rx * fx
        stress[0, 1] += 0.5 * (rx * fy + ry * fx)
        stress[1, 1] += ry * fy
    stress[1, 0] = stress[0, 1]
    return generalized, stress


def implicit_spring_blocks(
    i: np.ndarray,
    j: np.ndarray,
    normal: np.ndarray,
    radii: np.ndarray,
    normal_stiffness_step: float,
    tangential_stiffness_step: float,
    sticking: np.ndarray,
) -> np.ndarray:
    """The implicit spring blocks alone (:func:`add_implicit_springs`), (M, 6, 6)."""
    blocks = np.zeros((len(i), 6, 6))
    add_implicit_springs(
        blocks, i, j, normal, np.zeros((len(i), 2)), radii,
        normal_stiffness_step, tangential_stiffness_step, sticking, len(radii),
    )  # fmt: skip
    return blocks


@njit(cache=True)
def pair_block_forces(
    i: np.ndarray,
    j: np.ndarray,
    separation: np.ndarray,
    blocks: np.ndarray,
    velocity: np.ndarray,
    shear_rate: float,
    affine: bool,
    n_particles: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Force on i, generalised forces and xF stress sum of pair blocks for given velocities.

    Serves every velocity-dependent contact force of R_FU: the dashpot (§6.2) and
    the implicit spring increments (§6.6).

    The pair velocity vector is (V_i, w_i, V_j, w_j) + affine * shear_rate *
    (0, 0, -1/2, r_y, 0, -1/2) (rigid translation of i is a null vector).
    """
    m = len(i)
    generalized = np.zeros((n_particles, 3))
    force_on_i = np.empty((m, 2))
    stress = np.zeros((2, 2))
    u = np.empty(6)
    for c in range(m):
        a, b = i[c], j[c]
        for k in range(3):
            u[k] = velocity[a, k]
            u[3 + k] = velocity[b, k]
        if affine:
            u[2] -= 0.5 * shear_rate
            u[3] += shear_rate * separation[c, 1]
            u[5] -= 0.5 * shear_rate
        for row in range(6):
            f = 0.0
            for col in range(6):
                f -= blocks[c, row, col] * u[col]
            if row < 3:
                generalized[a, row] += f
            else:
                generalized[b, row - 3] += f
            if row < 2:
                force_on_i[c, row] = f
        rx, ry = separation[c, 0], separation[c, 1]
        fx, fy = force_on_i[c, 0], force_on_i[c, 1]
        stress[0, 0] += rx * fx
        stress[0, 1] += 0.5 * (rx * fy + ry * fx)
        stress[1, 1] += ry * fy
    stress[1, 0] = stress[0, 1]
    return generalized, force_on_i, stress


@njit(cache=True)
def pair_block_stresses(
    i: np.ndarray,
    j: np.ndarray,
    separation: np.ndarray,
    blocks: np.ndarray,
    velocities: np.ndarray,
) -> np.ndarray:
    """The xF stress sums of pair blocks for several non-affine velocity fields at once.

    For each column ``s`` of ``velocities`` (N, 3, S) [a gd0, gd0] the stress [F0 a] of
    :func:`pair_block_forces` with ``affine=False``: the same products and sums in the
    same pair order, so each column is that function's stress bit for bit, in one
    pass over the pairs and with the force on i only (the rows the stress needs).

    Returns
    -------
    (S, 2, 2) float array
    """
    columns = velocities.shape[2]
    stress = np.zeros((columns, 2, 2))
    u = np.empty(6)
    for c in range(len(i)):
        a, b = i[c], j[c]
        rx, ry = separation[c, 0], separation[c, 1]
        for s in range(columns):
            for k in range(3):
                u[k] = velocities[a, k, s]
                u[3 + k] = velocities[b, k, s]
            fx = 0.0
            fy = 0.0
            for col in range(6):
                fx -= blocks[c, 0, col] * u[col]
            for col in range(6):
                fy -= blocks[c, 1, col] * u[col]
            stress[s, 0, 0] += rx * fx
            stress[s, 0, 1] += 0.5 * (rx * fy + ry * fx)
            stress[s, 1, 1] += ry * fy
    for s in range(columns):
        stress[s, 1, 0] = stress[s, 0, 1]
    return stress


@njit(cache=True)
def carry_over_contacts(
    old_keys: np.ndarray,
    old_stretch: np.ndarray,
    old_state: np.ndarray,
    keys: np.ndarray,
    index: np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
    normal: np.ndarray,
    gap: np.ndarray,
    radii: np.ndarray,
    kn: float,
    kt: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Match new contacts to the old ones (both key lists sorted) and project the stretch.

    Returns the projected stretch (zero for new contacts), the previous friction
    state (``NOT_FRICTIONAL`` for new ones), the spring normal force ``kn a_bar d``
    and the tangential stiffness ``kt a_bar`` of each new contact.
    """
    m = len(keys)
    stretch = np.zeros((m, 2))
    previous = np.full(m, NOT_FRICTIONAL, dtype=np.int8)
    normal_force = np.empty(m)
    stiffness = np.empty(m)
    q = 0
    for c in range(m):
        while q < len(old_keys) and old_keys[q] < keys[c]:
            q += 1
        row = index[c]
        nx, ny = normal[row, 0], normal[row, 1]
        if q < len(old_keys) and old_keys[q] == keys[c]:
            zx, zy = old_stretch[q, 0], old_stretch[q, 1]
            along = zx * nx + zy * ny
            stretch[c, 0] = zx - along * nx
            stretch[c, 1] = zy - along * ny
            previous[c] = old_state[q]
        a_bar = 0.5 * (radii[i[row]] + radii[j[row]])
        normal_force[c] = -kn * a_bar * gap[row]
        stiffness[c] = kt * a_bar
    return stretch, previous, normal_force, stiffness
