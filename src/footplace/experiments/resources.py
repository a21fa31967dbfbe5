"""What a batch of scenarios needs, checked before anything is allocated.

:func:`~footplace.experiments.build_batch` calls :func:`check_batch` first:
the run's tick count and memory are estimated from the configuration alone
(:func:`footplace._validate.check_run_size`: step logs, transport-delay
buffer, pushes), the signal levels the sensor noise is scaled to must be
finite, and every ``[policy.METHOD]`` table must name a controller and
options it has. Whatever fails is one :class:`~footplace.errors.ConfigError`
(or :class:`~footplace.errors.UnknownNameError`) naming the scenario field.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from footplace._validate import DEFAULT_LIMITS, ResourceLimits, check_run_size
from footplace.control import RobotKnowledge
from footplace.control.registry import resolve_policy
from footplace.errors import ConfigError, UnknownNameError
from footplace.experiments.scenario import per_axis
from footplace.models import gait_rms, lateral_gait_rms, time_constant

__all__ = ["check_batch", "check_policy_tables"]

_POLICY_ARGUMENTS = ("robot", "options", "n", "axes", "lateral_frame")
"""Policy arguments a ``[policy.METHOD]`` table may name here (build_batch refuses them itself)."""


def check_batch(scenarios: Sequence, limits: ResourceLimits | None = None, method: str | None = None) -> None:
    """Check that a batch of ``scenarios`` (one per walker) fits ``limits`` and names real policies.

    Args:
        scenarios: :class:`~footplace.experiments.Scenario` objects.
        limits: the bounds (default :data:`footplace._validate.DEFAULT_LIMITS`).

    Raises:
        ConfigError: too many walkers (``n``), too many ticks
            (``walker.steps`` or ``walker.dt``), too much memory (the largest
            contributor: ``walker.steps``, ``sensor.transport_delay``,
            ``disturbance.push_count``), or a gait RMS / noise level that
            overflows (``walker.target_velocity``, ``sensor.snr_db``).
        UnknownNameError: a ``[policy.METHOD]`` table of an unknown
            controller, or an option that controller does not have.
    """
    scenarios = list(scenarios)
    if not scenarios:
        return
    n = len(scenarios)
    walker = max((s.walker for s in scenarios), key=lambda w: w.steps * max(round(w.step_time / w.dt), 1))
    ticks_per_step = max(int(round(walker.step_time / walker.dt)), 1)
    slowest = max(scenarios, key=lambda s: s.sensor.transport_delay)
    pushed = max(scenarios, key=lambda s: s.disturbance.push_count)
    delay_ticks = math.ceil(slowest.sensor.transport_delay / slowest.walker.dt)
    check_run_size(
        limits,
        walkers=n,
        axes=walker.axes,
        steps=walker.steps,
        ticks_per_step=ticks_per_step,
        delay_ticks=delay_ticks,
        pushes=pushed.disturbance.push_count,
        values={
            "n": n,
            "walker.steps": walker.steps,
            "walker.dt": walker.dt,
            "sensor.transport_delay": slowest.sensor.transport_delay,
            "disturbance.push_count": pushed.disturbance.push_count,
        },
    )
    _check_force_pushes(scenarios, limits)
    for s in scenarios:
        _check_signal_levels(s)
        check_policy_tables(s.policy, method)


def _check_force_pushes(scenarios, limits: ResourceLimits | None) -> None:
    """``push.count`` (MuJoCo) within the pushes per walker, and its cost within the tick limit.

    The backend checks every push at every tick (about 2 µs each), so a run
    of m ticks with k pushes costs like k·m ticks: k·m ≤ ``limits.ticks``.
    """
    limits = DEFAULT_LIMITS if limits is None else limits
    for s in scenarios:
        count = 0 if s.push is None else s.push.count
        if not count:
            continue
        if count > limits.pushes:
            raise ConfigError(
                "push.count",
                count,
                f"pushes per walker, above the limit of {limits.pushes:.3g} (raise ResourceLimits.pushes)",
            )
        ticks = s.walker.steps * max(int(round(s.walker.step_time / s.walker.dt)), 1)
        if count * ticks > limits.ticks:
            raise ConfigError(
                "push.count",
                count,
                f"{count} pushes checked at each of {ticks} ticks cost like {count * ticks:.3g} ticks, "
                f"above the limit of {limits.ticks:.3g} (raise ResourceLimits.ticks)",
            )


def _check_signal_levels(scenario) -> None:
    """The gait RMS the noise is scaled to, and the noise itself, must be finite."""
    w, sensor = scenario.walker, scenario.sensor
    target = w.target_velocity[0] if isinstance(w.target_velocity, tuple) else w.target_velocity
    scale = 10.0 ** (-float(sensor.snr_db) / 20.0) if math.isfinite(sensor.snr_db) else 0.0
    with np.errstate(all="ignore"):
        rms = np.asarray(gait_rms(target, w.step_time, time_constant(w.com_height)))
        noise = rms * scale
    if not np.isfinite(rms).all():
        raise ConfigError(
            "walker.target_velocity",
            w.target_velocity,
            f"gives a non-finite gait RMS with walker.com_height={w.com_height:g}, "
            f"walker.step_time={w.step_time:g}",
        )
    if w.axes == 2:  # the lateral sway: the mean lateral velocity and the step width
        t_c, vy = time_constant(w.com_height), per_axis(w.target_velocity, 2)[1]
        with np.errstate(all="ignore"):
            lateral = np.asarray(lateral_gait_rms(vy, w.step_width, w.step_time, t_c))
            unswayed = np.asarray(lateral_gait_rms(vy, 0.0, w.step_time, t_c))
            noise = np.concatenate([noise.reshape(-1), (lateral * scale).reshape(-1)])
        if not np.isfinite(lateral).all():
            field, value = ("walker.step_width", w.step_width)
            if not np.isfinite(unswayed).all():
                field, value = ("walker.target_velocity", list(per_axis(w.target_velocity, 2)))
            raise ConfigError(field, value, "gives a non-finite lateral gait RMS (the sway overflows)")
    if not np.isfinite(noise).all():
        raise ConfigError("sensor.snr_db", sensor.snr_db, "gives a non-finite noise level")


def check_policy_tables(tables: dict, method: str | None = None) -> None:
    """Every ``[policy.METHOD]`` table names a known controller and only its options.

    A plug-in run as ``method`` (an import path or an entry point) may also be
    given its options under its own ``name`` (``[policy.offset_lip]`` for
    ``--method mypkg.mod:OffsetLipPolicy``).

    A table for a controller other than the one run is checked too (its
    values are checked when that controller is built). Robot-knowledge
    fields and constructor arguments pass here: the runner refuses them with
    its own message.

    Raises:
        UnknownNameError: an unknown controller (``policy.METHOD``) or option
            (``policy.METHOD.OPTION``).
        ConfigError: a controller named by an import path that does not import.
    """
    running = None if method is None else resolve_policy(method)
    for name, options in tables.items():
        if running is not None and name == running.name:
            cls = running
        else:
            try:
                cls = resolve_policy(name)
            except UnknownNameError as exc:
                raise UnknownNameError("controller in [policy]", f"policy.{name}", exc.known) from None
        allowed = (*cls.option_names(), *RobotKnowledge.field_names(), *_POLICY_ARGUMENTS)
        for key in options:
            if key not in allowed:
                known = sorted(cls.option_names()) or [f"none ({name} has no options)"]
                raise UnknownNameError(f"option of controller {name!r}", f"policy.{name}.{key}", known)
