"""One controller for every condition: the learned maps, trusted as far as they predict better.

The online estimators (Sec. III) win by 20–100x where the LIP model is
wrong (a COM bias, a wrong COM height, a filter's lag) and lose where it is
right: there every coefficient they learn is fitted noise, and the placement
inherits it. This policy learns as :class:`OnlineRobustPolicy` does
(forgetting, the filter-lag target, the push gate) and then decides, from
the data, how far to move from the LIP prior θ0 towards the learned θ̂, per
stage and per walker: it places with

    θ_w = θ0 + w (θ̂ − θ0),   0 ≤ w ≤ 1,

w chosen by how well each model *predicted* the records it had not yet
seen (a forecast combination; Bates and Granger 1969).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplace._validate import positive_number
from footplace.control.base import StepRecord
from footplace.control.robust import OnlineRobustPolicy, RobustOptions
from footplace.errors import ConfigError

__all__ = ["AdaptiveOptions", "AdaptivePolicy", "blend_weight", "combination_weight", "trust"]


@dataclass(frozen=True)
class AdaptiveOptions(RobustOptions):
    """Options of :class:`AdaptivePolicy`: :class:`RobustOptions` plus the blend.

    Attributes:
        blend_forgetting: λ_w per step of the evidence sums, 0 < λ_w ≤ 1
            (default 0.8: a memory of 5 steps, the estimator's).
        blend_prior: κ, pseudo-evidence for the learned model [(m/s)²]
            (default 1e-6, a disagreement of 1 mm/s): where the two models
            differ by less than √κ per step the learned one is used, since
            they place the foot alike.
        integral_gain: k_I of the residual integral, per step [–] (default
            0.25, the critically damped gain of the one-step-delayed loop,
            as for ``lip_integral``), 0 < k_I < 1.
        integral_clip: e_max, the largest error one record adds to the
            integral [m/s] (default 5e-4: the shrinkage bias it removes is
            of order 1e-5 to 1e-3 m/s, while a humanoid's step-to-step
            scatter of 1-5 cm/s must not drive it: with e_max = 0.01 the
            integral and the estimator chase each other on the G1, 3.3x
            the best with a 10 % COM height error against 1.5x).
    """

    blend_forgetting: float = 0.8
    blend_prior: float = 1e-6
    integral_gain: float = 0.25
    integral_clip: float = 5e-4

    def __post_init__(self) -> None:
        super().__post_init__()
        forgetting = positive_number("policy.blend_forgetting", self.blend_forgetting)
        if forgetting > 1:
            raise ConfigError("policy.blend_forgetting", self.blend_forgetting, "must be <= 1")
        object.__setattr__(self, "blend_forgetting", forgetting)
        object.__setattr__(self, "blend_prior", positive_number("policy.blend_prior", self.blend_prior))
        gain = positive_number("policy.integral_gain", self.integral_gain)
        if gain >= 1:
            raise ConfigError("policy.integral_gain", self.integral_gain, "must be < 1 (unstable)")
        object.__setattr__(self, "integral_gain", gain)
        object.__setattr__(self, "integral_clip", positive_number("policy.integral_clip", self.integral_clip))


def combination_weight(
    prior_residual: NDArray[np.float64], difference: NDArray[np.float64], forgetting: float, prior: float
) -> NDArray[np.float64]:
    """The least-squares combination weight w* of the two forecasts [–] (Bates and Granger 1969).

    Given, for records i = 1..m (oldest first), the prior model's residual
    r0_i = y_i − x_i θ0 and the difference d_i = x_i (θ̂_i − θ0) of the
    learned model's prediction from the prior's (θ̂_i estimated *before*
    record i), a blend's residual is r0_i − w d_i, and

        w* = (Σ λ^{m−i} r0_i d_i + κ) / (Σ λ^{m−i} d_i² + κ),

    the minimiser of Σ λ^{m−i} (r0_i − w d_i)² + κ (1 − w)² (κ: a
    pseudo-record at w = 1).

    Args:
        prior_residual: r0, ``(..., m)`` [m/s].
        difference: d, ``(..., m)`` [m/s].
        forgetting: λ.
        prior: κ [(m/s)²].
    """
    r0 = np.asarray(prior_residual, dtype=float)
    d = np.asarray(difference, dtype=float)
    discount = forgetting ** np.arange(r0.shape[-1] - 1, -1, -1.0)
    numerator = np.sum(discount * r0 * d, axis=-1) + prior
    denominator = np.sum(discount * d * d, axis=-1) + prior
    return numerator / denominator


def trust(combination: NDArray[np.float64]) -> NDArray[np.float64]:
    """The weight w = clip(2 w* − 1/2, 0, 1) the policy places with, from w* (:func:`combination_weight`).

    The learned model predicted the records better than the prior exactly
    where w* > 1/2: the difference of their discounted squared errors is
    Σ λ (r0² − (r0 − d)²) = 2 S_rd − S_dd = S_dd (2 w* − 1) (κ aside). w*
    itself is attenuated by the learned model's own estimation noise (with
    a bias b and coefficient noise of variance σ², E[r0 d] = b² and
    E[d²] = b² + σ², so w* = b² / (b² + σ²)): on a humanoid's step-to-step
    scatter it stayed at 0.7-0.9 where the LIP was 11x off, and placing
    with it kept a fifth of the LIP's bias. The ramp crosses 1/2 where the
    two models predict equally well, trusts the learned model in full from
    w* = 3/4 and the prior in full below w* = 1/4.
    """
    return np.minimum(np.maximum(2.0 * np.asarray(combination, dtype=float) - 0.5, 0.0), 1.0)  # clip


def blend_weight(
    prior_residual: NDArray[np.float64], difference: NDArray[np.float64], forgetting: float, prior: float
) -> NDArray[np.float64]:
    """w = trust(w*) over a record sequence: the closed form the policy's recursive sums compute [–]."""
    return trust(combination_weight(prior_residual, difference, forgetting, prior))


class AdaptivePolicy(OnlineRobustPolicy):
    """:class:`OnlineRobustPolicy` blended with the LIP prior by its predictive evidence.

    Per stage s ∈ {α, β} and folded entry, before a record enters the
    windows, the policy forms on it the residual of the prior model and the
    difference of the learned model's prediction from the prior's, both
    under the estimate of the *previous* touchdown, so that neither model
    has seen the record (expressed as an end-of-step velocity error [m/s],
    the β stage divided by |β0_2| = T_c csch τ_s as in the robust gate):

        r0 = y − x θ0          (α: eq. (18) with α0; β: eq. (20) with β0)
        d  = x (θ̂ − θ0)

    so that the learned model's residual is r0 − d and a blend's is
    r0 − w d. The evidence sums, over accepted records (the gate's outliers
    and missing records leave them unchanged),

        S_rd ← λ_w S_rd + r0 d,   S_dd ← λ_w S_dd + d²,

    give the least-squares combination weight w* = (S_rd + κ) / (S_dd + κ)
    and the weight w = clip(2 w* − 1/2, 0, 1) (:func:`combination_weight`,
    :func:`trust`, :func:`blend_weight`), and the policy plans eqs. (18) and
    (23) with θ_w = θ0 + w (θ̂ − θ0).

    What w measures. If the LIP is right, r0 is noise that θ̂ (estimated on
    earlier records) cannot predict: E[r0 d] ≈ 0 and w → 0, the fixed LIP
    law, which does not turn sensor noise into coefficient noise. If the
    LIP is wrong by a bias b that θ̂ has learned, r0 ≈ b + e, d ≈ b:
    w → 1, the learned law. w* is the least-squares combination weight of
    the two forecasts (Bates and Granger 1969), with κ a pseudo-record at
    w = 1 that decides while the two models agree to within √κ (then the
    choice does not matter); the ramp of :func:`trust` undoes its
    attenuation by the learned model's estimation noise, crossing 1/2
    where both predict equally well. The policy starts at w = 1
    (no evidence: the parent's behaviour) and λ_w forgets old evidence so
    that a change of the robot is followed.

    The residual integral. The learned θ̂ is a Tikhonov-regularised fit
    over a forgetting window: shrunk towards θ0, it keeps a small bias
    where θ0 is wrong (a COM reading offset: ≈ 2e-5 m/s without sensor
    noise, 8x what an integrator reaches). The policy removes it as
    ``lip_integral`` does, on the records the estimator accepted: after
    each such step m with stance side s_m, the error against its planned
    target, clipped to ±e_max, is summed per stance side (the lateral
    errors alternate with the side, docs/3d.md),

        I_s ← I_s + clip(x̃̇_f^m − g ẋ_d^m, ±e_max),   s = s_m,

    and the step n+1 (stance side −s_n) is planned for the command
    g ẋ_d^{n+1} − w̄ k_I I_{−s_n}, w̄ the mean of the entry's two stage
    weights: the integral corrects the learned law in proportion to its
    use, so that where the prior is trusted (w → 0, sensor noise) it does
    not integrate noise into the placement. A record without its target
    (``StepRecord.target_velocity`` None) and each walker's first record
    leave the integral unchanged.

    The estimator, its lag-aware target g ẋ_d and the gate are the
    parent's, unchanged; the gate's rejected records (a push) count as
    missing here too. :attr:`alpha` and :attr:`beta` report θ_w, the
    coefficients that place the foot.

    Options: :class:`AdaptiveOptions`; the robot's filter τ_f from its
    knowledge, as for ``online_lag`` (told to every controller alike).

    Attributes:
        weight: w per folded entry and stage [α, β], ``(n·d, 2)``.
        integral: I per folded entry and stance side [s ≥ 0, s < 0], ``(n·d, 2)`` [m/s].
    """

    name = "adaptive"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law
    Options = AdaptiveOptions

    def setup(self) -> None:
        super().setup()
        o = self.options
        self.blend_forgetting, self.blend_prior = o.blend_forgetting, o.blend_prior
        self._evidence = np.zeros((self.batch, 2, 2))  # [S_rd, S_dd] per stage [(m/s)²]
        self._sums = np.empty_like(self._evidence)  # scratch: the evidence after the next record
        self.weight = np.ones((self.batch, 2))
        self.integral_gain, self.integral_clip = o.integral_gain, o.integral_clip
        self.integral = np.zeros((self.batch, 2))  # [m/s]
        self._started = np.zeros(self.batch, dtype=bool)  # a record of this entry came before

    def forget(self) -> None:
        super().forget()
        self._evidence[...] = 0.0
        self.weight[...] = 1.0
        self.integral[...] = 0.0
        self._started[...] = False

    def blended_theta(self) -> NDArray[np.float64]:
        """θ_w = θ0 + w (θ̂ − θ0), ``(n·d, 2, F)``."""
        prior = self.estimator.prior
        return prior + self.weight[..., None] * (self.estimator.theta - prior)

    def learn(self, record: StepRecord, valid: NDArray[np.bool_] | None) -> None:
        rows, targets = self.regression_rows(record)  # (n·d, 2, F), (n·d, 2): scratch, read before the parent
        prior, theta = self.estimator.prior, self.estimator.theta
        # both models on the record, under the previous touchdown's estimate (a missing entry: anything)
        r0 = (targets - np.add.reduce(rows * prior, axis=-1)) / self._per_velocity  # (n·d, 2) [m/s]
        d = np.add.reduce(rows * (theta - prior), axis=-1) / self._per_velocity
        self.learn_rows(rows, targets, valid)  # the parent's gate and estimator
        present = self._everyone if valid is None else valid
        accepted = present & ~self.rejected
        if not accepted.any():
            self._started |= present
            return
        sums = np.multiply(self._evidence, self.blend_forgetting, out=self._sums)  # λ_w [S_rd, S_dd]
        sums[..., 0] += r0 * d
        sums[..., 1] += d * d
        accepted &= np.isfinite(sums).all(axis=(1, 2))  # an absurd record is no evidence
        np.copyto(self._evidence, sums, where=accepted[:, None, None])
        evidence = self._evidence + self.blend_prior  # [S_rd + κ, S_dd + κ]
        self.weight = trust(evidence[..., 0] / evidence[..., 1])
        if record.target_velocity is not None:
            self._integrate(record, accepted)
        self._started |= present

    def _integrate(self, record: StepRecord, accepted: NDArray[np.bool_]) -> None:
        error = record.velocity_final - self.target_gain * record.target_velocity
        error = np.minimum(np.maximum(error, -self.integral_clip), self.integral_clip)  # clip to ±e_max
        update = accepted & self._started & np.isfinite(error)
        if not update.any():
            return
        side = record.stance_side  # s_m per folded entry, (n·d,)
        right = np.zeros(self.batch, dtype=bool) if side is None else side < 0  # I_s's column: s < 0
        self.integral[update, right[update].astype(np.intp)] += error[update]

    def current_alpha(self) -> NDArray[np.float64]:
        return self.blended_theta()[:, 0, :3]

    def current_beta(self) -> NDArray[np.float64]:
        return self.blended_theta()[:, 1, :3]

    def place(
        self, x0: NDArray[np.float64], v0: NDArray[np.float64], vd: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        integral = np.where(self.plan_side > 0, self.integral[:, 1], self.integral[:, 0])  # I_{−s_n}
        weight = self.weight
        mean_weight = (weight[:, 0] + weight[:, 1]) / 2  # w̄
        correction = mean_weight * self.integral_gain * integral  # w̄ k_I I_{−s_n}
        return self.place_with(self.blended_theta(), x0, v0, self.target_gain * vd - correction)
