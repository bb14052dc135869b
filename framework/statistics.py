"""Strain averages with block-average error bars (PHYSICS.md §9 "Averages").

Samples taken at equal strain intervals are averaged after discarding a start-up
transient; the standard error comes from the scatter of block means (blocks long
enough to be nearly independent), which accounts for the correlation between
neighbouring samples that a naive ``std / sqrt(n)`` ignores.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Average:
    """A strain average and its block standard error.

    Attributes
    ----------
    mean : float
        Mean of the kept samples.
    error : float
        Standard error of the mean from ``blocks`` block means (NaN with < 2 blocks).
    samples : int
        Number of samples averaged.
    blocks : int
        Number of blocks used for the error.
    """

    mean: float
    error: float
    samples: int
    blocks: int


def block_average(values: np.ndarray, blocks: int = 8) -> Average:
    """Mean and block standard error of equally spaced samples.

    Parameters
    ----------
    values : (n,) float array
        Samples in order (NaNs are dropped).
    blocks : int
        Number of contiguous blocks (reduced when there are fewer samples);
        trailing samples that do not fill a block are used in the mean only.

    Examples
    --------
    >>> average = block_average(np.arange(16.0), blocks=4)
    >>> average.mean, round(average.error, 4)
    (7.5, 2.582)
    """
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    n = len(values)
    blocks = min(blocks, n)
    if n == 0:
        return Average(float("nan"), float("nan"), 0, 0)
    mean = float(values.mean())
    if blocks < 2:
        return Average(mean, float("nan"), n, blocks)
    size = n // blocks
    means = values[: size * blocks].reshape(blocks, size).mean(axis=1)
    error = float(means.std(ddof=1) / np.sqrt(blocks))
    return Average(mean, error, n, blocks)


def strain_average(
    strain: np.ndarray, values: np.ndarray, transient: float = 0.0, blocks: int = 8
) -> Average:
    """Block average of ``values`` over the samples with ``strain > transient``.

    Parameters
    ----------
    strain : (n,) float array
        Strain of each sample (equally spaced in strain).
    values : (n,) float array
        The observable.
    transient : float
        Start-up strain to discard.
    blocks : int
        Number of blocks for the error bar.
    """
    strain = np.asarray(strain, dtype=float)
    return block_average(np.asarray(values, dtype=float)[strain > transient], blocks)
