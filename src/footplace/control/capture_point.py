"""Capture-point stepping with a constant offset.

The instantaneous capture point (divergent component of motion) of the LIP
is ξ = x + T_c ẋ (Pratt et al., "Capture point: a step toward humanoid push
recovery", Humanoids 2006; Englsberger et al., IROS 2011). Stepping onto ξ
stops the robot; stepping a distance b behind it keeps walking:

    p* = x + T_c ẋ − b,   i.e.  p = p* − x = T_c ẋ − b

with b chosen so that the gait the robot is commanded to walk is a fixed
point: b(ẋ_d) for the period-one sagittal gait, and on the lateral axis the
step-width offset ±w/(1 + e^{τ_s}) of the period-two orbit on top of it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace.control.base import Policy
from footplace.models import end_velocity

__all__ = ["CapturePointPolicy", "capture_point_offset"]


def capture_point_offset(
    target_velocity: ArrayLike,
    step_time: ArrayLike,
    t_c: ArrayLike,
    start_velocity: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Offset b making the orbit through (ẋ_start, ẋ_d) a fixed point of capture-point stepping [m].

    A step that starts at ẋ_start and is placed at p = T_c ẋ_start − b ends
    at ẋ_f = e^{−τ_s} ẋ_start + b sinh(τ_s)/T_c (the LIP, eq. (2)), so the
    step ends at ẋ_d when

        b = T_c (ẋ_d − e^{−τ_s} ẋ_start) / sinh τ_s.

    Period-one gait (``start_velocity`` None: ẋ_start = ẋ_d, the sagittal
    axis): b = T_c ẋ_d (1 − tanh(τ_s/2)) = 2 T_c ẋ_d / (e^{τ_s} + 1).

    Lateral period-two orbit of mean velocity v̄ and step width w (mirrored
    by the coming step's stance side, ẋ_d = v̄ − S and ẋ_start = v̄ + S,
    S = (w/2T_c) tanh(τ_s/2)): b = 2 T_c v̄ / (e^{τ_s} + 1) − w / (1 + e^{τ_s}),
    the textbook step-width offset ±w/(1 + e^{τ_s}) (in the world frame its
    sign is the coming stance side's) on top of the period-one offset.

    Args:
        target_velocity: ẋ_d, the end velocity of the coming step [m/s].
        step_time: T [s].
        t_c: T_c [s].
        start_velocity: ẋ_start, the velocity the coming step starts with on
            the orbit [m/s] (default: ẋ_d).
    """
    tau = np.asarray(step_time, dtype=float) / t_c
    target = np.asarray(target_velocity, dtype=float)
    start = target if start_velocity is None else np.asarray(start_velocity, dtype=float)
    return t_c * (target - np.exp(-tau) * start) / np.sinh(tau)


class CapturePointPolicy(Policy):
    """Place the foot the offset b behind the predicted capture point.

    p^{n+1} = T_c x̂̇_f^n − b, with x̂̇_f^n the LIP eq. (2) prediction of the
    velocity at the coming touchdown from the measured state, and b from
    :func:`capture_point_offset` for the orbit the robot is commanded to
    walk: the period-one gait at ẋ_d^{n+1} sagittally; laterally the
    period-two orbit of ``RobotKnowledge.step_width`` that ends step n+1 at
    the commanded ẋ_d^{n+1} (:meth:`~footplace.control.Policy.orbit_start_velocity`).
    (The COM position x cancels in the placement relative to the COM.)

    On an ideal LIP, ẋ_f^{n+1} − ẋ_d^{n+1} = e^{−τ_s} (ẋ_f^n − ẋ_start*):
    exact on the orbit, but not deadbeat (e^{−τ_s} = 0.24 per step at
    z_c = 1.2 m, T = 0.5 s). In eq. (20) form, β = [T_c, −2 T_c / (e^{τ_s} + 1),
    β3] with β3 = 2σw / (e^{τ_s} + 1)² on the lateral axis (σ: the coming
    stance side in the policy's frame, +1 mirrored) and 0 sagittally.
    No parameters beyond :class:`Policy`'s.
    """

    name = "capture_point"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law

    def current_beta(self) -> NDArray[np.float64]:
        slope = capture_point_offset(1.0, self.step_time, self.t_c)
        offset = capture_point_offset(0.0, self.step_time, self.t_c, self.orbit_start_velocity(0.0))
        return np.stack([self.t_c, -slope, -offset], axis=-1)

    def place(
        self, x0: NDArray[np.float64], v0: NDArray[np.float64], vd: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        v_end = self.next_start(end_velocity(x0, v0, self.step_time, self.t_c))  # eq. (2)
        offset = capture_point_offset(vd, self.step_time, self.t_c, self.orbit_start_velocity(vd))
        return self.t_c * v_end - offset
