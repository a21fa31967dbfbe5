"""What the robot knows about itself: one frozen object given to every policy alike.

A controller's defaults are the paper's or the controller's own, never a value
calibrated for one scenario; what differs between robots comes in here. The
experiment runner builds one :class:`RobotKnowledge` per batch from the
scenario and hands the same object to whichever policy runs, so every
controller in a table has the same information about the robot.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import (
    check_gravity,
    check_step_exponent,
    non_negative,
    positive,
    positive_number,
    shown,
)
from footplace.errors import ConfigError
from footplace.models import GRAVITY

__all__ = ["RobotKnowledge"]


@dataclass(frozen=True, eq=False)
class RobotKnowledge:
    """The robot's model of itself and the design values of its own estimator.

    Array-valued fields hold one entry per walker, ``(n,)``; a policy built
    without an explicit ``n`` takes its batch size from them.

    Attributes:
        com_height: model COM height z_c [m], scalar or ``(n,)``.
        step_time: step duration T [s], scalar or ``(n,)``.
        gravity: g [m/s²].
        filter_time_constant: τ_f of the robot's own velocity/position filter
            [s], scalar or ``(n,)`` (0: the robot does not filter, or does not
            know its filter). A design value of the robot, not of the world.
        filter_sample_time: T_s of that filter [s].
        max_placement: the largest horizontal distance from the COM at which
            a policy may place the foot [m]. A longer planned placement is
            scaled back to this length (by its norm over the axes, keeping its
            direction) and reported in :attr:`Policy.clamped
            <footplace.control.Policy.clamped>`. Default 10 m: a guard against
            absurd output (a 1e300 record once gave −1.75e288 m), ten times
            the LIP walker's ``reach`` of 1 m, so that it changes no shipped
            result: a placement beyond the walker's reach makes it fall
            whether clamped or not (measured: the longest planned placement of
            any shipped scenario and controller is 1.45 m, at a fall). Set it to
            your robot's leg reach to have the policy itself respect it.
        step_width: the commanded step width w of the gait the robot walks
            [m], scalar or ``(n,)``: the lateral distance between consecutive
            footholds at zero mean lateral velocity (3D; 0 on one axis). A
            gait command, like ``step_time``; the end-of-step lateral targets
            the robot commands alternate by ±(w / 2T_c) tanh(τ_s/2) around the
            mean (:func:`footplace.models.lateral_target_velocity`), and a
            controller whose law is written for an orbit
            (``capture_point``, ``hlip``) needs w to know which period-two
            orbit those targets belong to.

    Raises:
        ConfigError: a field is not a finite real number of its range:
            heights, step time and gravity must give 1e-3 <= T/T_c <= 20
            (:data:`footplace._validate.STEP_EXPONENT_RANGE`), gravity lies in
            [0.01, 1000] m/s².
    """

    com_height: ArrayLike = 1.2
    step_time: ArrayLike = 0.5
    gravity: float = GRAVITY
    filter_time_constant: ArrayLike = 0.0
    filter_sample_time: float = 0.001
    max_placement: float = 10.0
    step_width: ArrayLike = 0.0

    def __post_init__(self) -> None:
        for name, check in (
            ("com_height", positive),
            ("step_time", positive),
            ("filter_time_constant", non_negative),
            ("step_width", non_negative),
        ):
            value = check(f"model.{name}", getattr(self, name))
            if value.ndim > 1:
                raise ConfigError(f"model.{name}", shown(value), "must be a scalar or one value per walker")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "gravity", check_gravity("gravity", self.gravity))
        object.__setattr__(
            self, "filter_sample_time", positive_number("model.filter_sample_time", self.filter_sample_time)
        )
        object.__setattr__(self, "max_placement", positive_number("model.max_placement", self.max_placement))
        check_step_exponent(
            "model.com_height", self.com_height, "model.step_time", self.step_time, self.gravity
        )

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the fields, e.g. for splitting keyword options."""
        return tuple(f.name for f in fields(cls))

    def size(self) -> int | None:
        """The batch size implied by array-valued fields (None if all are scalars).

        Raises:
            ConfigError: two array-valued fields disagree in length.
        """
        sizes = {
            name: np.size(getattr(self, name))
            for name in ("com_height", "step_time", "filter_time_constant", "step_width")
            if np.ndim(getattr(self, name)) == 1
        }
        distinct = set(sizes.values()) - {1}
        if len(distinct) > 1:
            raise ConfigError(
                "model", sizes, "array-valued fields must have one length, one value per walker"
            )
        return distinct.pop() if distinct else None

    def per_walker(self, name: str, n: int) -> NDArray[np.float64]:
        """Field ``name`` broadcast to ``(n,)``.

        Raises:
            ConfigError: the field holds a number of values other than 1 or ``n``.
        """
        value = np.asarray(getattr(self, name), dtype=float)
        if value.ndim == 1 and value.size not in (1, n):
            raise ConfigError(f"model.{name}", shown(value), f"needs 1 or n={n} values, one per walker")
        return np.broadcast_to(value.reshape(-1) if value.ndim else value, (n,))
