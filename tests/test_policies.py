"""Tier 1-2 tests of the foot-placement policies (footplace.control; paper Sec. III)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from footplace.control import (
    POLICIES,
    LipPolicy,
    OnlineEstimationPolicy,
    Policy,
    StepRecord,
    Touchdown,
    check_measurement,
    make_policy,
)
from footplace.errors import (
    ConfigError,
    FootplaceError,
    MeasurementError,
    NonFinitePlacementError,
    UnknownNameError,
)
from footplace.estimation import step_weights, tikhonov_solve
from footplace.models import (
    end_velocity,
    nominal_alpha,
    nominal_beta,
    periodic_gait,
    propagate,
    time_constant,
)

STEP_TIME = 0.5
RECORD_FIELDS = ("com_rel_stance", "velocity_initial", "velocity_final", "placement")
PLAN_ARGS = ("com_rel_stance", "velocity", "target_velocity")


def lip_records(rng, n, steps, com_height=1.2, step_time=STEP_TIME, bias=0.0):
    """Records of steps that follow the LIP exactly (plus an optional constant end-velocity bias).

    The COM starts −p̃ from the stance foot (x̃0 = −p̃, as the walker measures it) and
    ẋ̃_f = α0 · [x̃0, ẋ̃0, 1] + bias (eq. (13)).
    """
    t_c = time_constant(com_height)
    records = []
    for _ in range(steps):
        x0 = rng.uniform(-0.25, -0.05, n)
        v0 = rng.uniform(0.2, 0.8, n)
        vf = end_velocity(x0, v0, step_time, t_c) + bias
        records.append(StepRecord(x0, v0, vf, -x0))
    return records


def estimator_state(policy):
    est = policy.estimator
    return (
        est.window.features.copy(),
        est.window.targets.copy(),
        est.window.count.copy(),
        est.theta.copy(),
    )


def assert_state_equal(before, after):
    for a, b in zip(before, after, strict=True):
        assert np.array_equal(a, b)


# -- LIP policy: deadbeat with the exact model -----------------------------------------------


@settings(max_examples=80, deadline=None)
@given(
    x0=st.floats(-0.5, 0.5),
    v0=st.floats(-2.0, 2.0),
    target=st.floats(-2.0, 2.0),
    com_height=st.floats(0.5, 2.0),
    step_time=st.floats(0.2, 0.8),
)
def test_lip_policy_is_deadbeat_with_exact_model(x0, v0, target, com_height, step_time):
    policy = LipPolicy(com_height=com_height, step_time=step_time, max_placement=100.0)  # no clamp
    t_c = time_constant(com_height)
    p = policy.plan(x0, v0, target)  # placement at the end of the current step
    assert p.shape == (1,)  # scalar inputs: a scalar robot, (1,)
    _, v_touchdown = propagate(x0, v0, step_time, t_c)  # the current step
    _, v_end = propagate(-p, v_touchdown, step_time, t_c)  # the step the new foot supports
    assert v_end[0] == pytest.approx(target, abs=1e-12)


def test_lip_policy_batch_with_per_walker_heights(rng):
    heights = np.array([1.0, 1.2, 1.32, 1.5])
    policy = LipPolicy(com_height=heights, n=4)
    np.testing.assert_array_equal(policy.alpha, nominal_alpha(heights, STEP_TIME)[:, None])  # (n, 1, 3)
    np.testing.assert_array_equal(policy.beta, nominal_beta(heights, STEP_TIME)[:, None])
    x0, v0, vd = rng.uniform(-0.2, 0.2, 4), rng.uniform(0, 1, 4), rng.uniform(0, 1, 4)
    p = policy.plan(x0, v0, vd)
    for i in range(4):
        single = LipPolicy(com_height=heights[i]).plan(x0[i], v0[i], vd[i])
        assert p[i] == pytest.approx(single[0], rel=1e-15, abs=1e-15)
    t_c = time_constant(heights)
    _, v_end = propagate(-p, propagate(x0, v0, STEP_TIME, t_c)[1], STEP_TIME, t_c)
    np.testing.assert_allclose(v_end, vd, rtol=0, atol=3e-15)  # measured 3.3e-16


def test_lip_policy_ignores_observations(rng):
    policy = LipPolicy(n=2)
    for record in lip_records(rng, 2, 5, bias=0.3):
        policy.observe(record)
    np.testing.assert_array_equal(policy.alpha, policy.alpha0)
    np.testing.assert_array_equal(policy.beta, policy.beta0)


# -- online policy: defaults and the two-stage estimator ---------------------------------------


def test_online_defaults_are_the_papers():
    policy = OnlineEstimationPolicy()
    assert policy.k_vel == 2 and policy.k_fp == 6
    np.testing.assert_array_equal(policy.com_height, [1.2])
    np.testing.assert_array_equal(policy.step_time, [0.5])
    est = policy.estimator
    weights = est.row_weights  # (stage, k): the α row is the tail of the shared window
    assert weights.shape == (2, 6)
    np.testing.assert_allclose(weights[0], [0, 0, 0, 0, 0.1, 0.2], rtol=1e-15)  # P1 = diag(0.1, 0.2)
    np.testing.assert_allclose(weights[1], [0.1, 0.2, 0.3, 0.4, 0.5, 0.6], rtol=1e-15)  # P2
    np.testing.assert_allclose(est.reg, [[0.1, 0.1, 0.001], [0.1, 0.1, 0.001]], rtol=1e-15)  # Q1, Q2
    np.testing.assert_array_equal(np.broadcast_to(est.min_rows, (1, 2)), [[2, 6]])
    np.testing.assert_allclose(policy.alpha, [[nominal_alpha(1.2, 0.5)]], rtol=1e-15)  # (1, 1, 3)
    np.testing.assert_allclose(policy.beta, [[nominal_beta(1.2, 0.5)]], rtol=1e-15)


def test_online_coefficients_stay_nominal_until_windows_fill(rng):
    policy = OnlineEstimationPolicy(n=3)
    records = lip_records(rng, 3, 7, bias=0.05)  # inconsistent with α0, so an estimate moves
    for i, record in enumerate(records, start=1):
        policy.observe(record)
        if i < 2:
            np.testing.assert_array_equal(policy.alpha, policy.alpha0)
        else:
            assert not np.allclose(policy.alpha, policy.alpha0)
        if i < 6:
            np.testing.assert_array_equal(policy.beta, policy.beta0)
        else:
            assert not np.allclose(policy.beta, policy.beta0, rtol=0, atol=1e-12)
    policy.reset()
    np.testing.assert_array_equal(policy.alpha, policy.alpha0)
    np.testing.assert_array_equal(policy.beta, policy.beta0)
    assert not policy.estimator.window.count.any()


def test_online_estimates_are_eq16_over_the_last_k_rows(rng):
    policy = OnlineEstimationPolicy(n=2)
    records = lip_records(rng, 2, 9, bias=0.02)
    for record in records:
        policy.observe(record)
    last_vel, last_fp = records[-2:], records[-6:]
    for i in range(2):
        x1 = np.array([[r.com_rel_stance[i], r.velocity_initial[i], 1.0] for r in last_vel])  # eq. (14)
        y1 = np.array([r.velocity_final[i] for r in last_vel])
        x2 = np.array([[r.velocity_initial[i], r.velocity_final[i], 1.0] for r in last_fp])  # eq. (21)
        y2 = np.array([r.placement[i] for r in last_fp])
        alpha = tikhonov_solve(x1, y1, policy.alpha0[i, 0], step_weights(2, 0.1), [0.1, 0.1, 0.001])
        beta = tikhonov_solve(x2, y2, policy.beta0[i, 0], step_weights(6, 0.1), [0.1, 0.1, 0.001])
        np.testing.assert_allclose(
            policy.alpha[i, 0], alpha, rtol=1e-12, atol=1e-14
        )  # measured 1.2e-13 rel, 2.4e-15 abs
        np.testing.assert_allclose(policy.beta[i, 0], beta, rtol=1e-12, atol=1e-14)


def test_online_plan_reaches_the_target_two_steps_on_in_a_biased_world(rng):
    """Eqs. (18) then (23), checked by what they are for: in a world whose steps all end 0.04 m/s
    faster than the LIP says, the placement planned at step n makes step n+1 end at ẋ_d.

    The two steps are propagated with the closed-form LIP map plus the bias (not with the
    policy's coefficients). Measured after 8 records: |ẋ_f^{n+1} − ẋ_d| ≤ 3.4e-4 m/s
    (the regularisation's pull towards α0); the LIP law misses by 0.128 m/s.
    """
    bias, t_c = 0.04, time_constant(1.2)
    policy = OnlineEstimationPolicy(n=3)
    for record in lip_records(rng, 3, 8, bias=bias):
        policy.observe(record)
    x0, v0, vd = rng.uniform(-0.2, 0, 3), rng.uniform(0.3, 0.7, 3), np.full(3, 0.5)

    def next_end_velocity(placement):
        v_end_n = end_velocity(x0, v0, STEP_TIME, t_c) + bias  # end of step n
        return end_velocity(-placement, v_end_n, STEP_TIME, t_c) + bias  # end of step n+1

    assert np.all(np.abs(next_end_velocity(policy.plan(x0, v0, vd)) - vd) < 1e-3)
    assert np.all(np.abs(next_end_velocity(LipPolicy(n=3).plan(x0, v0, vd)) - vd) > 0.1)


def test_online_before_estimation_plans_like_lip(rng):
    online, lip = OnlineEstimationPolicy(n=4), LipPolicy(n=4)
    x0, v0, vd = rng.uniform(-0.2, 0.2, 4), rng.uniform(0, 1, 4), rng.uniform(0, 1, 4)
    np.testing.assert_allclose(online.plan(x0, v0, vd), lip.plan(x0, v0, vd), rtol=1e-15, atol=1e-16)


def test_online_keeps_nominal_coefficients_on_exact_lip_records(rng):
    policy = OnlineEstimationPolicy(n=3)
    for record in lip_records(rng, 3, 12):
        policy.observe(record)
    # measured: 2.2e-16 (a fraction of an ulp of α0 ≈ 5.6); 2e-15 allowed
    np.testing.assert_allclose(policy.alpha, policy.alpha0, rtol=0, atol=2e-15)
    np.testing.assert_allclose(policy.beta, policy.beta0, rtol=0, atol=2e-15)


def test_online_keeps_nominal_coefficients_on_a_steady_lip_gait():
    # identical rows every step (the worst-conditioned window): still α0, β0
    t_c = time_constant(1.2)
    x0, v0 = periodic_gait(0.5, STEP_TIME, t_c)
    vf = end_velocity(x0, v0, STEP_TIME, t_c)
    policy = OnlineEstimationPolicy()
    for _ in range(10):
        policy.observe(StepRecord(x0, v0, vf, -x0))
    # measured: 2.2e-16 (a fraction of an ulp of α0 ≈ 5.6); 2e-15 allowed
    np.testing.assert_allclose(policy.alpha, policy.alpha0, rtol=0, atol=2e-15)
    np.testing.assert_allclose(policy.beta, policy.beta0, rtol=0, atol=2e-15)


def test_online_recovers_a_biased_alpha3(rng):
    bias = 0.05  # e.g. a sensor lag lumped into α3, eq. (13)
    policy = OnlineEstimationPolicy(n=2)
    records = lip_records(rng, 2, 8, bias=bias)
    for record in records:
        policy.observe(record)
    alpha, alpha0 = policy.alpha[:, 0], policy.alpha0[:, 0]  # (n, 3): the sagittal axis
    np.testing.assert_allclose(alpha[:, 2], bias, rtol=0.02)  # Q1's α3 entry is small: it takes the bias
    np.testing.assert_allclose(alpha[:, :2], alpha0[:, :2], rtol=0.02)
    # the estimated map predicts the biased end velocity far better than α0 does
    test = lip_records(rng, 2, 1, bias=bias)[0]
    row = np.stack([test.com_rel_stance, test.velocity_initial, np.ones(2)], axis=-1)
    err_online = np.abs(np.sum(row * alpha, axis=-1) - test.velocity_final)
    err_lip = np.abs(np.sum(row * alpha0, axis=-1) - test.velocity_final)
    assert np.all(err_online < 0.05 * err_lip)


# -- rejected measurements leave the state untouched ---------------------------------------------


def primed_policy(rng, n=3):
    policy = OnlineEstimationPolicy(n=n)
    for record in lip_records(rng, n, 7, bias=0.01):
        policy.observe(record)
    return policy


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("field", RECORD_FIELDS)
def test_nonfinite_record_raises_and_changes_nothing(rng, field, bad):
    policy = primed_policy(rng)
    twin = copy.deepcopy(policy)  # never sees the bad record
    before = estimator_state(policy)
    good = lip_records(rng, 3, 1)[0]
    values = {name: getattr(good, name).copy() for name in RECORD_FIELDS}
    values[field][1] = bad
    with pytest.raises(MeasurementError) as info:
        policy.observe(StepRecord(**values))
    assert info.value.field == f"{field}[1]"
    message = str(info.value)
    assert field in message and repr(float(bad)) in message
    assert_state_equal(before, estimator_state(policy))
    # the rejected call did not poison later ones: the next record acts exactly as without it
    policy.observe(good)
    twin.observe(good)
    assert_state_equal(estimator_state(twin), estimator_state(policy))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("argument", PLAN_ARGS)
@pytest.mark.parametrize("cls", [LipPolicy, OnlineEstimationPolicy])
def test_nonfinite_plan_argument_raises_and_changes_nothing(rng, cls, argument, bad):
    policy = cls(n=3)
    for record in lip_records(rng, 3, 7, bias=0.01):
        policy.observe(record)
    alpha, beta = policy.alpha.copy(), policy.beta.copy()
    state = estimator_state(policy) if cls is OnlineEstimationPolicy else None
    args = {
        "com_rel_stance": np.full(3, -0.1),
        "velocity": np.full(3, 0.5),
        "target_velocity": np.full(3, 0.5),
    }
    args[argument][2] = bad
    with pytest.raises(MeasurementError) as info:
        policy.plan(Touchdown(**args))
    assert info.value.field == f"{argument}[2]"
    assert argument in str(info.value) and repr(float(bad)) in str(info.value)
    assert np.array_equal(alpha, policy.alpha) and np.array_equal(beta, policy.beta)
    if state is not None:
        assert_state_equal(state, estimator_state(policy))


def test_wrong_shape_measurement_raises_measurement_error():
    policy = LipPolicy(n=3)
    with pytest.raises(MeasurementError) as info:
        policy.plan(np.zeros(2), 0.5, 0.5)
    assert "com_rel_stance" in str(info.value)
    with pytest.raises(MeasurementError):
        check_measurement("x", "not a number", 3)


def test_invalid_entries_may_be_nan_and_are_ignored(rng):
    policy = primed_policy(rng)
    before = estimator_state(policy)
    good = lip_records(rng, 3, 1)[0]
    values = {name: getattr(good, name).copy() for name in RECORD_FIELDS}
    for name in RECORD_FIELDS:
        values[name][1] = np.nan
    valid = np.array([True, False, True])
    policy.observe(StepRecord(**values), valid)
    after = estimator_state(policy)
    for a, b in zip(before, after, strict=True):
        assert np.array_equal(a[1], b[1])  # walker 1: untouched
        assert np.all(np.isfinite(b))
    newest = after[0][:, :, -1, :2]  # (walker, stage, feature): the row just pushed
    for i in (0, 2):
        assert newest[i, 0].tolist() == [values["com_rel_stance"][i], values["velocity_initial"][i]]
        assert newest[i, 1].tolist() == [values["velocity_initial"][i], values["velocity_final"][i]]
    # all-invalid: nothing happens at all
    policy.observe(StepRecord(*(np.full(3, np.nan) for _ in RECORD_FIELDS)), np.zeros(3, bool))
    assert_state_equal(after, estimator_state(policy))


def test_counts_follow_valid_mask(rng):
    policy = OnlineEstimationPolicy(n=2)
    for i, record in enumerate(lip_records(rng, 2, 4)):
        policy.observe(record, valid=[True, i % 2 == 0])
    np.testing.assert_array_equal(policy.estimator.window.count, [[4, 4], [2, 2]])


# -- plan() is always finite -------------------------------------------------------------------


class NanPlan(LipPolicy):
    """A policy whose own rule breaks for walker 0 (it does not declare the LIP fallback)."""

    def place(self, x0, v0, vd):
        p = self.lip_placement(x0, v0, vd) + 0.1
        p[0] = np.nan
        return p


class NanPlanWithFallback(NanPlan):
    """The same rule, declaring that the fixed LIP law stands in where it breaks."""

    lip_fallback = True


def test_plan_falls_back_to_lip_for_nonfinite_rule_only_where_declared(rng):
    x0, v0, vd = rng.uniform(-0.2, 0, 3), rng.uniform(0.3, 0.7, 3), np.full(3, 0.5)
    policy = NanPlanWithFallback(n=3)
    p = policy.plan(x0, v0, vd)
    lip = policy.lip_placement(x0, v0, vd)
    assert p[0] == lip[0]
    np.testing.assert_allclose(p[1:], lip[1:] + 0.1, rtol=1e-15)

    policy = NanPlan(n=3)  # not declared, and not inherited from LipPolicy: walker 0 is frozen
    assert LipPolicy.lip_fallback and not NanPlan.lip_fallback
    with pytest.raises(NonFinitePlacementError) as info:
        policy.plan(x0, v0, vd)
    assert info.value.walkers.tolist() == [True, False, False]
    assert info.value.placement[0] == 0.0
    np.testing.assert_allclose(info.value.placement[1:], lip[1:] + 0.1, rtol=1e-15)
    assert "test_policies.NanPlan" in str(info.value) and "\n" not in str(info.value)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    log_scale=st.integers(-150, 150),
    steady=st.booleans(),
)
def test_ill_conditioned_windows_give_finite_coefficients_and_plans(seed, log_scale, steady):
    rng = np.random.default_rng(seed)
    scale = 10.0**log_scale
    policy = OnlineEstimationPolicy(n=2)
    fixed = rng.normal(size=(4, 2)) * scale
    for _ in range(8):
        values = fixed if steady else rng.normal(size=(4, 2)) * scale
        with np.errstate(all="ignore"):
            policy.observe(StepRecord(*values))
    assert np.all(np.isfinite(policy.alpha)) and np.all(np.isfinite(policy.beta))
    if log_scale >= 5:  # the data outweigh Q: the fit, not a silent fall-back to the prior α0, β0
        assert np.all(np.abs(policy.alpha - policy.alpha0).max(axis=(1, 2)) > 1e-2)
        assert np.all(np.abs(policy.beta - policy.beta0).max(axis=(1, 2)) > 1e-2)
    with np.errstate(all="ignore"):
        p = policy.plan(rng.uniform(-0.2, 0, 2), rng.uniform(0, 1, 2), 0.5)
    assert p.shape == (2,) and np.all(np.isfinite(p))


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), bias=st.floats(-1.0, 1.0))
def test_walkers_of_a_batch_learn_and_plan_independently(seed, bias):
    """A batch of 3 is 3 policies of 1: walker i's plan after arbitrary moderate records is
    bit-identical to that of a policy fed only walker i's records (and not the LIP plan)."""
    rng = np.random.default_rng(seed)
    policy = OnlineEstimationPolicy(n=3)
    singles = [OnlineEstimationPolicy(n=1) for _ in range(3)]
    for _ in range(9):
        values = rng.normal(scale=5.0, size=(4, 3)) + bias  # (field, walker)
        policy.observe(StepRecord(*values))
        for i, single in enumerate(singles):
            single.observe(StepRecord(*values[:, i : i + 1]))
    args = rng.normal(size=(3, 3))  # (x0 | v0 | vd, walker)
    p = policy.plan(*args)
    alone = np.concatenate([single.plan(*args[:, i : i + 1]) for i, single in enumerate(singles)])
    np.testing.assert_array_equal(p, alone)
    np.testing.assert_array_equal(policy.alpha[:, 0], np.concatenate([s.alpha[:, 0] for s in singles]))
    assert not np.allclose(p, LipPolicy(n=3).plan(*args))  # it did learn something


# -- construction and registry -----------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"n": 0}, "n"),
        ({"n": -2}, "n"),
        ({"com_height": 0.0}, "com_height"),
        ({"com_height": -1.2}, "com_height"),
        ({"com_height": np.nan}, "com_height"),
        ({"step_time": 0.0}, "step_time"),
        ({"step_time": -0.5}, "step_time"),
        ({"step_time": np.inf}, "step_time"),
        ({"gravity": 0.0}, "gravity"),
    ],
)
@pytest.mark.parametrize("cls", [LipPolicy, OnlineEstimationPolicy])
def test_invalid_policy_config_raises(cls, kwargs, field):
    with pytest.raises(ConfigError) as info:
        cls(**kwargs)
    assert field in info.value.field
    assert field in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"k_vel": 0}, "k_vel"),
        ({"k_vel": 1.5}, "k_vel"),
        ({"k_fp": 0}, "k_fp"),
        ({"gain_vel": -0.1}, "gain_vel"),
        ({"gain_vel": np.nan}, "gain_vel"),
        ({"gain_fp": -1.0}, "gain_fp"),
        ({"gain_fp": np.inf}, "gain_fp"),
        ({"reg_vel": (0.1, -0.1, 0.001)}, "reg_vel"),
        ({"reg_vel": (0.1, np.nan, 0.001)}, "reg_vel"),
        ({"reg_fp": (0.1, 0.1, -0.001)}, "reg_fp"),
        ({"reg_fp": (np.inf, 0.1, 0.001)}, "reg_fp"),
        ({"reg_vel": (0.1, 0.1), "reg_fp": (0.1, 0.1)}, "reg_vel"),
    ],
)
def test_invalid_online_config_raises(kwargs, field):
    with pytest.raises(ConfigError) as info:
        OnlineEstimationPolicy(**kwargs)
    assert field in info.value.field
    assert field in str(info.value)


def test_reg_of_wrong_length_raises_config_error():
    with pytest.raises(ConfigError) as info:
        OnlineEstimationPolicy(reg_vel=(0.1, 0.1))
    assert "reg_vel" in info.value.field


def test_k_vel_one_is_allowed():
    policy = OnlineEstimationPolicy(k_vel=1, k_fp=1)
    np.testing.assert_allclose(policy.estimator.row_weights, [[0.1], [0.1]])


def test_make_policy_by_name():
    assert set(POLICIES) >= {"lip", "online"}
    assert isinstance(make_policy("lip", n=2), LipPolicy)
    policy = make_policy("online", n=3, k_fp=4)
    assert isinstance(policy, OnlineEstimationPolicy) and policy.n == 3 and policy.k_fp == 4
    for cls in POLICIES.values():
        assert issubclass(cls, Policy)


@pytest.mark.parametrize("name", ["nope", "", None, 3])
def test_make_policy_unknown_name(name):
    with pytest.raises(UnknownNameError) as info:
        make_policy(name)
    assert isinstance(info.value, FootplaceError) and isinstance(info.value, KeyError)
    message = str(info.value)
    assert repr(name) in message and "lip" in message and "online" in message
