"""Raibert's foot-placement heuristic, a fixed-gain baseline.

Raibert, *Legged Robots That Balance* (MIT Press, 1986), Ch. 2: the foot is
placed at the neutral point v·T/2 ahead of the hip plus a correction
proportional to the velocity error,

    p = v T / 2 + k (v − ẋ_d)   [m, relative to the COM],

with the stance duration T and a hand-tuned gain k [s].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import finite
from footplace.control.base import Policy
from footplace.errors import ConfigError
from footplace.models import end_velocity

__all__ = ["RaibertOptions", "RaibertPolicy", "raibert_deadbeat_gain", "raibert_fixed_point"]


def _step_map_terms(step_time, t_c):
    """(cosh τ, sinh τ / T_c) of the LIP end-velocity map, τ = T / T_c."""
    tau = np.asarray(step_time, dtype=float) / t_c
    return np.cosh(tau), np.sinh(tau) / t_c


def raibert_deadbeat_gain(step_time: ArrayLike, t_c: ArrayLike) -> NDArray[np.float64]:
    """Gain making the heuristic's LIP step-to-step map deadbeat [s].

    On an ideal LIP the heuristic gives ẋ_f^{n+1} = λ ẋ_f^n + k s ẋ_d with
    λ = cosh τ − (T/2 + k) sinh(τ)/T_c, s = sinh(τ)/T_c; λ = 0 for
    k = T_c coth τ − T/2 (0.142 s at z_c = 1.2 m, T = 0.5 s).

    It is positive only while τ tanh τ < 2 (τ < 2.07): for longer steps the
    neutral point v T/2 already lies beyond the LIP's, and for
    (τ/2) tanh(τ/2) > 1 (τ > 2.40) no positive gain is stable at all.
    """
    c, s = _step_map_terms(step_time, t_c)
    return c / s - np.asarray(step_time, dtype=float) / 2


def raibert_fixed_point(
    target_velocity: ArrayLike, gain: ArrayLike, step_time: ArrayLike, t_c: ArrayLike
) -> NDArray[np.float64]:
    """End-of-step velocity the heuristic settles at on an ideal LIP [m/s].

    With exact sensing and model the closed loop is
    ẋ_f^{n+1} = (c − (T/2 + k) s) ẋ_f^n + k s ẋ_d, c = cosh τ,
    s = sinh(τ)/T_c, whose fixed point is

        ẋ* = k s ẋ_d / (1 − c + T s / 2 + k s).

    1 − c + T s/2 = (τ/2) sinh τ − (cosh τ − 1) > 0 for every τ > 0
    (tanh(τ/2) < τ/2), so ẋ* ≠ ẋ_d for every gain: for k > 0 the heuristic
    undershoots, 0 < ẋ*/ẋ_d < 1 (0.80 with the deadbeat gain at
    z_c = 1.2 m, T = 0.5 s); for k < 0 ẋ* even has the opposite sign. The
    gait there is the period-one gait at ẋ*.

    Args:
        target_velocity: ẋ_d [m/s].
        gain: k [s].
        step_time: T [s].
        t_c: T_c [s].
    """
    c, s = _step_map_terms(step_time, t_c)
    k = np.asarray(gain, dtype=float)
    return k * s * target_velocity / (1 - c + np.asarray(step_time, dtype=float) * s / 2 + k * s)


@dataclass(frozen=True)
class RaibertOptions:
    """Options of :class:`RaibertPolicy`.

    Attributes:
        gain: k [s], a number or one per walker; ``None``: the deadbeat gain.
    """

    gain: object = None

    def __post_init__(self) -> None:
        if self.gain is not None:
            gain = finite("policy.gain", self.gain)
            if gain.ndim > 1:
                raise ConfigError("policy.gain", gain.tolist(), "must be a number or one per walker")
            object.__setattr__(self, "gain", gain)


class RaibertPolicy(Policy):
    """Raibert's heuristic p = v T/2 + k (v − ẋ_d), relative to the COM.

    v is the *predicted end-of-step velocity*, v = x̂̇_f^n =
    x̃_0 sinh(τ_s)/T_c + x̃̇_0 cosh(τ_s) (LIP eq. (2) from the measured state
    at the start of the step). The heuristic is a rule for the moment the
    foot lands, using the velocity then; the policy plans at the start of
    the step, and the velocity changes a lot within a LIP step (it dips to
    its minimum over the foot and rises again), so the measured start
    velocity would be a step stale. The prediction is the same look-ahead
    the LIP policy uses (eq. (8)), so the two differ only in the placement
    law. T is the step time.

    Not exact for the ideal LIP: its fixed point is off ẋ_d for every gain,
    below it for k > 0 (0.8 ẋ_d with the default gain at z_c = 1.2 m,
    T = 0.5 s; see :func:`raibert_fixed_point`). In eq. (20) form it is
    β = [T/2 + k, −k, 0].

    Options (:class:`RaibertOptions`):
        gain: k [s], scalar or ``(n,)``. Default ``None``: the deadbeat gain
            k = T_c coth τ_s − T/2 (:func:`raibert_deadbeat_gain`, 0.142 s at
            z_c = 1.2 m, T = 0.5 s), which settles in one step (it turns
            negative for τ_s > 2.07, see :func:`raibert_deadbeat_gain`). Must
            keep the model's step map stable,
            |cosh τ − (T/2 + k) sinh(τ)/T_c| < 1 (−0.035 s < k < 0.32 s at
            z_c = 1.2 m, T = 0.5 s).

    Raises:
        ConfigError: ``policy.raibert.gain`` not finite or destabilising.
    """

    name = "raibert"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law
    Options = RaibertOptions

    def setup(self) -> None:
        gain = self.options.gain
        if gain is None:
            self.gain = raibert_deadbeat_gain(self.step_time, self.t_c)
            return
        if gain.shape not in ((), (1,), (self.n,)):
            raise ConfigError("policy.gain", gain.tolist(), f"must be a scalar or shape ({self.n},)")
        self.gain = np.repeat(np.broadcast_to(gain, (self.n,)), self.axes)  # (n·d,)
        c, s = _step_map_terms(self.step_time, self.t_c)
        pole = c - (self.step_time / 2 + self.gain) * s
        if np.any(np.abs(pole) >= 1):
            raise ConfigError("policy.gain", gain.tolist(), "makes the LIP step-to-step map unstable")

    def current_beta(self) -> NDArray[np.float64]:
        return np.stack([self.step_time / 2 + self.gain, -self.gain, np.zeros(self.batch)], axis=-1)

    def place(
        self, x0: NDArray[np.float64], v0: NDArray[np.float64], vd: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        v_end = self.next_start(end_velocity(x0, v0, self.step_time, self.t_c))  # eq. (2)
        return v_end * self.step_time / 2 + self.gain * (v_end - vd)
