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


@pytest.fixture
def cli(capfd):
    """``footplace`` in this process: ``cli(*argv) -> (status, stdout, stderr)``.

    stderr is read at the file-descriptor level, so MuJoCo's own C-level
    warnings count too.
    """
    from footplace.cli import main

    def run(*argv):
        capfd.readouterr()
        status = main([str(a) for a in argv])
        out, err = capfd.readouterr()
        return status, out, err

    return run


def _one_error_line(status, err, *needles):
    assert status == 2, err
    assert err.count("\n") == 1 and err.startswith("footplace: error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, (needle, err)


@pytest.fixture
def one_error_line():
    """``one_error_line(status, stderr, *needles)``: exit 2 and one ``footplace: error:`` line naming them."""
    return _one_error_line
