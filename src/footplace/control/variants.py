"""Variants of the paper's online estimation (Sec. III).

Both keep the paper's two stages, regressors and Tikhonov prior, and change
one thing each:

* :class:`OnlineRlsPolicy` ("online_rls") replaces the 6-step FIFO with
  linearly rising weights by exponential forgetting, and estimates from the
  first step instead of waiting for a full window.
* :class:`OnlineLagPolicy` ("online_lag") also corrects the target for the
  known lag of the robot's own velocity filter, so that the *true* end
  velocity, not the filtered reading, reaches ẋ_d.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import coefficient_weights, positive_int, positive_number
from footplace.control.online import OnlineEstimationPolicy
from footplace.errors import ConfigError
from footplace.estimation import WindowedTikhonov
from footplace.models import lowpass_gain

__all__ = ["OnlineRlsPolicy", "OnlineLagPolicy", "RlsOptions", "lowpass_lip_gain"]


@dataclass(frozen=True)
class RlsOptions:
    """Options of :class:`OnlineRlsPolicy` (and its lag-aware and robust variants).

    Attributes:
        forgetting: λ per step, 0 < λ ≤ 1 (default 0.8: a row's weight halves
            in 3.1 steps; a memory 1/(1 − λ) = 5 steps, close to the paper's
            6-step window).
        window: K, rows kept (default 40, so λ^K = 1.3e-4).
        gain: G, weight of the newest row [–] (default 0.6, the weight the
            paper's P2 gives its newest row).
        reg_vel, reg_fp: diag(Q1), diag(Q2) (the paper's [0.1, 0.1, 0.001]).
        side_offset: the stance-side offset of
            :class:`~footplace.control.online.OnlineOptions` (two axes only).
    """

    forgetting: float = 0.8
    window: int = 40
    gain: float = 0.6
    reg_vel: tuple = (0.1, 0.1, 0.001)
    reg_fp: tuple = (0.1, 0.1, 0.001)
    side_offset: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.side_offset, bool):
            raise ConfigError("policy.side_offset", self.side_offset, "must be true or false")
        object.__setattr__(self, "window", positive_int("policy.window", self.window))
        forgetting = positive_number("policy.forgetting", self.forgetting)
        if forgetting > 1:
            raise ConfigError("policy.forgetting", self.forgetting, "must be <= 1")
        object.__setattr__(self, "forgetting", forgetting)
        object.__setattr__(self, "gain", positive_number("policy.gain", self.gain))
        for name in ("reg_vel", "reg_fp"):
            weights = coefficient_weights(f"policy.{name}", getattr(self, name))
            object.__setattr__(self, name, tuple(float(w) for w in weights))


class OnlineRlsPolicy(OnlineEstimationPolicy):
    """Online estimation with exponential forgetting, estimating from step one.

    Each stage minimises the cost recursive least squares with forgetting
    factor λ minimises, regularised towards the LIP prior as in eq. (15):

        min_θ Σ_{i=0}^{K−1} G λ^i (x_{n−i} θ − y_{n−i})² + ‖θ − θ0‖²_Q,

    i being the age of a row in steps, solved in closed form by eq. (16)
    over the newest K rows (the dropped tail weighs λ^K, 1.3e-4 for the
    defaults). Regressors, targets, prediction (18) and placement (23) are
    the paper's (:class:`OnlineEstimationPolicy`); the target of (23) is
    g ẋ_d, g = 1 unless a filter time constant is given (then g corrects
    for the filter's lag, see :class:`OnlineLagPolicy`).

    Why: (1) the paper waits until its 6-row window is full before leaving
    the LIP model (3 s at T = 0.5 s), though eq. (16) is well posed from the
    first row on — the prior Q regularises the unidentified directions, and
    Q's small offset weight (0.001) sends a single row's residual almost
    entirely into the offsets α3, β3, which is the right first guess for a
    sensor bias. (2) Forgetting weights the newest rows most, as the paper's
    w_i = i does, but decays geometrically, so a change in the robot is
    followed at a rate set by one parameter. (3) Plain RLS with forgetting
    also forgets its initial covariance and winds up when a steady gait
    stops exciting it (rank-deficient data); keeping Q constant in the cost
    avoids that: the normal matrix is never below Q.

    Options: :class:`RlsOptions`. The filter τ_f and T_s come from the
    robot's knowledge (:class:`~footplace.control.RobotKnowledge`); this
    class ignores them (:attr:`corrects_filter_lag` is False), the lag-aware
    subclasses use them.
    """

    name = "online_rls"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law
    Options = RlsOptions
    corrects_filter_lag: ClassVar[bool] = False
    """True for a policy that aims at g ẋ_d with the robot's own filter lag g."""

    def setup(self) -> None:
        o = self.options
        prior, reg = self._prior_and_reg(o.reg_vel, o.reg_fp)
        self.k_vel = self.k_fp = o.window
        self.forgetting, self.gain = o.forgetting, o.gain
        weights = self.gain * self.forgetting ** np.arange(o.window - 1, -1, -1.0)  # newest last, (K,)
        self.estimator = WindowedTikhonov(prior, weights, reg, min_rows=1)
        self._rows = np.ones((self.batch, 2, self.features))  # scratch: constant column stays 1
        self._targets = np.empty((self.batch, 2))
        tau_f = np.repeat(self.robot.per_walker("filter_time_constant", self.n), self.axes)
        self.filter_time_constant = tau_f if self.corrects_filter_lag else np.zeros(self.batch)
        self.filter_sample_time = self.robot.filter_sample_time
        self.target_gain = lowpass_lip_gain(
            self.filter_time_constant, self.filter_sample_time, self.step_time, self.t_c
        )  # g, (n·d,)

    def place(
        self, x0: NDArray[np.float64], v0: NDArray[np.float64], vd: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        return super().place(x0, v0, self.target_gain * vd)


def lowpass_lip_gain(
    filter_time_constant: ArrayLike, sample_time: ArrayLike, step_time: ArrayLike, t_c: ArrayLike
) -> NDArray[np.float64]:
    """Ratio measured / true end-of-step velocity of a period-one LIP gait [–].

    The robot's filter is the first-order low-pass y_k = y_{k−1} + a (u_k −
    y_{k−1}), a = 1 − exp(−T_s/τ_f), on both the COM position and the
    velocity. Within a step the LIP state is A e^{λt} + B e^{−λt}
    (λ = 1/T_c), on which a linear filter acts by its gain at each exponent,
    H± = a / (1 − (1 − a) e^{∓λ T_s}) (transients from the last touchdown
    are (1 − a)^{T/T_s} small). On the period-one gait at end velocity ẋ the
    end state is x − p* = T_c ẋ tanh(τ_s/2), so at its end
    A e^{λT} = T_c ẋ (1 + tanh(τ_s/2))/2, B e^{−λT} = T_c ẋ (tanh(τ_s/2) − 1)/2
    and the filtered end velocity is

        x̃̇_f = ẋ [H+ (1 + tanh(τ_s/2)) + H− (1 − tanh(τ_s/2))] / 2,

    which for T_s → 0 is ẋ (1 − τ_f λ tanh(τ_s/2)) / (1 − τ_f² λ²).

    Args:
        filter_time_constant: τ_f [s] (0: no filter, gain 1).
        sample_time: T_s [s].
        step_time: T [s].
        t_c: T_c [s].
    """
    a = lowpass_gain(filter_time_constant, sample_time)
    decay = np.exp(np.asarray(sample_time, dtype=float) / t_c)  # e^{λ T_s}
    h_plus = a / (1 - (1 - a) / decay)
    h_minus = a / (1 - (1 - a) * decay)
    th = np.tanh(np.asarray(step_time, dtype=float) / (2 * t_c))
    return (h_plus * (1 + th) + h_minus * (1 - th)) / 2


class OnlineLagPolicy(OnlineRlsPolicy):
    """:class:`OnlineRlsPolicy` aiming the filtered reading where the truth is ẋ_d.

    The estimator can only drive the velocity it *measures* to its target;
    the filter makes the reading at touchdown lag the true velocity (by
    ≈ τ_f ẍ, 5e-3 m/s in the paper's Cases 2–4), and that lag stays in the
    true end velocity. This policy gives the estimator the target
    x̃̇_d = g ẋ_d, g = :func:`lowpass_lip_gain` — the reading the filter
    produces when the true gait is the period-one gait at ẋ_d — so the true
    end velocity settles at ẋ_d.

    What the policy is assumed to know: the time constant τ_f and sample
    period T_s of the robot's own state-estimation filter (a design
    parameter of its estimator, not a property of the world), and its model
    height, which sets λ in g. It does not know the true height, the noise
    or any COM offset; a model-height error leaves a residual ∝ τ_f Δλ (about
    4e-4 m/s for the 10% error of Case 3). τ_f = 0 gives g = 1, the
    :class:`OnlineRlsPolicy`.

    Same options as :class:`OnlineRlsPolicy`; τ_f and T_s are the robot's
    (``RobotKnowledge.filter_time_constant``, ``filter_sample_time``; the
    default knowledge, τ_f = 0, makes it :class:`OnlineRlsPolicy`).
    """

    name = "online_lag"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law
    corrects_filter_lag = True
