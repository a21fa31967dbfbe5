"""The LIP policy plus integral action on the step-to-step velocity error.

The first fix a practitioner reaches for when a model-based placement leaves
a steady-state error: integrate the error and feed it back, here as a
correction of the velocity commanded to the LIP placement law (eq. (9)).
"""

from __future__ import annotations

import numpy as np

from footplace._validate import positive
from footplace.control.lip import LipPolicy
from footplace.errors import ConfigError
from footplace.models import GRAVITY

__all__ = ["LipIntegralPolicy"]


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

    The policy remembers the targets of its last two :meth:`plan` calls to
    know which target each observed step had (one plan per step, as in
    :class:`~footplace.sim.SagittalWalker`); the first step's target is
    never given to it, so that step is not integrated.

    Args:
        com_height, step_time, n, gravity: see :class:`Policy`.
        integral_gain: k_I, per step [–] (default 0.25), 0 < k_I < 1.
        integral_limit: I_max, largest correction of the command [m/s]
            (default 0.5 m/s, the largest error a LIP baseline shows in the
            paper's cases, 0.3 m/s, with margin).

    Raises:
        ConfigError: ``policy.integral_gain`` or ``policy.integral_limit``
            invalid.
    """

    name = "lip_integral"

    def __init__(
        self,
        com_height=1.2,
        step_time=0.5,
        *,
        n=1,
        gravity=GRAVITY,
        integral_gain=0.25,
        integral_limit=0.5,
    ):
        super().__init__(com_height, step_time, n=n, gravity=gravity)
        self.integral_gain = float(positive("policy.integral_gain", integral_gain))
        if self.integral_gain >= 1:
            raise ConfigError("policy.integral_gain", integral_gain, "must be < 1 (the loop is unstable)")
        self.integral_limit = float(positive("policy.integral_limit", integral_limit))
        self.integral = np.zeros(self.n)  # I [m/s]
        self._targets = np.zeros((2, self.n))  # targets of the last two plans, newest last
        self._plans = 0

    def reset(self):
        self.integral[...] = 0.0
        self._targets[...] = 0.0
        self._plans = 0

    @property
    def correction(self):
        """Current command correction −k_I I [m/s], ``(n,)``."""
        return -self.integral_gain * self.integral

    def _observe(self, record, valid):
        if self._plans < 2:
            return
        error = record.velocity_final - self._targets[0]
        bound = self.integral_limit / self.integral_gain
        updated = np.clip(self.integral + error, -bound, bound)
        self.integral[...] = updated if valid is None else np.where(valid, updated, self.integral)

    def _plan(self, x0, v0, vd):
        self._targets[0] = self._targets[1]
        self._targets[1] = vd
        self._plans += 1
        return self.lip_placement(x0, v0, vd + self.correction)
