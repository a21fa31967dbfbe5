"""Shared fixtures; every random source of the suite is seeded."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import settings

# Property tests draw the same examples on every run (no example database needed).
settings.register_profile("footplace", derandomize=True, database=None, deadline=None)
settings.load_profile("footplace")


@pytest.fixture
def rng():
    """A seeded generator: every test that draws random numbers starts from the same state."""
    return np.random.default_rng(20240607)
