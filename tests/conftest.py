"""Shared fixtures (the helpers that are not fixtures are in ``tests/helpers.py``)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from framework.packing import Packing, random_packing

os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(os.path.dirname(__file__), ".numba_cache"))


@pytest.fixture
def rng():
    """A seeded generator, fresh for every test."""
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def packing_078() -> Packing:
    """A relaxed random packing, N = 400 at area fraction 0.78 (seed 3); do not change it."""
    return random_packing(400, 0.78, seed=3)


@pytest.fixture(scope="session")
def packing_084() -> Packing:
    """A relaxed random packing at the jamming edge, N = 500 at 0.84 (seed 0); do not change it."""
    return random_packing(500, 0.84, seed=0)
