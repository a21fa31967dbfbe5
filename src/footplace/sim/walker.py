"""The batched sagittal LIP walker: the simulation backend.

N walkers advance together as arrays. Within a step each follows the true
LIP dynamics of its own COM height, integrated in closed form every ``dt``:
[x, ẋ]_{k+1} = Φ(dt) [x, ẋ]_k with Φ of eqs. (1)-(2) (exact, no
integration error). The foot is a point, the step time fixed and the
support exchange instantaneous.

What a policy sees comes through the sensor chain only. At the touchdown
ending step n the swing foot lands at the planned offset p from the robot's
*measured* COM (the leg places the foot in the frame where the COM estimate
lives), so a COM reading error shifts the real foothold and x̃_0 = −p̃
holds for the measurement, as the paper assumes for eq. (12).

A walker falls when its COM is farther than ``reach`` from its stance foot.
|x − p*| over a LIP arc is largest at one of its ends (x is convex where
positive, concave where negative), so checking at touchdowns and at pushes
is exact. A fallen walker, or one whose policy returned a non-finite
placement, is frozen where it is; every array stays finite.

Axis layout: per-step logs are ``(steps, n)``; the lateral axis can be added
as a trailing axis of the state without changing the loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footplace._validate import finite, positive, positive_int, whole_ratio
from footplace.control import Policy, StepRecord
from footplace.errors import ConfigError
from footplace.models import GRAVITY, propagate, relative_placement_for_velocity, time_constant
from footplace.sensing import POSITION, VELOCITY, SensorChain
from footplace.sensing.stages import empty_aligned

__all__ = ["SagittalWalker", "StepLog", "TickTrace", "Status"]


class Status:
    """Walker status codes in :attr:`StepLog.status`."""

    WALKING = 0
    FALLEN = 1
    NONFINITE_PLACEMENT = 2


@dataclass(frozen=True)
class TickTrace:
    """Per-tick trace, arrays ``(ticks + 1, n)`` starting at t = 0."""

    time: np.ndarray
    com_rel_stance: np.ndarray
    velocity: np.ndarray
    measured_com_rel_stance: np.ndarray
    measured_velocity: np.ndarray


@dataclass(frozen=True)
class StepLog:
    """Per-step record of a run; step arrays are ``(steps, n)``.

    Row n describes step n: its start state, its end velocity and target, the
    coefficients the policy held while planning during it, and the placement
    planned during it for step n+1.

    Attributes:
        time_end: end time of each step [s], ``(steps,)``.
        target_velocity: ẋ_d for the end of step n [m/s].
        com_rel_stance, velocity_initial, velocity_final: true state [m], [m/s].
        measured_com_rel_stance, measured_velocity_initial,
        measured_velocity_final: what the sensor chain reported [m], [m/s].
        placement: planned p^{n+1} relative to the measured COM [m].
        placement_realized: foothold minus true COM at that touchdown [m].
        placement_ideal: the placement that, from the true state with the
            true model, reaches ẋ_d^{n+1} exactly (eq. (9)) [m].
        alpha, beta: policy coefficients while planning, ``(steps, n, 3)``.
        status: :class:`Status` code after the step ends.
        record_lost: the record of step n never reached the policy.
        trace: optional :class:`TickTrace`.
    """

    time_end: np.ndarray
    target_velocity: np.ndarray
    com_rel_stance: np.ndarray
    velocity_initial: np.ndarray
    velocity_final: np.ndarray
    measured_com_rel_stance: np.ndarray
    measured_velocity_initial: np.ndarray
    measured_velocity_final: np.ndarray
    placement: np.ndarray
    placement_realized: np.ndarray
    placement_ideal: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    status: np.ndarray
    record_lost: np.ndarray
    trace: TickTrace | None = None

    @property
    def fallen(self):
        """``(n,)``: the walker ended the run fallen or frozen."""
        return self.status[-1] != Status.WALKING

    @property
    def fall_step(self):
        """``(n,)``: first step after which the walker was not walking, −1 if never."""
        down = self.status != Status.WALKING
        return np.where(down.any(axis=0), down.argmax(axis=0), -1)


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
        com_height=1.2,
        step_time=0.5,
        dt=0.001,
        *,
        n=1,
        sensor=None,
        reach=1.0,
        initial_com_rel_stance=0.0,
        initial_velocity=0.0,
        gravity=GRAVITY,
    ):
        self.n = positive_int("n", n)
        self.com_height = np.broadcast_to(positive("walker.com_height", com_height), (self.n,))
        self.step_time = float(positive("walker.step_time", step_time))
        self.dt = float(positive("walker.dt", dt))
        self.ticks_per_step = whole_ratio(self.step_time, self.dt)
        if self.ticks_per_step is None:
            raise ConfigError("walker.dt", dt, f"must divide walker.step_time={step_time}")
        self.reach = float(positive("walker.reach", reach))
        self.initial_com_rel_stance = np.broadcast_to(
            finite("walker.initial_com_rel_stance", initial_com_rel_stance), (self.n,)
        )
        self.initial_velocity = np.broadcast_to(
            finite("walker.initial_velocity", initial_velocity), (self.n,)
        )
        self.gravity = float(positive("gravity", gravity))
        self.sensor = sensor if sensor is not None else SensorChain([], self.dt)
        if abs(self.sensor.dt - self.dt) > 1e-12:
            raise ConfigError("sensor.dt", self.sensor.dt, f"must equal walker.dt={self.dt}")
        self.t_c = time_constant(self.com_height, self.gravity)
        tau = self.dt / self.t_c
        self._phi = (np.cosh(tau), self.t_c * np.sinh(tau), np.sinh(tau) / self.t_c)

    def run(self, policy: Policy, steps, target_velocity=0.5, *, trace=False, lost_records=None, pushes=None):
        """Walk ``steps`` steps under ``policy``.

        Args:
            policy: a :class:`Policy` of batch size ``n``.
            steps: number of steps.
            target_velocity: ẋ_d [m/s], broadcasting to ``(steps + 1, n)``:
                row n is the target for the end of step n (a scalar, a
                per-walker ``(n,)`` or a schedule ``(steps + 1, 1)``).
            trace: also record every tick (memory ``steps·T/dt·n·5`` floats).
            lost_records: boolean ``(steps, n)``; True drops step n's record
                before it reaches the policy.
            pushes: ``{tick: Δẋ (n,)}`` velocity impulses [m/s] applied at
                those ticks (tick 0 is the first of the run).

        Returns:
            :class:`StepLog`.
        """
        steps = positive_int("walker.steps", steps)
        if policy.n != self.n:
            raise ConfigError("policy.n", policy.n, f"must equal walker n={self.n}")
        n, m = self.n, self.ticks_per_step
        targets = np.broadcast_to(finite("walker.target_velocity", target_velocity), (steps + 1, n))
        lost = (
            np.zeros((steps, n), bool) if lost_records is None else np.broadcast_to(lost_records, (steps, n))
        )
        if pushes is None:
            pushes = {}
        else:
            pushes = {int(k): np.broadcast_to(finite("push", dv), (n,)) for k, dv in pushes.items()}

        log = {name: np.zeros((steps, n)) for name in _STEP_FIELDS}
        alpha_log, beta_log = np.zeros((steps, n, 3)), np.zeros((steps, n, 3))
        status_log = np.zeros((steps, n), np.int8)
        if trace:
            total = steps * m + 1
            tr = {name: np.zeros((total, n)) for name in ("x", "v", "mx", "mv")}

        # One (3, n) array holds the sensor input in rows 0-1 ([POSITION, VELOCITY])
        # and the LIP state [ẋ, x − p*] in rows 1-2: no copy between them per tick.
        rows = empty_aligned((3, n))
        signal, lip_state = rows[:2], rows[1:]  # views, (2, n) each
        position, v, x = rows[POSITION], rows[VELOCITY], rows[2]
        swapped = lip_state[::-1]  # [x − p*, ẋ], a view
        # Φ(dt) on [ẋ, x]: ẋ ← a ẋ + c x, x ← a x + b ẋ
        a = empty_aligned(n)  # cosh τ, on both rows
        a[:] = self._phi[0]
        cross = empty_aligned((2, n))  # [c; b]
        cross[0], cross[1] = self._phi[2], self._phi[1]
        cross_terms = empty_aligned((2, n))
        x[:] = self.initial_com_rel_stance
        v[:] = self.initial_velocity
        stance = empty_aligned(n)  # p*, world frame [m]
        stance[:] = 0.0
        np.add(stance, x, out=position)
        sensor = self.sensor
        sensor.reset(signal)
        status = np.zeros(n, np.int8)
        prev = None
        began = -(sensor.output[POSITION] - stance)  # p̃ = −x̃_0 for the first step
        tick = 0

        def record_trace(i):
            out = sensor.output
            tr["x"][i] = x
            tr["v"][i] = v
            tr["mx"][i] = out[POSITION] - stance
            tr["mv"][i] = out[VELOCITY]

        if trace:
            record_trace(0)
        for step in range(steps):
            active = status == Status.WALKING
            meas = sensor.output
            mx0 = meas[POSITION] - stance
            mv0 = meas[VELOCITY].copy()
            if not active.all():  # a frozen walker's readings are meaningless: plan from rest
                mx0[~active] = 0.0
                mv0[~active] = 0.0
            if prev is not None:  # the record of step − 1, completed just now
                valid = active & ~lost[step - 1]
                policy.observe(StepRecord(prev[0], prev[1], mv0, prev[2]), valid)
            alpha_log[step] = policy.alpha
            beta_log[step] = policy.beta
            placement = policy.plan(mx0, mv0, targets[step + 1])
            bad = active & ~np.isfinite(placement)
            placement = np.where(active & ~bad, placement, 0.0)
            log["com_rel_stance"][step] = x
            log["velocity_initial"][step] = v
            log["measured_com_rel_stance"][step] = mx0
            log["measured_velocity_initial"][step] = mv0
            if bad.any():  # a policy bug: freeze that walker, never propagate it
                status[bad] = Status.NONFINITE_PLACEMENT
                self._freeze(status, a, cross, v)

            for k in range(m):
                dv = pushes.get(tick)
                tick += 1
                if dv is not None:
                    v += np.where(status == Status.WALKING, dv, 0.0)
                    self._fall_check(status, self._leaves_reach(x, v, (m - k) * self.dt))
                    self._freeze(status, a, cross, v)
                np.multiply(cross, swapped, out=cross_terms)  # [c x; b ẋ]
                lip_state *= a
                lip_state += cross_terms
                np.add(stance, x, out=position)
                sensor.tick(signal)
                if trace:
                    record_trace(tick)

            # touchdown: the swing foot lands at p from the measured COM
            active = status == Status.WALKING
            meas = sensor.output
            x_world = stance + x
            new_stance = meas[POSITION] + placement
            realized = new_stance - x_world
            log["velocity_final"][step] = v
            log["measured_velocity_final"][step] = meas[VELOCITY]
            log["placement"][step] = placement
            log["placement_realized"][step] = realized
            log["placement_ideal"][step] = relative_placement_for_velocity(
                v, targets[step + 1], self.step_time, self.t_c
            )
            fell = active & ((np.abs(x) > self.reach) | (np.abs(realized) > self.reach))
            self._fall_check(status, fell)
            moving = status == Status.WALKING
            np.copyto(x, -realized, where=moving)
            np.copyto(stance, new_stance, where=moving)
            np.add(stance, x, out=position)
            status_log[step] = status
            prev = (mx0, mv0, began)
            began = placement
            self._freeze(status, a, cross, v)

        trace_out = None
        if trace:
            trace_out = TickTrace(
                time=np.arange(steps * m + 1) * self.dt,
                com_rel_stance=tr["x"],
                velocity=tr["v"],
                measured_com_rel_stance=tr["mx"],
                measured_velocity=tr["mv"],
            )
        return StepLog(
            time_end=(np.arange(steps) + 1) * self.step_time,
            target_velocity=np.array(targets[:-1]),
            alpha=alpha_log,
            beta=beta_log,
            status=status_log,
            record_lost=np.array(lost),
            trace=trace_out,
            **log,
        )

    def _leaves_reach(self, x, v, remaining):
        """Whether the arc from (x, ẋ) over ``remaining`` [s] ends beyond reach.

        |x| is largest at an end of a LIP arc, so this is exact for the rest of
        the step; a push so large that the arc overflows counts as a fall.
        """
        with np.errstate(over="ignore", invalid="ignore"):
            x_end, _ = propagate(x, v, remaining, self.t_c)
            return (np.abs(x) > self.reach) | ~(np.abs(x_end) <= self.reach)

    @staticmethod
    def _fall_check(status, fell):
        status[fell & (status == Status.WALKING)] = Status.FALLEN

    @staticmethod
    def _freeze(status, a, cross, v):
        """Stop the dynamics of every walker that is not walking (in place).

        Φ becomes [[1, 0], [0, 1]] for it (``a`` = 1, ``cross`` = 0) and ẋ = 0.
        """
        stopped = status != Status.WALKING
        if stopped.any():
            a[stopped] = 1.0
            cross[:, stopped] = 0.0
            v[stopped] = 0.0


_STEP_FIELDS = (
    "com_rel_stance",
    "velocity_initial",
    "velocity_final",
    "measured_com_rel_stance",
    "measured_velocity_initial",
    "measured_velocity_final",
    "placement",
    "placement_realized",
    "placement_ideal",
)
