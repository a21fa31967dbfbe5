"""The LIP policy plus integral action on the step-to-step velocity error.

The first fix a practitioner reaches for when a model-based placement leaves
a steady-state error: integrate the error and feed it back, here as a
correction of the velocity commanded to the LIP placement law (eq. (9)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import positive_number
from footplace.control.base import StepRecord
from footplace.control.lip import LipPolicy
from footplace.errors import ConfigError, MeasurementError

__all__ = ["IntegralOptions", "LipIntegralPolicy"]


@dataclass(frozen=True)
class IntegralOptions:
    """Options of :class:`LipIntegralPolicy`.

    Attributes:
        integral_gain: k_I, per step [–] (default 0.25), 0 < k_I < 1.
        integral_limit: I_max, largest correction of the command [m/s]
            (default 0.5 m/s, the largest error a LIP baseline shows in the
            paper's cases, 0.3 m/s, with margin).
    """

    integral_gain: float = 0.25
    integral_limit: float = 0.5

    def __post_init__(self) -> None:
        gain = positive_number("policy.integral_gain", self.integral_gain)
        if gain >= 1:
            raise ConfigError(
                "policy.integral_gain", self.integral_gain, "must be < 1 (the loop is unstable)"
            )
        object.__setattr__(self, "integral_gain", gain)
        object.__setattr__(
            self, "integral_limit", positive_number("policy.integral_limit", self.integral_limit)
        )


class LipIntegralPolicy(LipPolicy):
    """LIP placement with the target shifted by an integral of past errors.

    After each completed step m the error e^m = x̃̇_f^m − ẋ_d^m (measured
    end velocity minus the target that step was planned for) is summed,

        I^m = clip(I^{m−1} + e^m, ±I_max / k_I),

    and the placement is eq. (9) with a corrected command,
    p^{n+1} = β0 · [x̂̇_f^n, ẋ_d^{n+1} − k_I I, 0]. The clip is the
    anti-windup: the correction never exceeds I_max in magnitude. With an
    exact model and sensing every e is zero and this is the LIP policy.

    Gain choice: the error of step m is known at the start of step m+1,
    and the placement planned then sets the end of step m+2, so against a
    constant disturbance d the loop is I^{m+1} = I^m − k_I I^{m−1} + d, with
    poles z² − z + k_I = 0. The default k_I = 1/4 is the critically damped
    double pole z = 1/2, the smallest spectral radius this one-step-delayed
    integrator can reach; 0 < k_I < 1 is stable (|z| = √k_I above 1/4).

    Each record must carry the target its step was planned for
    (``StepRecord.target_velocity``, which the robot commanded); planning
    keeps no state, so a rejected or repeated :meth:`plan` changes nothing.
    The record of the walk's first step (each walker's first valid record
    after construction or :meth:`reset`) is not integrated: the policy did
    not place the foot that began it. A record marked invalid changes
    nothing, not even which record counts as the first.

    Options: :class:`IntegralOptions`.

    Raises:
        ConfigError: ``policy.lip_integral.integral_gain`` or
            ``policy.lip_integral.integral_limit`` invalid.
    """

    name = "lip_integral"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law
    Options = IntegralOptions

    def setup(self) -> None:
        self.integral_gain = self.options.integral_gain
        self.integral_limit = self.options.integral_limit
        self.integral = np.zeros(self.batch)  # I [m/s]
        self._started = np.zeros(self.batch, bool)  # a valid record of this entry came before

    def forget(self) -> None:
        self.integral[...] = 0.0
        self._started[...] = False

    @property
    def correction(self) -> NDArray[np.float64]:
        """Current command correction −k_I I [m/s], ``(n,)``."""
        return -self.integral_gain * self.integral

    def observe(self, record: StepRecord, valid: ArrayLike | None = None) -> None:
        if isinstance(record, StepRecord) and record.target_velocity is None:
            raise MeasurementError(
                "record.target_velocity", None, "lip_integral needs the target each step was planned for"
            )
        super().observe(record, valid)

    def learn(self, record: StepRecord, valid: NDArray[np.bool_] | None) -> None:
        present = np.ones(self.batch, bool) if valid is None else valid
        error = np.where(present, record.velocity_final - record.target_velocity, 0.0)
        bound = self.integral_limit / self.integral_gain
        updated = np.clip(self.integral + error, -bound, bound)
        self.integral[...] = np.where(present & self._started, updated, self.integral)
        self._started |= present

    def place(
        self, x0: NDArray[np.float64], v0: NDArray[np.float64], vd: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        return self.lip_placement(x0, v0, vd + self.correction)
