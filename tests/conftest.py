"""Shared fixtures: small states and simulations built by hand."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(os.path.dirname(__file__), ".numba_cache"))

from framework.box import LeesEdwardsBox  # noqa: E402
from framework.state import State  # noqa: E402


@pytest.fixture
def rng():
    """A seeded generator, fresh for every test."""
    return np.random.default_rng(12345)


def make_state(positions, radii, lx=20.0, ly=20.0, offset=0.0):
    """A State from positions and radii in a box (angles zero)."""
    positions = np.array(positions, dtype=float)
    radii = np.array(radii, dtype=float)
    return State(positions, np.zeros(len(radii)), radii, LeesEdwardsBox(lx, ly, offset))


def random_state(rng, n=120, area_fraction=0.6, size_ratio=1.4):
    """Random (overlapping) bidisperse disks in a square box."""
    radii = np.where(np.arange(n) < n // 2, 1.0, size_ratio)
    side = np.sqrt(np.sum(np.pi * radii**2) / area_fraction)
    positions = rng.uniform(0.0, side, (n, 2))
    return make_state(positions, radii, side, side, offset=rng.uniform(0, side))
