"""Capture-point stepping with a constant offset.

The instantaneous capture point (divergent component of motion) of the LIP
is ξ = x + T_c ẋ (Pratt et al., "Capture point: a step toward humanoid push
recovery", Humanoids 2006; Englsberger et al., IROS 2011). Stepping onto ξ
stops the robot; stepping a distance b(ẋ_d) behind it keeps walking:

    p* = x + T_c ẋ − b(ẋ_d),   i.e.  p = p* − x = T_c ẋ − b(ẋ_d)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace.control.base import Policy
from footplace.models import end_velocity

__all__ = ["CapturePointPolicy", "capture_point_offset"]


def capture_point_offset(
    target_velocity: ArrayLike, step_time: ArrayLike, t_c: ArrayLike
) -> NDArray[np.float64]:
    """Offset b(ẋ_d) making the period-one gait at ẋ_d a fixed point [m].

    The period-one gait places the foot at p = T_c ẋ_d tanh(τ_s/2)
    (:func:`footplace.models.periodic_gait`), so
    b = T_c ẋ_d (1 − tanh(τ_s/2)) = 2 T_c ẋ_d / (e^{τ_s} + 1).

    Args:
        target_velocity: ẋ_d [m/s].
        step_time: T [s].
        t_c: T_c [s].
    """
    tau = np.asarray(step_time, dtype=float) / t_c
    return 2 * t_c * target_velocity / (np.exp(tau) + 1)


class CapturePointPolicy(Policy):
    """Place the foot the offset b(ẋ_d) behind the predicted capture point.

    p^{n+1} = T_c x̂̇_f^n − b(ẋ_d^{n+1}), with x̂̇_f^n the LIP eq. (2)
    prediction of the velocity at the coming touchdown from the measured
    state, and b from :func:`capture_point_offset`. (The COM position x
    cancels in the placement relative to the COM.)

    On an ideal LIP, ẋ_f^{n+1} − ẋ_d = e^{−τ_s} (ẋ_f^n − ẋ_d): exact at the
    fixed point, but not deadbeat (e^{−τ_s} = 0.24 per step at z_c = 1.2 m,
    T = 0.5 s). In eq. (20) form, β = [T_c, −2 T_c / (e^{τ_s} + 1), 0].
    No parameters beyond :class:`Policy`'s.
    """

    name = "capture_point"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law

    def current_beta(self) -> NDArray[np.float64]:
        offset = capture_point_offset(1.0, self.step_time, self.t_c)
        return np.stack([self.t_c, -offset, np.zeros(self.batch)], axis=-1)

    def place(
        self, x0: NDArray[np.float64], v0: NDArray[np.float64], vd: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        v_end = self.next_start(end_velocity(x0, v0, self.step_time, self.t_c))  # eq. (2)
        return self.t_c * v_end - capture_point_offset(vd, self.step_time, self.t_c)
