"""The paper's policy: two-stage online Tikhonov estimation (Sec. III)."""

from __future__ import annotations

import numpy as np

from footplace._validate import coefficient_weights, positive, positive_int
from footplace.control.base import Policy
from footplace.estimation import WindowedTikhonov, step_weights
from footplace.models import GRAVITY

__all__ = ["OnlineEstimationPolicy"]

_ALPHA, _BETA = 0, 1  # stage axis of the shared estimator


class OnlineEstimationPolicy(Policy):
    """Foot placement with α and β re-estimated every step (Sec. III).

    Stage 1, the velocity map within a step, eqs. (13)-(16), (18):
    rows [x̃_0, x̃̇_0, 1] → x̃̇_f over the last ``k_vel`` steps, then
    x̂̇_f^n = [x̃_0^n, x̃̇_0^n, 1] α.

    Stage 2, the step-to-step placement map, eqs. (20)-(23):
    rows [x̃̇_f^{n−1}, x̃̇_f^n, 1] → p̃^n over the last ``k_fp`` steps, then
    p^{n+1} = [x̂̇_f^n, ẋ_d^{n+1}, 1] β.

    Each stage uses its nominal LIP coefficients (α0, β0) until its window is
    full (Sec. III-C step 1). Both stages are one batched estimator with a
    stage axis; the shorter α window is the tail of a ``max(k_vel, k_fp)``
    window whose older rows carry zero weight.

    Args:
        com_height, step_time, n, gravity: see :class:`Policy`.
        k_vel: α window length (paper: 2).
        k_fp: β window length (paper: 6).
        gain_vel: G_P of P1 (paper: 0.1, so P1 = diag(0.1, 0.2)).
        gain_fp: G_P of P2 (paper: 0.1, so P2 = diag(0.1, ..., 0.6)).
        reg_vel: diag(Q1) (paper: [0.1, 0.1, 0.001]).
        reg_fp: diag(Q2) (paper: [0.1, 0.1, 0.001]).
    """

    name = "online"

    def __init__(
        self,
        com_height=1.2,
        step_time=0.5,
        *,
        n=1,
        gravity=GRAVITY,
        k_vel=2,
        k_fp=6,
        gain_vel=0.1,
        gain_fp=0.1,
        reg_vel=(0.1, 0.1, 0.001),
        reg_fp=(0.1, 0.1, 0.001),
    ):
        super().__init__(com_height, step_time, n=n, gravity=gravity)
        self.k_vel = positive_int("policy.k_vel", k_vel)
        self.k_fp = positive_int("policy.k_fp", k_fp)
        positive("policy.gain_vel", gain_vel)
        positive("policy.gain_fp", gain_fp)
        reg = np.stack(
            [coefficient_weights("policy.reg_vel", reg_vel), coefficient_weights("policy.reg_fp", reg_fp)]
        )  # (2, 3)
        k = max(self.k_vel, self.k_fp)
        weights = np.zeros((2, k))
        weights[_ALPHA, k - self.k_vel :] = step_weights(self.k_vel, gain_vel)
        weights[_BETA, k - self.k_fp :] = step_weights(self.k_fp, gain_fp)
        prior = np.stack([self.alpha0, self.beta0], axis=1)  # (n, 2, 3)
        self.estimator = WindowedTikhonov(prior, weights, reg, min_rows=[self.k_vel, self.k_fp])
        self._rows = np.ones((self.n, 2, 3))  # scratch: constant column stays 1
        self._targets = np.empty((self.n, 2))

    def reset(self):
        self.estimator.reset()

    @property
    def alpha(self):
        return self.estimator.theta[:, _ALPHA].copy()

    @property
    def beta(self):
        return self.estimator.theta[:, _BETA].copy()

    def regression_rows(self, record):
        """Both stages' regression rows and targets for one record, eqs. (14) and (21).

        α: [x̃_0, x̃̇_0, 1] → x̃̇_f;  β: [x̃̇_f^{n−1}, x̃̇_f^n, 1] → p̃^n.

        Returns:
            rows ``(n, 2, 3)`` and targets ``(n, 2)``, stage axis [α, β]; scratch
            arrays that the next call overwrites.
        """
        rows, targets = self._rows, self._targets
        rows[:, _ALPHA, 0] = record.com_rel_stance  # −p̃^n, eq. (14)
        rows[:, _ALPHA, 1] = record.velocity_initial
        targets[:, _ALPHA] = record.velocity_final
        rows[:, _BETA, 0] = record.velocity_initial  # x̃̇_f^{n−1}, eq. (21)
        rows[:, _BETA, 1] = record.velocity_final
        targets[:, _BETA] = record.placement
        return rows, targets

    def _observe(self, record, valid):
        rows, targets = self.regression_rows(record)
        mask = None if valid is None else valid[:, None]
        self.estimator.update_inplace(rows, targets, mask)

    def _plan(self, x0, v0, vd):
        theta = self.estimator.theta
        alpha, beta = theta[:, _ALPHA], theta[:, _BETA]
        v_end = alpha[:, 0] * x0 + alpha[:, 1] * v0 + alpha[:, 2]  # eq. (18)
        return beta[:, 0] * v_end + beta[:, 1] * vd + beta[:, 2]  # eq. (23)
