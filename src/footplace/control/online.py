"""The paper's policy: two-stage online Tikhonov estimation (Sec. III)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from footplace._validate import coefficient_weights, positive_int, positive_number
from footplace.control.base import Policy, StepRecord
from footplace.errors import ConfigError
from footplace.estimation import WindowedTikhonov, step_weights

__all__ = ["OnlineEstimationPolicy", "OnlineOptions", "VelocityMapOptions"]

_ALPHA, _BETA = 0, 1  # stage axis of the shared estimator


@dataclass(frozen=True)
class VelocityMapOptions:
    """The α stage (eqs. (13)-(16), (18)): window, row gain and regularisation.

    Attributes:
        k_vel: α window length (paper: 2).
        gain_vel: G_P of P1 (paper: 0.1, so P1 = diag(0.1, 0.2)).
        reg_vel: diag(Q1) (paper: [0.1, 0.1, 0.001]).
    """

    k_vel: int = 2
    gain_vel: float = 0.1
    reg_vel: tuple = (0.1, 0.1, 0.001)

    def __post_init__(self) -> None:
        object.__setattr__(self, "k_vel", positive_int("policy.k_vel", self.k_vel))
        object.__setattr__(self, "gain_vel", positive_number("policy.gain_vel", self.gain_vel))
        weights = coefficient_weights("policy.reg_vel", self.reg_vel)
        object.__setattr__(self, "reg_vel", tuple(float(w) for w in weights))


@dataclass(frozen=True)
class OnlineOptions(VelocityMapOptions):
    """Options of :class:`OnlineEstimationPolicy`: both stages (paper's values).

    Attributes:
        k_fp: β window length (paper: 6).
        gain_fp: G_P of P2 (paper: 0.1, so P2 = diag(0.1, ..., 0.6)).
        reg_fp: diag(Q2) (paper: [0.1, 0.1, 0.001]).
        side_offset: on the lateral axis of a 3D walker (alternating feet), a
            fourth coefficient per stage, an offset that changes sign with the
            stance side (its regressor is s_n, its prior 0, its weight in Q
            the offset's; on the sagittal axis its regressor is 0). Ignored
            on one axis, where the policy is the paper's.
    """

    k_fp: int = 6
    gain_fp: float = 0.1
    reg_fp: tuple = (0.1, 0.1, 0.001)
    side_offset: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.side_offset, bool):
            raise ConfigError("policy.side_offset", self.side_offset, "must be true or false")
        object.__setattr__(self, "k_fp", positive_int("policy.k_fp", self.k_fp))
        object.__setattr__(self, "gain_fp", positive_number("policy.gain_fp", self.gain_fp))
        weights = coefficient_weights("policy.reg_fp", self.reg_fp)
        object.__setattr__(self, "reg_fp", tuple(float(w) for w in weights))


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

    On two axes the feet alternate and a steady gait is period-two; an error
    that is constant on one side and opposite on the other (in the policy's
    lateral frame) is not an offset. With ``side_offset`` each stage also
    regresses on the stance side s_n: rows [x̃_0, x̃̇_0, 1, s_n] → x̃̇_f and
    [x̃̇_f^{n−1}, x̃̇_f^n, 1, s_n] → p̃^n, so α3 absorbs what is the same on
    both sides and α4 s_n what alternates (a constant lateral COM offset in
    the mirrored frame); the sagittal axis keeps the paper's rows (s_n = 0
    there: measured, a side term there only adds noise, 2.5e-4 against
    1.7e-4 m/s in 3D Case 2). Planning uses
    s_n for α and s_{n+1} = −s_n for β. :attr:`alpha` and :attr:`beta` keep
    the three coefficients of eqs. (13), (20); :attr:`side_terms` gives
    [α4, β4].

    Options: :class:`OnlineOptions` (``k_vel``, ``gain_vel``, ``reg_vel``,
    ``k_fp``, ``gain_fp``, ``reg_fp``, ``side_offset``).
    """

    name = "online"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law
    Options: ClassVar[type] = OnlineOptions

    def setup(self) -> None:
        o = self.options
        self.k_vel, self.k_fp = o.k_vel, o.k_fp
        k = max(self.k_vel, self.k_fp)
        weights = np.zeros((2, k))
        weights[_ALPHA, k - self.k_vel :] = step_weights(self.k_vel, o.gain_vel)
        weights[_BETA, k - self.k_fp :] = step_weights(self.k_fp, o.gain_fp)
        prior, reg = self._prior_and_reg(o.reg_vel, o.reg_fp)
        self.estimator = WindowedTikhonov(prior, weights, reg, min_rows=[self.k_vel, self.k_fp])
        self._rows = np.ones((self.batch, 2, self.features))  # scratch: constant column stays 1
        self._targets = np.empty((self.batch, 2))

    def _prior_and_reg(self, reg_vel, reg_fp):
        """θ0 ``(n·d, 2, F)`` (α0, β0, and 0 for a side term) and diag(Q) ``(2, F)``."""
        self.features = 4 if self.axes > 1 and self.options.side_offset else 3
        prior = np.stack([self._alpha0, self._beta0], axis=1)  # (n·d, 2, 3)
        reg = np.array([reg_vel, reg_fp])  # (2, 3)
        if self.features == 4:
            prior = np.concatenate([prior, np.zeros((self.batch, 2, 1))], axis=-1)
            reg = np.concatenate([reg, reg[:, 2:3]], axis=-1)  # the side term weighs as the offset
        return prior, reg

    @property
    def side_terms(self) -> NDArray[np.float64]:
        """[α4, β4] of the side-dependent offset, ``(n, d, 2)`` [m/s, m] (0 without one)."""
        theta = self.estimator.theta
        if self.features == 3:
            return np.zeros((self.n, self.axes, 2))
        return self._unfold(theta[:, :, 3].copy())

    def forget(self) -> None:
        self.estimator.reset()

    def current_alpha(self) -> NDArray[np.float64]:
        return self.estimator.theta[:, _ALPHA, :3].copy()

    def current_beta(self) -> NDArray[np.float64]:
        return self.estimator.theta[:, _BETA, :3].copy()

    def regression_rows(self, record: StepRecord) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Both stages' regression rows and targets for one record, eqs. (14) and (21).

        α: [x̃_0, x̃̇_0, 1] → x̃̇_f;  β: [x̃̇_f^{n−1}, x̃̇_f^n, 1] → p̃^n.

        Returns:
            rows ``(n·d, 2, 3)`` and targets ``(n·d, 2)``, stage axis [α, β]; scratch
            arrays that the next call overwrites.
        """
        rows, targets = self._rows, self._targets
        rows[:, _ALPHA, 0] = record.com_rel_stance  # −p̃^n, eq. (14)
        rows[:, _ALPHA, 1] = record.velocity_initial
        targets[:, _ALPHA] = record.velocity_final
        rows[:, _BETA, 0] = record.velocity_initial  # x̃̇_f^{n−1}, eq. (21)
        rows[:, _BETA, 1] = record.velocity_final
        targets[:, _BETA] = record.placement
        if self.features == 4:
            rows[:, :, 3] = record.stance_side[:, None]  # s_n, both stages
        return rows, targets

    def learn(self, record: StepRecord, valid: NDArray[np.bool_] | None) -> None:
        rows, targets = self.regression_rows(record)
        self.learn_rows(rows, targets, valid)

    def learn_rows(
        self, rows: NDArray[np.float64], targets: NDArray[np.float64], valid: NDArray[np.bool_] | None
    ) -> None:
        """Learn from one record given as its regression rows (:meth:`regression_rows`).

        Pushes both stages' rows into the windows and re-solves eq. (16);
        entries where ``valid`` is False are left as they are.
        """
        self.estimator.update_inplace(rows, targets, None if valid is None else valid[:, None])

    def place(
        self, x0: NDArray[np.float64], v0: NDArray[np.float64], vd: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        return self.place_with(self.estimator.theta, x0, v0, vd)

    def place_with(
        self,
        theta: NDArray[np.float64],
        x0: NDArray[np.float64],
        v0: NDArray[np.float64],
        vd: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Eq. (18) then eq. (23) with the coefficients ``theta`` ``(n·d, 2, F)``, stage axis [α, β]."""
        alpha, beta = theta[:, _ALPHA], theta[:, _BETA]
        v_end = alpha[:, 0] * x0 + alpha[:, 1] * v0 + alpha[:, 2]  # eq. (18)
        if self.features == 4:  # s_n for step n, s_{n+1} = −s_n for the step being placed
            v_end = v_end + alpha[:, 3] * self.plan_side
            return (
                beta[:, 0] * self.next_start(v_end)
                + beta[:, 1] * vd
                + beta[:, 2]
                - beta[:, 3] * self.plan_side
            )
        return beta[:, 0] * self.next_start(v_end) + beta[:, 1] * vd + beta[:, 2]  # eq. (23)
