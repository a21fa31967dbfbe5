"""Tier 1-2 tests of the batched sagittal LIP walker (footplace.sim)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from footplace.control import LipPolicy, OnlineEstimationPolicy, Policy
from footplace.errors import ConfigError
from footplace.models import end_velocity, propagate, time_constant
from footplace.sensing import SensorChain
from footplace.sim import SagittalWalker, Status, StepLog

DT = 0.005  # 100 ticks per 0.5 s step: fast, and the walker's integration is exact anyway
STEP_TIME = 0.5
TICKS = int(round(STEP_TIME / DT))


def log_arrays(log: StepLog):
    """Every per-step array of a StepLog (and of its trace), by name; fields left unset (None) are skipped.

    ``push_times`` is not per step (``(n, k)`` event times, inf-padded): it is left out.
    """
    arrays = {
        f.name: getattr(log, f.name)
        for f in dataclasses.fields(log)
        if f.name not in ("trace", "push_times") and getattr(log, f.name) is not None
    }
    if log.trace is not None:
        arrays |= {f"trace.{f.name}": getattr(log.trace, f.name) for f in dataclasses.fields(log.trace)}
    return arrays


def assert_all_finite(log: StepLog):
    for name, array in log_arrays(log).items():
        assert np.all(np.isfinite(array)), f"{name} is not finite: {array}"


class RecordingLip(LipPolicy):
    """The LIP policy, remembering every record and validity mask it was told."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.calls = []

    def observe(self, record, valid=None):
        self.calls.append((dataclasses.replace(record), None if valid is None else np.array(valid)))
        super().observe(record, valid)


class HugePlacement(LipPolicy):
    """LIP, except that walker 1 always steps 5 m ahead (beyond any reach; its own reach allows it)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, max_placement=10.0, **kwargs)

    def place(self, x0, v0, vd):
        p = self.lip_placement(x0, v0, vd)
        p[1] += 5.0
        return p


class NanPlacement(Policy):
    """A broken policy: overrides plan itself (bypassing Policy.plan's LIP fallback)."""

    def __init__(self, *args, bad_walker=1, from_call=0, **kwargs):
        super().__init__(*args, **kwargs)
        self.bad_walker, self.from_call, self.calls = bad_walker, from_call, 0

    def place(self, x0, v0, vd):
        return self.lip_placement(x0, v0, vd)

    def plan(self, touchdown, *args, **kwargs):
        p = super().plan(touchdown, *args, **kwargs).copy()  # the LIP placement, (n, d)
        if self.calls >= self.from_call:
            p[self.bad_walker] = np.nan
        self.calls += 1
        return p


# -- configuration -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"com_height": 0.0}, "walker.com_height"),
        ({"com_height": [1.2, -1.0], "n": 2}, "walker.com_height"),
        ({"step_time": 0.0}, "walker.step_time"),
        ({"step_time": -0.5}, "walker.step_time"),
        ({"dt": 0.0}, "walker.dt"),
        ({"dt": -0.001}, "walker.dt"),
        ({"dt": 0.003}, "walker.dt"),  # does not divide 0.5 s
        ({"dt": 0.7}, "walker.dt"),
        ({"n": 0}, "n"),
        ({"reach": 0.0}, "walker.reach"),
        ({"initial_velocity": np.nan}, "walker.initial_velocity"),
        ({"initial_com_rel_stance": np.inf}, "walker.initial_com_rel_stance"),
        ({"sensor": SensorChain([], 0.002)}, "sensor.dt"),
    ],
)
def test_invalid_walker_config_raises(kwargs, field):
    with pytest.raises(ConfigError) as info:
        SagittalWalker(**kwargs)
    assert info.value.field == field
    assert field in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"steps": 0}, "walker.steps"),
        ({"steps": -3}, "walker.steps"),
        ({"steps": 2, "target_velocity": np.nan}, "walker.target_velocity"),
        ({"steps": 2, "target_velocity": [0.5, np.inf]}, "walker.target_velocity"),
        ({"steps": 2, "pushes": {3: np.nan}}, "pushes[3]"),
        ({"steps": 2, "pushes": {"3": 0.1}}, "pushes"),
    ],
)
def test_invalid_run_arguments_raise(kwargs, field):
    walker = SagittalWalker(dt=DT, n=2)
    with pytest.raises(ConfigError) as info:
        walker.run(LipPolicy(n=2), **kwargs)
    assert info.value.field == field


def test_policy_batch_size_must_match():
    with pytest.raises(ConfigError) as info:
        SagittalWalker(dt=DT, n=2).run(LipPolicy(n=3), 2)
    assert info.value.field == "policy.n"


# -- exact sensing with the exact model ------------------------------------------------------------


HEIGHTS = np.array([1.1, 1.2, 1.32])


def deadbeat_run(steps=5, target=0.5, trace=False):
    walker = SagittalWalker(
        com_height=HEIGHTS,
        step_time=STEP_TIME,
        dt=DT,
        n=3,
        initial_com_rel_stance=[-0.05, 0.0, 0.03],
        initial_velocity=[0.3, 0.0, 0.8],
    )
    return walker.run(LipPolicy(com_height=HEIGHTS, step_time=STEP_TIME, n=3), steps, target, trace=trace)


def test_exact_lip_reaches_target_at_end_of_step_one():
    log = deadbeat_run()
    assert log.velocity_final.shape == (5, 3, 1)  # (steps, n, d)
    assert not np.allclose(log.velocity_final[0], 0.5)  # step 0 is not controlled
    np.testing.assert_allclose(log.velocity_final[1:], 0.5, rtol=0, atol=5e-13)  # measured 5.7e-14
    np.testing.assert_array_equal(log.status, Status.WALKING)
    assert not log.fallen.any()
    np.testing.assert_array_equal(log.fall_step, [-1, -1, -1])
    # exact sensing: measurements are the truth, the realised placement is the planned one
    np.testing.assert_allclose(log.measured_velocity_final, log.velocity_final, atol=1e-15)
    np.testing.assert_allclose(log.measured_com_rel_stance, log.com_rel_stance, atol=1e-14)
    np.testing.assert_allclose(log.placement_realized, log.placement, atol=1e-14)
    np.testing.assert_allclose(log.placement, log.placement_ideal, rtol=0, atol=1e-13)  # measured 9.9e-15
    np.testing.assert_array_equal(
        log.alpha, np.broadcast_to(LipPolicy(com_height=HEIGHTS, n=3).alpha0, (5, 3, 1, 3))
    )


def test_step_bookkeeping():
    log = deadbeat_run(steps=4).axis(0)  # the sagittal view, (steps, n)
    np.testing.assert_allclose(log.time_end, [0.5, 1.0, 1.5, 2.0])
    np.testing.assert_array_equal(log.com_rel_stance[0], [-0.05, 0.0, 0.03])
    np.testing.assert_array_equal(log.velocity_initial[0], [0.3, 0.0, 0.8])
    np.testing.assert_array_equal(log.target_velocity, np.full((4, 3), 0.5))
    # the velocity is continuous across a touchdown; the new step starts −p from the new foot
    np.testing.assert_array_equal(log.velocity_initial[1:], log.velocity_final[:-1])
    np.testing.assert_allclose(log.com_rel_stance[1:], -log.placement_realized[:-1], atol=1e-15)
    # within a step the truth follows eqs. (1)-(2) of its own height
    t_c = time_constant(HEIGHTS)
    np.testing.assert_allclose(
        log.velocity_final, end_velocity(log.com_rel_stance, log.velocity_initial, STEP_TIME, t_c), atol=1e-11
    )
    assert log.trace is None


def test_target_schedule_is_tracked_with_one_step_delay():
    schedule = np.array([0.5, 0.5, 0.8, 0.2, -0.1, 0.4])[:, None]  # (steps + 1, 1)
    walker = SagittalWalker(dt=DT, n=2, initial_velocity=[0.5, 0.2])
    log = walker.run(LipPolicy(n=2), 5, schedule).axis(0)
    np.testing.assert_array_equal(log.target_velocity, np.broadcast_to(schedule[:-1], (5, 2)))
    np.testing.assert_allclose(
        log.velocity_final[1:], np.broadcast_to(schedule[1:-1], (4, 2)), rtol=0, atol=5e-14
    )  # measured 5.8e-15


# -- batch = separate runs ------------------------------------------------------------------------


def test_batch_equals_separate_single_runs():
    n, steps = 3, 12
    true_heights = np.array([1.2, 1.26, 1.32])
    seeds = [101, 202, 303]
    noise_std = np.array([[1e-4, 3e-4, 0.0], [1e-3, 2e-3, 5e-4]])  # (2, n)
    taus = np.array([0.01, 0.02, 0.005])

    def run(index):
        idx = slice(None) if index is None else [index]
        m = n if index is None else 1
        chain = SensorChain.from_parameters(
            m, DT, seeds=np.array(seeds)[idx], noise_std=noise_std[:, idx], lowpass_time_constant=taus[idx]
        )
        walker = SagittalWalker(com_height=true_heights[idx], dt=DT, n=m, sensor=chain, initial_velocity=0.4)
        return walker.run(OnlineEstimationPolicy(com_height=1.2, n=m), steps, 0.5)

    batch = run(None)
    assert not np.allclose(batch.alpha[-1], batch.alpha[0])  # the estimator did move
    for i in range(n):
        single = run(i)
        for name, array in log_arrays(batch).items():
            other = log_arrays(single)[name]
            if array.ndim >= 2:  # per-walker arrays: (steps, n, ...)
                np.testing.assert_allclose(array[:, i], other[:, 0], rtol=1e-12, atol=1e-12, err_msg=name)
            else:
                np.testing.assert_array_equal(array, other, err_msg=name)


# -- falls and broken policies --------------------------------------------------------------------


def test_walker_stepping_out_of_reach_falls_and_freezes():
    walker = SagittalWalker(dt=DT, n=3, initial_velocity=0.5, reach=1.0)
    log = walker.run(HugePlacement(n=3), 6, 0.5, trace=True)
    np.testing.assert_array_equal(log.status[:, 1], Status.FALLEN)
    np.testing.assert_array_equal(log.status[:, [0, 2]], Status.WALKING)
    np.testing.assert_array_equal(log.fallen, [False, True, False])
    np.testing.assert_array_equal(log.fall_step, [-1, 0, -1])
    # frozen: the fallen walker no longer moves
    assert np.all(log.com_rel_stance[1:, 1] == log.com_rel_stance[1, 1])
    np.testing.assert_array_equal(log.velocity_initial[1:, 1], 0.0)
    np.testing.assert_array_equal(log.velocity_final[1:, 1], 0.0)
    x_after = log.trace.com_rel_stance[TICKS:, 1]
    assert np.all(x_after == x_after[0])
    np.testing.assert_array_equal(log.trace.velocity[TICKS + 1 :, 1], 0.0)
    # the others are untouched by their neighbour's fall
    np.testing.assert_allclose(log.velocity_final[1:, [0, 2]], 0.5, rtol=0, atol=5e-14)  # measured 5.2e-15
    assert_all_finite(log)


def test_huge_push_makes_a_walker_fall():
    walker = SagittalWalker(dt=DT, n=3, initial_velocity=0.5)
    push_tick = TICKS + TICKS // 2  # the middle of step 1
    log = walker.run(LipPolicy(n=3), 6, 0.5, pushes={push_tick: [0.1, 0.0, 20.0]}, trace=True)
    np.testing.assert_array_equal(log.fall_step, [-1, -1, 1])
    np.testing.assert_array_equal(log.fallen, [False, False, True])
    np.testing.assert_array_equal(log.status[:1, 2], Status.WALKING)
    np.testing.assert_array_equal(log.status[1:, 2], Status.FALLEN)
    np.testing.assert_array_equal(log.velocity_initial[2:, 2], 0.0)
    # the push shows in the trace exactly at its tick
    jump = (
        log.trace.velocity[push_tick + 1, 0]
        - propagate(
            log.trace.com_rel_stance[push_tick, 0], log.trace.velocity[push_tick, 0], DT, time_constant(1.2)
        )[1]
    )
    assert jump == pytest.approx(0.1 * np.cosh(DT / time_constant(1.2)), rel=1e-9)
    # a small push is rejected by the deadbeat controller two steps later; an unpushed walker is unaffected
    assert abs(log.velocity_final[2, 0] - 0.5) > 1e-3
    np.testing.assert_allclose(log.velocity_final[3:, 0], 0.5, rtol=0, atol=5e-14)  # measured 5.0e-15
    np.testing.assert_allclose(log.velocity_final[1:, 1], 0.5, rtol=0, atol=5e-14)  # measured 5.2e-15
    assert_all_finite(log)


def test_push_on_a_fallen_walker_is_ignored():
    walker = SagittalWalker(dt=DT, n=3, initial_velocity=0.5)
    log = walker.run(HugePlacement(n=3), 4, 0.5, pushes={3 * TICKS: [0.0, 50.0, 0.0]})
    np.testing.assert_array_equal(log.velocity_final[1:, 1], 0.0)
    assert_all_finite(log)


def test_extreme_push_falls_without_crashing():
    walker = SagittalWalker(dt=0.01, n=2, initial_velocity=0.3)
    with np.errstate(over="ignore"):
        log = walker.run(LipPolicy(n=2), 4, 0.5, pushes={60: [0.0, 1e308]})  # a finite, if absurd, push
    np.testing.assert_array_equal(log.fallen, [False, True])
    assert_all_finite(log)


@pytest.mark.parametrize("from_call", [0, 2])
def test_nonfinite_placement_marks_walker_and_does_not_crash(from_call):
    walker = SagittalWalker(dt=DT, n=3, initial_velocity=0.5)
    log = walker.run(NanPlacement(n=3, from_call=from_call), 6, 0.5)
    np.testing.assert_array_equal(log.status[:from_call, 1], Status.WALKING)
    np.testing.assert_array_equal(log.status[from_call:, 1], Status.NONFINITE_PLACEMENT)
    np.testing.assert_array_equal(log.fall_step, [-1, from_call, -1])
    np.testing.assert_array_equal(log.fallen, [False, True, False])
    # frozen from that step on, with finite state
    np.testing.assert_array_equal(log.velocity_final[from_call:, 1], 0.0)
    assert np.all(log.com_rel_stance[from_call + 1 :, 1] == log.com_rel_stance[from_call, 1])
    # the step that got the NaN placement logs it as 0, never as NaN
    assert log.placement[from_call, 1] == 0.0
    for name in (
        "com_rel_stance",
        "velocity_initial",
        "velocity_final",
        "measured_com_rel_stance",
        "measured_velocity_initial",
        "measured_velocity_final",
        "placement_ideal",
    ):
        assert np.all(np.isfinite(getattr(log, name))), name
    np.testing.assert_allclose(log.velocity_final[1:, [0, 2]], 0.5, rtol=0, atol=5e-14)  # measured 5.2e-15


def test_nonfinite_placement_leaves_step_log_finite():
    walker = SagittalWalker(dt=DT, n=3, initial_velocity=0.5)
    log = walker.run(NanPlacement(n=3), 4, 0.5)
    assert_all_finite(log)


# -- lost records --------------------------------------------------------------------------------


def test_lost_record_reaches_policy_as_invalid():
    steps, n = 5, 3
    lost = np.zeros((steps, n), bool)
    lost[1, 0] = True
    lost[3, 2] = True
    chain = SensorChain.from_parameters(n, DT, seeds=[1, 2, 3], lowpass_time_constant=0.01)
    walker = SagittalWalker(dt=DT, n=n, sensor=chain, initial_velocity=0.4)
    policy = RecordingLip(n=n)
    log = walker.run(policy, steps, 0.5, lost_records=lost)
    np.testing.assert_array_equal(log.record_lost, lost)
    assert len(policy.calls) == steps - 1  # the last step's record arrives after the run
    for j, (record, valid) in enumerate(policy.calls):  # call j carries the record of step j
        np.testing.assert_array_equal(valid, ~lost[j])
        np.testing.assert_array_equal(record.com_rel_stance, log.measured_com_rel_stance[j])
        np.testing.assert_array_equal(record.velocity_initial, log.measured_velocity_initial[j])
        np.testing.assert_array_equal(record.velocity_final, log.measured_velocity_final[j])
        np.testing.assert_array_equal(record.target_velocity, log.target_velocity[j])  # what step j aimed at
        began = -log.measured_com_rel_stance[0] if j == 0 else log.placement[j - 1]
        np.testing.assert_array_equal(record.placement, began)
        np.testing.assert_allclose(record.com_rel_stance, -record.placement, atol=1e-14)  # x̃0 = −p̃


def test_lost_records_shrink_the_online_window():
    steps, n = 5, 2
    lost = np.zeros((steps, n), bool)
    lost[[0, 2], 1] = True
    walker = SagittalWalker(dt=DT, n=n, initial_velocity=0.4)
    policy = OnlineEstimationPolicy(n=n)
    walker.run(policy, steps, 0.5, lost_records=lost)
    np.testing.assert_array_equal(policy.estimator.window.count[:, 1], [4, 2])


# -- per-tick trace ------------------------------------------------------------------------------


def test_trace_agrees_with_step_log():
    steps, n = 4, 3
    chain = SensorChain.from_parameters(
        n, DT, seeds=[4, 5, 6], noise_std=(1e-4, 1e-3), lowpass_time_constant=0.02
    )
    walker = SagittalWalker(com_height=HEIGHTS, dt=DT, n=n, sensor=chain, initial_velocity=[0.3, 0.5, 0.7])
    log = walker.run(LipPolicy(com_height=1.2, n=n), steps, 0.5, trace=True)
    tr = log.trace
    total = steps * TICKS + 1
    for array in (tr.com_rel_stance, tr.velocity, tr.measured_com_rel_stance, tr.measured_velocity):
        assert array.shape == (total, n, 1)  # (ticks + 1, n, d)
    log = log.axis(0)  # the sagittal view: steps (steps, n), trace (ticks + 1, n)
    tr = log.trace
    np.testing.assert_allclose(tr.time, np.arange(total) * DT, rtol=1e-15)
    assert tr.time[-1] == pytest.approx(log.time_end[-1])
    ends = (np.arange(steps) + 1) * TICKS
    starts = ends - TICKS
    np.testing.assert_array_equal(tr.velocity[ends], log.velocity_final)
    np.testing.assert_array_equal(tr.velocity[starts], log.velocity_initial)
    np.testing.assert_array_equal(tr.measured_velocity[ends], log.measured_velocity_final)
    np.testing.assert_array_equal(tr.measured_velocity[starts], log.measured_velocity_initial)
    np.testing.assert_array_equal(tr.com_rel_stance[0], log.com_rel_stance[0])
    np.testing.assert_array_equal(tr.measured_com_rel_stance[0], log.measured_com_rel_stance[0])
    assert not np.allclose(tr.measured_velocity, tr.velocity)  # the sensor chain is in the loop
    # within each step the trace is the closed-form LIP arc from the logged start state
    t_c = time_constant(HEIGHTS)
    offsets = np.arange(1, TICKS + 1)[:, None] * DT  # (ticks, 1)
    for s in range(steps):
        x, v = propagate(log.com_rel_stance[s], log.velocity_initial[s], offsets, t_c)
        np.testing.assert_allclose(tr.com_rel_stance[starts[s] + 1 : ends[s] + 1], x, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(tr.velocity[starts[s] + 1 : ends[s] + 1], v, rtol=1e-10, atol=1e-12)


def test_trace_does_not_change_the_run():
    a = deadbeat_run(steps=3, trace=False)
    b = deadbeat_run(steps=3, trace=True)
    for name, array in log_arrays(a).items():
        np.testing.assert_array_equal(array, log_arrays(b)[name], err_msg=name)
