"""Lees–Edwards periodic box (PHYSICS.md §7).

The box is ``[0, lx) x [0, ly)``; the image above is displaced by the shear
offset ``offset`` along x (flow direction) and moves at ``shear_rate * ly``
relative to the box. Every pair vector in loopdem goes through
:meth:`LeesEdwardsBox.minimal_image` (or its numba twin
:func:`minimal_image_pair`), so the geometry has one definition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def minimal_image_pair(
    rx: float, ry: float, lx: float, ly: float, offset: float
) -> tuple[float, float, int]:
    """Minimal Lees–Edwards image of ``r = x_j - x_i`` (numba kernel).

    Parameters
    ----------
    rx, ry : float
        Raw separation [length].
    lx, ly : float
        Box sides [length].
    offset : float
        Shear offset of the image above [length], in ``[0, lx)``.

    Returns
    -------
    rx, ry : float
        Minimal-image separation [length].
    image : int
        Image index ``k`` of particle j (+1: j's image above, -1: below); the
        image moves with ``U_j + k * shear_rate * ly * e_x``.
    """
    image = 0
    if ry > 0.5 * ly:
        ry -= ly
        rx -= offset
        image = -1
    elif ry < -0.5 * ly:
        ry += ly
        rx += offset
        image = 1
    rx -= lx * np.floor(rx / lx + 0.5)
    return rx, ry, image


@dataclass
class LeesEdwardsBox:
    """Periodic box sheared by a Lees–Edwards offset.

    Parameters
    ----------
    lx, ly : float
        Box sides along flow (x) and gradient (y) [length, units of the small radius a].
    offset : float
        Current x-displacement of the image above [length], kept in ``[0, lx)``.

    Examples
    --------
    >>> box = LeesEdwardsBox(10.0, 10.0)
    >>> box.advance(shear_rate=1.0, dt=0.25)  # strain 0.25 -> offset 2.5
    >>> float(box.offset)
    2.5
    """

    lx: float
    ly: float
    offset: float = 0.0

    def __post_init__(self) -> None:
        if not (self.lx > 0 and self.ly > 0):
            raise ValueError(f"box sides must be positive, got lx={self.lx}, ly={self.ly}")
        self.lx = float(self.lx)
        self.ly = float(self.ly)
        self.offset = float(self.offset) % self.lx

    @property
    def area(self) -> float:
        """Box area ``lx * ly`` [length^2]."""
        return self.lx * self.ly

    def advance(self, shear_rate: float, dt: float) -> None:
        """Advance the offset by ``shear_rate * dt * ly`` (modulo ``lx``).

        Parameters
        ----------
        shear_rate : float
            Shear rate [1/time].
        dt : float
            Time step [time].
        """
        self.offset = (self.offset + shear_rate * dt * self.ly) % self.lx

    def wrap(self, positions: np.ndarray) -> np.ndarray:
        """Wrap positions into the box in place and return the crossing index.

        A particle leaving through the top re-enters at the bottom shifted by
        ``-offset`` in x (and through the bottom by ``+offset``). Non-affine
        velocities are unchanged by wrapping; the total velocity of a particle
        crossing the top drops by ``shear_rate * ly`` (the affine field is
        ``shear_rate * y``), which the caller gets from the returned index.

        Parameters
        ----------
        positions : (N, 2) float array
            Positions [length], modified in place.

        Returns
        -------
        (N,) int array
            ``+1`` where a particle crossed the top, ``-1`` the bottom, else 0.
        """
        y = positions[:, 1]
        crossed = np.floor(y / self.ly).astype(np.int64)
        if np.any(crossed):
            positions[:, 1] = y - crossed * self.ly
            positions[:, 0] -= crossed * self.offset
        positions[:, 0] %= self.lx
        # floating point: x % lx can return lx for tiny negative x
        positions[positions[:, 0] >= self.lx, 0] = 0.0
        positions[positions[:, 1] >= self.ly, 1] = 0.0
        return crossed

    @property
    def tilt(self) -> float:
        """Tilt factor ``xy`` of this lattice as a triclinic box (HOOMD's, dimensionless).

        The lattice of images is spanned by ``(lx, 0)`` and ``(offset, ly)``, or
        equally by ``(lx, 0)`` and ``(xy ly, ly)`` with the offset reduced to
        ``[-lx/2, lx/2)``: ``xy = reduced offset / ly``.

        Examples
        --------
        >>> LeesEdwardsBox(10.0, 5.0, offset=7.5).tilt  # offset 7.5 = -2.5 + lx
        -0.5
        """
        return ((self.offset + 0.5 * self.lx) % self.lx - 0.5 * self.lx) / self.ly

    def centred_in_tilted_cell(self, positions: np.ndarray) -> np.ndarray:
        """Positions in the origin-centred tilted cell of HOOMD's box convention.

        Each centre is shifted by ``-(lx/2, ly/2)`` and then by a box period
        ``(lx, 0)`` into the cell ``-lx/2 <= x - xy y < lx/2``, ``-ly/2 <= y < ly/2``
        (``xy``: :attr:`tilt`). A uniform shift and whole periods change no pair's
        minimal image, so the contacts are those of the box.

        Parameters
        ----------
        positions : (N, 2) float array
            Centres wrapped into ``[0, lx) x [0, ly)`` [length].

        Returns
        -------
        (N, 2) float array
            The centres in the tilted cell [length] (a new array).
        """
        centred = np.array(positions, dtype=np.float64, copy=True)
        centred[:, 0] -= 0.5 * self.lx
        centred[:, 1] -= 0.5 * self.ly
        sheared_x = centred[:, 0] - self.tilt * centred[:, 1]
        centred[:, 0] -= self.lx * np.floor(sheared_x / self.lx + 0.5)
        return centred

    def minimal_image(self, separation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Minimal Lees–Edwards image of separations ``r = x_j - x_i`` (vectorised).

        Parameters
        ----------
        separation : (M, 2) float array
            Raw separations [length].

        Returns
        -------
        r : (M, 2) float array
            Minimal-image separations [length].
        image : (M,) int array
            Image index of j (see :func:`minimal_image_pair`).
        """
        r = np.array(separation, dtype=np.float64, copy=True)
        image = np.zeros(len(r), dtype=np.int64)
        up = r[:, 1] > 0.5 * self.ly
        down = r[:, 1] < -0.5 * self.ly
        r[up, 1] -= self.ly
        r[up, 0] -= self.offset
        image[up] = -1
        r[down, 1] += self.ly
        r[down, 0] += self.offset
        image[down] = 1
        r[:, 0] -= self.lx * np.floor(r[:, 0] / self.lx + 0.5)
        return r, image
