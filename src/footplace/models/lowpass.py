"""The sampled first-order low-pass filter, as a pure map.

Shared by the sensor chain (which runs the filter) and by the lag-aware
policies (which predict what it reports).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["lowpass_gain"]


def lowpass_gain(time_constant: ArrayLike, sample_time: ArrayLike) -> NDArray[np.float64]:
    """Update gain a of y_k = y_{k−1} + a (u_k − y_{k−1}) [–].

    a = 1 − exp(−T_s / τ), the exact sampled response of τ ẏ = u − y to an
    input held over each sample; τ = 0 gives a = 1 (no filter).

    Args:
        time_constant: τ [s], ≥ 0, any shape.
        sample_time: T_s [s].
    """
    tau = np.asarray(time_constant, dtype=float)
    safe = np.where(tau > 0, tau, 1.0)
    return np.where(tau > 0, -np.expm1(-np.asarray(sample_time, dtype=float) / safe), 1.0)
