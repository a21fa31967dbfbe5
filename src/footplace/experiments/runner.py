"""Build the walker, sensors and policy of a batch of scenarios, and run it.

One call simulates ``n`` walkers at once: each has its own scenario (its
own true and model heights, sensors, disturbances) and its own seed; they
must share the step time, tick and step count. A walker's random streams
depend only on its seed, never on its batch-mates, so a walker gives the
same numbers alone or in any batch.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from footplace.control import Policy, RobotKnowledge, make_policy
from footplace.errors import ConfigError
from footplace.experiments.backends import build_backend
from footplace.experiments.resources import check_batch
from footplace.experiments.scenario import Scenario, per_axis
from footplace.experiments.streams import LOSSES, NOISE, PROCESS, PUSHES, stream_seed
from footplace.models import gait_rms, lateral_gait_rms, lateral_target_velocity, time_constant
from footplace.sensing import SensorChain, noise_std_for_snr
from footplace.sim import LipWalker, StepLog, run_episode

__all__ = ["Batch", "batch_key", "build_batch", "robot_knowledge", "run_batch", "simulate", "stream_seed"]


@dataclass(frozen=True)
class Batch:
    """Everything needed to run a batch; see :func:`build_batch`.

    Attributes:
        backend: the simulator (a :class:`~footplace.sim.Backend`, batch size n).
        sensor: the sensor chain on the backend's signal.
        policy: the policy (batch size n, the backend's axes).
        robot: what every policy of this batch was told (:class:`RobotKnowledge`).
        steps: steps to run.
        targets: ``(steps + 1, n, d)`` target velocities [m/s], step frame.
        lost_records: ``(steps, n)`` booleans.
        push_times: ``(n, max push_count)`` sorted push times [s], padded with inf.
        seeds: ``(n,)`` walker seeds.
        yaw_rate: commanded turning rate [rad/s].
        step_width: ``(n,)`` commanded step widths [m].
        replan_period, replan_lead: re-planning within a step [s] (0: off).
    """

    backend: LipWalker
    sensor: SensorChain
    policy: Policy
    robot: RobotKnowledge
    steps: int
    targets: np.ndarray
    lost_records: np.ndarray
    push_times: np.ndarray
    seeds: np.ndarray
    yaw_rate: float = 0.0
    step_width: np.ndarray | None = None
    replan_period: float = 0.0
    replan_lead: float = 0.0

    @property
    def walker(self):
        """The backend (the name of the first releases)."""
        return self.backend

    @property
    def pushes(self) -> dict:
        """``{tick: Δẋ (n, d)}`` [m/s] of the LIP backend."""
        return {tick: dv.T for tick, dv in self.backend.pushes.items()}


def _shared(scenarios, getter, field):
    values = {getter(s) for s in scenarios}
    if len(values) != 1:
        raise ConfigError(field, sorted(values), "must be the same for every walker of a batch")
    return values.pop()


def batch_key(scenario: Scenario, method: str) -> tuple:
    """What walkers must share to run in one batch: :func:`build_batch` refuses a mix.

    The benchmark groups its tasks by this key; keep it in step with the
    ``_shared`` checks of :func:`build_batch` and the backend builder.
    """
    import dataclasses
    import json

    s = scenario
    body = [None if x is None else dataclasses.asdict(x) for x in (s.biped, s.gait, s.humanoid)]
    return (
        s.walker.backend,
        s.walker.axes,
        s.walker.step_time,
        s.walker.dt,
        s.walker.steps,
        s.walker.reach,
        s.walker.yaw_rate,
        s.walker.replan_period,
        s.walker.replan_lead,
        s.walker.placement_record,
        s.sensor.sample_time or s.walker.dt,
        s.robot.state_estimator,
        s.robot.kalman_acceleration_std,
        s.robot.velocity_signal,
        json.dumps(s.policy_options(method), sort_keys=True),
        json.dumps(s.backend, sort_keys=True),
        json.dumps(body, sort_keys=True),
    )


def robot_knowledge(scenarios: Sequence[Scenario]) -> RobotKnowledge:
    """What the robots of ``scenarios`` know about themselves, one entry per walker.

    The model COM height, the gait it is commanded to walk (step time and
    step width) and the design values of the robot's own estimator filter:
    its time constant is ``model.filter_time_constant`` where a scenario
    sets it (a wrong belief), else the sensor's own
    ``sensor.lowpass_time_constant`` (a robot knows its own filter). It
    describes the lag in the estimate the controllers get: with a
    ``robot.state_estimator`` that undoes the filter (``lag_compensated``,
    ``kalman``) it is 0. Every policy of a batch gets this same object.
    """
    scenarios = list(scenarios)
    step_time = _shared(scenarios, lambda s: s.walker.step_time, "walker.step_time")
    dt = _shared(scenarios, lambda s: s.walker.dt, "walker.dt")
    sample_time = _shared(scenarios, lambda s: s.sensor.sample_time or dt, "sensor.sample_time")

    def col(getter):
        return np.array([getter(s) for s in scenarios], dtype=float)

    return RobotKnowledge(
        com_height=col(lambda s: s.model.com_height),
        step_time=step_time,
        filter_time_constant=col(
            lambda s: 0.0 if s.robot.state_estimator != "lowpass" else believed_filter(s)
        ),
        filter_sample_time=sample_time,
        step_width=col(lambda s: s.walker.step_width),
    )


def believed_filter(scenario: Scenario) -> float:
    """The robot's belief of its own filter's τ [s]: ``model.filter_time_constant``, else the true one."""
    if scenario.model.filter_time_constant is None:
        return scenario.sensor.lowpass_time_constant
    return scenario.model.filter_time_constant


def _targets(scenarios, steps, step_time, axes, model_t_c):
    """``(steps + 1, n, d)`` end-of-step targets: the command, plus the lateral sway of the orbit."""
    time_end = (np.arange(steps + 1) + 1) * step_time  # end of step i, for i = 0..steps
    targets = np.stack(
        [s.command.targets(time_end, s.walker.target_velocity, axes) for s in scenarios], axis=1
    )  # (steps + 1, n, d)
    if axes == 1:
        return targets
    side = np.array([s.walker.initial_stance_side for s in scenarios], dtype=float)
    sides = side * (-1.0) ** np.arange(steps + 1)[:, None]  # stance side of step i, (steps + 1, n)
    width = np.array([s.walker.step_width for s in scenarios], dtype=float)
    targets = np.array(targets)
    targets[..., 1] = lateral_target_velocity(targets[..., 1], width, sides, step_time, model_t_c)
    return targets


def build_batch(
    scenarios: Sequence[Scenario], method: str, *, seeds=None, policy_options=None, limits=None
) -> Batch:
    """Assemble backend, sensor chain, policy and disturbances for ``scenarios``.

    Args:
        scenarios: one per walker.
        method: a registered policy name (``footplace.control.POLICIES``).
        seeds: per-walker seeds (default: each scenario's ``seed``).
        policy_options: keyword options for the policy (default: the
            scenarios' ``[policy.METHOD]`` table, which must agree).
        limits: resource bounds checked before anything is built
            (:class:`~footplace._validate.ResourceLimits`, default
            ``DEFAULT_LIMITS``; see :func:`~footplace.experiments.resources.check_batch`).
    """
    scenarios = list(scenarios)
    check_batch(scenarios, limits, method)
    n = len(scenarios)
    if n == 0:
        raise ConfigError("scenarios", [], "need at least one")
    seeds = np.array([s.seed for s in scenarios] if seeds is None else seeds, dtype=np.int64)
    if seeds.shape != (n,):
        raise ConfigError("seeds", seeds.tolist(), f"need one per walker ({n})")
    _shared(scenarios, lambda s: s.walker.backend, "walker.backend")  # one backend per batch
    axes = _shared(scenarios, lambda s: s.walker.axes, "walker.axes")
    step_time = _shared(scenarios, lambda s: s.walker.step_time, "walker.step_time")
    dt = _shared(scenarios, lambda s: s.walker.dt, "walker.dt")
    steps = _shared(scenarios, lambda s: s.walker.steps, "walker.steps")
    sample_time = _shared(scenarios, lambda s: s.sensor.sample_time or dt, "sensor.sample_time")
    yaw_rate = _shared(scenarios, lambda s: s.walker.yaw_rate, "walker.yaw_rate")

    def col(getter):
        return np.array([getter(s) for s in scenarios], dtype=float)

    def vec(getter):  # (n, d)
        return np.array([per_axis(getter(s), axes) for s in scenarios], dtype=float)

    true_height = col(lambda s: s.walker.com_height)
    true_t_c = time_constant(true_height)
    mean_target = vec(lambda s: s.walker.target_velocity)  # (n, d)
    rms = np.array(gait_rms(mean_target[:, 0], step_time, true_t_c))  # (2, n)
    if axes == 2:
        lateral = np.array(
            lateral_gait_rms(mean_target[:, 1], col(lambda s: s.walker.step_width), step_time, true_t_c)
        )
        rms = np.stack([rms, lateral], axis=1)  # (2, d, n)
    sensor = SensorChain.from_parameters(
        n,
        dt,
        seeds=[stream_seed(s, NOISE) for s in seeds],
        axes=axes,
        noise_std=noise_std_for_snr(col(lambda s: s.sensor.snr_db), rms),  # (2, n) or (2, d, n)
        lowpass_time_constant=col(lambda s: s.sensor.lowpass_time_constant),
        transport_delay=col(lambda s: s.sensor.transport_delay),
        com_position_bias=vec(lambda s: s.sensor.com_position_bias).T,  # (d, n)
        sample_time=sample_time,
        estimator=_shared(scenarios, lambda s: s.robot.state_estimator, "robot.state_estimator"),
        estimator_time_constant=col(believed_filter),
        model_time_constant=time_constant(col(lambda s: s.model.com_height)),
        acceleration_std=_shared(
            scenarios, lambda s: s.robot.kalman_acceleration_std, "robot.kalman_acceleration_std"
        ),
        bias_std=col(lambda s: s.robot.kalman_bias_std),
    )
    pushes, push_times, lost = _disturbances(scenarios, seeds, steps, step_time, dt, axes)
    backend, push_times = build_backend(scenarios, seeds, pushes=pushes, push_times=push_times)
    process = col(lambda s: s.walker.acceleration_std)
    if np.any(process > 0):  # only the LIP walker takes it (WalkerSpec refuses it elsewhere)
        backend.set_process_noise(process, [stream_seed(s, PROCESS) for s in seeds])
    if policy_options is None:
        options = [s.policy_options(method) for s in scenarios]
        if any(o != options[0] for o in options):
            raise ConfigError(f"policy.{method}", options[0], "must be the same for every walker of a batch")
        policy_options = options[0]
    reserved = {"robot", "options", "n", "axes", *RobotKnowledge.field_names()}
    for key in policy_options:
        if key in reserved:
            raise ConfigError(
                f"policy.{method}.{key}",
                policy_options[key],
                "is set by the scenario ([walker], [model], [sensor]), not as a policy option",
            )
    robot = robot_knowledge(scenarios)
    policy = make_policy(method, robot=robot, n=n, axes=axes, limits=limits, **dict(policy_options))
    targets = _targets(scenarios, steps, step_time, axes, time_constant(col(lambda s: s.model.com_height)))
    return Batch(
        backend,
        sensor,
        policy,
        robot,
        steps,
        targets,
        lost,
        push_times,
        seeds,
        yaw_rate=yaw_rate,
        step_width=col(lambda s: s.walker.step_width),
        replan_period=_shared(scenarios, lambda s: s.walker.replan_period, "walker.replan_period"),
        replan_lead=_shared(scenarios, lambda s: s.walker.replan_lead, "walker.replan_lead"),
    )


def _disturbances(scenarios, seeds, steps, step_time, dt, axes):
    """Pushes ``{tick: Δẋ (n, d)}``, push times ``(n, k)`` (inf-padded) and lost records ``(steps, n)``."""
    n = len(scenarios)
    ticks_per_step = int(round(step_time / dt))
    pushes: dict[int, np.ndarray] = {}
    push_times = []
    lost = np.zeros((steps, n), bool)
    for i, (s, seed) in enumerate(zip(scenarios, seeds, strict=True)):
        d = s.disturbance
        rng = np.random.default_rng(stream_seed(seed, PUSHES))
        times = np.sort(rng.uniform(*d.push_window, size=d.push_count))
        signs = rng.choice([-1.0, 1.0], size=d.push_count)
        angle = np.deg2rad(d.push_direction)
        direction = np.array([1.0]) if axes == 1 else np.array([np.cos(angle), np.sin(angle)])
        push_times.append(times)
        for t, sign in zip(times, signs, strict=True):
            tick = int(round(t / dt))
            if tick < steps * ticks_per_step:
                pushes.setdefault(tick, np.zeros((n, axes)))[i] += sign * d.push_velocity * direction
        if d.record_loss_probability > 0:
            lost[:, i] = (
                np.random.default_rng(stream_seed(seed, LOSSES)).random(steps) < d.record_loss_probability
            )
    width = max((len(t) for t in push_times), default=0)
    push_array = np.full((n, width), np.inf)
    for i, t in enumerate(push_times):
        push_array[i, : len(t)] = t
    return pushes, push_array, lost


def simulate(scenarios, method: str, *, seeds=None, trace=False, policy_options=None) -> StepLog:
    """Run ``method`` on a batch of scenarios (one per walker); see :func:`build_batch`."""
    if isinstance(scenarios, Scenario):
        scenarios = [scenarios]
    return run_batch(build_batch(scenarios, method, seeds=seeds, policy_options=policy_options), trace=trace)


def run_batch(batch: Batch, *, trace=False) -> StepLog:
    """Run a batch from :func:`build_batch` (its pushes and lost records included).

    The log carries the push times (``StepLog.push_times``) and the backend's
    oracle placement where it has one (the LIP walker: eq. (9) from the true
    state and model).
    """
    log = run_episode(
        batch.backend,
        batch.policy,
        batch.sensor,
        batch.steps,
        batch.targets,
        lost_records=batch.lost_records if batch.lost_records.any() else None,
        yaw_rate=batch.yaw_rate,
        replan_period=batch.replan_period,
        replan_lead=batch.replan_lead,
        trace=trace,
    )
    log = dataclasses.replace(
        log,
        push_times=np.array(batch.push_times, dtype=float),
        step_width=None if batch.step_width is None else np.array(batch.step_width, dtype=float),
    )
    oracle = getattr(batch.backend, "ideal_placement", None)
    if oracle is None:
        return log
    return log.with_ideal(oracle(log.velocity_final, batch.targets[1:]))
