"""The touchdown bookkeeping: one implementation for the episode loop and for a robot's own loop.

At the touchdown that starts step n a walker batch

1. completes the record of step n−1 from what was measured at its start
   (x̃_0, x̃̇_0, the placement that began it, its stance side) and the
   velocity measured now (its x̃̇_f), and gives it to the policy
   (:meth:`~footplace.control.Policy.observe`), unless the record is lost, the
   walker is down, or step n−1 was the start of a robot that
   ``starts_standing`` (a walk out of double support is no gait step);
2. asks the policy for p^{n+1} (:meth:`~footplace.control.Policy.plan`) from
   the measured state and the target of step n+1; a walker whose placement is
   not finite is reported (the caller freezes it), never propagated;
3. keeps what step n's record will need.

Mid-step, :meth:`StepBookkeeping.replan` maps the fresher measurement back
to the step's start with the robot's own LIP model, [x̃_0, x̃̇_0] = Φ(−t)
[x̃(t), x̃̇(t)] (eqs. (1)-(2), T_c of the policy's model), so that every
controller re-plans unchanged. :func:`footplace.sim.run_episode` (the
simulators' loop) and :class:`footplace.sim.RobotLoop` (a robot's loop,
which owns time itself) both call this class.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplace.control import Policy, StepRecord, Touchdown
from footplace.errors import NonFinitePlacementError
from footplace.models import propagate

__all__ = ["Plan", "StepBookkeeping"]


@dataclass(frozen=True)
class Plan:
    """A placement the policy planned, per walker.

    Attributes:
        placement: p^{n+1} relative to the measured COM [m], ``(n, d)``; 0
            where a walker is down or its placement was not finite.
        bad: ``(n,)`` walkers (walking ones) whose placement was not finite: freeze them.
        clamped: ``(n,)`` walking walkers whose placement was scaled back to the reach.
        com_rel_stance, velocity: the state it was planned from, ``(n, d)``
            (zero where a walker is down: it plans from rest).
    """

    placement: NDArray[np.float64]
    bad: NDArray[np.bool_]
    clamped: NDArray[np.bool_]
    com_rel_stance: NDArray[np.float64]
    velocity: NDArray[np.float64]


def _plan(policy, touchdown):
    """(placement ``(n, d)``, walkers without a finite one ``(n,)``, walkers clamped ``(n,)``).

    A :class:`~footplace.errors.NonFinitePlacementError` is not an error of
    the run: its walkers are frozen by the caller, the others walk on.
    """
    try:
        placement = policy.plan(touchdown)
    except NonFinitePlacementError as exc:
        return np.asarray(exc.placement), np.asarray(exc.walkers, bool), np.asarray(exc.clamped, bool)
    return placement, np.zeros(policy.n, bool), policy.clamped


class StepBookkeeping:
    """The records, stance sides, lost records and re-plans of ``policy``'s walkers, touchdown by touchdown.

    Args:
        policy: the :class:`~footplace.control.Policy` (n walkers, d axes).
        starts_standing: step 0 begins from a double-support start, not a
            state of the gait: its record is kept from the policy.

    Call :meth:`start` once with the measured state at t = 0, then at every
    touchdown :meth:`touchdown` (and :meth:`replan` within a step), and
    :meth:`landed` when the step's foot is down (what began the next step).
    """

    def __init__(self, policy: Policy, *, starts_standing: bool = False) -> None:
        self.policy = policy
        self.starts_standing = bool(starts_standing)
        self.step = 0
        self._pending = None  # (x̃_0, x̃̇_0, side) of the step under way
        self._began = None  # p̃ that began the step under way
        self._previous = None  # the step under way's measured start, its p̃ and side, for its record

    def start(self, com_rel_stance: NDArray[np.float64]) -> None:
        """Step 0 begins: its p̃ is −x̃_0 (``com_rel_stance`` ``(n, d)``, measured, step frame)."""
        self.step = 0
        self._began = -np.asarray(com_rel_stance, dtype=float)
        self._previous = None

    def touchdown(
        self,
        com_rel_stance: NDArray[np.float64],
        velocity: NDArray[np.float64],
        target: NDArray[np.float64],
        *,
        stance_side: NDArray[np.int8] | None,
        active: NDArray[np.bool_],
        lost: NDArray[np.bool_] | None = None,
        final_velocity: NDArray[np.float64] | None = None,
        previous_target: NDArray[np.float64] | None = None,
    ) -> Plan:
        """The touchdown starting step n: observe step n−1's record, plan p^{n+1}.

        Args:
            com_rel_stance: measured x̃_0^n, COM − stance foot ``(n, d)`` [m] (step frame).
            velocity: measured x̃̇_0^n ``(n, d)`` [m/s].
            target: ẋ_d^{n+1} ``(n, d)`` [m/s].
            stance_side: s_n ``(n,)`` (None for d = 1).
            active: ``(n,)`` walkers still walking (the others plan from rest).
            lost: ``(n,)`` step n−1's record never reached the policy (None: none lost).
            final_velocity: x̃̇_f^{n−1} in step n−1's frame (default: ``velocity``;
                a turning walker measures it in the previous frame).
            previous_target: ẋ_d^n, the target step n−1 was planned for.
        """
        x0, v0 = np.array(com_rel_stance, dtype=float), np.array(velocity, dtype=float)
        if not active.all():  # a frozen walker's readings are meaningless: plan from rest
            x0[~active] = 0.0
            v0[~active] = 0.0
        if self._previous is not None:  # the record of step n − 1, completed just now
            valid = active.copy()
            if lost is not None:
                valid &= ~lost
            if self.step == 1 and self.starts_standing:
                valid[:] = False
            final = v0 if final_velocity is None else np.array(final_velocity, dtype=float)
            if final_velocity is not None and not active.all():
                final[~active] = 0.0
            px0, pv0, began, side = self._previous
            self.policy.observe(StepRecord(px0, pv0, final, began, previous_target, side), valid)
        plan = self._plan(x0, v0, target, stance_side, active)
        self._pending = (x0, v0, stance_side)
        return plan

    def replan(
        self,
        elapsed: float,
        com_rel_stance: NDArray[np.float64],
        velocity: NDArray[np.float64],
        target: NDArray[np.float64],
        *,
        stance_side: NDArray[np.int8] | None,
        active: NDArray[np.bool_],
    ) -> Plan:
        """Re-plan ``elapsed`` [s] after the touchdown from the measured state now (step frame)."""
        t_c = self.policy.t_c.reshape(self.policy.n, self.policy.axes)
        x0, v0 = propagate(com_rel_stance, velocity, -elapsed, t_c)  # Φ(−t): back to the step's start
        x0 = np.where(active[:, None], x0, 0.0)
        v0 = np.where(active[:, None], v0, 0.0)
        return self._plan(x0, v0, target, stance_side, active)

    def landed(self, began: NDArray[np.float64]) -> None:
        """Step n's foot is down: ``began`` ``(n, d)`` is the p̃ that begins step n+1, step frame [m].

        What the simulators' loop records: the robot's own record where its
        backend keeps one (the MuJoCo backend's ``placement_recorded``, the
        foot sent after every re-plan), else the placement planned at the
        touchdown. With re-planning on the LIP walker that is not where the
        foot went (the last re-plan is): measured, recording the last re-plan
        instead raises ``online``'s true error in Case 4 at 30 dB with the
        Kalman estimator, re-planned every 50 ms, from 0.010 to 0.14 m/s
        (``online_robust`` 0.011 to 0.14; ``lip_integral`` and capture point do
        not learn from it). Why the stale plan serves the regression better
        is not understood yet; the record is kept as it was.
        """
        x0, v0, side = self._pending
        self._previous = (x0, v0, self._began, side)
        self._began = np.array(began, dtype=float)
        self.step += 1

    def _plan(self, x0, v0, target, side, active) -> Plan:
        placement, frozen, clamped = _plan(self.policy, Touchdown(x0, v0, target, side))
        bad = active & (frozen | ~np.isfinite(placement).all(axis=-1))
        placement = np.where((active & ~bad)[:, None], placement, 0.0)
        return Plan(placement, bad, clamped & active, x0, v0)
