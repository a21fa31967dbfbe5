"""The innovation-gated online estimator (footplace.control.robust).

Tier 1 (contracts): configuration errors, non-finite records leave every
array unchanged, missing entries are skipped per walker. Tier 2 (math): the
docstring's innovations and gate, the period-one gait as a fixed point, a
push rejected without touching the estimate while ordinary noisy data is
accepted, a lasting change accepted after m rejections; the cost-saving
paths (the gate's median, the estimator's large-batch window) give the
plain computations' numbers bit for bit. Tier 3 (closed
loop): on the push sweep the gated policy re-settles where online_lag does
not, and on Cases 2-4 (no pushes) it is online_lag bit for bit.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from _lip_steps import STEP_TIME, lip_records
from footplace.control import POLICIES, OnlineRobustPolicy, StepRecord, make_policy
from footplace.control.robust import _median_last_axis
from footplace.errors import ConfigError, MeasurementError
from footplace.estimation import (
    FifoWindow,
    ScaledFifoWindow,
    WindowedTikhonov,
    column_scales,
    tikhonov_solve,
)
from footplace.experiments import build_batch, evaluate, load_scenario
from footplace.experiments.runner import run_batch
from footplace.models import end_velocity, periodic_gait, time_constant
from footplace.sim import SagittalWalker

RECORD_FIELDS = ("com_rel_stance", "velocity_initial", "velocity_final", "placement")


def pushed(record, walker, delta):
    """``record`` with the end velocity of ``walker`` moved by ``delta`` [m/s] (a push)."""
    vf = record.velocity_final.copy()
    vf[walker] += delta
    return StepRecord(record.com_rel_stance, record.velocity_initial, vf, record.placement)


def primed_policy(rng, n=3, steps=12, noise=1e-4, **options):
    policy = OnlineRobustPolicy(n=n, **options)
    for record in lip_records(rng, n, steps, noise=noise):
        policy.observe(record)
    return policy


def full_state(policy):
    """Every array the policy's learning touches."""
    est = policy.estimator
    return (
        est.window.features.copy(),
        est.window.targets.copy(),
        est.window.count.copy(),
        est.theta.copy(),
        policy._scale_window.copy(),
        policy._scale_count.copy(),
        policy.rejections.copy(),
        policy.rejected.copy(),
    )


def assert_walker_state_equal(before, after, walker=slice(None)):
    for a, b in zip(before, after, strict=True):
        assert np.array_equal(a[walker], b[walker])


# -- tier 1: contracts -----------------------------------------------------------------------


def test_registered_by_name():
    assert POLICIES["online_robust"] is OnlineRobustPolicy
    policy = make_policy("online_robust", n=2, gate_floor=0.1, max_rejections=2)
    assert policy.n == 2 and policy.gate_floor == 0.1 and policy.max_rejections == 2


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"gate_sigmas": 0.0}, "policy.online_robust.gate_sigmas"),
        ({"gate_floor": -0.01}, "policy.online_robust.gate_floor"),
        ({"gate_floor": np.nan}, "policy.online_robust.gate_floor"),
        ({"max_rejections": 0}, "policy.online_robust.max_rejections"),
        ({"max_rejections": 2.5}, "policy.online_robust.max_rejections"),
        ({"scale_window": 0}, "policy.online_robust.scale_window"),
        ({"forgetting": 1.5}, "policy.online_robust.forgetting"),
    ],
)
def test_invalid_configuration_names_the_field(options, field):
    with pytest.raises(ConfigError) as info:
        OnlineRobustPolicy(n=2, **options)
    assert info.value.field == field


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("field", RECORD_FIELDS)
def test_nonfinite_record_raises_and_changes_nothing(rng, field, bad):
    policy = primed_policy(rng)
    twin = copy.deepcopy(policy)  # never sees the bad record
    before = full_state(policy)
    good = lip_records(rng, 3, 1)[0]
    values = {name: getattr(good, name).copy() for name in RECORD_FIELDS}
    values[field][1] = bad
    with pytest.raises(MeasurementError) as info:
        policy.observe(StepRecord(**values))
    assert info.value.field == f"{field}[1]"
    assert_walker_state_equal(before, full_state(policy))
    policy.observe(good)  # not poisoned: the next record acts exactly as without the bad one
    twin.observe(good)
    assert_walker_state_equal(full_state(twin), full_state(policy))


def test_missing_entries_may_be_nan_and_leave_that_walker_unchanged(rng):
    policy = primed_policy(rng)
    before = full_state(policy)
    good = lip_records(rng, 3, 1)[0]
    values = {name: getattr(good, name).copy() for name in RECORD_FIELDS}
    for name in RECORD_FIELDS:
        values[name][1] = np.nan
    policy.observe(StepRecord(**values), valid=np.array([True, False, True]))
    after = full_state(policy)
    assert_walker_state_equal(before, after, walker=1)
    assert np.all(after[2][[0, 2]] >= before[2][[0, 2]])  # the others took the row
    assert np.all(after[5][[0, 2]] == before[5][[0, 2]] + 1)
    assert np.isfinite(after[4]).all() and np.isfinite(after[3]).all()


def test_reset_returns_to_the_constructed_state(rng):
    fresh = full_state(OnlineRobustPolicy(n=3))
    policy = primed_policy(rng)
    policy.observe(pushed(lip_records(rng, 3, 1)[0], 0, 0.3))
    policy.reset()
    assert_walker_state_equal(fresh, full_state(policy))


# -- tier 2: the math in the docstring --------------------------------------------------------


def test_innovations_and_gate_follow_the_docstring(rng):
    policy = primed_policy(rng, noise=0.01)
    record = lip_records(rng, 3, 1, noise=0.01)[0]
    theta = policy.estimator.theta
    ones = np.ones(3)
    x_alpha = np.stack([record.com_rel_stance, record.velocity_initial, ones], axis=-1)
    x_beta = np.stack([record.velocity_initial, record.velocity_final, ones], axis=-1)
    r_alpha = record.velocity_final - np.einsum("ni,ni->n", x_alpha, theta[:, 0])
    t_c, tau = time_constant(1.2), STEP_TIME / time_constant(1.2)
    r_beta = (record.placement - np.einsum("ni,ni->n", x_beta, theta[:, 1])) / (t_c / np.sinh(tau))
    np.testing.assert_allclose(
        policy.innovations(record), np.abs(np.stack([r_alpha, r_beta], -1)), rtol=1e-12
    )

    sigma = 1.4826 * np.median(policy._scale_window, axis=-1)
    np.testing.assert_array_equal(policy.gate(), np.maximum(4.0 * sigma, 0.05))
    assert np.all(np.isinf(OnlineRobustPolicy(n=3).gate()))  # not armed before the window is full


def test_a_push_gives_the_same_velocity_innovation_in_both_stages():
    """At the nominal estimate an end-velocity shift δ gives |r_α| = |r_β| = |δ| (exact LIP rows)."""
    heights = np.array([0.8, 1.2, 1.6])
    t_c = time_constant(heights)
    x0, v0 = periodic_gait(0.5, STEP_TIME, t_c)
    vf = end_velocity(x0, v0, STEP_TIME, t_c)
    policy = OnlineRobustPolicy(com_height=heights, step_time=STEP_TIME, n=3)
    delta = np.array([0.3, -0.2, 0.05])
    innovation = policy.innovations(StepRecord(x0, v0, vf + delta, -x0))
    np.testing.assert_allclose(innovation, np.abs(delta)[:, None] * np.ones(2), rtol=1e-9)


@pytest.mark.parametrize("step_time", [0.3, 0.5, 0.8])
def test_exact_sensing_on_the_periodic_gait_is_a_fixed_point(step_time):
    heights = np.repeat([0.6, 1.2, 1.8], 3)
    vd = np.tile([-0.3, 0.5, 1.0], 3)
    start = periodic_gait(vd, step_time, time_constant(heights))
    walker = SagittalWalker(
        heights, step_time, 0.01, n=heights.size, initial_com_rel_stance=start[0], initial_velocity=start[1]
    )
    policy = OnlineRobustPolicy(com_height=heights, step_time=step_time, n=heights.size)
    log = walker.run(policy, 20, vd).axis(0)  # the sagittal view, (steps, n)
    steady = np.broadcast_to(vd, (20, vd.size))
    # measured: within 9.2e-14 over the heights and step times
    np.testing.assert_allclose(log.velocity_final, steady, rtol=0, atol=5e-13)
    np.testing.assert_allclose(log.velocity_initial, steady, rtol=0, atol=5e-13)
    np.testing.assert_allclose(
        log.com_rel_stance, np.broadcast_to(start[0], (20, vd.size)), rtol=0, atol=5e-13
    )
    assert not policy.rejected.any() and not policy.rejections.any()


def test_a_push_is_rejected_and_leaves_that_walkers_estimate_unchanged(rng):
    policy = primed_policy(rng)
    before = full_state(policy)
    theta_before = policy.estimator.theta.copy()
    policy.observe(pushed(lip_records(rng, 3, 1, noise=1e-4)[0], 1, 0.3))
    assert policy.rejected.tolist() == [False, True, False]
    assert policy.rejections.tolist() == [0, 1, 0]
    for i in (0, 1, 2, 3):  # window and estimate of walker 1: untouched
        assert np.array_equal(before[i][1], full_state(policy)[i][1])
    assert np.array_equal(policy.estimator.theta[1], theta_before[1])
    assert not np.array_equal(policy.estimator.theta[[0, 2]], theta_before[[0, 2]])
    # the gate of walker 1 did not widen: the push entered its scale at the gate
    assert np.all(policy.gate()[1] == 0.05)
    # the next ordinary record is accepted again
    policy.observe(lip_records(rng, 3, 1, noise=1e-4)[0])
    assert not policy.rejected.any() and policy.rejections.tolist() == [0, 0, 0]


@pytest.mark.parametrize(("noise", "max_rate"), [(1e-4, 0.0), (3e-3, 0.0), (0.02, 0.05)])
def test_ordinary_noisy_records_are_accepted(rng, noise, max_rate):
    """White velocity noise: none rejected up to 3e-3 m/s; at 0.02 m/s (about 27 dB SNR on the
    gait) the 4σ̂ gate of an 8-record median drops a few (measured 4 of 160)."""
    policy = primed_policy(rng, n=4, noise=noise)
    rejected = 0
    for record in lip_records(rng, 4, 40, noise=noise):
        policy.observe(record)
        rejected += policy.rejected.sum()
    assert rejected <= max_rate * 160


@pytest.mark.parametrize("max_rejections", [1, 2, 3])
def test_a_lasting_change_is_accepted_after_m_rejections(rng, max_rejections):
    """A velocity-reading bias that appears and stays: m records rejected, then learned."""
    policy = primed_policy(rng, n=2, max_rejections=max_rejections)
    bias = np.array([0.1, 0.0])  # walker 1 keeps its sensor: the control
    history = []
    for record in lip_records(rng, 2, 30, noise=1e-4, velocity_bias=bias):
        theta = policy.estimator.theta.copy()
        policy.observe(record)
        history.append((policy.rejected.copy(), np.array_equal(theta[0], policy.estimator.theta[0])))
    rejected = np.array([h[0] for h in history])  # (30, 2)
    assert rejected[:max_rejections, 0].all() and not rejected[max_rejections:, 0].any()
    assert not rejected[:, 1].any()
    assert all(unchanged for _, unchanged in history[:max_rejections])  # nothing learned while rejecting
    # learned: the new map predicts the biased readings again
    test = lip_records(rng, 2, 1, velocity_bias=bias)[0]
    assert np.all(policy.innovations(test) < 2e-3)
    assert np.all(policy.gate()[0] < 0.06)  # and the gate has closed again


def test_a_com_bias_step_is_accepted_after_m_rejections(rng):
    """A 2 cm COM reading offset appears (Case 4's kind): α3 must move by −α1 b ≈ −0.11 m/s."""
    policy = primed_policy(rng, n=1)
    flags = []
    for record in lip_records(rng, 1, 30, noise=1e-4, com_bias=0.02):
        policy.observe(record)
        flags.append(bool(policy.rejected[0]))
    assert flags[:3] == [True, True, True] and not any(flags[3:])
    test = lip_records(rng, 1, 1, com_bias=0.02)[0]
    assert np.all(policy.innovations(test) < 2e-3)


def test_a_change_below_the_floor_is_learned_at_once(rng):
    """The robot's height drops from the model's 1.2 m to 1.1 m: innovations stay under γ_min."""
    policy = primed_policy(rng, n=2)
    for record in lip_records(rng, 2, 20, com_height=1.1, noise=1e-4):
        policy.observe(record)
        assert not policy.rejected.any()


# -- tier 2: what the cost-saving paths compute is what the plain ones compute ---------------


@pytest.mark.parametrize("length", [1, 2, 7, 8, 9])
def test_the_scale_median_is_numpys_bit_for_bit(rng, length):
    values = np.abs(rng.normal(size=(40, 2, length))) * 10.0 ** rng.integers(-6, 2, (40, 2, 1))
    values[3, 0, 0] = np.nan
    values[5, 1, -1] = np.inf
    values[7, 0] = 0.0
    values[9, 1, : length // 2] = np.nan
    np.testing.assert_array_equal(_median_last_axis(values), np.median(values, axis=-1))


def fifo_reference(features, targets, count, row, target, mask, k):
    """One push into a plain FIFO (the window before row-by-row updates), where ``mask`` holds."""
    pushed = np.broadcast_to(np.ones(count.shape, bool) if mask is None else mask, count.shape)
    shifted_f = np.concatenate([features[..., 1:, :], row[..., None, :]], axis=-2)
    shifted_t = np.concatenate([targets[..., 1:], target[..., None]], axis=-1)
    return (
        np.where(pushed[..., None, None], shifted_f, features),
        np.where(pushed[..., None], shifted_t, targets),
        np.where(pushed, np.minimum(count + 1, k), count),
        pushed,
    )


@pytest.mark.parametrize(
    ("batch", "k", "batch_weights", "parts"),
    [(1000, 12, False, 1), (3000, 12, True, 2), (1200, 40, False, 3)],
)
def test_a_large_window_updated_row_by_row_solves_to_the_same_numbers(rng, batch, k, batch_weights, parts):
    """A batch past ROWWISE_SIZE keeps its column scales and X_s row by row, moves its rows
    only every slack + 1 pushes and is solved in parts: every step's θ equals pushing into a
    plain FIFO and solving eq. (16) afresh, to the last bit, through a gait speeding up (new
    maxima everywhere), spikes (one window's maximum) that later leave the window, missing
    records (masks of either shape), and a deep copy of the estimator half-way."""
    n = 3
    prior = rng.normal(size=(batch, 2, n))
    if batch_weights:
        weights = rng.uniform(0.1, 1.0, (batch, 2, k))
        reg = rng.uniform(1e-3, 0.1, (batch, 2, n))
    else:
        weights = 0.6 * 0.8 ** np.arange(k - 1, -1, -1.0)
        reg = np.array([[0.1, 0.1, 0.001], [0.1, 0.1, 0.001]])
    estimator = WindowedTikhonov(prior, weights, reg, min_rows=[1, k // 2])
    assert isinstance(estimator.window, ScaledFifoWindow)
    assert len(estimator._parts) == parts
    features, targets = np.zeros((batch, 2, k, n)), np.zeros((batch, 2, k))
    count, theta = np.zeros((batch, 2), np.int64), prior.copy()
    ready_rows = np.broadcast_to([1, k // 2], (batch, 2))
    for step in range(3 * k + 7):
        row = rng.normal(size=(batch, 2, n)) * min(step + 1, 5)  # growing, then steady
        row[..., 2] = 1.0  # the constant column
        if step % 5 == 2:
            row[rng.random((batch, 2)) < 0.05] *= 40.0  # a few new maxima, which leave k steps later
        target = rng.normal(size=(batch, 2))
        mask = None
        if step % 4 == 3:
            mask = rng.random((batch, 1)) < 0.9 if step % 8 == 3 else rng.random((batch, 2)) < 0.5
        features, targets, count, pushed = fifo_reference(features, targets, count, row, target, mask, k)
        ready = (count >= ready_rows) & pushed
        if ready.any():
            fresh = tikhonov_solve(features, targets, prior, weights, reg)
            theta = np.where(ready[..., None], fresh, theta)
        estimator.update_inplace(row, target, mask)
        if step == 2 * k:
            estimator = copy.deepcopy(estimator)  # the copy goes on where the original stood
        np.testing.assert_array_equal(estimator.window.features, features)
        np.testing.assert_array_equal(estimator.window.targets, targets)
        scale = column_scales(features)
        np.testing.assert_array_equal(estimator.window.column_scale, scale)
        np.testing.assert_array_equal(estimator.window.scaled, features / scale[..., None, :])
        np.testing.assert_array_equal(estimator.theta, theta)
    estimator.reset()
    assert not estimator.window.features.any() and not estimator.window.scaled.any()
    assert not estimator.window.column_max.any() and (estimator.window.column_scale == 1).all()
    np.testing.assert_array_equal(estimator.theta, prior)


@pytest.mark.parametrize("slack", [1, 3, 8])
def test_a_window_with_slack_holds_the_rows_of_one_without(rng, slack):
    plain, roomy = FifoWindow((5, 2), 4, 3), FifoWindow((5, 2), 4, 3, slack=slack)
    for step in range(30):
        row, target = rng.normal(size=(5, 2, 3)), rng.normal(size=(5, 2))
        mask = None if step % 3 else rng.random((5, 2)) < 0.5
        plain.push_inplace(row, target, mask)
        roomy.push_inplace(row, target, mask)
        np.testing.assert_array_equal(roomy.features, plain.features)
        np.testing.assert_array_equal(roomy.targets, plain.targets)
        np.testing.assert_array_equal(roomy.count, plain.count)
    roomy.reset()
    assert not roomy.features.any() and not roomy.count.any()
    with pytest.raises(ConfigError):
        FifoWindow((2,), 3, 3, slack=-1)


# -- tier 3: closed loop ---------------------------------------------------------------------


def run(scenarios, method, seeds=None):
    batch = build_batch(scenarios, method, seeds=seeds)
    return evaluate(run_batch(batch), events=batch.push_times if batch.push_times.size else None)


def test_push_sweep_recovers_where_online_lag_does_not():
    """push_3x0p3, 20 seeds, 60 pushes, judged push by push. Measured: online_robust recovers
    from 50 (median 3.2 s, worst 4.5 s) and never fails; the next push interrupts the other 10,
    each after at most 3.2 s, less than its worst completed recovery. online_lag recovers from 21
    (median 8.2 s), is interrupted on 29 and fails on 10; median true steady-state error 1.9e-3
    vs 4.2e-2 m/s."""
    from footplace.experiments import Outcome, recoveries

    scenario = load_scenario("sweeps/push_3x0p3")

    def pushes(method):
        batch = build_batch([scenario] * 20, method, seeds=range(20))
        log = run_batch(batch)
        return evaluate(log), [r for r in recoveries(log) if r.kind == "push"]

    robust, robust_pushes = pushes("online_robust")
    lag, lag_pushes = pushes("online_lag")
    assert len(robust_pushes) == len(lag_pushes) == 60
    done = [r.duration for r in robust_pushes if r.outcome == Outcome.RECOVERED]
    cut = [r.duration for r in robust_pushes if r.outcome == Outcome.INTERRUPTED]
    assert len(done) >= 45 and len(done) + len(cut) == 60  # none failed, none fell
    assert np.median(done) < 4.0 and max(done) < 5.0
    assert max(cut) < max(done)  # an interrupted push had less time than the slowest recovery took
    assert np.isfinite(robust.recovery_time).all()  # no walker's worst recovery is NaN
    lag_done = [r for r in lag_pushes if r.outcome == Outcome.RECOVERED]
    assert len(lag_done) <= 30 and sum(r.outcome == Outcome.FAILED for r in lag_pushes) >= 5
    assert np.median(robust.sse_true) < 0.2 * np.median(lag.sse_true)
    assert not robust.fell.any()


def test_without_pushes_cases_2_to_4_are_online_lag_bit_for_bit():
    scenarios = [load_scenario(name) for name in ("case2", "case3", "case4")]
    logs = {}
    for method in ("online_lag", "online_robust"):
        logs[method] = run_batch(build_batch(scenarios, method))
    assert np.array_equal(logs["online_lag"].placement, logs["online_robust"].placement)
    metrics = evaluate(logs["online_robust"])
    assert np.all(metrics.sse_true <= 1e-3)
    assert np.all(metrics.convergence_time <= 4.0)
