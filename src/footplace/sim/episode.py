"""The episode loop: the one home of the touchdown protocol, for every backend.

At the touchdown that starts step n the loop

1. reads the robot's measurement (``sensor.output``) and the stance foot,
   expressed in the step's frame (heading ψ_n, if the walker turns);
2. gives the policy the record of step n−1 (unless lost, or the walker is
   down, or it is the first step of a backend that ``starts_standing``: a
   start from double support is not a step of the gait) with
   :meth:`~footplace.control.Policy.observe`;
3. asks the policy for the placement p^{n+1} (:meth:`~footplace.control.Policy.plan`);
   a walker whose placement is not finite (a
   :class:`~footplace.errors.NonFinitePlacementError`, or a NaN from a policy
   that overrides ``plan``) is frozen (status ``NONFINITE_PLACEMENT``), at
   touchdown or at a re-plan, never propagated;
4. advances the backend through the step, optionally re-planning from
   fresher measurements every ``replan_period`` until ``replan_lead`` before
   touchdown, and lands the foot;
5. logs the true and measured state, the placement and the coefficients.

Re-planning (off by default: the paper plans once, at touchdown, and
Table I keeps that). A policy's input is the state at the start of the step.
Mid-step, at time t after the touchdown, the loop maps the measured state
back to the start of the step with the robot's own LIP model,
[x̃_0, x̃̇_0] = Φ(−t) [x̃(t), x̃̇(t)] (eqs. (1)-(2), T_c of the policy's model),
so that every controller re-plans unchanged; for a LIP-model controller this
is its prediction over the remaining T − t, which shortens the horizon that
multiplies a measurement error (Φ(T − t) instead of Φ(T)).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, fields
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import (
    ResourceLimits,
    check_run_size,
    finite,
    finite_number,
    non_negative_number,
    positive_int,
    shown,
)
from footplace.control import Policy
from footplace.errors import ConfigError, FootplaceError
from footplace.sensing.chain import SensorChain, position_rows, velocity_rows
from footplace.sim.backend import Backend, Status
from footplace.sim.touchdown import StepBookkeeping

if TYPE_CHECKING:
    import pandas

__all__ = ["StepLog", "TickTrace", "run_episode"]


@dataclass(frozen=True)
class TickTrace:
    """Per-tick trace, arrays ``(ticks + 1, n, d)`` starting at t = 0 (``time`` is ``(ticks + 1,)``)."""

    time: NDArray[np.float64]
    com_rel_stance: NDArray[np.float64]
    velocity: NDArray[np.float64]
    measured_com_rel_stance: NDArray[np.float64]
    measured_velocity: NDArray[np.float64]


@dataclass(frozen=True)
class StepLog:
    """Per-step record of a run; step arrays are ``(steps, n, d)`` (d axes).

    Row n describes step n: its start state, its end velocity and target, the
    coefficients the policy held while planning during it, and the placement
    planned during it for step n+1. Horizontal quantities are in the step's
    frame (world axes unless the walker turns), not mirrored.

    Attributes:
        time_end: end time of each step [s], ``(steps,)``.
        target_velocity: ẋ_d for the end of step n [m/s].
        com_rel_stance, velocity_initial, velocity_final: true state [m], [m/s].
        measured_com_rel_stance, measured_velocity_initial,
        measured_velocity_final: what the sensor chain reported [m], [m/s].
        placement: planned p^{n+1} relative to the measured COM [m].
        placement_realized: foothold minus true COM at that touchdown [m].
        stance_foot: the stance foot during step n, world [m].
        stance_side: +1 left, −1 right, ``(steps, n)``.
        heading: ψ_n of the step frame [rad], ``(steps,)``.
        alpha, beta: policy coefficients while planning, ``(steps, n, d, 3)``
            (in the policy's mirrored frame).
        status: :class:`~footplace.sim.Status` code after the step ends, ``(steps, n)``.
        record_lost: the record of step n never reached the policy, ``(steps, n)``.
        placement_ideal: an oracle placement (see
            :func:`footplace.experiments.ideal_placement`), or None.
        trace: optional :class:`TickTrace`.
        placement_clamped: the placement planned during step n was longer than
            the robot's reach (``RobotKnowledge.max_placement``) and scaled
            back to it, ``(steps, n)`` (any re-plan of the step counts); None
            for a policy that does not report it.
        push_times: when the run's pushes began, ``(n, k)`` [s], sorted,
            inf-padded; None where the caller did not record them (the
            backend owns its pushes: the experiment runner adds them).
        step_width: the commanded step width per walker ``(n,)`` [m] (3D;
            the experiment runner adds it, so that
            :func:`~footplace.experiments.evaluate` finds it); None if not recorded.
    """

    time_end: NDArray[np.float64]
    target_velocity: NDArray[np.float64]
    com_rel_stance: NDArray[np.float64]
    velocity_initial: NDArray[np.float64]
    velocity_final: NDArray[np.float64]
    measured_com_rel_stance: NDArray[np.float64]
    measured_velocity_initial: NDArray[np.float64]
    measured_velocity_final: NDArray[np.float64]
    placement: NDArray[np.float64]
    placement_realized: NDArray[np.float64]
    stance_foot: NDArray[np.float64]
    stance_side: NDArray[np.int8]
    heading: NDArray[np.float64]
    alpha: NDArray[np.float64]
    beta: NDArray[np.float64]
    status: NDArray[np.int8]
    record_lost: NDArray[np.bool_]
    placement_ideal: NDArray[np.float64] | None = None
    trace: TickTrace | None = None
    placement_clamped: NDArray[np.bool_] | None = None
    push_times: NDArray[np.float64] | None = None
    step_width: NDArray[np.float64] | None = None

    @property
    def axes(self) -> int:
        """d, horizontal axes of the run."""
        return self.velocity_final.shape[-1]

    @property
    def fallen(self) -> NDArray[np.bool_]:
        """``(n,)``: the walker ended the run fallen or frozen."""
        return self.status[-1] != Status.WALKING

    @property
    def fall_step(self) -> NDArray[np.int64]:
        """``(n,)``: first step after which the walker was not walking, −1 if never."""
        down = self.status != Status.WALKING
        return np.where(down.any(axis=0), down.argmax(axis=0), -1)

    def axis(self, a: int) -> StepLog:
        """The view of axis ``a`` (0 sagittal, 1 lateral): per-axis arrays become ``(steps, n)``.

        ``alpha``/``beta`` become ``(steps, n, 3)`` and a trace's arrays
        ``(ticks + 1, n)``: the layout of the first releases, for code that
        studies one axis.
        """
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in (*_STEP_FIELDS, "target_velocity", "placement_ideal"):
            if values[name] is not None:
                values[name] = values[name][..., a]
        values["alpha"], values["beta"] = self.alpha[:, :, a], self.beta[:, :, a]
        if self.trace is not None:
            t = self.trace
            values["trace"] = TickTrace(
                t.time,
                t.com_rel_stance[..., a],
                t.velocity[..., a],
                t.measured_com_rel_stance[..., a],
                t.measured_velocity[..., a],
            )
        return StepLog(**values)

    def to_pandas(self) -> pandas.DataFrame:
        """The log as a long (tidy) pandas DataFrame: one row per step × walker × axis.

        Columns: ``step`` (0-based), ``walker``, ``axis`` (``"x"`` sagittal,
        ``"y"`` lateral), ``time`` (end of the step [s]), every per-axis field
        (``velocity_final``, ``measured_velocity_final``, ``target_velocity``,
        ``placement``, …, ``placement_ideal`` when set), ``alpha_1`` ..
        ``alpha_3`` and ``beta_1`` .. ``beta_3`` of that axis, the per-walker
        ``stance_side``, ``status``, ``record_lost`` and ``fallen`` (repeated on
        both axes) and the step's ``heading`` [rad]. The tick trace is left out.

        Raises:
            FootplaceError: pandas is not installed (``pip install 'footplace[benchmark]'``).
        """
        pd = require_pandas("StepLog.to_pandas")
        flat = self.velocity_final.ndim == 2  # a one-axis view (``log.axis(a)``): (steps, n)
        steps, n = self.velocity_final.shape[:2]
        d = 1 if flat else self.velocity_final.shape[2]

        def per_axis(values):  # (steps, n[, d]) → (steps·n·d,)
            values = np.asarray(values)
            return (values[..., None] if flat else values).reshape(-1)

        def per_walker(values):  # (steps, n) → (steps·n·d,)
            return np.repeat(np.asarray(values).reshape(-1), d)

        index = np.indices((steps, n, d)).reshape(3, -1)  # (3, steps·n·d)
        columns = {
            "step": index[0],
            "walker": index[1],
            "axis": np.array(["x", "y"][:d] if not flat else ["x"])[index[2]],
            "time": self.time_end[index[0]],
        }
        for name in ("target_velocity", *_STEP_FIELDS, "placement_ideal"):
            if getattr(self, name) is not None:
                columns[name] = per_axis(getattr(self, name))
        for name in ("alpha", "beta"):
            values = getattr(self, name)  # (steps, n[, d], 3)
            for j in range(3):
                columns[f"{name}_{j + 1}"] = per_axis(values[..., j])
        columns["stance_side"] = per_walker(self.stance_side)
        columns["status"] = per_walker(self.status)
        columns["record_lost"] = per_walker(self.record_lost)
        columns["fallen"] = per_walker(np.broadcast_to(self.status != Status.WALKING, (steps, n)))
        columns["heading"] = self.heading[index[0]]
        return pd.DataFrame(columns)

    def with_ideal(self, placement_ideal: NDArray[np.float64] | None) -> StepLog:
        """A copy with :attr:`placement_ideal` set."""
        return dataclasses.replace(self, placement_ideal=placement_ideal)


_STEP_FIELDS = (
    "com_rel_stance",
    "velocity_initial",
    "velocity_final",
    "measured_com_rel_stance",
    "measured_velocity_initial",
    "measured_velocity_final",
    "placement",
    "placement_realized",
    "stance_foot",
)


def require_pandas(what: str) -> ModuleType:
    """The pandas module, or a :class:`~footplace.errors.FootplaceError` naming the extra that installs it."""
    try:
        import pandas
    except ImportError:
        raise FootplaceError(
            f"{what} needs pandas, which is not installed: pip install 'footplace[benchmark]' "
            "(or pip install pandas)"
        ) from None
    return pandas


def _rotation(heading):
    """R(ψ) ``(2, 2)``: step-frame vectors to world (world = R · step)."""
    c, s = np.cos(heading), np.sin(heading)
    return np.array([[c, -s], [s, c]])


def _times(values, matrix):
    """Row vectors ``(..., 2)`` times a ``(2, 2)`` matrix, ``values @ matrix``, written out per element.

    A walker's numbers must not depend on its batch-mates: ``@`` hands an
    ``(n, 2)`` product to BLAS, whose summation differs with n (3D turning
    runs differed by 4e-14 between batch sizes); two products and a sum per
    element do not.
    """
    x, y = values[..., 0:1], values[..., 1:2]
    return np.concatenate([x * matrix[0, 0] + y * matrix[1, 0], x * matrix[0, 1] + y * matrix[1, 1]], axis=-1)


def _to_step(values, rotation):
    """World row vectors ``(n, 2)`` in the step frame of ``rotation`` (None: the world frame itself)."""
    return values if rotation is None else _times(values, rotation)


def _to_world(values, rotation):
    """Step-frame row vectors in world axes (the inverse of :func:`_to_step`)."""
    return values if rotation is None else _times(values, rotation.T)


def run_episode(
    backend: Backend,
    policy: Policy,
    sensor: SensorChain,
    steps: int,
    target_velocity: ArrayLike,
    *,
    lost_records: ArrayLike | None = None,
    yaw_rate: float = 0.0,
    replan_period: float = 0.0,
    replan_lead: float = 0.0,
    trace: bool = False,
    limits: ResourceLimits | None = None,
) -> StepLog:
    """Walk ``steps`` steps of ``backend`` under ``policy``, sensing through ``sensor``.

    Args:
        backend: the simulator (:class:`~footplace.sim.Backend`), n walkers, d axes.
        policy: a :class:`~footplace.control.Policy` for the same n and d.
        sensor: the :class:`~footplace.sensing.SensorChain` on the ``(2 d, n)`` signal.
        steps: number of steps.
        target_velocity: ẋ_d [m/s] in the step frame, broadcasting to
            ``(steps + 1, n, d)``: row n is the target for the end of step n (a
            scalar, per walker, or a schedule).
        lost_records: boolean ``(steps, n)``; True drops step n's record
            before it reaches the policy.
        yaw_rate: ω, the commanded turning rate [rad/s]: the step frame turns
            by ω T at every touchdown (needs d = 2).
        replan_period: re-plan every this many seconds within a step [s]
            (0: plan once, at touchdown).
        replan_lead: stop re-planning this long before touchdown [s].
        trace: also record every tick (memory ``steps·T/dt·n·d·4`` floats).
        limits: bounds on ticks and memory, checked before anything is
            allocated (:class:`~footplace._validate.ResourceLimits`; default:
            the policy's ``limits``, else 10^7 ticks, 2 GiB).

    Returns:
        :class:`StepLog`.

    Raises:
        ConfigError: a setting does not fit the backend or the policy, or the
            run would exceed ``limits``.
    """
    for name, value, kind in (
        ("backend", backend, Backend),
        ("policy", policy, Policy),
        ("sensor", sensor, SensorChain),
    ):
        if not isinstance(value, kind):
            raise ConfigError(name, type(value).__name__, f"must be a {kind.__name__}")
    if limits is not None and not isinstance(limits, ResourceLimits):
        raise ConfigError("limits", shown(limits), "must be a ResourceLimits (or None)")
    steps = positive_int("walker.steps", steps)
    n, d = backend.n, backend.axes
    check_run_size(
        limits if limits is not None else policy.limits,
        walkers=n,
        axes=d,
        steps=steps,
        ticks_per_step=backend.ticks_per_step,
        trace=bool(trace),
        values={"walker.steps": steps, "walker.dt": backend.dt, "n": n},
    )
    if policy.n != n:
        raise ConfigError("policy.n", policy.n, f"must equal walker n={n}")
    if policy.axes != d:
        raise ConfigError("policy.axes", policy.axes, f"must equal the walker's axes d={d}")
    targets = _targets(target_velocity, steps, n, d)
    lost = _lost_records(lost_records, steps, n)
    yaw_rate = finite_number("walker.yaw_rate", yaw_rate)
    if yaw_rate and d < 2:
        raise ConfigError("walker.yaw_rate", yaw_rate, "needs a walker on two axes (walker.axes = 2)")
    replan_ticks = _replan_ticks(backend, replan_period, replan_lead)

    log = {name: np.zeros((steps, n, d)) for name in _STEP_FIELDS}
    side_log = np.zeros((steps, n), np.int8)
    alpha_log, beta_log = np.zeros((steps, n, d, 3)), np.zeros((steps, n, d, 3))
    status_log = np.zeros((steps, n), np.int8)
    clamp_log = np.zeros((steps, n), bool)
    heading = yaw_rate * backend.step_time * np.arange(steps) if yaw_rate else np.zeros(steps)
    recorder = _TraceRecorder(backend, sensor, steps) if trace else None

    backend.reset(sensor)
    standing = bool(getattr(backend, "starts_standing", False))  # step 0 is a start, not a gait step
    if hasattr(sensor, "touchdown"):
        sensor.touchdown(backend.stance_foot())  # the robot's estimator learns its stance foot
    pos_rows, vel_rows = position_rows(d), velocity_rows(d)
    turn = yaw_rate != 0.0

    def measured(stance, rot):
        """Measured COM relative to stance and velocity ``(n, d)``, in the step frame of ``rot``."""
        out = sensor.output
        return _to_step(out[pos_rows].T - stance, rot), _to_step(out[vel_rows].T.copy(), rot)

    turn_step = _rotation(yaw_rate * backend.step_time) if turn else None  # ω T, one touchdown

    stance = backend.stance_foot()
    if recorder is not None:
        recorder.record(0, stance)
    books = StepBookkeeping(policy, starts_standing=standing)
    rot = _rotation(heading[0]) if turn else None  # world = R · step, per step; None: no turning
    books.start(measured(stance, rot)[0])
    for step in range(steps):
        prev_rot, rot = rot, (_rotation(heading[step]) if turn else None)
        active = backend.status == Status.WALKING
        stance = backend.stance_foot()
        side = backend.stance_side.copy() if d > 1 else None
        mx0, mv0 = measured(stance, rot)
        plan_target = targets[step + 1]
        if turn:  # the target of step n+1 lives in its own frame, turned by ω T
            plan_target = _times(plan_target, turn_step.T)
        plan = books.touchdown(
            mx0,
            mv0,
            plan_target,
            stance_side=side,
            active=active,
            lost=lost[step - 1] if step else None,
            final_velocity=measured(stance, prev_rot)[1] if turn and step else None,
            previous_target=targets[step - 1] if step else None,
        )
        alpha_log[step] = policy.alpha  # the coefficients planned with (after the record)
        beta_log[step] = policy.beta
        placement, bad = plan.placement, plan.bad
        clamp_log[step] = plan.clamped
        truth = backend.state()
        x0, v0 = plan.com_rel_stance, plan.velocity  # as the policy saw them (from rest if down)
        log["com_rel_stance"][step] = _to_step(truth.com_rel_stance, rot)
        log["velocity_initial"][step] = _to_step(truth.velocity, rot)
        log["measured_com_rel_stance"][step] = x0
        log["measured_velocity_initial"][step] = v0
        log["stance_foot"][step] = stance
        side_log[step] = side if side is not None else 1
        if bad.any():  # a policy bug: freeze that walker, never propagate it
            backend.status[bad] = Status.NONFINITE_PLACEMENT
            backend.freeze(bad)

        on_tick = None if recorder is None else recorder.on_tick(stance)
        world = _to_world(placement, rot)
        if replan_ticks:
            world = _advance_replanning(
                backend,
                books,
                sensor,
                replan_ticks,
                world,
                plan_target,
                side,
                functools.partial(measured, stance, rot),
                rot,
                on_tick,
                clamp_log[step],
            )
        realized = backend.touchdown(world, sensor, on_tick)
        if hasattr(sensor, "touchdown"):
            sensor.touchdown(backend.stance_foot())
        out = sensor.output
        log["velocity_final"][step] = _to_step(backend.velocity_end, rot)
        log["measured_velocity_final"][step] = _to_step(out[vel_rows].T, rot)
        log["placement"][step] = placement
        log["placement_realized"][step] = _to_step(realized, rot)
        status_log[step] = backend.status
        # the p̃ that begins the next step: the placement planned at this touchdown (StepBookkeeping.landed),
        # or the backend's own record
        recorded = getattr(backend, "placement_recorded", None)
        books.landed(placement if recorded is None else np.array(_to_step(recorded, rot)))
    return StepLog(
        time_end=(np.arange(steps) + 1) * backend.step_time,
        target_velocity=np.array(targets[:-1]),
        stance_side=side_log,
        heading=heading,
        alpha=alpha_log,
        beta=beta_log,
        status=status_log,
        record_lost=np.array(lost),
        trace=None if recorder is None else recorder.result(),
        placement_clamped=clamp_log,
        **log,
    )


def _lost_records(lost_records, steps, n):
    """The lost-record mask as a bool ``(steps, n)`` array (booleans or 0/1 only)."""
    if lost_records is None:
        return np.zeros((steps, n), bool)
    raw = np.asarray(lost_records)
    if raw.dtype.kind not in "biu" or (raw.dtype.kind != "b" and not np.isin(raw, (0, 1)).all()):
        shown = raw.tolist() if raw.size <= 10 else f"array of {raw.dtype} {raw.shape}"
        raise ConfigError("lost_records", shown, "must be booleans, shape (steps, n)")
    try:
        return np.broadcast_to(raw.astype(bool), (steps, n))
    except ValueError:
        raise ConfigError(
            "lost_records", raw.shape, f"must broadcast to (steps, n) = ({steps}, {n})"
        ) from None


def _targets(target_velocity, steps, n, d):
    """The target schedule as ``(steps + 1, n, d)``.

    For d = 1 an ``(n,)`` or ``(steps + 1, n)`` schedule gains the axis.
    """
    arr = finite("walker.target_velocity", target_velocity)
    if d == 1 and arr.ndim in (1, 2):
        arr = arr[..., None]
    try:
        return np.broadcast_to(arr, (steps + 1, n, d))
    except ValueError:
        raise ConfigError(
            "walker.target_velocity",
            arr.shape,
            f"must broadcast to (steps + 1, n, d) = ({steps + 1}, {n}, {d})",
        ) from None


def _replan_ticks(backend, period, lead):
    """Tick counts of the re-planning chunks of a step (empty: no re-planning)."""
    period = non_negative_number("episode.replan_period", period)
    lead = non_negative_number("episode.replan_lead", lead)
    if period == 0.0:
        return []
    m, dt = backend.ticks_per_step, backend.dt
    every = max(1, int(round(period / dt)))
    last = m - int(round(lead / dt))
    if last <= 0:
        raise ConfigError(
            "episode.replan_lead", lead, f"must be shorter than the step ({backend.step_time} s)"
        )
    marks = list(range(every, last + 1, every))
    return [b - a for a, b in zip([0, *marks[:-1]], marks, strict=True)]


def _advance_replanning(backend, books, sensor, chunks, world, target, side, measure, rot, on_tick, clamped):
    """Advance through the step in ``chunks``, re-planning after each from the fresher measurement.

    ``measure()`` gives the measured COM relative to stance and velocity in the
    step frame; ``rot`` turns step-frame placements into world axes.
    ``clamped`` ``(n,)`` gains (in place) every walker whose re-plan was clamped.
    """
    elapsed = 0
    for ticks in chunks:
        backend.advance(ticks, world, sensor, on_tick)
        elapsed += ticks
        rel, vel = measure()
        active = backend.status == Status.WALKING
        plan = books.replan(elapsed * backend.dt, rel, vel, target, stance_side=side, active=active)
        if plan.bad.any():  # a policy bug mid-step: freeze that walker, as at touchdown
            backend.status[plan.bad] = Status.NONFINITE_PLACEMENT
            backend.freeze(plan.bad)
        fine = active & ~plan.bad
        clamped |= plan.clamped & fine
        world = np.where(fine[:, None], _to_world(plan.placement, rot), world)
    return world


class _TraceRecorder:
    """Collects the per-tick :class:`TickTrace` (true and measured state)."""

    def __init__(self, backend, sensor, steps):
        total = steps * backend.ticks_per_step + 1
        shape = (total, backend.n, backend.axes)
        self.dt, self.total, self.sensor, self.d = backend.dt, total, sensor, backend.axes
        self.backend = backend
        self.x, self.v, self.mx, self.mv = (np.zeros(shape) for _ in range(4))

    def record(self, tick, stance):
        truth = self.backend.state()
        self._store(tick, truth.com_rel_stance.T, truth.velocity.T, stance)

    def _store(self, tick, x, v, stance):
        out = self.sensor.output
        d = self.d
        self.x[tick] = x.T
        self.v[tick] = v.T
        self.mx[tick] = out[position_rows(d)].T - stance
        self.mv[tick] = out[velocity_rows(d)].T

    def on_tick(self, stance):
        def callback(tick, x, v):
            self._store(tick, x, v, stance)

        return callback

    def result(self):
        return TickTrace(
            time=np.arange(self.total) * self.dt,
            com_rel_stance=self.x,
            velocity=self.v,
            measured_com_rel_stance=self.mx,
            measured_velocity=self.mv,
        )
