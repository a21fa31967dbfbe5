"""The fixed LIP policy: the model-based baseline of the paper."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from footplace.control.base import Policy

__all__ = ["LipPolicy"]


class LipPolicy(Policy):
    """Fixed LIP model foot placement.

    Predicts the end velocity of the current step with eq. (2),
    x̂̇_f = x̃_0 sinh(τ_s)/T_c + x̃̇_0 cosh(τ_s), then places the foot by
    eq. (9), p = T_c x̂̇_f coth τ_s − T_c ẋ_d csch τ_s. With exact model and
    sensing this is deadbeat: the target is reached at the end of the next
    step.
    """

    name = "lip"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law

    def place(
        self, x0: NDArray[np.float64], v0: NDArray[np.float64], vd: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        return self.lip_placement(x0, v0, vd)
