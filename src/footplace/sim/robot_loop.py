"""A robot's own control loop: footplace's touchdown protocol, step-synchronous, the robot owning time.

On a robot nothing calls ``advance(ticks)``: the robot samples its sensors
at its own rate and knows itself when a foot touches down.
:class:`RobotLoop` wraps what footplace does around a policy on a
simulator, for that loop:

* the robot-side estimator: a :class:`~footplace.sensing.SensorChain` of the
  robot's own stages (its low-pass filter, ``lag_compensated`` or a
  ``kalman`` estimator; :meth:`RobotLoop.for_robot` builds it as a scenario
  would), fed sample by sample with :meth:`RobotLoop.sample`;
* the touchdown bookkeeping of the episode loop (:class:`~footplace.sim.touchdown.StepBookkeeping`,
  the same code): the records, the stance side, lost records, re-planning.

A robot calls it like this, once per sample and once per touchdown::

    loop = RobotLoop.for_robot(policy, dt=0.002, estimator="kalman", lowpass_time_constant=0.0062)
    p = loop.start(com_position, com_velocity, stance_foot, stance_side, target)  # at t = 0: p¹
    while walking:
        loop.sample(com_position, com_velocity)                         # every sensor sample
        if touched_down:                                                 # the swing foot is down
            p = loop.touchdown(stance_foot, stance_side, target)         # p, relative to the COM estimate
        elif time_to_replan:
            p = loop.replan(time_since_touchdown)

Arrays are ``(n, d)`` per robot and axis (n = 1 for one robot), world axes
(no turning), as the policy's. ``examples/robot_loop.py`` drives a MuJoCo
biped through it, reading only what the robot's sensors give, and
reproduces :func:`~footplace.sim.run_episode`'s placements (tested).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace.control import Policy
from footplace.errors import ConfigError
from footplace.sensing import SensorChain
from footplace.sensing.chain import position_rows, velocity_rows
from footplace.sim.touchdown import Plan, StepBookkeeping

__all__ = ["RobotLoop"]


class RobotLoop:
    """``policy`` on a robot: its estimator fed sample by sample, the touchdown protocol, step by step.

    Args:
        policy: the :class:`~footplace.control.Policy` (n robots, d axes).
        estimator: the robot-side :class:`~footplace.sensing.SensorChain` on the
            ``(2 d, n)`` signal [COM position per axis; COM velocity per axis].
        starts_standing: the robot starts from double support: step 0's record
            is no gait step and is kept from the policy.

    Attributes:
        policy, estimator: as given.
        last: the last :class:`~footplace.sim.touchdown.Plan` (placement, walkers with no finite one, clamps).
    """

    def __init__(self, policy: Policy, estimator: SensorChain, *, starts_standing: bool = False) -> None:
        if not isinstance(policy, Policy):
            raise ConfigError("policy", type(policy).__name__, "must be a footplace.control.Policy")
        if not isinstance(estimator, SensorChain):
            raise ConfigError(
                "estimator", type(estimator).__name__, "must be a footplace.sensing.SensorChain"
            )
        self.policy, self.estimator = policy, estimator
        self.n, self.axes = policy.n, policy.axes
        self._books = StepBookkeeping(policy, starts_standing=starts_standing)
        self._stance = None
        self._side = None
        self._targets: dict[int, NDArray[np.float64]] = {}  # ẋ_d for the end of step k, by k
        self.last: Plan | None = None

    @classmethod
    def for_robot(
        cls,
        policy: Policy,
        *,
        dt: float,
        estimator: str = "lowpass",
        lowpass_time_constant: ArrayLike = 0.0,
        acceleration_std: float = 0.1,
        starts_standing: bool = False,
    ) -> RobotLoop:
        """A loop whose estimator is the robot's own: its filter, then ``estimator`` (no simulated noise).

        Args:
            dt: the robot's sample period [s].
            estimator: ``"lowpass"`` (the filter alone), ``"lag_compensated"`` or
                ``"kalman"`` (:mod:`footplace.sensing.estimators`; the model T_c is the policy's).
            lowpass_time_constant: the robot's filter τ [s].
            acceleration_std: σ_a of the Kalman filter [m/s²].
        """
        n, d = policy.n, policy.axes
        chain = SensorChain.from_parameters(
            n,
            dt,
            seeds=np.zeros(n, np.int64),
            axes=d,
            lowpass_time_constant=lowpass_time_constant,
            estimator=estimator,
            model_time_constant=policy.t_c.reshape(n, d)[:, 0],
            acceleration_std=acceleration_std,
        )
        return cls(policy, chain, starts_standing=starts_standing)

    # ------------------------------------------------------------------ the robot's calls
    def _signal(self, com_position, com_velocity):
        d = self.axes
        position = np.broadcast_to(np.asarray(com_position, dtype=float), (self.n, d))
        velocity = np.broadcast_to(np.asarray(com_velocity, dtype=float), (self.n, d))
        if not (np.isfinite(position).all() and np.isfinite(velocity).all()):
            raise ConfigError("sample", [position.tolist(), velocity.tolist()], "must be finite")
        return np.concatenate([position.T, velocity.T])  # (2 d, n)

    def start(
        self, com_position, com_velocity, stance_foot, stance_side=None, target_velocity=0.0, step_target=0.0
    ) -> NDArray[np.float64]:
        """The robot stands at t = 0: settle the estimator at this reading; step 0 begins.

        Args:
            com_position, com_velocity: the first reading, world ``(n, d)`` [m], [m/s].
            stance_foot: the stance foot, world ``(n, d)`` [m].
            stance_side: +1 left, −1 right ``(n,)`` (needed on two axes).
            target_velocity: ẋ_d for the end of step 1 ``(n, d)`` [m/s].
            step_target: ẋ_d for the end of step 0 (its record's target).

        Returns:
            the first placement (p¹, for the foot that ends step 0), ``(n, d)`` [m].
        """
        self.estimator.reset(self._signal(com_position, com_velocity))
        self._stance = self._per_robot(stance_foot)
        self._targets = {0: self._per_robot(step_target)}
        if hasattr(self.estimator, "touchdown"):
            self.estimator.touchdown(self._stance)
        self._books.start(self.measured()[0])
        return self._touchdown(stance_side, target_velocity, None, None)

    def _per_robot(self, value):
        return np.array(np.broadcast_to(np.asarray(value, dtype=float), (self.n, self.axes)))

    def sample(self, com_position, com_velocity) -> None:
        """One sensor sample: the raw COM position (world) and velocity, ``(n, d)`` [m], [m/s]."""
        self.estimator.tick(self._signal(com_position, com_velocity))

    def measured(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The estimate now: COM − stance foot and velocity, ``(n, d)`` each [m], [m/s]."""
        out = self.estimator.output
        d = self.axes
        return out[position_rows(d)].T - self._stance, out[velocity_rows(d)].T.copy()

    def touchdown(
        self,
        stance_foot,
        stance_side=None,
        target_velocity=0.0,
        *,
        walking=None,
        lost=None,
        placement_recorded=None,
    ) -> NDArray[np.float64]:
        """A foot touched down, step n begins: step n−1's record goes to the policy; the next foothold.

        Args:
            stance_foot: the new stance foot, world ``(n, d)`` [m] (leg kinematics).
            stance_side: +1 left, −1 right, ``(n,)`` (needed on two axes).
            target_velocity: ẋ_d for the end of step n+1 ``(n, d)`` [m/s]
                (on the lateral axis: that step's end-of-step target,
                :func:`footplace.models.lateral_target_velocity`).
            walking: ``(n,)`` robots still walking (default all).
            lost: ``(n,)`` the step just done is not to be learned from.
            placement_recorded: the p̃ that began step n, if the robot measured
                it (default: the placement planned at the last touchdown, as the
                episode loop records it; see :meth:`StepBookkeeping.landed`).

        Returns:
            the placement p^{n+1} relative to the COM estimate, ``(n, d)`` [m];
            the foot goes to (COM estimate at the step's end) + p.
        """
        began = self._planned if placement_recorded is None else self._per_robot(placement_recorded)
        self._books.landed(began)
        self._stance = self._per_robot(stance_foot)
        if hasattr(self.estimator, "touchdown"):
            self.estimator.touchdown(self._stance)
        return self._touchdown(stance_side, target_velocity, walking, lost)

    def _touchdown(self, stance_side, target_velocity, walking, lost):
        n, step = self.n, self._books.step
        self._side = None if stance_side is None else np.array(np.broadcast_to(stance_side, (n,)), np.int8)
        x0, v0 = self.measured()
        active = np.ones(n, bool) if walking is None else np.asarray(walking, bool)
        self._targets[step + 1] = self._per_robot(target_velocity)
        self.last = self._books.touchdown(
            x0,
            v0,
            self._targets[step + 1],
            stance_side=self._side,
            active=active,
            lost=None if lost is None else np.asarray(lost, bool),
            previous_target=self._targets.pop(step - 1, None),
        )
        self._planned = self.last.placement  # the record's p̃ (StepBookkeeping.landed): the touchdown's plan
        return self.last.placement

    def replan(self, elapsed: float, *, walking=None) -> NDArray[np.float64]:
        """A fresher foothold ``elapsed`` [s] after the touchdown, from the estimate now (mapped by Φ(−t))."""
        x, v = self.measured()
        active = np.ones(self.n, bool) if walking is None else np.asarray(walking, bool)
        target = self._targets[self._books.step + 1]
        plan = self._books.replan(float(elapsed), x, v, target, stance_side=self._side, active=active)
        fine = active & ~plan.bad
        self.last = Plan(
            np.where(fine[:, None], plan.placement, self.last.placement),
            plan.bad,
            plan.clamped,
            self.last.com_rel_stance,
            self.last.velocity,
        )
        return self.last.placement
