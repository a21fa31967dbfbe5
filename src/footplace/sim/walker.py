"""The sagittal LIP walker of the first releases: :class:`LipWalker` on one axis, with its loop.

Kept as the short way to run a sagittal experiment: ``SagittalWalker(...).run(policy, steps)``
builds a one-axis :class:`~footplace.sim.LipWalker` and runs
:func:`~footplace.sim.run_episode` on it, adding the LIP oracle
(``placement_ideal``) to the log.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from footplace._validate import (
    finite,
    positive_int,
)
from footplace.control import Policy
from footplace.errors import ConfigError
from footplace.models import GRAVITY
from footplace.sensing import SensorChain
from footplace.sim.episode import StepLog, run_episode
from footplace.sim.lip import LipWalker

__all__ = ["SagittalWalker"]


class SagittalWalker:
    """A batch of ``n`` sagittal LIP walkers.

    Args:
        com_height: true COM height z [m], scalar or ``(n,)``.
        step_time: step duration T [s] (one for the batch).
        dt: integration tick [s]; must divide ``step_time``.
        n: walkers.
        sensor: the :class:`SensorChain` (default: exact sensing).
        reach: largest |COM − stance foot| before a fall [m].
        initial_com_rel_stance: x_0 − p* at t = 0 [m], scalar or ``(n,)``.
        initial_velocity: ẋ_0 at t = 0 [m/s], scalar or ``(n,)``.
        gravity: g [m/s²].
    """

    def __init__(
        self,
        com_height: ArrayLike = 1.2,
        step_time: float = 0.5,
        dt: float = 0.001,
        *,
        n: int = 1,
        sensor: SensorChain | None = None,
        reach: float = 1.0,
        initial_com_rel_stance: ArrayLike = 0.0,
        initial_velocity: ArrayLike = 0.0,
        gravity: float = GRAVITY,
    ) -> None:
        self._arguments = dict(
            com_height=com_height,
            step_time=step_time,
            dt=dt,
            n=n,
            reach=reach,
            initial_com_rel_stance=initial_com_rel_stance,
            initial_velocity=initial_velocity,
            gravity=gravity,
        )
        walker = self.backend()  # validates every argument (the LipWalker's own checks)
        self.n, self.com_height, self.t_c = walker.n, walker.com_height, walker.t_c
        self.step_time, self.dt, self.ticks_per_step = walker.step_time, walker.dt, walker.ticks_per_step
        self.reach, self.gravity = walker.reach, walker.gravity
        self.initial_com_rel_stance = walker.initial_com_rel_stance[:, 0]
        self.initial_velocity = walker.initial_velocity[:, 0]
        self.sensor = sensor if sensor is not None else SensorChain([], self.dt)
        if abs(self.sensor.dt - self.dt) > 1e-12:
            raise ConfigError("sensor.dt", self.sensor.dt, f"must equal walker.dt={self.dt}")

    def backend(self, pushes: dict[int, ArrayLike] | None = None) -> LipWalker:
        """The one-axis :class:`LipWalker` this walker runs (with ``pushes``)."""
        return LipWalker(pushes=pushes, **self._arguments)

    def run(
        self,
        policy: Policy,
        steps: int,
        target_velocity: ArrayLike = 0.5,
        *,
        trace: bool = False,
        lost_records: ArrayLike | None = None,
        pushes: dict[int, ArrayLike] | None = None,
    ) -> StepLog:
        """Walk ``steps`` steps under ``policy``.

        Args:
            policy: a :class:`Policy` of batch size ``n`` on one axis.
            steps: number of steps.
            target_velocity: ẋ_d [m/s], broadcasting to ``(steps + 1, n)``:
                row n is the target for the end of step n (a scalar, a
                per-walker ``(n,)`` or a schedule ``(steps + 1, 1)``).
            trace: also record every tick (memory ``steps·T/dt·n·4`` floats).
            lost_records: boolean ``(steps, n)``; True drops step n's record
                before it reaches the policy.
            pushes: ``{tick: Δẋ (n,)}`` velocity impulses [m/s] applied at
                those ticks (tick 0 is the first of the run).

        Returns:
            :class:`StepLog` with ``(steps, n, 1)`` arrays and ``placement_ideal``.
        """
        steps = positive_int("walker.steps", steps)
        if pushes is not None:
            if not isinstance(pushes, dict):
                raise ConfigError("pushes", type(pushes).__name__, "must be a dict {tick: velocity change}")
            checked: dict[int, ArrayLike] = {}
            for tick, dv in pushes.items():
                if isinstance(tick, (bool, np.bool_)) or not isinstance(tick, (int, np.integer)) or tick < 0:
                    raise ConfigError("pushes", tick, "keys must be ticks, integers >= 0")
                try:
                    checked[int(tick)] = np.broadcast_to(finite(f"pushes[{tick}]", dv), (self.n,))[:, None]
                except ValueError:
                    raise ConfigError(
                        f"pushes[{tick}]", np.shape(dv), f"must be a number or ({self.n},)"
                    ) from None
            pushes = checked
        backend = self.backend(pushes)
        log = run_episode(
            backend, policy, self.sensor, steps, target_velocity, lost_records=lost_records, trace=trace
        )
        targets = np.broadcast_to(np.asarray(target_velocity, dtype=float), (steps + 1, self.n))
        return log.with_ideal(backend.ideal_placement(log.velocity_final, targets[1:, :, None]))
