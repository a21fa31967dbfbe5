"""What a benchmark checks before any work: resource limits, and every point built.

A benchmark either rejects its input up front (a :class:`ConfigError` naming
the field, nothing written) or runs it; a configuration error never reaches
a batch. :func:`check_points` first estimates each scenario's cost from its
configuration alone (no array is allocated), then builds every point with
every controller for one seed (:func:`~footplace.experiments.runner.build_batch`),
which runs every check the walker, sensor chain and controller make.

The limits (:class:`Limits`) are documented defaults; a user with the
machine for more raises them (``footplace benchmark --limit ticks=1e8``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from footplace.benchmark.errors import BenchmarkError
from footplace.errors import ConfigError, FootplaceError, UnknownNameError

__all__ = ["BYTES_PER_WALKER_STEP", "Limits", "check_points", "parse_limits", "run_cost"]

BYTES_PER_WALKER_STEP = 256
"""Measured memory of one walker-step in a batch (step logs, metrics) [B], rounded up."""

_BYTES_PER_BUFFERED_TICK = 64
"""Memory of one tick held in a walker's transport-delay buffer [B], rounded up."""

_BYTES_PER_PUSH = 64
"""Memory of one planned push of a walker [B], rounded up."""

_FINE_TICKS = 10_000
"""Ticks per step above which a too-long run is blamed on ``walker.dt`` rather than ``walker.steps``."""

# build_batch passes these to every controller itself
_RESERVED_POLICY_OPTIONS = {
    "n": "one walker per seed: the batch size is not a controller option",
    "com_height": "the controller's COM height is model.com_height",
    "step_time": "the controller's step time is walker.step_time",
}


@dataclass(frozen=True)
class Limits:
    """Upper bounds a benchmark checks before any work.

    Attributes:
        seeds: seeds per scenario × controller (``--seeds``).
        runs: runs in all: scenarios × controllers × seeds.
        ticks: simulation ticks of one run: ``walker.steps × walker.step_time /
            walker.dt`` (the run's time; 10^7 ticks ≈ 6 min per batch).
        run_bytes: estimated memory of one run [B] (its step logs, its
            transport-delay buffer, its pushes).
        batch_steps: walker-steps (walkers × walker.steps) per batch; a group
            of long runs is cut into smaller batches to stay under it (≈ 1 GB
            at the default; no number changes).
        workers: LocalCluster worker processes (``--workers``); None: the
            cores this process may use.
        policy_int: largest integer controller option (window lengths such
            as ``policy.online.k_fp``).
        connect_timeout: longest wait for a scheduler [s].
        task_timeout: longest a batch may run [s]; one that runs longer (a
            controller that hangs) is a failed batch: reported, not stored,
            retried by a rerun (a 3D MuJoCo walker-step costs about 14 ms
            in a batch of 50: 1000 walkers × 60 steps take about 14 min).
    """

    seeds: int = 100_000
    runs: int = 2_000_000
    ticks: int = 10_000_000
    run_bytes: int = 512 * 2**20
    batch_steps: int = 4_000_000
    workers: int | None = None
    policy_int: int = 10_000
    connect_timeout: float = 3600.0
    task_timeout: float = 3600.0

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name == "workers" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 1:
                raise ConfigError(f"--limit {field.name}", value, "must be a number >= 1")
            if field.name not in ("connect_timeout", "task_timeout") and not float(value).is_integer():
                raise ConfigError(f"--limit {field.name}", value, "must be a whole number")


def parse_limits(limits) -> Limits:
    """A :class:`Limits` from None, a Limits, a mapping, or ``NAME=VALUE`` strings (``--limit``).

    Raises:
        UnknownNameError: an unknown limit name.
        ConfigError: a malformed assignment or a value < 1.
    """
    if limits is None:
        return Limits()
    if isinstance(limits, Limits):
        return limits
    names = [f.name for f in dataclasses.fields(Limits)]
    values = {}
    if isinstance(limits, Mapping):
        items = list(limits.items())
    else:
        if isinstance(limits, str):
            limits = [limits]
        items = []
        for text in limits:
            name, sep, value = str(text).partition("=")
            if not sep:
                raise ConfigError("--limit", text, "must be NAME=VALUE, e.g. ticks=1e8")
            try:
                number = float(value)
            except ValueError:
                raise ConfigError(f"--limit {name.strip()}", value, "must be a number") from None
            items.append((name.strip(), int(number) if number.is_integer() else number))
    for name, value in items:
        if name not in names:
            raise UnknownNameError("limit", name, names)
        values[name] = value
    return Limits(**values)


def _ticks_per_step(walker) -> int:
    return max(int(round(walker.step_time / walker.dt)), 1)


def run_cost(scenario) -> tuple[int, int]:
    """(ticks, estimated bytes) of one run of ``scenario``, from its configuration alone."""
    walker, sensor, disturbance = scenario.walker, scenario.sensor, scenario.disturbance
    ticks = int(walker.steps) * _ticks_per_step(walker)
    delay_ticks = int(sensor.transport_delay / walker.dt) + 1
    size = (
        int(walker.steps) * BYTES_PER_WALKER_STEP
        + delay_ticks * _BYTES_PER_BUFFERED_TICK
        + int(disturbance.push_count) * _BYTES_PER_PUSH
    )
    return ticks, size


def _check_cost(point, limits: Limits) -> None:
    s = point.scenario
    walker = s.walker
    steps, tps = walker.steps, _ticks_per_step(walker)
    if not math.isfinite(steps) or steps != int(steps):
        raise ConfigError("walker.steps", steps, f"must be an integer (scenario {point.name!r})")
    ticks, size = run_cost(s)
    if ticks > limits.ticks:
        # blame the tick when it is absurdly fine (over 10^4 ticks per step), else the step count
        field, value = ("walker.dt", walker.dt) if tps > _FINE_TICKS else ("walker.steps", steps)
        raise ConfigError(
            field,
            value,
            f"scenario {point.name!r}: {steps:g} steps × {tps} ticks per step = {ticks:.3g} ticks per run, "
            f"above the limit of {limits.ticks:.3g} (raise it with --limit ticks=N)",
        )
    if size > limits.run_bytes:
        parts = {
            "walker.steps": int(steps) * BYTES_PER_WALKER_STEP,
            "sensor.transport_delay": int(s.sensor.transport_delay / walker.dt) * _BYTES_PER_BUFFERED_TICK,
            "disturbance.push_count": int(s.disturbance.push_count) * _BYTES_PER_PUSH,
        }
        field = max(parts, key=parts.get)
        value = {"walker.steps": steps, "sensor.transport_delay": s.sensor.transport_delay}.get(
            field, s.disturbance.push_count
        )
        raise ConfigError(
            field,
            value,
            f"scenario {point.name!r}: one run needs about {size / 2**20:.3g} MB, above the limit of "
            f"{limits.run_bytes / 2**20:.3g} MB (raise it with --limit run_bytes=N)",
        )


def _check_options(point, method: str, limits: Limits) -> None:
    options = point.scenario.policy_options(method)
    for key, value in options.items():
        field = f"policy.{method}.{key}"
        if key in _RESERVED_POLICY_OPTIONS:
            raise ConfigError(field, value, f"{_RESERVED_POLICY_OPTIONS[key]} (scenario {point.name!r})")
        if isinstance(value, int) and not isinstance(value, bool) and abs(value) > limits.policy_int:
            raise ConfigError(
                field,
                value,
                f"scenario {point.name!r}: above the limit of {limits.policy_int} for an integer "
                "controller option (raise it with --limit policy_int=N)",
            )


def _build(point, method: str) -> None:
    from footplace.experiments.runner import build_batch

    s = point.scenario
    try:
        with np.errstate(all="ignore"):
            build_batch([s], method, seeds=[0])
    except ConfigError as exc:
        raise ConfigError(
            exc.field, exc.value, f"{exc.reason} (scenario {s.name!r}, controller {method!r})"
        ) from None
    except FootplaceError:
        raise
    except MemoryError:
        raise ConfigError(
            f"{s.name}: policy.{method}", s.policy_options(method), "building one run ran out of memory"
        ) from None
    except Exception as exc:  # a controller that cannot be built (from these options)
        message = " ".join(f"{type(exc).__name__}: {exc}".split())
        options = s.policy_options(method)
        if options:
            raise ConfigError(
                f"policy.{method}", options, f"scenario {s.name!r}: building it fails: {message}"
            ) from None
        raise BenchmarkError(
            f"controller {method!r} cannot be built for scenario {s.name!r}: {message}"
        ) from None


def check_points(points: Iterable, methods: Iterable[str], limits: Limits) -> None:
    """Check every point's cost, then build it with every controller for one seed.

    Raises:
        ConfigError: a run above a :class:`Limits` bound, a reserved or
            absurd controller option, or any configuration error the
            walker, sensor chain or controller raises when built.
        FootplaceError: another error a build raises on purpose.
    """
    from footplace.experiments.metrics import check_run_length

    methods = list(methods)
    for point in points:
        _check_cost(point, limits)
        try:
            check_run_length(point.scenario.walker.steps)
        except ConfigError as exc:
            raise ConfigError(exc.field, exc.value, f"{exc.reason} (scenario {point.name!r})") from None
        for method in methods:
            _check_options(point, method, limits)
            _build(point, method)
