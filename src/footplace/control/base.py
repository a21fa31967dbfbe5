"""The foot-placement policy interface every controller implements.

Timing (sagittal, fixed step time T). At the touchdown that starts step n a
policy is

1. told the completed step n−1 as the robot measured it
   (:meth:`Policy.observe` with a :class:`StepRecord`), then
2. asked for the placement p^{n+1} that the swing foot will take at the end
   of step n (:meth:`Policy.plan`), given the measured state at the start of
   step n and the target velocity for the end of step n+1.

p is the foothold relative to the COM at that touchdown [m] (eq. (9)); the
policy never sees the true state. All arrays have the batch shape ``(n,)``:
one entry per walker.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from footplace._validate import positive, positive_int
from footplace.errors import MeasurementError
from footplace.models import GRAVITY, nominal_alpha, nominal_beta, time_constant

__all__ = ["Policy", "StepRecord", "check_measurement"]


@dataclass(frozen=True)
class StepRecord:
    """One completed step as measured by the robot, per walker ``(n,)``.

    Attributes:
        com_rel_stance: COM position relative to the stance foot at the start
            of the step, x̃_0 = −p̃ [m].
        velocity_initial: measured velocity at its start, x̃̇_0 [m/s].
        velocity_final: measured velocity at its end, x̃̇_f [m/s].
        placement: the placement that began the step, p̃ (foot relative to
            COM at its touchdown) [m].
    """

    com_rel_stance: np.ndarray
    velocity_initial: np.ndarray
    velocity_final: np.ndarray
    placement: np.ndarray


def check_measurement(name, value, n, valid=None):
    """Return ``value`` as a float array of shape ``(n,)``, or raise.

    Entries where ``valid`` is False are not checked (they will be ignored).

    Raises:
        MeasurementError: naming ``name`` and the first non-finite value.
    """
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,))
    except (TypeError, ValueError):
        raise MeasurementError(name, value, f"must be a number or an array of shape ({n},)") from None
    finite = np.isfinite(arr)
    if valid is not None:
        finite = finite | ~valid
    if not finite.all():
        index = int(np.flatnonzero(~finite)[0])
        raise MeasurementError(f"{name}[{index}]", float(arr[index]), "must be finite")
    return arr


_RECORD_FIELDS = ("com_rel_stance", "velocity_initial", "velocity_final", "placement")
_PLAN_FIELDS = ("com_rel_stance", "velocity", "target_velocity")


def _check_stacked(names, values, n, valid=None):
    """:func:`check_measurement` of each of ``values``, stacked: a new ``(len(values), n)`` array.

    The usual case, every value an ``(n,)`` array of finite numbers, costs one
    conversion and one finiteness test; anything else is checked value by
    value, in order, so the same :class:`MeasurementError` is raised.
    """
    try:
        stacked = np.array(values, dtype=float)
    except (TypeError, ValueError):
        stacked = None
    if stacked is not None and stacked.shape == (len(values), n) and np.isfinite(stacked).all():
        return stacked
    checked = [check_measurement(name, value, n, valid) for name, value in zip(names, values, strict=True)]
    return np.stack(checked)


class Policy(ABC):
    """A batch of ``n`` foot-placement controllers sharing one configuration.

    Args:
        com_height: the model's COM height z_c [m], scalar or ``(n,)``.
        step_time: step duration T [s], scalar or ``(n,)``.
        n: batch size (walkers).
        gravity: g [m/s²].
    """

    name: ClassVar[str] = "policy"
    knows_sensor_filter: ClassVar[bool] = False
    """True for a policy told the robot's own estimator filter: it takes
    ``filter_time_constant`` [s] and ``filter_sample_time`` [s], and the
    experiment runner passes it the scenario's (a design value of the robot)."""

    def __init__(self, com_height=1.2, step_time=0.5, *, n=1, gravity=GRAVITY):
        self.n = positive_int("n", n)
        self.com_height = np.broadcast_to(positive("model.com_height", com_height), (self.n,))
        self.step_time = np.broadcast_to(positive("walker.step_time", step_time), (self.n,))
        self.gravity = float(positive("gravity", gravity))
        self.t_c = time_constant(self.com_height, self.gravity)
        self.alpha0 = nominal_alpha(self.com_height, self.step_time, self.gravity)  # (n, 3)
        self.beta0 = nominal_beta(self.com_height, self.step_time, self.gravity)  # (n, 3)

    # -- the interface ---------------------------------------------------
    def reset(self):  # noqa: B027 -- an optional hook: a policy without memory has nothing to forget
        """Forget everything learned; back to the state after construction."""

    def observe(self, record: StepRecord, valid=None):
        """Take in a completed step; entries where ``valid`` is False are missing.

        Raises:
            MeasurementError: a (valid) entry is not finite; nothing changes.
        """
        if valid is not None:
            valid = np.asarray(valid, dtype=bool)
            if valid.shape != (self.n,):
                valid = np.broadcast_to(valid, (self.n,))
        checked = _check_stacked(
            _RECORD_FIELDS,
            (record.com_rel_stance, record.velocity_initial, record.velocity_final, record.placement),
            self.n,
            valid,
        )
        if valid is not None:
            if valid.all():
                valid = None  # nothing missing: the unmasked path
            elif not valid.any():
                return
        self._observe(StepRecord(*checked), valid)

    def plan(self, com_rel_stance, velocity, target_velocity):
        """Placement p^{n+1} [m] for the touchdown ending the current step.

        Args:
            com_rel_stance: measured x̃_0^n at the start of the current step [m].
            velocity: measured x̃̇_0^n [m/s].
            target_velocity: ẋ_d^{n+1} [m/s].

        Returns:
            finite ``(n,)`` placements relative to the COM at touchdown [m].
        """
        x0, v0, vd = _check_stacked(_PLAN_FIELDS, (com_rel_stance, velocity, target_velocity), self.n)
        placement = self._plan(x0, v0, vd)
        if not np.isfinite(placement).all():
            fallback = self.lip_placement(x0, v0, vd)
            placement = np.where(np.isfinite(placement), placement, fallback)
            if not np.isfinite(placement).all():
                i = int(np.flatnonzero(~np.isfinite(placement))[0])
                raise MeasurementError(f"velocity[{i}]", float(v0[i]), "gives a non-finite placement")
        return placement

    @property
    def alpha(self):
        """Current velocity-map coefficients α, ``(n, 3)`` (eq. (13))."""
        return self.alpha0

    @property
    def beta(self):
        """Current placement-map coefficients β, ``(n, 3)`` (eq. (20))."""
        return self.beta0

    # -- for subclasses --------------------------------------------------
    def _observe(self, record: StepRecord, valid):  # noqa: B027 -- optional: not every policy learns
        """Learn from a validated record (default: nothing to learn)."""

    @abstractmethod
    def _plan(self, x0, v0, vd):
        """Placement from validated ``(n,)`` inputs."""

    def lip_placement(self, x0, v0, vd):
        """The fixed-LIP placement: eq. (2) prediction then eq. (7)/(9)."""
        v_end = self.alpha0[:, 0] * x0 + self.alpha0[:, 1] * v0
        return self.beta0[:, 0] * v_end + self.beta0[:, 1] * vd
