"""The simulator of a batch of scenarios: the LIP walker or a MuJoCo robot (the biped, a humanoid).

:func:`build_backend` turns the ``[walker]`` (and, for MuJoCo, ``[biped]``
or ``[humanoid]``, ``[gait]``, ``[push]``) tables of a batch of scenarios into one backend of
:mod:`footplace.sim.backend`. Everything random about a walker comes from
its own seed (:func:`footplace.experiments.streams.stream_seed`), never from
its batch-mates:

* initial state jitter: ``walker.initial_velocity_jitter`` σ [m/s], one
  Gaussian draw per axis from stream :data:`INITIAL`;
* push timing (biped): the start of each ``[push]`` drawn uniformly in
  ``push.window`` from stream :data:`FORCE_PUSHES`;
* sensor noise: the sensor chain's own per-seed stream (runner).

What the robot knows about the biped is built by the runner as for any
backend: its model height is ``model.com_height``, which a mujoco scenario
defaults to the gait's whole-body COM height ``gait.com_height``
(:mod:`footplace.experiments.scenario`). The biped has no LIP oracle
(``ideal_placement``): its logs carry ``placement_ideal = None``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from footplace._plugins import one_line
from footplace.errors import ConfigError, FootplaceError
from footplace.experiments.scenario import Scenario, per_axis
from footplace.experiments.streams import FORCE_PUSHES, INITIAL, stream_seed
from footplace.sim import BackendSetup, LipWalker
from footplace.sim.plugins import backend_options, is_builtin, resolve_backend

__all__ = ["FORCE_PUSHES", "INITIAL", "BuiltBackend", "build_backend", "force_pushes"]



class BuiltBackend(NamedTuple):
    """A batch's backend and its push times.

    Attributes:
        backend: a :class:`~footplace.sim.LipWalker` or a
            :class:`~footplace.sim.mujoco.MujocoBackend` of n walkers.
        push_times: ``(n, k)`` sorted push start times [s], inf-padded (the
            events metrics measure recovery from).
    """

    backend: object
    push_times: np.ndarray


def _same(scenarios, getter, field):
    first = getter(scenarios[0])
    for s in scenarios[1:]:
        if getter(s) != first:
            raise ConfigError(field, getter(s), f"must be the same for every walker of a batch (not {first})")
    return first


def _initial_velocity(scenarios, seeds, axes):
    """``(n, d)`` initial velocities [m/s]: the scenario's, plus its seed's jitter."""
    base = np.array([per_axis(s.walker.initial_velocity, axes) for s in scenarios], dtype=float)
    for i, (s, seed) in enumerate(zip(scenarios, seeds, strict=True)):
        sigma = s.walker.initial_velocity_jitter
        if sigma > 0:
            base[i] += sigma * np.random.default_rng(stream_seed(seed, INITIAL)).standard_normal(axes)
    return base


def force_pushes(scenarios: Sequence[Scenario], seeds, axes: int):
    """The biped's pushes: ``(list of Push, push_times (n, k))`` from each scenario's ``[push]``.

    Push ``j`` of every walker is one :class:`~footplace.sim.mujoco.Push` with
    per-walker start, duration and force (zero force where a walker has fewer
    pushes); start times are drawn per walker from stream :data:`FORCE_PUSHES`.
    """
    from footplace.sim.mujoco import Push

    n = len(scenarios)
    times = []
    for s, seed in zip(scenarios, seeds, strict=True):
        p = s.push
        if p is None or p.count == 0:
            times.append(np.zeros(0))
            continue
        rng = np.random.default_rng(stream_seed(seed, FORCE_PUSHES))
        times.append(np.sort(rng.uniform(*p.window, size=p.count)))
    width = max((len(t) for t in times), default=0)
    push_times = np.full((n, width), np.inf)
    pushes = []
    for j in range(width):
        start, duration, force = np.zeros(n), np.zeros(n), np.zeros((n, axes))
        for i, (s, t) in enumerate(zip(scenarios, times, strict=True)):
            if j < len(t):
                push_times[i, j] = start[i] = t[j]
                duration[i] = s.push.duration
                force[i] = s.push.force_vector(axes)
        pushes.append(Push(time=start, duration=duration, force=force))
    return pushes, push_times


def build_backend(
    scenarios: Sequence[Scenario], seeds, *, pushes=None, push_times=None, nthread: int = 1
) -> BuiltBackend:
    """The backend of a batch: one walker per scenario, ``walker.backend`` shared.

    Args:
        scenarios: one per walker (validated :class:`Scenario` s).
        seeds: ``(n,)`` walker seeds.
        pushes: the LIP walker's velocity impulses ``{tick: Δẋ (n, d)}`` (runner).
        push_times: their ``(n, k)`` times [s] (the LIP walker's events).
        nthread: MuJoCo threads stepping the batch (0: all CPUs).

    Raises:
        ConfigError: the walkers cannot share one backend (the field is named).
    """
    scenarios = list(scenarios)
    seeds = np.asarray(seeds, dtype=np.int64)
    name = _same(scenarios, lambda s: s.walker.backend, "walker.backend")
    axes = _same(scenarios, lambda s: s.walker.axes, "walker.axes")
    n = len(scenarios)
    velocity = _initial_velocity(scenarios, seeds, axes)
    offsets = np.array([per_axis(s.walker.initial_com_rel_stance, axes) for s in scenarios], dtype=float)
    if not is_builtin(name):
        return _plugin_backend(name, scenarios, seeds, offsets, velocity, axes)
    if name == "lip":
        backend = LipWalker(
            np.array([s.walker.com_height for s in scenarios], dtype=float),
            _same(scenarios, lambda s: s.walker.step_time, "walker.step_time"),
            _same(scenarios, lambda s: s.walker.dt, "walker.dt"),
            n=n,
            axes=axes,
            reach=_same(scenarios, lambda s: s.walker.reach, "walker.reach"),
            initial_com_rel_stance=offsets,
            initial_velocity=velocity,
            initial_stance_side=np.array([s.walker.initial_stance_side for s in scenarios], dtype=np.int8),
            pushes={} if pushes is None else pushes,
        )
        return BuiltBackend(backend, np.full((n, 0), np.inf) if push_times is None else push_times)
    from footplace.sim.mujoco import MujocoBackend

    biped = _same(scenarios, lambda s: s.biped, "biped")
    humanoid = _same(scenarios, lambda s: s.humanoid, "humanoid")
    gait = _same(scenarios, lambda s: s.gait, "gait")
    record = _same(scenarios, lambda s: s.walker.placement_record, "walker.placement_record")
    signal = _same(scenarios, lambda s: s.robot.velocity_signal, "robot.velocity_signal")
    force, times = force_pushes(scenarios, seeds, axes)
    robot = None
    if humanoid is not None:
        from footplace.sim.mujoco.robots.humanoid import HumanoidRobot

        robot = HumanoidRobot(humanoid)
    backend = MujocoBackend(
        n,
        robot=robot,
        variant="3d" if axes == 2 else "planar",
        biped=biped,
        gait=gait,
        initial_com_rel_stance=offsets,
        initial_velocity=velocity,
        pushes=force,
        placement_record=record,
        velocity_signal=signal,
        nthread=nthread,
    )
    return BuiltBackend(backend, times)


def _plugin_backend(name, scenarios, seeds, offsets, velocity, axes) -> BuiltBackend:
    """A plug-in backend ``name`` built from :class:`~footplace.sim.BackendSetup` (its options shared)."""
    import json

    tables = {json.dumps(s.backend, sort_keys=True) for s in scenarios}
    if len(tables) != 1:
        raise ConfigError("backend", sorted(tables), "must be the same for every walker of a batch")
    cls = resolve_backend(name)
    n = len(scenarios)
    setup = BackendSetup(
        n=n,
        axes=axes,
        dt=_same(scenarios, lambda s: s.walker.dt, "walker.dt"),
        step_time=_same(scenarios, lambda s: s.walker.step_time, "walker.step_time"),
        com_height=np.array([s.walker.com_height for s in scenarios], dtype=float),
        reach=_same(scenarios, lambda s: s.walker.reach, "walker.reach"),
        initial_com_rel_stance=offsets,
        initial_velocity=velocity,
        initial_stance_side=np.array([s.walker.initial_stance_side for s in scenarios], dtype=np.int8),
        seeds=np.asarray(seeds, dtype=np.int64),
        options=backend_options(name, scenarios[0].backend),
    )
    try:
        backend = cls(setup)
    except FootplaceError:
        raise
    except Exception as exc:  # a plug-in's constructor that fails names itself, in one line
        raise ConfigError(
            "walker.backend", name, f"{cls.__name__}(setup) raised {type(exc).__name__}: {one_line(exc)}"
        ) from None
    return BuiltBackend(backend, np.full((n, 0), np.inf))
