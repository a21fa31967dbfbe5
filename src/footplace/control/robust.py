"""Online estimation that keeps pushed steps out of its regression windows.

A push (an unmodelled velocity impulse Δẋ at time t within step n) makes
that step's end velocity x̃̇_f^n differ from what the velocity map predicts
by about Δẋ cosh((T − t)/T_c), and the step's record enters *both*
regressions, as the target of its α row and as a regressor of its β row.
The online estimators take it for ordinary data: the offsets α3, β3 absorb
it, and the error decays only as fast as the window forgets the row. This
variant tests each completed record against the current estimate first
(innovation gating) and hands an outlier to the estimator as a missing
record.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplace._validate import positive_int, positive_number
from footplace.control.base import StepRecord
from footplace.control.variants import OnlineRlsPolicy, RlsOptions

__all__ = ["OnlineRobustPolicy", "RobustOptions"]

MAD_TO_SIGMA = 1.4826
"""σ of a zero-mean normal variable per unit of its median |r|: 1 / Φ⁻¹(3/4) [–]."""

_ALPHA, _BETA = 0, 1  # stage axis, as in OnlineEstimationPolicy


@dataclass(frozen=True)
class RobustOptions(RlsOptions):
    """Options of :class:`OnlineRobustPolicy`: :class:`RlsOptions` plus the gate.

    Attributes:
        gate_sigmas: k [–].
        gate_floor: γ_min [m/s].
        max_rejections: m, consecutive rejections after which records are
            accepted again.
        scale_window: records in the running scale, and the warm-up.
    """

    gate_sigmas: float = 4.0
    gate_floor: float = 0.05
    max_rejections: int = 3
    scale_window: int = 8

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "gate_sigmas", positive_number("policy.gate_sigmas", self.gate_sigmas))
        object.__setattr__(self, "gate_floor", positive_number("policy.gate_floor", self.gate_floor))
        object.__setattr__(self, "max_rejections", positive_int("policy.max_rejections", self.max_rejections))
        object.__setattr__(self, "scale_window", positive_int("policy.scale_window", self.scale_window))


class OnlineRobustPolicy(OnlineRlsPolicy):
    """:class:`OnlineRlsPolicy` (lag-aware when given τ_f) with an innovation gate.

    Before the record of step n enters the windows, its innovation in each
    stage under the current estimate (α, β) is formed, both expressed as an
    end-of-step velocity error [m/s]:

        r_α = x̃̇_f^n − [x̃_0^n, x̃̇_0^n, 1] α                  (eq. (18))
        r_β = (p̃^n − [x̃̇_f^{n−1}, x̃̇_f^n, 1] β) / |β0_2|      (eq. (20))

    with |β0_2| = T_c csch τ_s the nominal sensitivity of the placement to
    x̃̇_f^n, so that a push moving x̃̇_f^n by δ gives |r_α| ≈ |r_β| ≈ |δ|.
    Each stage keeps, per walker, a robust scale of its recent innovations,
    the normal-consistent median absolute innovation over the last
    ``scale_window`` records, σ̂ = 1.4826 med |r|, and the gate

        γ = max(k σ̂, γ_min).

    A walker's record is *rejected* — given to the estimator as missing,
    exactly like a lost record — when its gate is armed and |r_α| > γ_α or
    |r_β| > γ_β, unless the previous ``max_rejections`` records were all
    rejected: then it is accepted, and so is every following record until
    one falls inside the gate again, so that a lasting change of the robot
    (a new COM bias, a model-height error) is learned m steps late rather
    than never (sooner if m exceeds half the scale window: the clipped
    outliers then lift the median and open the gate first). Every valid record enters the scale window with
    min(|r|, γ) (an outlier counts at the gate: it cannot widen the gate
    for the next push, while a persistent change still opens it).

    What is gated, and why:

    * Both rows of a record together: a record is one step, and a push
      corrupts x̃̇_f^n, which is the α row's target and a β row regressor.
    * The step *after* a push only by its own innovation. Its rows start
      from the pushed state but obey the same maps — its β row pairs the
      pushed x̃̇_f^n with the placement actually taken and the end velocity
      it actually produced — so they are data, not disturbance. When the
      filter carries a push from a step's last milliseconds into the next
      reading, that record's innovation is large and it is gated too.
      (Measured on ``sweeps/push_3x0p3``, 20 seeds: also rejecting the
      record after each rejection raised the median recovery time from
      4.0 s to 4.5 s; widening the gate in proportion to the record's
      distance from the window's data, to admit more of the recovery
      steps, did the same.)

    What the policy assumes: disturbances are short against a step and
    rare — fewer than ``max_rejections`` outlying records in a row and
    fewer than half of any ``scale_window``; ordinary innovations are
    zero-mean; the estimate has seen the robot before it judges it: a
    walker's gate is armed only once its scale window is full
    (``scale_window`` valid records, 4 s at the defaults), and until then
    every record is accepted, as the parent policy would. Missing records
    (``valid`` False) change nothing, neither scale nor rejection count.
    With exact sensing on the period-one gait every innovation is zero and
    the policy is :class:`OnlineRlsPolicy`.

    Defaults (set on the paper's Cases 2–4 and the ±0.3 m/s push sweep):

    * ``gate_sigmas`` k = 4: at 110 dB σ̂ ~ 1e-4 m/s and the floor decides;
      at 20 dB σ̂ ≈ 0.035 m/s and the run stays within 1 % of the parent's.
    * ``gate_floor`` γ_min = 0.05 m/s: once the gate is armed, ordinary
      innovations stay below 0.045 m/s in Cases 2–4 and the bias (±3 cm),
      height (±10 %, +20 %), command, record-loss and 40 dB sweeps; where
      they do not (20 dB noise, 30 ms lag, the −20 % height case, which
      the parent does not stabilise either) the median scale has widened
      the gate first. A 0.3 m/s push gives 0.3–0.65 m/s (measured on the
      push sweep; 0.08 m/s for one 2.5 ms before a touchdown, whose
      remainder the filter carries into the next record: 0.47 m/s there).
    * ``max_rejections`` m = 3: a push corrupts one record, two when it
      comes at a touchdown; a genuine change is learned 1.5 s late at
      T = 0.5 s.
    * ``scale_window`` = 8 records, enough for a median that ignores two
      outliers and a warm-up shorter than the 5 s before the first push.

    Options: :class:`RobustOptions`; the robot's filter τ_f from its
    knowledge, as for ``online_lag``.

    Attributes:
        rejections: consecutive rejected records per folded entry, ``(n·d,)``.
        rejected: whether each entry's last valid record was rejected, ``(n·d,)``.
    """

    name = "online_robust"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law
    Options = RobustOptions
    corrects_filter_lag = True

    def setup(self) -> None:
        super().setup()
        o = self.options
        self.gate_sigmas, self.gate_floor = o.gate_sigmas, o.gate_floor
        self.max_rejections, self.scale_window = o.max_rejections, o.scale_window
        # stage residual per m/s of end velocity: 1 for α, |∂p/∂x̃̇_f| = T_c csch τ_s for β
        self._per_velocity = np.stack([np.ones(self.batch), np.abs(self._beta0[:, 1])], axis=-1)  # (n·d, 2)
        self._scale_window = np.zeros((self.batch, 2, self.scale_window))  # min(|r|, γ), newest last [m/s]
        self._scale_count = np.zeros(self.batch, dtype=np.int64)
        self.rejections = np.zeros(self.batch, dtype=np.int64)
        self.rejected = np.zeros(self.batch, dtype=bool)
        self._everyone = np.ones(self.batch, dtype=bool)  # present: a record without missing entries
        self._everyone.flags.writeable = False

    def forget(self) -> None:
        super().forget()
        self._scale_window[...] = 0.0
        self._scale_count[...] = 0
        self.rejections[...] = 0
        self.rejected[...] = False

    def innovations(self, record: StepRecord) -> NDArray[np.float64]:
        """|r_α|, |r_β| of a folded ``record`` under the current estimate, ``(n·d, 2)`` [m/s]."""
        return self._innovations(*self.regression_rows(record))

    def _innovations(self, rows: NDArray[np.float64], targets: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`innovations` of a record given as its rows ``(n·d, 2, F)`` and targets ``(n·d, 2)``."""
        residual = targets - np.add.reduce(rows * self.estimator.theta, axis=-1)  # [r_α, r_β]
        return np.divide(np.abs(residual, out=residual), self._per_velocity, out=residual)

    def gate(self) -> NDArray[np.float64]:
        """Current gates γ_α, γ_β per folded entry, ``(n·d, 2)`` [m/s]; inf where not yet armed."""
        sigma = MAD_TO_SIGMA * _median_last_axis(self._scale_window)  # (n, 2)
        gate = np.maximum(self.gate_sigmas * sigma, self.gate_floor)
        armed = self._scale_count >= self.scale_window
        return np.where(armed[:, None], gate, np.inf)

    def learn_rows(
        self, rows: NDArray[np.float64], targets: NDArray[np.float64], valid: NDArray[np.bool_] | None
    ) -> None:
        """Gate the record (its innovations against :meth:`gate`), then learn from what it accepts."""
        innovation = self._innovations(rows, targets)  # (n, 2); a missing entry may hold anything
        if valid is not None:
            innovation[~valid] = 0.0
        gate = self.gate()
        inside = (innovation <= gate).all(axis=-1)  # (n,)
        accept = self._count_rejections(inside, valid)
        window = self._scale_window  # (n, 2, scale_window), newest last
        if valid is None:
            window[..., :-1] = window[..., 1:]
            np.minimum(innovation, gate, out=window[..., -1])
            self._scale_count += 1
        else:
            shifted = np.concatenate([window[..., 1:], np.minimum(innovation, gate)[..., None]], axis=-1)
            np.copyto(window, shifted, where=valid[:, None, None])
            self._scale_count += valid
        if accept is None:
            super().learn_rows(rows, targets, None)
        elif accept.any():
            super().learn_rows(rows, targets, accept)

    def _count_rejections(
        self, inside: NDArray[np.bool_], valid: NDArray[np.bool_] | None
    ) -> NDArray[np.bool_] | None:
        """Update :attr:`rejections` and :attr:`rejected`; the accepted entries, None for all of them."""
        if valid is None and inside.all():  # the usual record: every entry present and inside its gate
            self.rejections[...] = 0
            self.rejected[...] = False
            return None
        present = self._everyone if valid is None else valid
        accept = present & (inside | (self.rejections >= self.max_rejections))
        reject = present & ~accept
        # a record inside its gate ends a run of rejections; a rejected one extends it
        self.rejections[...] = np.where(present & inside, 0, self.rejections + reject)
        np.copyto(self.rejected, reject, where=present)
        return None if accept.all() else accept


def _median_last_axis(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """``np.median(values, axis=-1)``, the same numbers, for a short last axis.

    The mean of the two middle values of the sorted axis (the middle one for
    an odd length), NaN where the axis holds a NaN, as :func:`numpy.median`
    computes it; one sort costs a fraction of its calls on small arrays.
    """
    ordered = np.sort(values, axis=-1)
    half = ordered.shape[-1] // 2
    if ordered.shape[-1] % 2:
        median = ordered[..., half]
    else:
        median = (ordered[..., half - 1] + ordered[..., half]) / 2
    nan = np.isnan(ordered[..., -1])  # a NaN sorts last
    return np.where(nan, np.nan, median) if nan.any() else median
