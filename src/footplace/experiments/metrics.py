"""Metrics of a run, per walker, from its :class:`~footplace.sim.StepLog`.

All velocity errors are on the end-of-step velocity ẋ_f, the quantity the
policy controls (Sec. IV). On two axes the unsuffixed errors use the
horizontal norm |ẋ_f − ẋ_d| (on one axis: the sagittal |ẋ_f − ẋ_d|, as in
the first releases) and ``_x``/``_y`` fields give each axis. Undefined values
(a walker that fell, a time that never came, a lateral field of a sagittal
run) are NaN in the arrays and ``null`` in JSON.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from footplace.errors import ConfigError
from footplace.sim import StepLog
from footplace.sim.episode import require_pandas

__all__ = [
    "MIN_TAIL",
    "Metrics",
    "Outcome",
    "Recovery",
    "check_run_length",
    "evaluate",
    "recoveries",
    "settle_time",
]

STEADY_STEPS = 10
"""Steps at the end of a run over which the steady-state error is averaged."""

TOLERANCE = 0.01
"""Band around the target that counts as converged [m/s] (±1 cm/s)."""


@dataclass(frozen=True)
class Metrics:
    """Per-walker metrics, arrays of shape ``(n,)``.

    Attributes:
        sse_true: mean |ẋ_f − ẋ_d| of the TRUE velocity over the last 10 steps [m/s].
        sse_measured: the same on the MEASURED velocity [m/s].
        convergence_time: first step end after which the true error stays
            within ±1 cm/s to the end of the run, for at least the last
            :data:`MIN_TAIL` (10) steps [s]; NaN ("never") otherwise.
        placement_error: mean |p_realized − p_ideal| over the last 10 steps,
            p_ideal from the true state and true model (eq. (9)) [m].
        rms_velocity_error: RMS of the true ẋ_f − ẋ_d over the whole run [m/s].
        recovery_time: longest time from a push or command change until the
            true error re-entered ±1 cm/s for good, over the events that
            recovered before the next one (:func:`recoveries`) [s]; 0 without
            events; NaN if an event never recovered by the end of the run
            (:attr:`Outcome.FAILED`) or the walker fell. An event the next one
            interrupted is not in it: it is counted in ``interrupted_events``.
        max_placement: largest |planned placement| of the run [m].
        fell: the walker fell (or was frozen for a non-finite placement).
        sse_true_x, sse_true_y: :attr:`sse_true` of the sagittal and lateral axis [m/s].
        sse_measured_x, sse_measured_y: :attr:`sse_measured` per axis [m/s].
        step_width_error: mean |w − w_cmd| over the last 10 steps of the
            realized step width w = s_n (y_n − y_{n+1} + v̄_y T) (footholds y in
            the step frame, s_n the stance side, v̄_y the mean lateral target)
            against the commanded one [m]; NaN for a sagittal run.
        recovered_events, interrupted_events, failed_events: how many of the
            walker's pushes and command changes recovered, were interrupted by
            the next event first, or never recovered to the end of the run
            (:class:`Outcome`); NaN if the walker fell.
    """

    sse_true: np.ndarray
    sse_measured: np.ndarray
    convergence_time: np.ndarray
    placement_error: np.ndarray
    rms_velocity_error: np.ndarray
    recovery_time: np.ndarray
    max_placement: np.ndarray
    fell: np.ndarray
    sse_true_x: np.ndarray
    sse_true_y: np.ndarray
    sse_measured_x: np.ndarray
    sse_measured_y: np.ndarray
    step_width_error: np.ndarray
    recovered_events: np.ndarray
    interrupted_events: np.ndarray
    failed_events: np.ndarray

    def to_pandas(self):
        """One row per walker (``walker`` 0 .. n−1), one column per metric; NaN where undefined.

        Raises:
            FootplaceError: pandas is not installed (``pip install 'footplace[benchmark]'``).
        """
        pd = require_pandas("Metrics.to_pandas")
        columns = {name: np.asarray(getattr(self, name)) for name in self.__dataclass_fields__}
        n = columns["fell"].shape[0]
        return pd.DataFrame({"walker": np.arange(n), **columns})

    def row(self, i: int) -> dict:
        """Walker ``i`` as a JSON-ready dict (NaN → None)."""
        out = {}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)[i].item()
            out[name] = None if isinstance(value, float) and not np.isfinite(value) else value
        return out


MIN_TAIL = STEADY_STEPS
"""Steps a walker must stay inside the band, to the end of the run, to count as converged."""


def settle_time(error, time_end, start=0, stop=None, tolerance=TOLERANCE, min_tail=1):
    """First ``time_end[i]``, start ≤ i < stop, after which |error| ≤ tol up to stop.

    The band must be held for at least ``min_tail`` steps (i ≤ stop − min_tail):
    a run that enters the band only in its last few steps has not settled.

    Args:
        error: ``(steps, n)`` errors [m/s].
        time_end: ``(steps,)`` step end times [s].
        min_tail: fewest steps the band must be held to the end of the slice.

    Returns:
        ``(n,)`` times [s], NaN where the band is not held for ``min_tail`` steps.
    """
    stop = error.shape[0] if stop is None else stop
    inside = np.abs(error[start:stop]) <= tolerance  # (m, n)
    # held[i]: inside at every step from i to the end of the slice
    held = np.flip(np.logical_and.accumulate(np.flip(inside, axis=0), axis=0), axis=0)
    first = np.argmax(held, axis=0)
    found = held.any(axis=0) & (inside.shape[0] - first >= min_tail)
    return np.where(found, time_end[start:stop][first], np.nan)


def check_run_length(steps: int, steady_steps: int = STEADY_STEPS) -> None:
    """Refuse a run too short for the steady-state metrics.

    Raises:
        ConfigError: ``walker.steps`` below twice the SSE window (the window
            must follow at least as many steps of transient).
    """
    if steps < 2 * steady_steps:
        raise ConfigError(
            "walker.steps",
            steps,
            f"must be >= {2 * steady_steps}: the steady-state error averages the last {steady_steps} steps,"
            " which must follow as many steps of transient",
        )


def _mean_steps(values):
    """Mean over the leading (step) axis, summed in the same order for every walker, whatever n.

    ``np.mean(axis=0)`` sums a ``(steps, 1)`` array pairwise but a
    ``(steps, n)`` one row by row, so a walker's metrics differed in the last
    bit with its batch size; here each walker's steps are one contiguous row.
    """
    return np.ascontiguousarray(np.moveaxis(values, 0, -1)).mean(axis=-1)


def _norm(error):
    """Horizontal |error| over the trailing axis: ``(..., d)`` → ``(...)`` (|e| itself for d = 1)."""
    if error.shape[-1] == 1:
        return np.abs(error[..., 0])
    return np.hypot(error[..., 0], error[..., 1])  # d = 2, without overflowing for absurd values


@np.errstate(over="ignore")  # a walker's error overflows only once it is far beyond its reach (fallen)
def evaluate(
    log: StepLog, *, events=None, steady_steps=STEADY_STEPS, tolerance=TOLERANCE, step_width=None
) -> Metrics:
    """Compute :class:`Metrics` for every walker of ``log``.

    Args:
        log: the run.
        events: optional ``(n, k)`` event times [s] (pushes; inf pads);
            default: the pushes the log records (``log.push_times``). Command
            changes are found from the target schedule itself.
        step_width: commanded step width per walker ``(n,)`` [m] (3D runs);
            default: the width the log records (``log.step_width``).

    Raises:
        ConfigError: the run is shorter than twice ``steady_steps``
            (:func:`check_run_length`).
    """
    check_run_length(log.velocity_final.shape[0], steady_steps)
    if step_width is None:
        step_width = log.step_width
    err_true = log.velocity_final - log.target_velocity  # (steps, n, d)
    err_meas = log.measured_velocity_final - log.target_velocity
    tail = slice(-steady_steps, None)
    fell = log.fallen
    nan_if_fell = np.where(fell, np.nan, 1.0)
    steps, n, d = err_true.shape
    sse_axes_true = _mean_steps(np.abs(err_true[tail])) * nan_if_fell[:, None]  # (n, d)
    sse_axes_meas = _mean_steps(np.abs(err_meas[tail])) * nan_if_fell[:, None]
    sse_true = _mean_steps(_norm(err_true[tail])) * nan_if_fell
    sse_meas = _mean_steps(_norm(err_meas[tail])) * nan_if_fell
    if log.placement_ideal is None:
        placement_error = np.full(n, np.nan)
    else:
        placement_error = (
            _mean_steps(_norm(log.placement_realized - log.placement_ideal)[tail]) * nan_if_fell
        )
    norm_true = _norm(err_true)  # (steps, n)
    convergence = (
        settle_time(norm_true, log.time_end, tolerance=tolerance, min_tail=min(MIN_TAIL, steady_steps))
        * nan_if_fell
    )
    rms = np.sqrt(_mean_steps(np.sum(err_true**2, axis=-1))) * nan_if_fell
    if events is None:
        events = log.push_times
    counts, recovery = _recovery_summary(_recoveries(log, norm_true, events, tolerance), n)
    recovery = recovery * nan_if_fell
    counts = counts * nan_if_fell[:, None]  # (n, 4)
    lateral = np.full(n, np.nan)
    return Metrics(
        sse_true=sse_true,
        sse_measured=sse_meas,
        convergence_time=convergence,
        placement_error=placement_error,
        rms_velocity_error=rms,
        recovery_time=recovery,
        max_placement=np.max(_norm(log.placement), axis=0),
        fell=fell,
        sse_true_x=sse_axes_true[:, 0],
        sse_true_y=sse_axes_true[:, 1] if d > 1 else lateral,
        sse_measured_x=sse_axes_meas[:, 0],
        sse_measured_y=sse_axes_meas[:, 1] if d > 1 else lateral,
        step_width_error=_step_width_error(log, step_width, steady_steps) * nan_if_fell if d > 1 else lateral,
        recovered_events=counts[:, Outcome.RECOVERED],
        interrupted_events=counts[:, Outcome.INTERRUPTED],
        failed_events=counts[:, Outcome.FAILED],
    )


def step_widths(log: StepLog) -> np.ndarray:
    """Realized step widths w_n = s_n (y_n − y_{n+1} + v̄_y T), ``(steps − 1, n)`` [m].

    y: footholds in the frame of step n (heading ψ_n); v̄_y: the mean of the
    lateral targets of steps n and n+1 (the commanded mean lateral velocity).
    """
    feet = log.stance_foot  # (steps, n, 2), world
    delta = feet[1:] - feet[:-1]  # (steps − 1, n, 2)
    c, s = np.cos(log.heading[:-1])[:, None], np.sin(log.heading[:-1])[:, None]
    lateral = -s * delta[..., 0] + c * delta[..., 1]  # Rᵀ(ψ_n) Δ, y component
    mean_vy = (log.target_velocity[1:, :, 1] + log.target_velocity[:-1, :, 1]) / 2
    step_time = log.time_end[0]
    return log.stance_side[:-1] * (-lateral + mean_vy * step_time)


def _step_width_error(log, step_width, steady_steps):
    n = log.velocity_final.shape[1]
    if step_width is None or log.velocity_final.shape[0] < 2:
        return np.full(n, np.nan)
    widths = step_widths(log)[-steady_steps:]
    return _mean_steps(np.abs(widths - np.broadcast_to(step_width, (n,))))


class Outcome(IntEnum):
    """How the recovery after an event (a push or a command change) ended."""

    RECOVERED = 0
    """The true error re-entered the band for good before the next event (or the end of the run)."""
    INTERRUPTED = 1
    """The next event came first: the error had not re-entered the band for good by then."""
    FAILED = 2
    """The error had not re-entered the band for good by the end of the run (no later event)."""
    FELL = 3
    """The walker fell before it recovered."""


@dataclass(frozen=True)
class Recovery:
    """The recovery after one event of one walker.

    Attributes:
        walker: the walker's index.
        kind: ``"push"`` or ``"command"`` (the start of the step whose target
            ends a run of command changes: a ramp counts once, from its end).
        time: when the event happened [s].
        step: the step it happened in (0-based).
        outcome: :class:`Outcome`.
        duration: for :attr:`Outcome.RECOVERED`, the time from the event to
            the step end after which the true error stayed within the band
            until the next event [s]; otherwise the time the walker was
            watched without recovering (until the next event, the end of the
            run, or the end of the step it fell in), a lower bound.
    """

    walker: int
    kind: str
    time: float
    step: int
    outcome: Outcome
    duration: float

    def to_dict(self) -> dict:
        """JSON-ready: the outcome by name (``"recovered"``, ``"interrupted"``, ``"failed"``, ``"fell"``)."""
        return {
            "kind": self.kind,
            "time": self.time,
            "step": self.step,
            "outcome": self.outcome.name.lower(),
            "duration": self.duration,
        }


def recoveries(log: StepLog, events=None, tolerance: float = TOLERANCE) -> tuple[Recovery, ...]:
    """The recovery after every push and command change of every walker, in walker and time order.

    Each event is watched from the step it happens in to the step of the
    next event (a later event in the same step interrupts it at once), or to
    the end of the run; within that window the true error |ẋ_f − ẋ_d| must
    re-enter ±``tolerance`` and stay there (:func:`settle_time`).

    Args:
        log: the run.
        events: ``(n, k)`` push times [s], inf-padded; default ``log.push_times``.
        tolerance: the band [m/s].
    """
    err_true = _norm(log.velocity_final - log.target_velocity)
    return _recoveries(log, err_true, log.push_times if events is None else events, tolerance)


def _events(log, events):
    """Per walker, the sorted ``(step, time [s], kind)`` of its command changes and pushes."""
    steps, n = log.velocity_final.shape[:2]
    step_time = log.time_end[0]
    changed = np.zeros((steps, n), bool)
    target = log.target_velocity[..., 0]  # the sagittal command (the lateral target alternates by design)
    changed[1:] = target[1:] != target[:-1]
    settles = changed & ~np.roll(np.append(changed, np.zeros((1, n), bool), axis=0), -1, axis=0)[:steps]
    out = []
    for i in range(n):
        marks = [(int(s), s * step_time, "command") for s in np.flatnonzero(settles[:, i])]
        if events is not None:
            times = np.asarray(events, dtype=float)[i]
            marks += [
                (min(int(t // step_time), steps - 1), float(t), "push") for t in times[np.isfinite(times)]
            ]
        out.append(sorted(marks, key=lambda m: (m[1], m[0])))
    return out


def _recoveries(log, err_true, events, tolerance):
    """:func:`recoveries` from the ``(steps, n)`` true error norm."""
    steps = err_true.shape[0]
    down = log.fall_step  # (n,), −1 if it kept walking
    out = []
    for i, marks in enumerate(_events(log, events)):
        for j, (step, t, kind) in enumerate(marks):
            following = marks[j + 1] if j + 1 < len(marks) else None
            stop = following[0] if following is not None else steps
            if 0 <= down[i] < stop:  # fell in the window (or before it)
                outcome, duration = Outcome.FELL, max(float(log.time_end[down[i]]) - t, 0.0)
            elif stop <= step:  # a later event in the same step
                outcome, duration = Outcome.INTERRUPTED, following[1] - t
            else:
                settled = settle_time(err_true[:, i : i + 1], log.time_end, step, stop, tolerance)[0]
                if np.isfinite(settled):
                    outcome, duration = Outcome.RECOVERED, float(settled) - t
                elif following is not None:
                    outcome, duration = Outcome.INTERRUPTED, following[1] - t
                else:
                    outcome, duration = Outcome.FAILED, float(log.time_end[-1]) - t
            out.append(Recovery(i, kind, float(t), int(step), outcome, float(duration)))
    return tuple(out)


def _recovery_summary(records, n):
    """Per walker: each :class:`Outcome`'s count ``(n, 4)`` and :attr:`Metrics.recovery_time` ``(n,)``."""
    counts = np.zeros((n, len(Outcome)))
    worst = np.zeros(n)
    for r in records:
        counts[r.walker, r.outcome] += 1
        if r.outcome == Outcome.RECOVERED:
            worst[r.walker] = max(worst[r.walker], r.duration)
    worst[counts[:, Outcome.FAILED] > 0] = np.nan
    return counts, worst
