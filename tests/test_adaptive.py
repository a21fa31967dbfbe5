"""The adaptive controller (footplace.control.adaptive): the learned maps, trusted as far as they predict.

Tier 1 (contracts): configuration errors name the field; a rejected
record, a missing entry and a gated push leave the blend's evidence and
weight unchanged; reset returns to the constructed state; nothing
non-finite is placed. Tier 2 (math): :func:`blend_weight` is the clipped
minimiser of its docstring's weighted least squares (checked against
``numpy.linalg.lstsq``); the policy's recursive sums give that closed form
over the records it accepted; the weight falls towards the LIP where the
LIP is right and rises to 1 where it is biased. Tier 3 (closed loop): one
grid cell per regime: no systematic error (it stays near LIP), a bias (it
learns it), pushes (it recovers).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from _lip_steps import STEP_TIME, lip_records
from footplace.control import POLICIES, AdaptivePolicy, OnlineRobustPolicy, StepRecord, make_policy
from footplace.control.adaptive import blend_weight, combination_weight
from footplace.errors import ConfigError, MeasurementError
from footplace.experiments import build_batch, evaluate, load_scenario
from footplace.experiments.runner import run_batch
from footplace.models import end_velocity, time_constant

RECORD_FIELDS = ("com_rel_stance", "velocity_initial", "velocity_final", "placement")


def primed(rng, n=3, steps=12, **options):
    policy = AdaptivePolicy(n=n, **options)
    for record in lip_records(rng, n, steps, noise=1e-3, com_bias=0.01, target_velocity=0.5):
        policy.observe(record)
    return policy


def blend_state(policy):
    est = policy.estimator
    return (
        policy._evidence.copy(),
        policy.weight.copy(),
        policy.integral.copy(),
        policy._started.copy(),
        est.theta.copy(),
        est.window.count.copy(),
    )


def assert_state_equal(before, after, walker=slice(None)):
    for a, b in zip(before, after, strict=True):
        assert np.array_equal(a[walker], b[walker])


# -- tier 1: contracts -----------------------------------------------------------------------


def test_registered_by_name_and_is_the_robust_estimator_underneath():
    assert POLICIES["adaptive"] is AdaptivePolicy
    assert issubclass(AdaptivePolicy, OnlineRobustPolicy)
    policy = make_policy("adaptive", n=2, blend_forgetting=0.8, blend_prior=1e-4)
    assert (policy.blend_forgetting, policy.blend_prior) == (0.8, 1e-4)
    assert np.array_equal(policy.weight, np.ones((2, 2)))  # no evidence yet: the learned law


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"blend_forgetting": 0.0}, "policy.blend_forgetting"),
        ({"blend_forgetting": 1.5}, "policy.blend_forgetting"),
        ({"blend_forgetting": np.nan}, "policy.blend_forgetting"),
        ({"blend_prior": -1e-6}, "policy.blend_prior"),
        ({"blend_prior": np.inf}, "policy.blend_prior"),
        ({"gate_sigmas": 0.0}, "policy.adaptive.gate_sigmas"),
    ],
)
def test_invalid_configuration_names_the_field(options, field):
    with pytest.raises(ConfigError) as info:
        AdaptivePolicy(n=2, **options)
    assert info.value.field.endswith(field.split(".")[-1]) and field.split(".")[-1] in str(info.value)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
@pytest.mark.parametrize("field", RECORD_FIELDS)
def test_a_nonfinite_record_raises_and_changes_nothing(rng, field, bad):
    policy = primed(rng)
    twin = copy.deepcopy(policy)
    before = blend_state(policy)
    good = lip_records(rng, 3, 1, noise=1e-3, com_bias=0.01, target_velocity=0.5)[0]
    values = {name: getattr(good, name).copy() for name in RECORD_FIELDS}
    values[field][2] = bad
    with pytest.raises(MeasurementError):
        policy.observe(StepRecord(**values))
    assert_state_equal(before, blend_state(policy))
    policy.observe(good)  # not poisoned
    twin.observe(good)
    assert_state_equal(blend_state(twin), blend_state(policy))


def test_a_missing_entry_leaves_that_walkers_blend_unchanged(rng):
    policy = primed(rng)
    before = blend_state(policy)
    good = lip_records(rng, 3, 1, noise=1e-3, com_bias=0.01, target_velocity=0.5)[0]
    values = {name: getattr(good, name).copy() for name in RECORD_FIELDS}
    for name in RECORD_FIELDS:
        values[name][1] = np.nan
    policy.observe(StepRecord(**values), valid=np.array([True, False, True]))
    after = blend_state(policy)
    assert_state_equal(before, after, walker=1)
    assert not np.array_equal(before[0][[0, 2]], after[0][[0, 2]])  # the others took the record
    assert np.isfinite(after[0]).all() and np.isfinite(after[1]).all()


def test_a_gated_push_is_no_evidence(rng):
    policy = primed(rng, steps=20)
    record = lip_records(rng, 3, 1, noise=1e-3, com_bias=0.01, target_velocity=0.5)[0]
    vf = record.velocity_final.copy()
    vf[0] += 0.4  # a push at the end of walker 0's step
    before = blend_state(policy)
    policy.observe(StepRecord(record.com_rel_stance, record.velocity_initial, vf, record.placement, 0.5))
    assert policy.rejected[0] and not policy.rejected[1:].any()
    after = blend_state(policy)
    assert_state_equal(before, after, walker=0)
    assert not np.array_equal(before[0][1:], after[0][1:])


def test_reset_returns_to_the_constructed_state(rng):
    fresh = blend_state(AdaptivePolicy(n=3))
    policy = primed(rng)
    assert np.abs(policy._evidence).max() > 0 and np.abs(policy.integral).max() > 0  # it did learn
    policy.reset()
    assert_state_equal(fresh, blend_state(policy))


def test_the_reported_coefficients_are_the_ones_that_place(rng):
    policy = primed(rng)
    x0, v0, vd = np.full(3, -0.1), np.full(3, 0.45), np.full(3, 0.5)
    alpha, beta = policy.current_alpha(), policy.current_beta()
    v_end = alpha[:, 0] * x0 + alpha[:, 1] * v0 + alpha[:, 2]  # eq. (18)
    assert np.abs(policy.integral).max() > 0  # the biased records left a residual
    integral = policy.integral[:, 0]  # sagittal: one side
    command = policy.target_gain * vd - policy.weight.mean(axis=1) * policy.integral_gain * integral
    expected = beta[:, 0] * policy.next_start(v_end) + beta[:, 1] * command + beta[:, 2]  # eq. (23)
    np.testing.assert_allclose(policy.place(x0, v0, vd), expected, rtol=0, atol=1e-14)
    assert np.isfinite(expected).all()


# -- tier 2: the math in the docstring --------------------------------------------------------


@pytest.mark.parametrize("forgetting", [0.5, 0.9, 1.0])
@pytest.mark.parametrize("prior", [1e-9, 1e-6, 1e-2])
def test_the_combination_weight_is_the_weighted_least_squares_minimiser(rng, forgetting, prior):
    for _ in range(20):
        m = int(rng.integers(1, 12))
        d = rng.normal(0.0, 10 ** rng.uniform(-4, -1), m)
        r0 = rng.uniform(-1.5, 2.5) * d + rng.normal(0.0, 10 ** rng.uniform(-4, -1), m)
        # independent: min_w Σ λ^{m−i} (r0_i − w d_i)² + κ (1 − w)² as an augmented lstsq
        sqrt_weights = np.sqrt(forgetting ** np.arange(m - 1, -1, -1.0))
        a = np.concatenate([sqrt_weights * d, [np.sqrt(prior)]])[:, None]
        b = np.concatenate([sqrt_weights * r0, [np.sqrt(prior)]])
        w_star = np.linalg.lstsq(a, b, rcond=None)[0][0]
        assert combination_weight(r0, d, forgetting, prior) == pytest.approx(w_star, rel=1e-9, abs=1e-12)
        w = blend_weight(r0, d, forgetting, prior)
        assert w == pytest.approx(np.clip(2 * w_star - 0.5, 0, 1), rel=1e-9, abs=1e-12)
        # w > 1/2 exactly where the learned model's discounted squared error is the smaller
        discount = forgetting ** np.arange(m - 1, -1, -1.0)
        prior_error, learned_error = np.sum(discount * r0**2), np.sum(discount * (r0 - d) ** 2)
        if abs(prior_error - learned_error) > 1e-9 * prior_error + 4 * prior:
            assert (w > 0.5) == (learned_error < prior_error)


def test_the_policys_recursive_sums_are_the_closed_form_over_its_records(rng):
    """The residuals r0 and differences d formed before each record, fed to blend_weight at once."""
    policy = AdaptivePolicy(n=2)
    r0s, ds = [], []
    for record in lip_records(rng, 2, 25, noise=5e-3, com_bias=0.01, target_velocity=0.5):
        rows, targets = policy.regression_rows(record)
        prior, theta = policy.estimator.prior, policy.estimator.theta
        r0s.append((targets - np.sum(rows * prior, axis=-1)) / policy._per_velocity)
        ds.append(np.sum(rows * (theta - prior), axis=-1) / policy._per_velocity)
        policy.observe(record)
        assert not policy.rejected.any()  # every record is evidence here
    r0, d = np.moveaxis(np.array(r0s), 0, -1), np.moveaxis(np.array(ds), 0, -1)  # (n, 2, m)
    expected = blend_weight(r0, d, policy.blend_forgetting, policy.blend_prior)
    np.testing.assert_allclose(policy.weight, expected, rtol=1e-12, atol=1e-15)


def test_where_the_lip_is_right_the_weight_falls_and_where_it_is_biased_it_rises(rng):
    right, biased = AdaptivePolicy(n=20), AdaptivePolicy(n=20)
    for record in lip_records(rng, 20, 40, noise=0.01, target_velocity=0.5):
        right.observe(record)
    for record in lip_records(rng, 20, 40, noise=0.01, com_bias=0.02, target_velocity=0.5):
        biased.observe(record)
    assert np.median(right.weight[:, 0]) < 0.5  # fitted noise: the prior predicts better
    assert np.median(biased.weight[:, 0]) > 0.9  # a bias the learned model predicts


def test_the_residual_integral_is_kept_per_stance_side_and_clipped():
    """3D, world frame: a lateral error that alternates with the stance side stays apart by side."""
    policy = AdaptivePolicy(n=2, axes=2, lateral_frame="world", integral_clip=0.02)
    t_c = time_constant(1.2)
    x0 = np.array([[-0.1, -0.05]] * 2)
    v0 = np.array([[0.5, 0.1]] * 2)
    vf = end_velocity(x0, v0, STEP_TIME, t_c)
    lateral = {1.0: np.array([0.005, 0.5]), -1.0: np.array([-0.003, -0.5])}  # walker 1's are clipped
    for step in range(7):
        side = 1.0 if step % 2 == 0 else -1.0
        target = vf.copy()
        target[:, 1] -= lateral[side]  # the step ended lateral[side] above its target
        policy.observe(StepRecord(-x0, v0, vf, x0, target, stance_side=np.full(2, side)))
    # the first record is not integrated; then 3 records on each side
    integral = policy.integral.reshape(2, 2, 2)  # walker, axis, side [s ≥ 0, s < 0]
    np.testing.assert_allclose(integral[:, 1, 0], [3 * 0.005, 3 * 0.02], rtol=1e-12)
    np.testing.assert_allclose(integral[:, 1, 1], [-3 * 0.003, -3 * 0.02], rtol=1e-12)
    np.testing.assert_allclose(integral[:, 0], 0.0, atol=1e-15)  # no sagittal error
    without_target = copy.deepcopy(policy)
    without_target.observe(StepRecord(-x0, v0, vf, x0, stance_side=np.full(2, 1.0)))
    np.testing.assert_array_equal(without_target.integral, policy.integral)


# -- tier 3: closed loop, one grid cell per regime ---------------------------------------------


def run(name, method, seeds=5):
    batch = build_batch([load_scenario(name)] * seeds, method, seeds=range(seeds))
    return evaluate(run_batch(batch), events=batch.push_times if batch.push_times.size else None)


def test_closed_loop_it_stays_near_lip_without_a_systematic_error_and_learns_a_bias():
    """grid/case2_snr40 (the LIP is right, 40 dB, Kalman, re-planned) and grid/case4_snr110 (a COM
    reading bias, no noise to speak of) in one batch, 3 seeds each. Measured (100 seeds, the
    leaderboard): case 2 adaptive 1.07x LIP; case 4 adaptive 3.8e-6 m/s, lip_integral 2.6e-6,
    online_robust 2.1e-5 (its Tikhonov shrinkage, which the residual integral removes), LIP 6.5e-2."""
    scenarios = [load_scenario("grid/case2_snr40")] * 3 + [load_scenario("grid/case4_snr110")] * 3
    errors = {}
    for method in ("adaptive", "lip", "lip_integral", "online_robust"):
        metrics = evaluate(run_batch(build_batch(scenarios, method, seeds=[0, 1, 2] * 2)))
        assert not metrics.fell.any()
        errors[method] = {"no_bias": np.median(metrics.sse_true[:3]), "bias": np.median(metrics.sse_true[3:])}
    assert errors["adaptive"]["no_bias"] <= 1.25 * errors["lip"]["no_bias"]  # within the grid's 1.25x
    assert errors["adaptive"]["bias"] < 1e-3 * errors["lip"]["bias"]  # the bias is learned
    assert errors["adaptive"]["bias"] <= 2.0 * errors["lip_integral"]["bias"]
    assert errors["adaptive"]["bias"] < 0.5 * errors["online_robust"]["bias"]  # the integral's share


def test_closed_loop_it_recovers_from_pushes_as_fast_as_online_robust():
    """grid/push_sagittal, 5 seeds: measured median recovery 3.7 s for adaptive and online_robust,
    4.5 s for the paper's online; the fixed LIP never re-enters ±1 cm/s (its bias)."""
    adaptive, robust, online = (run("grid/push_sagittal", m) for m in ("adaptive", "online_robust", "online"))
    assert np.isfinite(adaptive.recovery_time).all() and not adaptive.fell.any()
    assert np.median(adaptive.recovery_time) <= 1.1 * np.median(robust.recovery_time)
    assert np.median(adaptive.recovery_time) < np.median(online.recovery_time)
