"""Tests written to kill surviving mutants of ``make mutation`` (see the README).

Each pins a behaviour of experiments/metrics.py, estimation/ or control/online.py
that no other test did: a closed-form value, an invariant or a documented contract.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from footplace.control import OnlineEstimationPolicy, OnlineOptions, StepRecord
from footplace.errors import ConfigError
from footplace.estimation import WindowedTikhonov, step_weights, tikhonov_solve
from footplace.experiments import evaluate, load_scenario, settle_time, simulate
from footplace.experiments.metrics import check_run_length, step_widths
from footplace.models import end_velocity, time_constant

STEP_TIME = 0.5  # [s], every shipped scenario


def with_errors(log, true_error):
    """A copy of ``log`` whose end velocities (true and measured) are the target plus ``true_error``.

    ``true_error`` broadcasts to the log's ``(steps, n, d)``.
    """
    velocity = log.target_velocity + np.broadcast_to(true_error, log.target_velocity.shape)
    return dataclasses.replace(log, velocity_final=velocity, measured_velocity_final=velocity)


# -- metrics: the horizontal norm of a two-axis run ------------------------------------------------


def test_two_axis_errors_are_the_horizontal_norm_and_each_axis_separately():
    log = simulate(load_scenario("3d/case1").with_overrides(["walker.steps=30"]), "lip")
    assert log.velocity_final.shape[1:] == (1, 2)
    m = evaluate(with_errors(log, np.array([0.003, 0.004])))  # a 3-4-5 triangle
    assert m.sse_true[0] == pytest.approx(0.005, rel=1e-12)
    assert m.sse_measured[0] == pytest.approx(0.005, rel=1e-12)
    assert m.sse_true_x[0] == pytest.approx(0.003, rel=1e-12)
    assert m.sse_true_y[0] == pytest.approx(0.004, rel=1e-12)
    assert m.rms_velocity_error[0] == pytest.approx(0.005, rel=1e-12)
    # each axis inside ±1 cm/s but |e| = 1.13 cm/s: the walker is not in the band
    assert np.isnan(evaluate(with_errors(log, np.array([0.008, 0.008]))).convergence_time[0])
    assert evaluate(with_errors(log, np.array([0.006, 0.0079]))).convergence_time[0] == pytest.approx(
        STEP_TIME
    )


# -- metrics: recovery after a command change ---------------------------------------------------------


def test_a_ramp_recovers_from_the_start_of_its_last_step_per_walker():
    scenario = load_scenario("case1").with_overrides(
        [
            "walker.steps=40",
            'command.kind="ramp"',
            "command.times=[0.0, 5.0, 6.5]",
            "command.velocities=[0.2, 0.2, 0.8]",
        ]
    )
    log = simulate([scenario, scenario], "lip")  # two walkers, the same schedule
    target = log.target_velocity[:, 0, 0]
    changes = np.flatnonzero(target[1:] != target[:-1]) + 1
    assert len(changes) >= 2 and np.all(np.diff(changes) == 1)  # one ramp over several steps
    last = changes[-1]
    error = np.zeros(log.target_velocity.shape)
    error[changes[0] : last + 4] = 0.05  # off during the ramp and 4 steps after it
    m = evaluate(with_errors(log, error))
    # back in the band at the end of step last + 4, i.e. 5 steps after step `last` began
    np.testing.assert_allclose(m.recovery_time, 5 * STEP_TIME, rtol=1e-12)


def test_recovery_is_the_worst_of_command_changes_and_pushes():
    scenario = load_scenario("case1").with_overrides(
        [
            "walker.steps=40",
            'command.kind="steps"',
            "command.times=[0.0, 8.0]",
            "command.velocities=[0.3, 0.7]",
        ]
    )
    log = simulate(scenario, "lip")
    change = (
        int(np.flatnonzero(np.diff(log.target_velocity[:, 0, 0]))[0]) + 1
    )  # the first step ending on the new target
    push = 14.25  # [s], during step 28
    error = np.zeros(log.target_velocity.shape)
    error[change : change + 4] = 0.05  # back in the band 5 steps after the change began: 2.5 s
    error[28:30] = 0.05  # back in the band at the end of step 30 (15.5 s): 1.25 s after the push
    m = evaluate(with_errors(log, error), events=[[push, np.inf]])
    assert m.recovery_time[0] == pytest.approx(5 * STEP_TIME, rel=1e-12)
    error[change : change + 4] = 0.0  # without the command's transient the push is the worst
    m = evaluate(with_errors(log, error), events=[[push, np.inf]])
    assert m.recovery_time[0] == pytest.approx(15.5 - push, rel=1e-12)


def test_a_push_in_the_last_step_counts_from_the_push_to_that_steps_end():
    log = simulate(load_scenario("case1").with_overrides(["walker.steps=30"]), "lip")
    push = log.time_end[-2] + 0.1  # [s], 0.1 s into the last step
    m = evaluate(with_errors(log, 0.0), events=[[push]])
    assert m.recovery_time[0] == pytest.approx(log.time_end[-1] - push, rel=1e-12)  # 0.4 s


# -- metrics: the run-length contract ---------------------------------------------------------------


def test_the_shortest_accepted_run_is_twice_the_sse_window():
    check_run_length(20)  # 10 steps of transient, then the 10-step window: accepted
    check_run_length(10, steady_steps=5)
    with pytest.raises(ConfigError) as info:
        check_run_length(9, steady_steps=5)
    assert info.value.reason.startswith("must be >= 10:")  # the message gives the minimum


def test_a_shorter_sse_window_accepts_a_shorter_run_and_averages_over_it():
    log = simulate(load_scenario("case1").with_overrides(["walker.steps=12"]), "lip")
    error = np.zeros(12)
    error[-5:] = 0.02  # inside the last 5 steps only
    m = evaluate(with_errors(log, error[:, None, None]), steady_steps=5)
    assert m.sse_true[0] == pytest.approx(0.02, rel=1e-12)


def test_the_band_is_closed_and_its_width_is_the_tolerance_argument():
    t = np.array([0.5, 1.0, 1.5])
    error = np.array([[0.5], [0.25], [-0.25]])  # exactly on the band's edge: inside (|e| <= tol)
    assert settle_time(error, t, tolerance=0.25)[0] == 1.0
    assert settle_time(error, t, tolerance=0.25, start=2)[0] == 1.5  # a one-step tail by default
    log = simulate(load_scenario("case1").with_overrides(["walker.steps=30"]), "lip")
    error = np.full(30, 0.05)  # 5 cm/s: outside the default ±1 cm/s, inside ±10 cm/s
    noisy = with_errors(log, error[:, None, None])
    assert np.isnan(evaluate(noisy).convergence_time[0])
    assert evaluate(noisy, tolerance=0.1).convergence_time[0] == pytest.approx(STEP_TIME)
    push = 10.1  # [s]: with ±10 cm/s the walker is back in the band at the end of the push's step
    assert evaluate(noisy, events=[[push]], tolerance=0.1).recovery_time[0] == pytest.approx(10.5 - push)
    assert np.isnan(evaluate(noisy, events=[[push]]).recovery_time[0])


def test_per_walker_metrics_stay_per_walker():
    log = simulate([load_scenario("3d/case1").with_overrides(["walker.steps=20"])] * 2, "lip")
    log = with_errors(log, np.array([[0.003, 0.004], [0.0, 0.012]]))  # (n, d): walker 1 off laterally
    placement = np.zeros_like(log.placement)
    placement[7, 0] = [0.3, 0.4]  # |p| = 0.5 once
    placement[3, 1] = [-0.6, 0.0]
    ideal = log.placement_realized.copy()
    ideal[:, 1, 1] += 0.02  # walker 1's footholds are 2 cm off the oracle's
    m = evaluate(dataclasses.replace(log, placement=placement, placement_ideal=ideal))
    np.testing.assert_allclose(m.rms_velocity_error, [0.005, 0.012], rtol=1e-12)
    np.testing.assert_allclose(m.max_placement, [0.5, 0.6], rtol=1e-12)
    np.testing.assert_allclose(m.placement_error, [0.0, 0.02], rtol=1e-12, atol=1e-15)
    # a backend without an oracle: the placement error is undefined, per walker
    no_oracle = evaluate(dataclasses.replace(log, placement_ideal=None))
    assert no_oracle.placement_error.shape == (2,) and np.isnan(no_oracle.placement_error).all()
    assert no_oracle.row(1)["placement_error"] is None


def test_a_sagittal_run_has_no_step_width_error_even_when_given_one():
    log = simulate(load_scenario("case1").with_overrides(["walker.steps=20"]), "lip")
    assert np.isnan(evaluate(log, step_width=0.2).step_width_error).all()


def test_a_later_push_in_the_same_step_supersedes_the_earlier_one():
    log = simulate(load_scenario("case1").with_overrides(["walker.steps=30"]), "lip")
    error = np.zeros(30)
    error[10:12] = 0.05  # off at the end of steps 10 and 11, back at the end of step 12 (6.5 s)
    m = evaluate(with_errors(log, error[:, None, None]), events=[[5.1, 5.3, np.inf]])
    assert m.recovery_time[0] == pytest.approx(6.5 - 5.3)  # from the later push, not 5.1


def test_each_push_is_recovered_interrupted_or_failed_and_an_interruption_is_never_nan():
    from footplace.experiments import Outcome, recoveries

    log = simulate(load_scenario("case1").with_overrides(["walker.steps=30"]), "lip")
    pushes = [[5.1, 8.1, 12.1]]  # [s]: in steps 10, 16 and 24
    error = np.zeros(30)
    error[10:18] = 0.05  # push 1 never settles before push 2; push 2 is back at the end of step 18 (9.5 s)
    error[24:] = 0.05  # push 3 never settles: the run ends
    log = with_errors(log, error[:, None, None])
    outcomes = [(r.outcome, pytest.approx(r.duration)) for r in recoveries(log, pushes)]
    assert outcomes == [
        (Outcome.INTERRUPTED, 8.1 - 5.1),  # watched until push 2
        (Outcome.RECOVERED, 9.5 - 8.1),
        (Outcome.FAILED, 15.0 - 12.1),  # watched until the end of the run
    ]
    m = evaluate(log, events=pushes)
    assert (m.recovered_events[0], m.interrupted_events[0], m.failed_events[0]) == (1, 1, 1)
    assert np.isnan(m.recovery_time[0])  # a failed recovery: never recovered
    error[25:] = 0.0  # push 3 back at the end of step 25 (13 s)
    m = evaluate(with_errors(log, error[:, None, None]), events=pushes)
    assert (m.recovered_events[0], m.interrupted_events[0], m.failed_events[0]) == (2, 1, 0)
    assert m.recovery_time[0] == pytest.approx(9.5 - 8.1)  # the interrupted push is left out, not NaN
    down = log.status.copy()
    down[27:] = 1  # fell in step 27, after push 3
    fell = recoveries(dataclasses.replace(with_errors(log, error[:, None, None]), status=down), pushes)
    assert [r.outcome for r in fell] == [Outcome.INTERRUPTED, Outcome.RECOVERED, Outcome.FELL]


def test_recoveries_default_to_the_pushes_the_log_records():
    from footplace.experiments import build_batch, recoveries, run_batch

    scenario = load_scenario("case1").with_overrides(
        ["walker.steps=30", "disturbance.push_count=2", "disturbance.push_velocity=0.3"]
    )
    batch = build_batch([scenario], "lip")
    log = run_batch(batch)
    np.testing.assert_array_equal(log.push_times, batch.push_times)
    assert [r.time for r in recoveries(log)] == list(batch.push_times[0])
    assert evaluate(log).recovered_events[0] == 2  # the deadbeat LIP recovers from both


# -- metrics: step width -------------------------------------------------------------------------------


def turning_gait(log, width, drift, turn_rate=0.15, stride=0.3):
    """``log`` with its feet replaced by a turning gait of step width ``width`` [m].

    Step n's frame is rotated by ψ_n = turn_rate·n; in it the next foot lands ``stride``
    ahead and s_n·width + drift·T to the side, where s_n alternates and drift [m/s] is the
    mean lateral target (the sway target alternates around it).
    """
    steps, n, _ = log.target_velocity.shape
    heading = turn_rate * np.arange(steps)  # (steps,)
    side = np.where(np.arange(steps) % 2 == 0, 1, -1)[:, None] * np.ones((1, n), dtype=np.int8)
    feet = np.zeros((steps, n, 2))
    for k in range(steps - 1):
        c, s = np.cos(heading[k]), np.sin(heading[k])
        local = np.stack([np.full(n, stride), -side[k] * width + drift * STEP_TIME], axis=-1)  # (n, 2)
        feet[k + 1] = feet[k] + local @ np.array([[c, s], [-s, c]])  # R(ψ_k) · local
    target = log.target_velocity.copy()
    target[..., 1] = drift + 0.1 * side  # alternating sway around the mean lateral velocity
    return dataclasses.replace(
        log, stance_foot=feet, stance_side=side.astype(np.int8), heading=heading, target_velocity=target
    )


def test_step_width_is_recovered_exactly_from_a_turning_drifting_gait():
    base = simulate([load_scenario("3d/case1").with_overrides(["walker.steps=24"])] * 3, "lip")
    log = turning_gait(base, width=0.2, drift=0.08)
    np.testing.assert_allclose(step_widths(log), 0.2, rtol=0, atol=1e-12)


def test_step_width_error_is_per_walker_over_the_last_steps_only():
    base = simulate([load_scenario("3d/case1").with_overrides(["walker.steps=24"])] * 3, "lip")
    log = turning_gait(base, width=0.2, drift=-0.05)
    log = with_errors(log, 0.0)
    feet = log.stance_foot.copy()
    feet[11] += np.array([0.0, 0.3])  # one foot astray: widths 10 and 11 are off, before the last 10
    commanded = np.array([0.2, 0.25, 0.1])
    m = evaluate(dataclasses.replace(log, stance_foot=feet), step_width=commanded)
    np.testing.assert_allclose(m.step_width_error, [0.0, 0.05, 0.1], rtol=0, atol=1e-12)
    # no commanded width (none given, none in the log): undefined, not a number against None
    assert np.isnan(evaluate(dataclasses.replace(log, step_width=None)).step_width_error).all()


# -- metrics: the table export ---------------------------------------------------------------------------


def test_to_pandas_has_one_row_per_walker_and_the_row_values():
    pytest.importorskip("pandas")
    log = simulate([load_scenario("3d/case1").with_overrides(["walker.steps=20"])] * 2, "lip")
    m = evaluate(with_errors(log, np.array([0.003, 0.004])))
    frame = m.to_pandas()
    assert list(frame.columns) == ["walker", *(f.name for f in dataclasses.fields(m))]
    assert frame["walker"].tolist() == [0, 1]
    for i in range(2):
        for name, value in m.row(i).items():
            got = frame[name].iloc[i]
            assert (value is None and np.isnan(got)) or got == value, name


# -- the online policy: options and gains -----------------------------------------------------------------


def test_online_options_from_numpy_values_are_plain_hashable_and_serialisable():
    options = OnlineOptions(
        k_vel=np.int64(3),
        gain_vel=np.array(0.2),
        reg_vel=np.array([0.1, 0.2, 0.003]),
        k_fp=np.float64(5.0),
        gain_fp=np.float32(0.5),
        reg_fp=[0.3, 0.1, 0.002],
    )
    plain = OnlineOptions(
        k_vel=3, gain_vel=0.2, reg_vel=(0.1, 0.2, 0.003), k_fp=5, gain_fp=0.5, reg_fp=(0.3, 0.1, 0.002)
    )
    assert options == plain and hash(options) == hash(plain)
    values = dataclasses.asdict(options)
    assert json.loads(json.dumps(values)) == {
        **values,
        "reg_vel": [0.1, 0.2, 0.003],
        "reg_fp": [0.3, 0.1, 0.002],
    }
    assert type(values["k_vel"]) is int and type(values["k_fp"]) is int
    assert type(values["gain_vel"]) is float and type(values["gain_fp"]) is float


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"k_vel": 0}, "policy.k_vel"),
        ({"gain_vel": 0.0}, "policy.gain_vel"),
        ({"reg_vel": (0.1, -1.0, 0.0)}, "policy.reg_vel"),
        ({"k_fp": 2.5}, "policy.k_fp"),
        ({"gain_fp": -1.0}, "policy.gain_fp"),
        ({"reg_fp": (0.1, 0.1, np.nan)}, "policy.reg_fp"),
        ({"side_offset": "yes"}, "policy.side_offset"),
    ],
)
def test_online_option_errors_name_the_scenario_field_and_value(kwargs, field):
    with pytest.raises(ConfigError) as info:
        OnlineOptions(**kwargs)
    assert info.value.field == field  # the dotted key a scenario file sets
    assert str(info.value).startswith(f"{field}=")
    if field == "policy.side_offset":
        assert info.value.value == "yes" and "true or false" in info.value.reason


def test_a_large_row_gain_makes_both_stages_fit_their_windows_exactly():
    """G_P ≫ Q: eq. (16) tends to the exact fit of the window (the rows outweigh the prior)."""
    rng = np.random.default_rng(7)
    t_c = time_constant(1.2)
    beta_true = np.array([0.9, -0.35, 0.02])  # the placement map the records follow, not β0
    records = []
    for _ in range(8):
        x0 = rng.uniform(-0.25, -0.05, 2)
        v0 = rng.uniform(0.2, 0.8, 2)
        vf = end_velocity(x0, v0, STEP_TIME, t_c) + 0.8 * x0  # α1 off by 0.8, which Q1 resists
        placement = beta_true[0] * v0 + beta_true[1] * vf + beta_true[2]
        records.append(StepRecord(x0, v0, vf, placement))
    stiff, paper = OnlineEstimationPolicy(n=2, gain_vel=1e6, gain_fp=1e6), OnlineEstimationPolicy(n=2)
    for record in records:
        stiff.observe(record)
        paper.observe(record)
    alpha = stiff.alpha[:, 0]  # (n, 3), the sagittal axis
    for r in records[-2:]:  # the α window (2 rows, 3 unknowns): interpolated
        predicted = alpha[:, 0] * r.com_rel_stance + alpha[:, 1] * r.velocity_initial + alpha[:, 2]
        np.testing.assert_allclose(predicted, r.velocity_final, rtol=0, atol=1e-6)
    np.testing.assert_allclose(
        stiff.beta[:, 0], np.tile(beta_true, (2, 1)), rtol=0, atol=1e-5
    )  # bias ~ Q/G_P
    # the paper's G_P = 0.1 keeps both stages visibly nearer their priors
    r = records[-1]
    paper_alpha = paper.alpha[:, 0]
    predicted = (
        paper_alpha[:, 0] * r.com_rel_stance + paper_alpha[:, 1] * r.velocity_initial + paper_alpha[:, 2]
    )
    assert np.all(np.abs(predicted - r.velocity_final) > 1e-4)
    assert np.all(np.max(np.abs(paper.beta[:, 0] - beta_true), axis=-1) > 1e-3)


# -- estimation: windows and the solver's contracts ------------------------------------------------------


def test_an_integer_prior_does_not_truncate_the_estimates(rng):
    a = WindowedTikhonov([0, 0, 0], step_weights(3), [0.1, 0.1, 0.001])  # a list of ints
    b = WindowedTikhonov(np.zeros(3), step_weights(3), [0.1, 0.1, 0.001])
    for _ in range(4):
        row, target = rng.normal(size=3), rng.normal()
        a.update_inplace(row, target)
        b.update_inplace(row, target)
    assert np.any(np.abs(b.theta) % 1 > 0)  # a fractional estimate, which an int array would lose
    np.testing.assert_array_equal(a.theta, b.theta)


def test_a_masked_update_still_waits_for_min_rows(rng):
    prior = np.zeros((2, 3))
    est = WindowedTikhonov(prior, step_weights(4), [0.1, 0.1, 0.001], min_rows=[1, 3])
    for step in range(1, 5):
        est.update_inplace(rng.normal(size=(2, 3)), rng.normal(size=2), mask=np.array([True, True]))
        assert not np.allclose(est.theta[0], prior[0])  # element 0 estimates from its first row
        if step < 3:
            np.testing.assert_array_equal(est.theta[1], prior[1])  # element 1 waits for 3 rows
    assert est.ready.all() and not np.allclose(est.theta[1], prior[1])


@pytest.mark.parametrize(
    ("kwargs", "field", "value", "reason"),
    [
        ({"reg": [0.1, 0.1]}, "reg", [0.1, 0.1], "needs 3 entries"),
        ({"min_rows": 5}, "min_rows", 5, "must lie in 1..2"),
        ({"min_rows": [1, 0]}, "min_rows", [1, 0], "must lie in 1..2"),
    ],
)
def test_windowed_tikhonov_errors_give_the_value_and_the_rule(kwargs, field, value, reason):
    args = {"prior": np.zeros((2, 3)), "row_weights": [0.1, 0.2], "reg": [0.1, 0.1, 0.001]} | kwargs
    with pytest.raises(ConfigError) as info:
        WindowedTikhonov(**args)
    assert info.value.field == field and info.value.value == value
    assert info.value.reason.startswith(reason)


def test_an_unrepresentable_minimiser_falls_back_to_that_windows_prior_only():
    """Documented: where the exact minimiser is not representable the result is the prior."""
    features = np.array([[[1e-150, 0.0]], [[1.0, 1.0]], [[0.5, 2.0]]])  # (3, k=1, n=2)
    targets = np.array([[1e300], [1.0], [2.0]])  # window 0: θ1 = 1e450, beyond float64
    prior = np.array([[0.25, -0.5], [0.0, 0.0], [1.0, 1.0]])
    weights, reg = np.ones(1), np.array([0.0, 1.0])
    with np.errstate(all="ignore"):
        theta = tikhonov_solve(features, targets, prior, weights, reg)
    assert theta.shape == (3, 2)
    np.testing.assert_array_equal(theta[0], prior[0])
    for i in (1, 2):  # the other windows keep their own solutions
        np.testing.assert_allclose(theta[i], tikhonov_solve(features[i], targets[i], prior[i], weights, reg))
        assert not np.array_equal(theta[i], prior[i])


def test_a_large_batch_equals_its_single_solves_with_extreme_row_magnitudes(rng):
    batch, k, n = 300, 6, 3  # 5400 entries: past the solver's small-batch path
    magnitude = 10.0 ** (40.0 * np.arange(k))  # rows from 1 to 1e200 ...
    order = np.array([rng.permutation(k) for _ in range(batch)])  # ... in a random row order
    features = rng.uniform(0.5, 2.0, (batch, k, n)) * magnitude[order][..., None]
    targets = rng.normal(size=(batch, k)) * 1e200
    prior, weights, reg = np.zeros(n), step_weights(k), np.array([0.1, 0.1, 0.001])
    with np.errstate(over="ignore"):  # Q S⁻²: (1e200)² overflows to inf, and Q / inf = 0 is right
        theta = tikhonov_solve(features, targets, prior, weights, reg)
        singles = [tikhonov_solve(features[i], targets[i], prior, weights, reg) for i in range(0, batch, 7)]
    assert np.isfinite(theta).all()
    np.testing.assert_allclose(theta[::7], singles, rtol=1e-12, atol=0)
