"""Build the walker, sensors and policy of a batch of scenarios, and run it.

One call simulates ``n`` walkers at once: each has its own scenario (its
own true and model heights, sensors, disturbances) and its own seed; they
must share the step time, tick and step count. A walker's random streams
depend only on its seed, never on its batch-mates, so a walker gives the
same numbers alone or in any batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from footplace.control import POLICIES, Policy, make_policy
from footplace.errors import ConfigError
from footplace.experiments.scenario import Scenario
from footplace.models import gait_rms, time_constant
from footplace.sensing import SensorChain, noise_std_for_snr
from footplace.sim import SagittalWalker, StepLog

__all__ = ["Batch", "build_batch", "run_batch", "simulate", "stream_seed"]

# independent random streams of one walker, keyed by (seed, stream)
NOISE, PUSHES, LOSSES = 0, 1, 2


def stream_seed(seed, stream):
    """A 64-bit seed for ``stream`` of the walker seeded ``seed``."""
    return int(np.random.SeedSequence([int(seed), int(stream)]).generate_state(1, np.uint64)[0])


@dataclass(frozen=True)
class Batch:
    """Everything needed to run a batch; see :func:`build_batch`.

    Attributes:
        walker, policy: the simulator and the policy (batch size n).
        steps: steps to run.
        targets: ``(steps + 1, n)`` target velocities [m/s].
        pushes: ``{tick: Δẋ (n,)}`` [m/s].
        lost_records: ``(steps, n)`` booleans.
        push_times: ``(n, max push_count)`` sorted push times [s], padded with inf.
        seeds: ``(n,)`` walker seeds.
    """

    walker: SagittalWalker
    policy: Policy
    steps: int
    targets: np.ndarray
    pushes: dict
    lost_records: np.ndarray
    push_times: np.ndarray
    seeds: np.ndarray


def _shared(scenarios, getter, field):
    values = {getter(s) for s in scenarios}
    if len(values) != 1:
        raise ConfigError(field, sorted(values), "must be the same for every walker of a batch")
    return values.pop()


def build_batch(scenarios: Sequence[Scenario], method: str, *, seeds=None, policy_options=None) -> Batch:
    """Assemble walker, sensor chain, policy and disturbances for ``scenarios``.

    Args:
        scenarios: one per walker.
        method: a registered policy name (``footplace.control.POLICIES``).
        seeds: per-walker seeds (default: each scenario's ``seed``).
        policy_options: keyword options for the policy (default: the
            scenarios' ``[policy.METHOD]`` table, which must agree).
    """
    scenarios = list(scenarios)
    n = len(scenarios)
    if n == 0:
        raise ConfigError("scenarios", [], "need at least one")
    seeds = np.array([s.seed for s in scenarios] if seeds is None else seeds, dtype=np.int64)
    if seeds.shape != (n,):
        raise ConfigError("seeds", seeds.tolist(), f"need one per walker ({n})")
    step_time = _shared(scenarios, lambda s: s.walker.step_time, "walker.step_time")
    dt = _shared(scenarios, lambda s: s.walker.dt, "walker.dt")
    steps = _shared(scenarios, lambda s: s.walker.steps, "walker.steps")
    sample_time = _shared(scenarios, lambda s: s.sensor.sample_time or dt, "sensor.sample_time")

    def col(getter):
        return np.array([getter(s) for s in scenarios], dtype=float)

    true_height = col(lambda s: s.walker.com_height)
    rms = np.array(gait_rms(col(lambda s: s.walker.target_velocity), step_time, time_constant(true_height)))
    sensor = SensorChain.from_parameters(
        n,
        dt,
        seeds=[stream_seed(s, NOISE) for s in seeds],
        noise_std=noise_std_for_snr(col(lambda s: s.sensor.snr_db), rms),  # (2, n)
        lowpass_time_constant=col(lambda s: s.sensor.lowpass_time_constant),
        transport_delay=col(lambda s: s.sensor.transport_delay),
        com_position_bias=col(lambda s: s.sensor.com_position_bias),
        sample_time=sample_time,
    )
    walker = SagittalWalker(
        true_height,
        step_time,
        dt,
        n=n,
        sensor=sensor,
        reach=_shared(scenarios, lambda s: s.walker.reach, "walker.reach"),
        initial_com_rel_stance=col(lambda s: s.walker.initial_com_rel_stance),
        initial_velocity=col(lambda s: s.walker.initial_velocity),
    )
    if policy_options is None:
        options = [s.policy_options(method) for s in scenarios]
        if any(o != options[0] for o in options):
            raise ConfigError(f"policy.{method}", options[0], "must be the same for every walker of a batch")
        policy_options = options[0]
    policy_options = dict(policy_options)
    lag_aware = method in POLICIES and POLICIES[method].knows_sensor_filter
    if lag_aware and "filter_time_constant" not in policy_options:
        # a lag-aware policy knows its robot's own estimator filter (a design value)
        policy_options["filter_time_constant"] = col(
            lambda s: (
                s.sensor.lowpass_time_constant
                if s.model.filter_time_constant is None
                else s.model.filter_time_constant
            )
        )
        policy_options.setdefault("filter_sample_time", sample_time)
    policy = make_policy(
        method, com_height=col(lambda s: s.model.com_height), step_time=step_time, n=n, **policy_options
    )

    time_end = (np.arange(steps + 1) + 1) * step_time  # end of step i, for i = 0..steps
    targets = np.stack([s.command.targets(time_end, s.walker.target_velocity) for s in scenarios], axis=1)

    ticks_per_step = walker.ticks_per_step
    pushes: dict[int, np.ndarray] = {}
    push_times = []
    lost = np.zeros((steps, n), bool)
    for i, (s, seed) in enumerate(zip(scenarios, seeds, strict=True)):
        d = s.disturbance
        rng = np.random.default_rng(stream_seed(seed, PUSHES))
        times = np.sort(rng.uniform(*d.push_window, size=d.push_count))
        signs = rng.choice([-1.0, 1.0], size=d.push_count)
        push_times.append(times)
        for t, sign in zip(times, signs, strict=True):
            tick = int(round(t / dt))
            if tick < steps * ticks_per_step:
                pushes.setdefault(tick, np.zeros(n))[i] += sign * d.push_velocity
        if d.record_loss_probability > 0:
            lost[:, i] = (
                np.random.default_rng(stream_seed(seed, LOSSES)).random(steps) < d.record_loss_probability
            )
    width = max((len(t) for t in push_times), default=0)
    push_array = np.full((n, width), np.inf)
    for i, t in enumerate(push_times):
        push_array[i, : len(t)] = t
    return Batch(walker, policy, steps, targets, pushes, lost, push_array, seeds)


def simulate(scenarios, method: str, *, seeds=None, trace=False, policy_options=None) -> StepLog:
    """Run ``method`` on a batch of scenarios (one per walker); see :func:`build_batch`."""
    if isinstance(scenarios, Scenario):
        scenarios = [scenarios]
    return run_batch(build_batch(scenarios, method, seeds=seeds, policy_options=policy_options), trace=trace)


def run_batch(batch: Batch, *, trace=False) -> StepLog:
    """Run a batch from :func:`build_batch` (its pushes and lost records included)."""
    return batch.walker.run(
        batch.policy,
        batch.steps,
        batch.targets,
        trace=trace,
        lost_records=batch.lost_records if batch.lost_records.any() else None,
        pushes=batch.pushes or None,
    )
