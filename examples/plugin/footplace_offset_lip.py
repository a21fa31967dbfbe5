"""An example controller in one file: LIP foot placement with a learned velocity offset.

The fixed LIP model predicts the end-of-step velocity with eq. (2),
x̂̇_f = α0_1 x̃_0 + α0_2 x̃̇_0. This controller adds an offset o, learned from
every completed step as an exponential average of what the model missed,

    o ← o + r (x̃̇_f − α0_1 x̃_0 − α0_2 x̃̇_0),     0 < r ≤ 1,

and places the foot by eq. (9) from x̂̇_f + o. In 3D it learns one offset per
stance side on the lateral axis: the axis is mirrored by the stance side, so
a constant lateral error in the world (a COM reading bias) alternates in
sign from step to step, and one averaged offset would chase it (learned per
side, it is constant again). It is the online policy's α3
alone, without its Tikhonov estimate of α1, α2 and β. On the paper's cases
it cuts the fixed LIP model's true steady-state error about threefold
(Case 2: 0.088 → 0.028 m/s; Case 4: 0.30 → 0.088 m/s) but stays far from
the online policy (≈ 5e-3 m/s): the placement map β keeps its error.

A footplace controller implements two hooks of :class:`footplace.control.Policy`
on *folded* ``(n·d,)`` arrays (n walkers × d axes, already validated and
mirrored): the planning hook (here ``place``) returns the placement, and the
optional learning hook (here ``learn``) takes in the record of a finished
step. ``Options`` is a frozen dataclass of the controller's own settings;
``setup`` checks them and sets up state, ``forget`` forgets what was learned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footplace.control import Policy
from footplace.errors import ConfigError

__all__ = ["OffsetLipOptions", "OffsetLipPolicy"]


@dataclass(frozen=True)
class OffsetLipOptions:
    """Options of :class:`OffsetLipPolicy`.

    Attributes:
        rate: r, share of the latest prediction error learned per step [–], 0 < r ≤ 1.
    """

    rate: float = 0.5

    def __post_init__(self):
        if not 0.0 < float(self.rate) <= 1.0:
            raise ConfigError("policy.offset_lip.rate", self.rate, "must be in (0, 1]")


class OffsetLipPolicy(Policy):
    """LIP placement with a learned end-of-step velocity offset (an example plug-in)."""

    name = "offset_lip"
    Options = OffsetLipOptions

    def setup(self) -> None:
        # o per folded entry and stance side [m/s], (n·d, 2): column 1 while the left foot is in
        # stance on the lateral axis, column 0 otherwise (the right foot; every sagittal entry)
        self._offset = np.zeros((self.batch, 2))
        self._rows = np.arange(self.batch)

    def forget(self) -> None:
        self._offset[:] = 0.0

    def _column(self, side):
        """The offset's column for the stance sides s_n ``(n·d,)`` (0 on the sagittal axis)."""
        return (np.asarray(side) > 0).astype(int)

    def learn(self, record, valid) -> None:
        predicted = self._alpha0[:, 0] * record.com_rel_stance + self._alpha0[:, 1] * record.velocity_initial
        rate = self.options.rate if valid is None else np.where(valid, self.options.rate, 0.0)
        column = self._column(record.stance_side)
        offset = self._offset[self._rows, column]
        self._offset[self._rows, column] = offset + rate * (record.velocity_final - predicted - offset)

    def place(self, x0, v0, vd):
        offset = self._offset[self._rows, self._column(self.plan_side)]
        v_end = self.next_start(self._alpha0[:, 0] * x0 + self._alpha0[:, 1] * v0 + offset)
        return self._beta0[:, 0] * v_end + self._beta0[:, 1] * vd

    def current_alpha(self):
        """α0 with α3 = o of the last plan's side: where the online policy reports its α3."""
        alpha = self._alpha0.copy()
        alpha[:, 2] = self._offset[self._rows, self._column(self.plan_side)]
        return alpha
