"""Small validators shared by every constructor (raise :class:`ConfigError`), and resource limits.

Every number a user can set passes through :func:`finite` (or one of the
validators built on it), which refuses what numpy would quietly turn into a
float: strings such as ``"0.5"``, bools, complex numbers (whose imaginary
part would be dropped), dates and times, and Python integers too large for
a float. :class:`ResourceLimits` bounds what one simulation may allocate,
checked from the configuration before any array is built
(:func:`check_run_size`).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

import numpy as np

from footplace.errors import ConfigError

__all__ = [
    "DEFAULT_LIMITS",
    "GRAVITY_RANGE",
    "STEP_EXPONENT_RANGE",
    "ResourceLimits",
    "check_gravity",
    "check_run_size",
    "check_step_exponent",
    "coefficient_weights",
    "finite",
    "finite_number",
    "non_negative",
    "non_negative_number",
    "positive",
    "positive_number",
    "positive_int",
    "shown",
    "whole_ratio",
]


def _describe(value: object) -> object:
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        return value
    if arr.dtype.kind in "fiub":
        return arr.item() if arr.ndim == 0 else arr.tolist()
    return value


def _short(value: object) -> object:
    """A huge Python int as a float (or ``"~10**N"``), so that a message stays one short line."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**20:
        digits = len(str(abs(value))) - 1
        return float(value) if digits < 300 else f"~{'-' if value < 0 else ''}10**{digits}"
    return value


def shown(value: object, items: int = 8) -> object:
    """A short stand-in for ``value`` in a one-line message: small arrays as lists, big ones by shape."""
    if isinstance(value, (int, float, str, bool, type(None))):
        return _short(value)
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        return type(value).__name__
    if arr.size > items or arr.ndim > 2:
        return f"<{arr.dtype} array of shape {arr.shape}>"
    if arr.dtype.kind == "O":
        flat = [_short(v) if isinstance(v, int) else v for v in arr.reshape(-1).tolist()]
        return flat if arr.ndim else flat[0]
    return arr.item() if arr.ndim == 0 else arr.tolist()


def _real_array(field: str, value: object) -> np.ndarray:
    """``value`` as a float array if it holds only real numbers (no bools, strings, complex, times)."""
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise ConfigError(field, value, "must be a number")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(field, value, "must be a number or an array of numbers of one shape") from None
    kind = arr.dtype.kind
    if kind == "O":  # Python ints beyond int64, mixed objects
        items = arr.reshape(-1).tolist()
        if not all(isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)) for v in items):
            raise ConfigError(field, value, "must be a number or an array of numbers")
        try:
            return np.array(items, dtype=float).reshape(arr.shape)
        except OverflowError:
            shown = [_short(v) for v in items] if arr.ndim else _short(items[0])
            raise ConfigError(field, shown, "must be finite (too large for a float)") from None
    if kind not in "fiu":
        raise ConfigError(field, _describe(value), "must be a real number or an array of real numbers")
    return arr.astype(float, copy=False)


def finite(field: str, value: object) -> np.ndarray:
    """Return ``value`` as a float array; raise unless every element is a finite real number."""
    arr = _real_array(field, value)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(field, _describe(value), "must be finite")
    return arr


def positive(field: str, value: object) -> np.ndarray:
    """Return ``value`` as a float array; raise unless every element is > 0."""
    arr = finite(field, value)
    if not np.all(arr > 0):
        raise ConfigError(field, _describe(value), "must be > 0")
    return arr


def non_negative(field: str, value: object) -> np.ndarray:
    """Return ``value`` as a float array; raise unless every element is >= 0."""
    arr = finite(field, value)
    if not np.all(arr >= 0):
        raise ConfigError(field, _describe(value), "must be >= 0")
    return arr


def finite_number(field: str, value: object) -> float:
    """One finite real number (an array of any other shape is refused)."""
    arr = finite(field, value)
    if arr.ndim != 0:
        raise ConfigError(field, _describe(value), "must be a single number")
    return float(arr)


def positive_number(field: str, value: object) -> float:
    """One real number > 0."""
    value_ = finite_number(field, value)
    if not value_ > 0:
        raise ConfigError(field, _describe(value), "must be > 0")
    return value_


def non_negative_number(field: str, value: object) -> float:
    """One real number >= 0."""
    value_ = finite_number(field, value)
    if not value_ >= 0:
        raise ConfigError(field, _describe(value), "must be >= 0")
    return value_


def coefficient_weights(field: str, value: object, size: int = 3) -> np.ndarray:
    """A diagonal weight (e.g. Q of eq. (15)): ``size`` finite entries, each >= 0."""
    arr = non_negative(field, value)
    if arr.shape != (size,):
        raise ConfigError(field, _describe(value), f"needs {size} entries, one per coefficient")
    return arr


def whole_ratio(numerator: float, denominator: float) -> int | None:
    """``numerator / denominator`` if it is a whole number >= 1 (to 1e-9 relative), else None.

    E.g. ticks per step (``step_time / dt``) or ticks per sensor sample.
    """
    ratio = numerator / denominator
    if not math.isfinite(ratio):
        return None
    count = round(ratio)
    if count < 1 or abs(ratio - count) > 1e-9 * ratio:
        return None
    return int(count)


def positive_int(field: str, value: object, limit: int | None = None, limit_name: str = "") -> int:
    """``value`` as an int; raise unless it is an integer >= 1 (and <= ``limit``, named ``limit_name``)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        if isinstance(value, (float, np.floating)) and math.isfinite(value) and float(value).is_integer():
            value = int(value)
        else:
            raise ConfigError(field, value, "must be an integer >= 1")
    if value < 1:
        raise ConfigError(field, value, "must be an integer >= 1")
    if limit is not None and value > limit:
        hint = f" (raise {limit_name})" if limit_name else ""
        raise ConfigError(field, _short(int(value)), f"is above the limit of {limit:.3g}{hint}")
    return int(value)


# -- model ranges -----------------------------------------------------------------

STEP_EXPONENT_RANGE = (1e-3, 20.0)
"""Accepted τ = T / T_c, step time per LIP time constant [–].

Within a step the LIP state grows as e^τ (a measurement error as much): at
τ = 20 by 4.9e8, so a larger τ (z = 0.01 m with T = 100 s gives τ = 3.1e3) has
no meaningful placement and overflows float64 beyond τ ≈ 710; at τ = 1e-3
(z = 2.5e5 m at T = 0.5 s) the placement law divides by sinh τ ≈ τ. The
shipped scenarios lie in τ ∈ [0.98, 2.7].
"""

GRAVITY_RANGE = (0.01, 1000.0)
"""Accepted gravity g [m/s²] (the Moon: 1.62, Earth: 9.81, the Sun's surface: 274)."""


def check_gravity(field: str, value: object) -> float:
    """``value`` as a float g in :data:`GRAVITY_RANGE` [m/s²], or raise ConfigError naming ``field``."""
    g = positive_number(field, value)
    low, high = GRAVITY_RANGE
    if not low <= g <= high:
        raise ConfigError(field, g, f"must lie in [{low:g}, {high:g}] m/s²")
    return g


def check_step_exponent(height_field: str, height, time_field: str, step_time, gravity: float) -> None:
    """Raise unless τ = T / T_c, T_c = √(z/g), lies in :data:`STEP_EXPONENT_RANGE` for every walker.

    Args:
        height_field, height: the COM height's field name and value z [m] (scalar or ``(n,)``).
        time_field, step_time: the step time's field name and value T [s] (scalar or ``(n,)``).
        gravity: g [m/s²], already in :data:`GRAVITY_RANGE`.
    """
    try:
        z, t = np.broadcast_arrays(np.asarray(height, dtype=float), np.asarray(step_time, dtype=float))
    except ValueError:
        return  # lengths that disagree are reported by the caller's shape check
    with np.errstate(all="ignore"):
        tau = t * np.sqrt(gravity / z)
    low, high = STEP_EXPONENT_RANGE
    bad = ~((tau >= low) & (tau <= high))
    if bad.any():
        i = int(np.flatnonzero(bad.reshape(-1))[0])
        zi, ti, taui = float(z.reshape(-1)[i]), float(t.reshape(-1)[i]), float(tau.reshape(-1)[i])
        raise ConfigError(
            height_field,
            zi,
            f"with {time_field}={ti:g} gives T/T_c = {taui:.3g} (T_c = sqrt(z/g), g = {gravity:g}), "
            f"outside [{low:g}, {high:g}]: the LIP grows by e^(T/T_c) in one step",
        )


# -- resource limits ---------------------------------------------------------------


@dataclass(frozen=True)
class ResourceLimits:
    """Upper bounds on one simulation, checked from its configuration before any allocation.

    Pass your own (``limits=ResourceLimits(memory_bytes=16 * 2**30)``) to
    :func:`~footplace.sim.run_episode`,
    :func:`~footplace.experiments.build_batch`,
    :class:`~footplace.control.Policy` or :class:`~footplace.sim.LipWalker`
    when the machine has room for more.

    Attributes:
        walkers: largest batch size n (walkers in one call).
        ticks: largest number of ticks of one run, ``walker.steps × walker.step_time /
            walker.dt`` (time: 10^7 ticks take minutes).
        memory_bytes: largest estimated memory of one run [B]: step logs,
            per-tick trace, transport-delay buffer, pushes, a policy's windows.
        policy_int: largest integer controller option (window lengths such
            as ``policy.online.k_fp``).
        pushes: largest number of pushes per walker (``disturbance.push_count``;
            each is drawn and scheduled in Python).
    """

    walkers: int = 1_000_000
    ticks: int = 10_000_000
    memory_bytes: int = 2 * 2**30
    policy_int: int = 10_000
    pushes: int = 100_000

    def __post_init__(self):
        for f in fields(self):
            positive_int(f"limits.{f.name}", getattr(self, f.name))


DEFAULT_LIMITS = ResourceLimits()
"""The limits used when a caller gives none."""

_BYTES_PER_AXIS_STEP = 128
"""Step-log memory per walker, axis and step [B]: 10 per-step arrays and 6 coefficients, float64."""

_BYTES_PER_STEP = 32
"""Step-log memory per walker and step that does not scale with the axes [B] (status, side, flags)."""

_BYTES_PER_TRACE_TICK = 32
"""Trace memory per walker, axis and tick [B]: 4 float64 arrays."""

_BYTES_PER_BUFFERED_TICK = 16
"""Transport-delay buffer per signal row and walker per tick [B] (rounded up from 8)."""

_BYTES_PER_PUSH = 64
"""Memory of one planned push per walker and axis [B], rounded up."""

_FINE_TICKS = 10_000
"""Ticks per step above which a too-long run is blamed on ``walker.dt`` rather than ``walker.steps``."""


def check_run_size(
    limits: ResourceLimits | None,
    *,
    walkers: int,
    axes: int,
    steps: int,
    ticks_per_step: int,
    trace: bool = False,
    delay_ticks: int = 0,
    pushes: int = 0,
    values: dict | None = None,
) -> tuple[int, int]:
    """Estimate the ticks and memory of a run and raise if it exceeds ``limits``.

    Memory [B] ≈ steps·n·(128 d + 32) (step logs) + (trace) steps·m·n·d·32
    + delay_ticks·2d·n·16 + pushes·n·d·64, m the ticks per step.

    Args:
        limits: the bounds (None: :data:`DEFAULT_LIMITS`).
        walkers, axes, steps, ticks_per_step: n, d, steps and m of the run.
        trace: whether every tick is recorded.
        delay_ticks: ticks held by the transport-delay buffer.
        pushes: planned pushes per walker.
        values: the configured value of each field a message may name
            (``walker.steps``, ``walker.dt``, ``sensor.transport_delay``,
            ``disturbance.push_count``, ``n``); missing ones are shown as the count.

    Returns:
        (ticks, estimated bytes).

    Raises:
        ConfigError: naming the field that contributes most to the excess.
    """
    limits = DEFAULT_LIMITS if limits is None else limits
    values = values or {}
    n, d, m = int(walkers), int(axes), int(ticks_per_step)
    if n > limits.walkers:
        raise ConfigError("n", values.get("n", n), f"walkers, above the limit of {limits.walkers:.3g}")
    if int(pushes) > limits.pushes:
        raise ConfigError(
            "disturbance.push_count",
            values.get("disturbance.push_count", pushes),
            f"pushes per walker, above the limit of {limits.pushes:.3g} (raise ResourceLimits.pushes)",
        )
    ticks = int(steps) * m
    if ticks > limits.ticks:
        field = "walker.dt" if m > _FINE_TICKS else "walker.steps"
        raise ConfigError(
            field,
            _short(values.get(field, steps if field == "walker.steps" else m)),
            f"{_short(int(steps))} steps × {m} ticks per step = {_short(ticks)} ticks, above the limit of "
            f"{limits.ticks:.3g} (raise ResourceLimits.ticks)",
        )
    parts = {
        "walker.steps": int(steps) * n * (_BYTES_PER_AXIS_STEP * d + _BYTES_PER_STEP),
        "trace": (ticks + 1) * n * d * _BYTES_PER_TRACE_TICK if trace else 0,
        "sensor.transport_delay": int(delay_ticks) * 2 * d * n * _BYTES_PER_BUFFERED_TICK,
        "disturbance.push_count": int(pushes) * n * d * _BYTES_PER_PUSH,
    }
    size = sum(parts.values())
    if size > limits.memory_bytes:
        field = max(parts, key=parts.get)
        if field == "walker.steps" and n > int(steps):  # many walkers rather than many steps
            field = "n"
        defaults = {"n": n, "walker.steps": steps, "trace": True, "sensor.transport_delay": delay_ticks}
        raise ConfigError(
            field,
            values.get(field, defaults.get(field, pushes)),
            f"a run of {n} walker{'s' if n != 1 else ''} × {int(steps)} steps needs about "
            f"{size / 2**20:.4g} MB "
            f"({field} the most), above the limit of {limits.memory_bytes / 2**20:.4g} MB "
            "(raise ResourceLimits.memory_bytes)",
        )
    return ticks, size
