"""You et al.-style online regression of a Raibert-form placement law.

The prior work the paper improves on (You et al., the paper's refs. [10],
[11]; the form below is as the paper describes it, Sec. I): the placement
law keeps Raibert's structure,

    p = c1 v + c2 (v − ẋ_d) + c3   [m, relative to the COM],

and its coefficients are refit every step by plain least squares over past
steps. The paper (Sec. I) blames this form for slow convergence: v appears
in both regressors, and in a steady gait v − ẋ_d ≈ 0, so c1 and c2 are
nearly collinear and their estimates fluctuate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplace._validate import positive_int
from footplace.control.base import Policy, StepRecord
from footplace.control.online import VelocityMapOptions
from footplace.estimation import WindowedTikhonov, step_weights
from footplace.models import end_velocity

__all__ = ["YouAlphaOptions", "YouOptions", "YouRegressionPolicy", "YouWithVelocityMapPolicy"]


@dataclass(frozen=True)
class YouOptions:
    """Options of :class:`YouRegressionPolicy`.

    Attributes:
        k: window length in steps (default 6, the paper's k_fp "inspired by
            You's work").
    """

    k: int = 6

    def __post_init__(self) -> None:
        object.__setattr__(self, "k", positive_int("policy.k", self.k))


@dataclass(frozen=True)
class YouAlphaOptions(VelocityMapOptions, YouOptions):
    """Options of :class:`YouWithVelocityMapPolicy`: ``k`` and the α stage's."""

    def __post_init__(self) -> None:
        YouOptions.__post_init__(self)
        VelocityMapOptions.__post_init__(self)


class YouRegressionPolicy(Policy):
    """Raibert-form placement with coefficients from unregularised least squares.

    Data: every completed step m gives the row
    [x̃̇_f^{m−1}, x̃̇_f^{m−1} − x̃̇_f^m, 1] → p̃^m: the velocity at the
    touchdown where the foot was placed, and the velocity that placement
    then produced standing in for the target. The last ``k`` rows are fit by
    min_c Σ (row · c − p̃)², all rows weighted equally, no regularisation.
    Until the window holds ``k`` rows the LIP law is used, written in this
    form: c0 = [T_c tanh(τ_s/2), T_c csch τ_s, 0] (eq. (9) rearranged).

    Placement: p^{n+1} = c1 v + c2 (v − ẋ_d^{n+1}) + c3 with v = x̂̇_f^n the
    LIP eq. (2) prediction from the measured state (You's method has no
    velocity-map stage; as for :class:`RaibertPolicy`, the velocity at the
    coming touchdown is what the law needs).

    Rank deficiency: a steady gait fills the window with (nearly) identical
    rows, where the least-squares problem has no unique solution. The fit is
    the Q → 0 limit of eq. (16) as :func:`footplace.estimation.tikhonov_solve`
    computes it (column-equilibrated normal equations with a 1e-13 relative
    ridge): a pseudo-inverse solution, the least-squares fit with the
    smallest (scaled) change from the LIP prior, so unidentifiable
    directions stay at c0 and the coefficients stay finite. On a
    well-conditioned window it is the ordinary least-squares solution.

    :attr:`coefficients` gives c; :attr:`beta` the equivalent eq. (20) form
    β = [c1 + c2, −c2, c3].

    Options: :class:`YouOptions`.

    Raises:
        ConfigError: ``policy.you.k`` not an integer ≥ 1.
    """

    name = "you"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law
    Options = YouOptions

    def setup(self) -> None:
        self.k = self.options.k
        b1, b2 = self._beta0[:, 0], self._beta0[:, 1]
        prior = np.stack([b1 + b2, -b2, np.zeros(self.batch)], axis=-1)  # c0, (n·d, 3)
        self.estimator = WindowedTikhonov(prior, np.ones(self.k), np.zeros(3))
        self._row = np.ones((self.batch, 3))  # scratch: constant column stays 1

    def forget(self) -> None:
        self.estimator.reset()

    @property
    def coefficients(self) -> NDArray[np.float64]:
        """Current [c1, c2, c3], ``(n, d, 3)`` [s, s, m]."""
        return self._unfold(self.estimator.theta.copy())

    def current_beta(self) -> NDArray[np.float64]:
        c = self.estimator.theta
        return np.stack([c[:, 0] + c[:, 1], -c[:, 1], c[:, 2]], axis=-1)

    def learn(self, record: StepRecord, valid: NDArray[np.bool_] | None) -> None:
        self._row[:, 0] = record.velocity_initial
        self._row[:, 1] = record.velocity_initial - record.velocity_final
        self.estimator.update_inplace(self._row, record.placement, valid)

    def _predict_end_velocity(self, x0, v0):
        """v = x̂̇_f^n, the LIP eq. (2) prediction from the measured state [m/s]."""
        return end_velocity(x0, v0, self.step_time, self.t_c)

    def place(
        self, x0: NDArray[np.float64], v0: NDArray[np.float64], vd: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        c = self.estimator.theta
        v_end = self.next_start(self._predict_end_velocity(x0, v0))
        return c[:, 0] * v_end + c[:, 1] * (v_end - vd) + c[:, 2]


class YouWithVelocityMapPolicy(YouRegressionPolicy):
    """You et al.'s placement law fed by the paper's learned velocity map.

    An ablation: it separates the paper's two contributions. The placement
    law is :class:`YouRegressionPolicy`'s (unregularised least squares of
    p = c1 v + c2 (v − ẋ_d) + c3), but v is predicted by the paper's first
    stage, eqs. (13)-(16) and (18): x̂̇_f^n = [x̃_0^n, x̃̇_0^n, 1] α, with α
    re-estimated every step over the last ``k_vel`` steps (P1 = G_P·diag(1..k),
    Q1), the LIP α0 until that window is full. If this matches the paper's
    method, its gain over You et al. comes from the velocity map, not from
    the decoupled form of the placement map.

    Options: :class:`YouAlphaOptions` (``k``; ``k_vel``, ``gain_vel``,
    ``reg_vel`` of the α stage, as in
    :class:`~footplace.control.online.OnlineEstimationPolicy`; paper: 2, 0.1,
    [0.1, 0.1, 0.001]).
    """

    name = "you_alpha"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law
    Options = YouAlphaOptions

    def setup(self) -> None:
        super().setup()
        o = self.options
        weights = step_weights(o.k_vel, o.gain_vel)
        self.velocity_map = WindowedTikhonov(self._alpha0, weights, np.array(o.reg_vel))
        self._alpha_row = np.ones((self.batch, 3))  # scratch: constant column stays 1

    def forget(self) -> None:
        super().forget()
        self.velocity_map.reset()

    def current_alpha(self) -> NDArray[np.float64]:
        return self.velocity_map.theta.copy()

    def learn(self, record: StepRecord, valid: NDArray[np.bool_] | None) -> None:
        super().learn(record, valid)
        self._alpha_row[:, 0] = record.com_rel_stance  # −p̃^n, eq. (14)
        self._alpha_row[:, 1] = record.velocity_initial
        self.velocity_map.update_inplace(self._alpha_row, record.velocity_final, valid)

    def _predict_end_velocity(self, x0, v0):
        alpha = self.velocity_map.theta
        return alpha[:, 0] * x0 + alpha[:, 1] * v0 + alpha[:, 2]  # eq. (18)
