"""Shared fixtures for the unit and math tests (tiers 1 and 2)."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def rng():
    """A seeded generator: every test that draws random numbers starts from the same state."""
    return np.random.default_rng(20240607)
