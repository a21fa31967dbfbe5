"""The random streams of one walker: every draw of a walker comes from its own seed.

``stream_seed(seed, stream)`` gives an independent 64-bit seed per
(walker seed, stream) pair, so a walker gives the same numbers alone or in
any batch. The streams in use, by number:

* :data:`NOISE` (0): the sensor chain's white noise;
* :data:`PUSHES` (1): the LIP walker's velocity impulses (times, signs);
* :data:`LOSSES` (2): lost touchdown records;
* :data:`PROCESS` (3): the LIP walker's process noise;
* :data:`INITIAL` (16): the initial-velocity jitter;
* :data:`FORCE_PUSHES` (17): a MuJoCo robot's push times.

It sits below the runner and the backend builder, which both draw from it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FORCE_PUSHES", "INITIAL", "LOSSES", "NOISE", "PROCESS", "PUSHES", "stream_seed"]

NOISE, PUSHES, LOSSES, PROCESS = 0, 1, 2, 3
INITIAL, FORCE_PUSHES = 16, 17


def stream_seed(seed, stream):
    """A 64-bit seed for ``stream`` of the walker seeded ``seed``."""
    return int(np.random.SeedSequence([int(seed), int(stream)]).generate_state(1, np.uint64)[0])
