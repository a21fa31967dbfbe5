"""Baseline and variant controllers: fixed points, contracts, closed-form claims.

Tier 1 (contracts): bad measurements and configurations, rank-deficient
windows. Tier 2 (math): every controller exact for the ideal LIP keeps the
period-one gait at ẋ_d; Raibert's heuristic keeps its own, derived fixed
point; the closed forms in the docstrings. Tier 3: the lag-aware variant
removes the filter-lag floor of the true velocity.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from footplace.control import (
    POLICIES,
    CapturePointPolicy,
    HlipPolicy,
    LipIntegralPolicy,
    LipPolicy,
    OnlineLagPolicy,
    OnlineRlsPolicy,
    RaibertPolicy,
    StepRecord,
    YouRegressionPolicy,
    make_policy,
)
from footplace.control.capture_point import capture_point_offset
from footplace.control.hlip import hlip_deadbeat_gain, hlip_step_matrices, hlip_sway_orbit
from footplace.control.raibert import raibert_deadbeat_gain, raibert_fixed_point
from footplace.control.variants import lowpass_lip_gain
from footplace.errors import ConfigError, MeasurementError
from footplace.models import (
    end_velocity,
    lateral_sway_velocity,
    lateral_target_velocity,
    periodic_gait,
    propagate,
    time_constant,
)
from footplace.sensing import Bias, SensorChain
from footplace.sim import SagittalWalker

NEW_POLICIES = [
    RaibertPolicy,
    YouRegressionPolicy,
    CapturePointPolicy,
    HlipPolicy,
    LipIntegralPolicy,
    OnlineRlsPolicy,
    OnlineLagPolicy,
]
# Options that make a policy's assumptions match exact sensing (what it is told about the robot).
EXACT_SENSING_OPTIONS = {"online_lag": {"filter_time_constant": 0.0}}
EXACT_FOR_LIP = sorted(set(POLICIES) - {"raibert"})

HEIGHTS = np.array([0.6, 1.2, 1.8])  # true = model COM height [m]
TARGETS = np.array([-0.3, 0.1, 0.5, 1.0])  # ẋ_d [m/s]
DT = 0.01  # the walker integrates in closed form: exact for any dt dividing T


def grid():
    """Every (height, target) pair as a batch ``(n,)``."""
    h, vd = np.meshgrid(HEIGHTS, TARGETS, indexing="ij")
    return h.ravel(), vd.ravel()


def walk(policy, heights, initial_state, targets, steps, step_time):
    walker = SagittalWalker(
        heights,
        step_time,
        DT,
        n=heights.size,
        initial_com_rel_stance=initial_state[0],
        initial_velocity=initial_state[1],
    )
    return walker.run(policy, steps, targets).axis(0)  # the sagittal view, (steps, n)


# -- tier 2: fixed points -------------------------------------------------------------------


@pytest.mark.parametrize("step_time", [0.3, 0.5, 0.8])
@pytest.mark.parametrize("method", EXACT_FOR_LIP)
def test_exact_policies_stay_on_the_periodic_gait(method, step_time):
    heights, vd = grid()
    policy = make_policy(
        method,
        com_height=heights,
        step_time=step_time,
        n=heights.size,
        **EXACT_SENSING_OPTIONS.get(method, {}),
    )
    start = periodic_gait(vd, step_time, time_constant(heights))
    log = walk(policy, heights, start, vd, 20, step_time)
    # measured: within 1.3e-13 over every method, height and step time
    np.testing.assert_allclose(log.velocity_final, np.broadcast_to(vd, (20, vd.size)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(log.velocity_initial, np.broadcast_to(vd, (20, vd.size)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        log.com_rel_stance, np.broadcast_to(start[0], (20, vd.size)), rtol=0, atol=1e-12
    )


def raibert_fixed_point_numeric(vd, gain, step_time, t_c):
    """The fixed point of the heuristic's LIP step map, found without the closed form.

    The end velocity of the next step, f(v) = ẋ_f(x_0 = −p(v), ẋ_0 = v) with
    p(v) = v T/2 + k (v − ẋ_d), is affine in v: v* = f(0) / (1 − (f(1) − f(0))).
    """

    def f(v):
        return end_velocity(-(v * step_time / 2 + gain * (v - vd)), v, step_time, t_c)

    f0 = f(np.zeros_like(vd))
    return f0 / (1 - (f(np.ones_like(vd)) - f0))


@pytest.mark.parametrize("step_time", [0.3, 0.4, 0.5])
@pytest.mark.parametrize("pole", [0.0, 0.5, -0.5])
def test_raibert_stays_at_and_converges_to_its_own_fixed_point(step_time, pole):
    """Gains k = k_deadbeat − pole / s put the LIP step map's pole at ``pole``.

    Step times stay below τ_s ≈ 2.1 for every height of the grid: beyond, the
    heuristic's fixed point has the wrong sign and several m/s (a walker would fall).
    """
    heights, vd = grid()
    t_c = time_constant(heights)
    s = np.sinh(step_time / t_c) / t_c
    gain = raibert_deadbeat_gain(step_time, t_c) - pole / s
    policy = RaibertPolicy(com_height=heights, step_time=step_time, n=heights.size, gain=gain)
    v_star = raibert_fixed_point(vd, policy.gain, step_time, t_c)
    np.testing.assert_allclose(
        v_star, raibert_fixed_point_numeric(vd, policy.gain, step_time, t_c), rtol=0, atol=3e-15
    )  # measured 3.3e-16
    # never the target; with a positive gain an undershoot
    assert np.all(np.abs(v_star - vd) > 1e-3 * np.abs(vd))
    positive = gain > 0
    assert np.all((v_star / vd)[positive] > 0) and np.all((v_star / vd)[positive] < 1)

    log = walk(policy, heights, periodic_gait(v_star, step_time, t_c), vd, 20, step_time)
    np.testing.assert_allclose(  # measured 2.3e-14
        log.velocity_final, np.broadcast_to(v_star, (20, vd.size)), rtol=0, atol=2e-13
    )

    policy.reset()
    log = walk(policy, heights, (np.zeros_like(vd), np.full_like(vd, 0.3)), vd, 40, step_time)
    # the error shrinks by |pole| ≤ 0.5 per step: 0.5^39 · 0.3 m/s ≈ 5e-13; measured 3.6e-12
    np.testing.assert_allclose(log.velocity_final[-1], v_star, rtol=0, atol=2e-11)


def test_raibert_deadbeat_gain_settles_in_one_step():
    heights, vd = grid()
    policy = RaibertPolicy(com_height=heights, step_time=0.5, n=heights.size)
    v_star = raibert_fixed_point(vd, policy.gain, 0.5, time_constant(heights))
    log = walk(policy, heights, (np.zeros_like(vd), np.full_like(vd, 0.3)), vd, 3, 0.5)
    # the first step's end is set by the initial state; the placement made during it fixes the next
    np.testing.assert_allclose(
        log.velocity_final[1:], np.broadcast_to(v_star, (2, vd.size)), rtol=0, atol=1e-13
    )  # measured 1.4e-14


# -- tier 2: closed forms in the docstrings ------------------------------------------------


def test_raibert_placement_is_the_heuristic_on_the_predicted_velocity(rng):
    policy = RaibertPolicy(n=5, gain=0.1)
    x0, v0, vd = rng.uniform(-0.2, 0.0, 5), rng.uniform(0.2, 0.8, 5), rng.uniform(0.2, 0.8, 5)
    v = end_velocity(x0, v0, 0.5, time_constant(1.2))
    np.testing.assert_allclose(policy.plan(x0, v0, vd), v * 0.25 + 0.1 * (v - vd), rtol=1e-13)
    beta = policy.beta[:, 0]  # (n, 3): the sagittal axis of (n, d, 3)
    np.testing.assert_allclose(policy.plan(x0, v0, vd), beta[:, 0] * v + beta[:, 1] * vd, rtol=1e-13)


def test_hlip_deadbeat_gain_makes_the_step_map_nilpotent():
    t_s = np.array([0.3, 0.4, 0.5, 0.7])
    t_d = np.array([0.0, 0.05, 0.1, 0.2])
    t_c = time_constant(np.array([0.8, 1.0, 1.2, 1.5]))
    a, b = hlip_step_matrices(t_s, t_d, t_c)
    k = hlip_deadbeat_gain(t_s, t_d, t_c)
    closed = a + b[..., :, None] * k[..., None, :]
    np.testing.assert_allclose(closed @ closed, 0.0, rtol=0, atol=2e-15)  # measured 1.6e-16


def test_hlip_without_double_support_is_the_lip_placement(rng):
    heights = rng.uniform(0.6, 1.8, 8)
    hlip = HlipPolicy(com_height=heights, step_time=0.45, n=8)
    lip = LipPolicy(com_height=heights, step_time=0.45, n=8)
    args = rng.uniform(-0.2, 0.0, 8), rng.uniform(0.2, 0.8, 8), rng.uniform(-0.5, 1.0, 8)
    np.testing.assert_allclose(hlip.plan(*args), lip.plan(*args), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(hlip.beta, lip.beta, rtol=1e-12, atol=1e-15)


def test_hlip_with_double_support_is_deadbeat_on_its_own_model(rng):
    """Propagate the policy's own H-LIP model (DSP, then SSP): ẋ_d is reached in one step."""
    policy = HlipPolicy(com_height=1.2, step_time=0.6, n=6, double_support_time=0.1)
    t_c, t_s, t_d = policy.t_c, 0.5, 0.1
    x0, v0, vd = rng.uniform(-0.2, 0.0, 6), rng.uniform(0.2, 0.8, 6), rng.uniform(0.2, 0.8, 6)
    for _ in range(2):  # two steps: the velocity settles in one, the whole state in two
        placement = policy.plan(x0, v0, vd)
        v_pre = end_velocity(x0 + v0 * t_d, v0, t_s, t_c)
        x0, v0 = -placement, v_pre
    np.testing.assert_allclose(v0, vd, rtol=0, atol=1e-14)  # measured 1.2e-15
    np.testing.assert_allclose(end_velocity(x0 + v0 * t_d, v0, t_s, t_c), vd, rtol=0, atol=1e-14)
    x_star, _ = policy.orbit(vd)
    np.testing.assert_allclose(x0 + v0 * t_d, -x_star, rtol=0, atol=1e-14)  # single support starts at −x*


def test_capture_point_contracts_by_exp_minus_tau_per_step():
    heights, vd = grid()
    policy = CapturePointPolicy(com_height=heights, step_time=0.5, n=heights.size)
    log = walk(policy, heights, (np.zeros_like(vd), np.full_like(vd, 0.3)), vd, 6, 0.5)
    error = log.velocity_final - vd
    ratio = np.exp(-0.5 / time_constant(heights))
    # atol: roundoff of errors up to 0.08 m/s (2.3e-14 measured with numpy 2.4)
    np.testing.assert_allclose(error[2:], ratio * error[1:-1], rtol=1e-9, atol=1e-12)


def test_capture_point_lateral_offset_is_the_textbook_step_width_offset(rng):
    """b = 2 T_c v̄ / (e^τ + 1) − w / (1 + e^τ) on the period-two orbit (mirrored), and β3 = 2w/(e^τ+1)²."""
    heights, widths, mean = rng.uniform(0.6, 1.8, 6), rng.uniform(0.0, 0.4, 6), rng.uniform(-0.3, 0.3, 6)
    t_c, step_time = time_constant(heights), 0.45
    e = np.exp(step_time / t_c)
    sway = lateral_sway_velocity(widths, step_time, t_c)
    b = capture_point_offset(mean - sway, step_time, t_c, mean + sway)
    np.testing.assert_allclose(b, 2 * t_c * mean / (e + 1) - widths / (1 + e), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(
        capture_point_offset(mean, step_time, t_c), 2 * t_c * mean / (e + 1), rtol=1e-12
    )
    policy = CapturePointPolicy(com_height=heights, step_time=step_time, step_width=widths, n=6, axes=2)
    policy.plan(np.zeros((6, 2)), np.zeros((6, 2)), np.zeros((6, 2)), stance_side=np.ones(6))
    np.testing.assert_allclose(policy.beta[:, 1, 2], 2 * widths / (e + 1) ** 2, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(policy.beta[:, 0, 2], 0.0)


def test_capture_point_lands_on_the_period_two_orbit(rng):
    """From a state on the lateral orbit the placement is the orbit's foothold, −s w/2 + T_c v̄ tanh(τ/2)."""
    heights, widths, mean = rng.uniform(0.6, 1.8, 6), rng.uniform(0.0, 0.4, 6), rng.uniform(-0.3, 0.3, 6)
    t_c, step_time = time_constant(heights), 0.5
    side = np.where(rng.random(6) < 0.5, 1, -1)
    y_p1 = periodic_gait(mean, step_time, t_c)[0]  # −T_c v̄ tanh(τ/2)
    # step n (stance side s) on the orbit starts at y − p* = −s w/2 + y_P1, ẏ = v̄ + s S
    y0, v0 = -side * widths / 2 + y_p1, mean + side * lateral_sway_velocity(widths, step_time, t_c)
    target = lateral_target_velocity(mean, widths, -side, step_time, t_c)  # the end of step n+1
    zeros = np.zeros(6)
    for frame in ("stance", "world"):
        policy = CapturePointPolicy(
            com_height=heights, step_time=step_time, step_width=widths, n=6, axes=2, lateral_frame=frame
        )
        placement = policy.plan(
            np.stack([zeros, y0], -1),
            np.stack([zeros, v0], -1),
            np.stack([zeros, target], -1),
            stance_side=side,
        )
        # step n+1 (side −s) starts at s w/2 + y_P1: the foot lands at minus that from the COM
        np.testing.assert_allclose(placement[:, 1], -(side * widths / 2 + y_p1), rtol=1e-12, atol=1e-15)


def test_hlip_sway_orbit_is_a_fixed_point_of_its_step_map():
    """Without double support X_w = [−w/2, −S]; with it, one H-LIP step maps −X_w (side flipped) to X_w."""
    t_c = time_constant(np.array([0.8, 1.2, 1.5]))
    widths = np.array([0.1, 0.2, 0.3])
    x, v = hlip_sway_orbit(widths, 0.5, 0.0, t_c)
    np.testing.assert_allclose(x, -widths / 2, rtol=1e-13)
    np.testing.assert_allclose(v, -lateral_sway_velocity(widths, 0.5, t_c), rtol=1e-13)
    t_s, t_d = 0.4, 0.1
    x, v = hlip_sway_orbit(widths, t_s, t_d, t_c)
    start_x, start_v = -x - widths, -v  # carried into the next step (mirrored: −X), the foot w further
    end_x, end_v = propagate(start_x + start_v * t_d, start_v, t_s, t_c)  # double support, then single
    np.testing.assert_allclose(end_x, x, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(end_v, v, rtol=1e-12, atol=1e-15)


def test_you_fit_is_ordinary_least_squares_on_a_well_conditioned_window(rng):
    policy = YouRegressionPolicy(n=1, k=6)
    rows, targets = [], []
    for _ in range(6):
        x0, v0, vf = rng.uniform(-0.2, 0.0), rng.uniform(0.2, 0.8), rng.uniform(0.2, 0.8)
        p = rng.uniform(0.0, 0.2)
        policy.observe(StepRecord(x0, v0, vf, p))
        rows.append([v0, v0 - vf, 1.0])
        targets.append(p)
    expected = np.linalg.lstsq(np.array(rows), np.array(targets), rcond=None)[0]
    np.testing.assert_allclose(
        policy.coefficients[0, 0], expected, rtol=1e-9, atol=3e-11
    )  # measured 1.7e-10 rel, 2.9e-12 abs
    c = policy.coefficients[0, 0]  # walker 0, sagittal axis
    np.testing.assert_allclose(policy.beta[0, 0], [c[0] + c[1], -c[1], c[2]])


def test_you_uses_the_lip_law_until_its_window_is_full(rng):
    you, lip = YouRegressionPolicy(n=4, k=6), LipPolicy(n=4)
    args = rng.uniform(-0.2, 0.0, 4), rng.uniform(0.2, 0.8, 4), rng.uniform(0.2, 0.8, 4)
    for _ in range(5):
        you.observe(StepRecord(*rng.uniform(0.1, 0.5, (4, 4))))
        np.testing.assert_allclose(you.plan(*args), lip.plan(*args), rtol=1e-13)


def test_lowpass_lip_gain_limits():
    t_c = time_constant(1.2)
    assert lowpass_lip_gain(0.0, 0.001, 0.5, t_c) == pytest.approx(1.0, abs=1e-15)
    tau_f, lam, th = 0.0062, 1 / t_c, np.tanh(0.5 / (2 * t_c))
    continuous = (1 - tau_f * lam * th) / (1 - tau_f**2 * lam**2)
    # the sampled filter tends to the continuous one at first order in T_s
    errors = [abs(lowpass_lip_gain(tau_f, ts, 0.5, t_c) - continuous) for ts in (1e-5, 1e-6)]
    assert errors[1] < 1e-6 and errors[0] / errors[1] == pytest.approx(10, rel=1e-3)


def test_integral_correction_is_clamped_and_cancels_a_constant_error():
    policy = LipIntegralPolicy(n=1, integral_gain=0.25, integral_limit=0.2)
    record = StepRecord(-0.1, 0.5, 1.5, 0.1, target_velocity=0.5)  # every step ends 1 m/s above its target
    for _ in range(30):
        policy.observe(record)
        policy.plan(-0.1, 0.5, 0.5)
        assert abs(policy.correction[0]) <= 0.2 + 1e-15
    assert policy.correction[0] == pytest.approx(-0.2)  # saturated, not wound up beyond
    # one error the other way unwinds at once
    policy.observe(StepRecord(-0.1, 0.5, 0.5 - 0.8, 0.1, target_velocity=0.5))
    assert policy.correction[0] == pytest.approx(0.0, abs=1e-12)


# -- tier 1: contracts ---------------------------------------------------------------------


def warmed_up(cls, rng):
    policy = cls(n=3)
    for _ in range(8):
        x0 = rng.uniform(-0.2, -0.05, 3)
        velocities = rng.uniform(0.3, 0.6, 3), rng.uniform(0.3, 0.6, 3)
        policy.observe(StepRecord(x0, *velocities, -x0, target_velocity=np.full(3, 0.5)))
        policy.plan(x0, rng.uniform(0.3, 0.6, 3), 0.5)
    return policy


@pytest.mark.parametrize("cls", NEW_POLICIES, ids=lambda c: c.name)
def test_non_finite_measurements_raise_and_leave_the_state_unchanged(cls, rng):
    policy = warmed_up(cls, rng)
    before = pickle.dumps(policy)
    good = dict(
        com_rel_stance=np.full(3, -0.1),
        velocity_initial=np.full(3, 0.5),
        velocity_final=np.full(3, 0.5),
        placement=np.full(3, 0.1),
    )
    for field in good:
        for bad in (np.nan, np.inf):
            values = dict(good)
            values[field] = np.array([0.1, bad, 0.1])
            with pytest.raises(MeasurementError, match=field):
                policy.observe(StepRecord(**values, target_velocity=np.full(3, 0.5)))
            assert pickle.dumps(policy) == before
    for i, name in enumerate(("com_rel_stance", "velocity", "target_velocity")):
        args = [np.full(3, -0.1), np.full(3, 0.5), np.full(3, 0.5)]
        args[i] = np.array([0.1, 0.1, np.nan])
        with pytest.raises(MeasurementError, match=name):
            policy.plan(*args)
        assert pickle.dumps(policy) == before


def test_integral_planning_keeps_no_state(rng):
    """The target of each step comes with its record: plan() may be repeated or rejected freely."""
    policy = warmed_up(LipIntegralPolicy, rng)
    before = pickle.dumps(policy)
    x0, v0 = np.full(3, -0.1), np.full(3, 0.5)
    first = policy.plan(x0, v0, 0.5)
    for vd in (0.5, -0.3, 1.2, 0.5):  # re-planning mid-step, with other targets
        policy.plan(x0, v0, vd)
        assert pickle.dumps(policy) == before
    np.testing.assert_array_equal(policy.plan(x0, v0, 0.5), first)


def test_integral_needs_the_target_of_every_record(rng):
    policy = warmed_up(LipIntegralPolicy, rng)
    before = pickle.dumps(policy)
    with pytest.raises(MeasurementError) as info:
        policy.observe(StepRecord(np.full(3, -0.1), np.full(3, 0.5), np.full(3, 0.5), np.full(3, 0.1)))
    assert info.value.field == "record.target_velocity"
    assert pickle.dumps(policy) == before


def test_lag_correction_uses_only_the_filter_the_robot_knows():
    """τ_f comes from RobotKnowledge (default 0: no known filter); no scenario value as a default."""
    assert OnlineLagPolicy.corrects_filter_lag and not OnlineRlsPolicy.corrects_filter_lag
    default = OnlineLagPolicy()
    np.testing.assert_array_equal(default.filter_time_constant, [0.0])
    np.testing.assert_array_equal(default.target_gain, [1.0])
    known = OnlineLagPolicy(filter_time_constant=0.0062, filter_sample_time=0.001)
    np.testing.assert_array_equal(known.filter_time_constant, [0.0062])
    np.testing.assert_allclose(known.target_gain, lowpass_lip_gain(0.0062, 0.001, 0.5, time_constant(1.2)))
    assert known.target_gain[0] < 1.0
    ignored = OnlineRlsPolicy(filter_time_constant=0.0062)  # knows the filter, does not correct for it
    np.testing.assert_array_equal(ignored.target_gain, [1.0])


BAD_CONFIGS = [
    (RaibertPolicy, {"gain": np.nan}, "policy.raibert.gain"),
    (RaibertPolicy, {"gain": 1.0}, "policy.raibert.gain"),  # unstable step map
    (RaibertPolicy, {"gain": [0.1, 0.1]}, "policy.raibert.gain"),  # wrong shape for n=3
    (YouRegressionPolicy, {"k": 0}, "policy.you.k"),
    (YouRegressionPolicy, {"k": 2.5}, "policy.you.k"),
    (CapturePointPolicy, {"com_height": -1.0}, "model.com_height"),
    (CapturePointPolicy, {"step_time": 0.0}, "model.step_time"),
    (HlipPolicy, {"double_support_time": -0.1}, "policy.hlip.double_support_time"),
    (HlipPolicy, {"double_support_time": 0.5}, "policy.hlip.double_support_time"),  # = step time
    (HlipPolicy, {"gain": [1.0, 5.0]}, "policy.hlip.gain"),  # unstable
    (HlipPolicy, {"gain": [1.0]}, "policy.hlip.gain"),
    (LipIntegralPolicy, {"integral_gain": 0.0}, "policy.lip_integral.integral_gain"),
    (LipIntegralPolicy, {"integral_gain": 1.0}, "policy.lip_integral.integral_gain"),
    (LipIntegralPolicy, {"integral_limit": -0.1}, "policy.lip_integral.integral_limit"),
    (OnlineRlsPolicy, {"forgetting": 0.0}, "policy.online_rls.forgetting"),
    (OnlineRlsPolicy, {"forgetting": 1.5}, "policy.online_rls.forgetting"),
    (OnlineRlsPolicy, {"window": 0}, "policy.online_rls.window"),
    (OnlineRlsPolicy, {"gain": -1.0}, "policy.online_rls.gain"),
    (OnlineRlsPolicy, {"reg_fp": (0.1, -0.1, 0.001)}, "policy.online_rls.reg_fp"),
    (OnlineLagPolicy, {"filter_time_constant": -0.001}, "model.filter_time_constant"),
    (OnlineLagPolicy, {"filter_time_constant": [0.1, 0.2]}, "model.filter_time_constant"),
    (OnlineLagPolicy, {"filter_sample_time": 0.0}, "model.filter_sample_time"),
    (OnlineLagPolicy, {"forgetting": np.inf}, "policy.online_lag.forgetting"),
]


@pytest.mark.parametrize(("cls", "options", "field"), BAD_CONFIGS)
def test_invalid_configuration_names_the_field(cls, options, field):
    with pytest.raises(ConfigError) as info:
        cls(n=3, **options)
    assert info.value.field == field


def rank_deficient_records(n):
    """Windows a steady gait or a standing robot produce: identical (or all-zero) rows."""
    x0, v = periodic_gait(0.5, 0.5, time_constant(1.2))
    target = np.full(n, 0.5)  # what each step was planned for (the plans below ask for 0.5)
    steady = StepRecord(np.full(n, x0), np.full(n, v), np.full(n, v), np.full(n, -x0), target)
    zero = StepRecord(*np.zeros((4, n)), target)
    tiny = StepRecord(*(np.full((4, n), 1e-150) * [[-1], [1], [1], [1]]), target)
    return {
        "steady": [steady] * 50,
        "standing": [zero] * 50,
        "tiny": [tiny] * 50,
        "near_steady": [
            StepRecord(
                steady.com_rel_stance,
                steady.velocity_initial,
                steady.velocity_final + 1e-13 * i,
                steady.placement,
                target,
            )
            for i in range(50)
        ],
    }


@pytest.mark.parametrize("method", sorted(POLICIES))
def test_rank_deficient_windows_teach_nothing(method):
    """Every row the same LIP-exact step: nothing to learn, so each plan stays that of an untrained
    policy of the same method (measured: within 5.4e-12 m; 5e-11 allowed), coefficients finite.

    Exception: the integrators on the standing/tiny windows, whose steps end at 0 m/s while
    their target was 0.5 m/s: their integral must act on that error (``lip_integral``
    measured 8.9e-2 m; ``adaptive``, whose residual integral takes at most 5e-4 m/s a step,
    2.2e-5 m).
    """
    integrators = {"lip_integral": 0.05, "adaptive": 1e-5}  # the least it must move the foot [m]
    for name, records in rank_deficient_records(2).items():
        policy, untrained = make_policy(method, n=2), make_policy(method, n=2)
        missed_target = method in integrators and name in ("standing", "tiny")
        for record in records:
            policy.observe(record)
            placement = policy.plan(record.com_rel_stance, record.velocity_final, 0.5)
            expected = untrained.plan(record.com_rel_stance, record.velocity_final, 0.5)
            if not missed_target:
                np.testing.assert_allclose(placement, expected, rtol=0, atol=5e-11, err_msg=name)
            assert np.isfinite(policy.alpha).all() and np.isfinite(policy.beta).all(), name
        if missed_target:  # steps shorter: speed up towards 0.5
            assert np.all(placement - expected < -integrators[method]), name


# -- tier 3: closed loop -------------------------------------------------------------------


def lowpass_run(policy, tau_f=0.0062, steps=40):
    sensor = SensorChain.from_parameters(1, 0.001, seeds=[0], lowpass_time_constant=tau_f)
    walker = SagittalWalker(n=1, sensor=sensor, initial_velocity=0.2)
    return walker.run(policy, steps, 0.5)


def test_lag_aware_variant_removes_the_filter_lag_floor():
    """A pure 6.2 ms low-pass: online_rls drives the *reading* to ẋ_d, online_lag the truth."""
    rls = lowpass_run(OnlineRlsPolicy())
    lag = lowpass_run(OnlineLagPolicy(filter_time_constant=0.0062, filter_sample_time=0.001))
    rls_true = np.abs(rls.velocity_final[-10:] - 0.5).mean()
    rls_measured = np.abs(rls.measured_velocity_final[-10:] - 0.5).mean()
    lag_true = np.abs(lag.velocity_final[-10:] - 0.5).mean()
    assert rls_measured < 1e-4 < 4e-3 < rls_true  # the floor: reading on target, truth lagging
    assert lag_true < 1e-4


def test_integral_loop_follows_its_documented_recurrence():
    """A constant velocity-reading offset: the errors obey e^{m+2} − e^{m+1} + k_I e^m = 0."""
    k = 0.25
    sensor = SensorChain([Bias([[0.0], [0.02]])], 0.01)
    log = SagittalWalker(dt=0.01, sensor=sensor, initial_velocity=0.4).run(
        LipIntegralPolicy(integral_gain=k), 30, 0.5
    )
    e = log.axis(0).measured_velocity_final[:, 0] - 0.5
    np.testing.assert_allclose(e[3:] - e[2:-1] + k * e[1:-2], 0.0, rtol=0, atol=3e-14)  # measured 2.7e-15
    assert abs(e[1]) > 0.05 and abs(e[-1]) < 1e-6  # a real error, removed (double pole 1/2)


def test_you_with_velocity_map_learns_the_papers_alpha(rng):
    """The ablation's velocity map is the paper's first stage: same records, same α."""
    from footplace.control import OnlineEstimationPolicy, StepRecord, YouWithVelocityMapPolicy

    ablation, paper = YouWithVelocityMapPolicy(n=3), OnlineEstimationPolicy(n=3)
    for _ in range(5):
        record = StepRecord(*(rng.normal(0.0, 0.1, 3) + offset for offset in (-0.1, 0.5, 0.5, 0.1)))
        ablation.observe(record)
        paper.observe(record)
        np.testing.assert_allclose(ablation.alpha, paper.alpha, rtol=1e-12, atol=1e-15)
    assert not np.allclose(ablation.alpha, ablation.alpha0)  # it did learn


def test_raibert_documented_numbers_at_the_papers_settings():
    """The values quoted in raibert.py's docstrings and the README."""
    t_c = time_constant(1.2)
    gain = raibert_deadbeat_gain(0.5, t_c)
    assert gain == pytest.approx(0.142, abs=5e-4)
    assert raibert_fixed_point(0.5, gain, 0.5, t_c) / 0.5 == pytest.approx(0.80, abs=5e-3)
