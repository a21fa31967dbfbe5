"""Small-array vector maths of the per-tick loop: numpy's arithmetic in fewer numpy calls.

At one robot a numpy call costs more than its arithmetic (about 0.2 µs for
``ndarray.take``, 1 µs for an indexed slice, 12 µs for ``np.cross``), so
these gather components with ``take`` and compute the same products and
sums, in the same order, as the written-out formulas: the results are the
same to the last bit.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["YZX", "ZXY", "cross"]

YZX = np.array([1, 2, 0])
"""Components (y, z, x) of a 3-vector: a.take(YZX, -1)."""
ZXY = np.array([2, 0, 1])
"""Components (z, x, y) of a 3-vector."""


def cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """a × b over the last axis (broadcasting): (a_y b_z − a_z b_y, a_z b_x − a_x b_z, a_x b_y − a_y b_x).

    ``(..., 3)`` each → ``(..., 3)``, the broadcast shape.
    """
    return a.take(YZX, -1) * b.take(ZXY, -1) - a.take(ZXY, -1) * b.take(YZX, -1)
