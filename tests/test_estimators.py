"""The robot's state estimators (issue 8): the same for every controller, a property of the robot."""

from __future__ import annotations

import numpy as np
import pytest

from footplace.control import LipPolicy
from footplace.errors import ConfigError, UnknownNameError
from footplace.experiments import evaluate, load_scenario, simulate
from footplace.models import propagate, time_constant
from footplace.sensing import SensorChain
from footplace.sensing.estimators import LagCompensation, LipKalman, _steady_gain, effective_lag
from footplace.sim import LipWalker, run_episode


def case2(estimator, *sets):
    return load_scenario("case2").with_overrides([f'robot.state_estimator="{estimator}"', *sets])


def sse(scenario, method="lip", seeds=1):
    m = evaluate(simulate([scenario] * seeds, method, seeds=list(range(seeds))))
    return np.median(m.sse_true), np.median(m.sse_measured)


def test_effective_lag_is_the_sampled_filters_ramp_lag():
    """Run the chain's own LowPass on a ramp and measure how late it comes out."""
    from footplace.sensing import LowPass

    tau, ts, slope = 0.0062, 0.001, 0.7
    stage = LowPass(tau, ts)
    stage.reset(np.zeros((1, 1)))
    for k in range(1, 400):
        out = stage.process(np.array([[slope * k * ts]]))
    measured_lag = (slope * 399 * ts - out[0, 0]) / slope
    assert effective_lag(tau, ts) == pytest.approx(measured_lag, rel=1e-9)
    assert effective_lag(0.0, ts) == 0.0
    assert effective_lag(tau, ts) == pytest.approx(tau - ts / 2 + ts**2 / (12 * tau), rel=1e-4)


def test_lag_compensation_removes_the_lip_policys_filter_error():
    """Case 2's LIP error is the filter's lag (8.2e-2 m/s measured); compensated, it goes."""
    lowpass_true, _ = sse(case2("lowpass"))
    compensated_true, _ = sse(case2("lag_compensated"))
    assert lowpass_true > 0.08
    assert compensated_true < 2e-4  # measured 1.0e-4


def test_lag_compensation_is_exact_on_a_ramp_of_the_filtered_signals():
    """x̂ = y_x + τ_eff y_v recovers a position ramp that the sampled filter delays by τ_eff."""
    tau, ts = 0.0062, 0.001
    stage = LagCompensation(tau, ts, t_c=1e9)  # ω² ≈ 0: no acceleration term
    lag = effective_lag(tau, ts)
    v = 0.5
    signal = np.array([[0.0], [v]])
    stage.reset(signal)
    stage.touchdown(np.zeros((1, 1)))
    out = stage.process(np.array([[1.0 - v * lag], [v]]))  # a filtered ramp: the true position is 1.0
    assert out[0, 0] == pytest.approx(1.0, abs=1e-12)


def test_kalman_gain_is_a_fixed_point_of_the_riccati_recursion():
    args = (1 - np.exp(-1 / 6.2), float(time_constant(1.2)), 1e-3, 4e-3, 0.001, 0.1, 1e-9)
    k = _steady_gain(*args, 4000)
    again = _steady_gain(*args, 8000)
    # measured: 3.4e-16 apart (1.5 ulp of the unit entries); 2000 iterations would still be 7.8e-9
    np.testing.assert_allclose(k, again, rtol=0, atol=3e-15)
    assert k.shape == (4, 2)


def test_kalman_on_the_exact_lip_tracks_the_true_state():
    """No noise, exact model: after its transient the estimate is the truth, the filter's lag undone."""
    walker = LipWalker(n=1, initial_velocity=0.4)
    sensor = SensorChain.from_parameters(
        1,
        0.001,
        seeds=[0],
        lowpass_time_constant=0.0062,
        estimator="kalman",
        model_time_constant=time_constant(1.2),
    )
    log = run_episode(walker, LipPolicy(n=1), sensor, 20, 0.5, trace=True)
    tail = slice(-2000, None)
    err = np.abs(log.trace.measured_velocity[tail] - log.trace.velocity[tail]).max()
    assert err < 1e-6  # the plain low-pass lags by ≈ τ ẍ ≈ 5e-3 m/s here


def test_kalman_beats_the_lowpass_at_realistic_noise_for_every_controller_family():
    for method in ("lip", "online", "lip_integral"):
        plain, _ = sse(case2("lowpass", "sensor.snr_db=40.0"), method, seeds=6)
        kalman, _ = sse(case2("kalman", "sensor.snr_db=40.0"), method, seeds=6)
        assert kalman < 0.8 * plain, method


def test_every_controller_gets_the_same_estimator_and_knowledge():
    """The estimator is the robot's: the chain and what the policy is told do not depend on the policy."""
    from footplace.control import POLICIES
    from footplace.experiments import build_batch

    scenario = case2("kalman", "walker.steps=20")
    batches = {m: build_batch([scenario], m) for m in POLICIES}
    reference = batches["lip"]
    for method, batch in batches.items():
        assert [type(s) for s in batch.sensor.stages] == [type(s) for s in reference.sensor.stages], method
        np.testing.assert_array_equal(batch.sensor.stages[-1].gain, reference.sensor.stages[-1].gain)
        for name in ("com_height", "step_time", "filter_time_constant", "filter_sample_time"):
            np.testing.assert_array_equal(
                getattr(batch.robot, name), getattr(reference.robot, name), err_msg=name
            )
    assert isinstance(reference.sensor.stages[-1], LipKalman)
    assert float(reference.robot.filter_time_constant[0]) == 0.0  # the Kalman filter leaves no lag


def test_estimator_is_checked():
    with pytest.raises(UnknownNameError):
        load_scenario("case2").with_overrides(['robot.state_estimator="oracle"'])
    with pytest.raises(ConfigError) as info:
        load_scenario("case2").with_overrides(["robot.kalman_acceleration_std=-1.0"])
    assert info.value.field == "robot.kalman_acceleration_std"
    with pytest.raises(ConfigError) as info:
        SensorChain.from_parameters(1, 0.001, seeds=[0], estimator="kalman")
    assert info.value.field == "model_time_constant"


def test_kalman_predicts_with_the_lip_between_samples():
    """The filter's prediction step is eq. (1)-(2) about the stance foot (here the world origin)."""
    t_c = float(time_constant(1.2))
    stage = LipKalman(0.0, 0.001, t_c, np.zeros((2, 1)))
    stage.reset(np.array([[0.01], [0.3]]))
    stage.touchdown(np.zeros((1, 1)))
    x, v = propagate(0.01, 0.3, 0.001, t_c)
    out = stage.process(np.array([[x], [v]]))  # a measurement that agrees with the prediction
    np.testing.assert_allclose(out[:, 0], [x, v], rtol=0, atol=1e-12)


def test_noise_study_table_ranks_within_each_estimator(tmp_path):
    from footplace.experiments.noise_study import run_noise_study

    study = run_noise_study(
        seeds=3,
        snrs=(40.0,),
        estimators=("lowpass", "kalman"),
        replan=(0.0,),
        methods=("lip", "capture_point"),
        parts=("levels",),
    )
    by = {(r["estimator"], r["method"]): r for r in study.rows}
    assert len(study.rows) == 4
    assert (
        by[("kalman", "lip")]["true_median"] < 0.1 * by[("lowpass", "lip")]["true_median"]
    )  # the lag is gone
    text = study.to_markdown()
    assert "### 40 dB, once per step" in text and "| `lip` |" in text and "(1)" in text and "(2)" in text
    files = study.write(tmp_path)
    assert sorted(f.name for f in files) == ["noise.csv", "noise.json", "noise.md"]


# -- the bias-estimating Kalman filter and the walker's process noise (issue 14) ------------------


def test_kalman_bias_learns_a_com_bias_the_plain_kalman_cannot_see():
    """Case 4's −1 cm bias at 40 dB, re-planned: with the bias in its state the error is the no-bias one."""
    sets = ("sensor.snr_db=40.0", "walker.replan_period=0.05", "walker.replan_lead=0.05", "walker.steps=30")
    plain_biased, _ = sse(case2("kalman", *sets, "sensor.com_position_bias=-0.01"), "lip", seeds=2)
    clean, _ = sse(case2("kalman_bias", *sets), "lip", seeds=2)
    biased, _ = sse(case2("kalman_bias", *sets, "sensor.com_position_bias=-0.01"), "lip", seeds=2)
    assert plain_biased > 0.05  # measured 7.4e-2: the bias becomes a velocity error
    assert biased < 1.05 * clean  # measured: 9.01e-4 both, to 3 digits
    assert biased < 1.5e-3


def test_kalman_bias_estimate_converges_to_the_reading_offset():
    """Exact LIP, noisy sensors: b̂ → the bias within the first steps, from the time-varying start."""
    scenario = case2("kalman_bias", "sensor.snr_db=60.0", "sensor.com_position_bias=-0.01", "walker.steps=20")
    from footplace.experiments import build_batch, run_batch

    batch = build_batch([scenario], "lip")
    run_batch(batch)
    estimate = batch.sensor.stages[-1].bias_estimate
    assert estimate[0, 0] == pytest.approx(-0.01, abs=5e-4)  # measured −0.00995


def test_a_steady_state_bias_filter_would_take_far_longer(monkeypatch):
    """The docstring's claim: started at P_∞ (no prior on the bias) the filter has not learned it in 10 s."""
    from footplace.experiments import build_batch, run_batch

    monkeypatch.setattr(LipKalman, "BIAS_PRIOR_STD", 0.0)
    scenario = case2("kalman_bias", "sensor.snr_db=60.0", "sensor.com_position_bias=-0.01", "walker.steps=20")
    batch = build_batch([scenario], "lip")
    run_batch(batch)
    assert abs(batch.sensor.stages[-1].bias_estimate[0, 0]) < 0.005  # measured −0.0029 after 10 s


def test_kalman_steady_state_solves_the_riccati_equation_with_and_without_the_bias():
    from footplace.sensing.estimators import _KalmanModel, _steady_state

    for bias_std in (None, 1e-4, 1e-2):
        model = _KalmanModel(
            1 - np.exp(-1 / 6.2), float(time_constant(1.2)), 7.5e-4, 4.3e-3, 0.001, 0.1, 1e-9, bias_std
        )
        gain, posterior = _steady_state(model, 4000)
        f, h, q, r = model.f, model.h, model.q, model.r
        pred = f @ posterior @ f.T + q
        again = pred - pred @ h.T @ np.linalg.solve(h @ pred @ h.T + r, h @ pred)
        np.testing.assert_allclose(again, posterior, rtol=0, atol=1e-12 * np.abs(posterior).max())
        np.testing.assert_allclose(
            gain, pred @ h.T @ np.linalg.inv(h @ pred @ h.T + r), rtol=1e-9, atol=1e-15
        )


def test_newton_agrees_with_the_plain_recursion_where_both_settle():
    """Without a bias the plain Riccati recursion settles in a few thousand samples: Newton lands on it."""
    from footplace.sensing.estimators import _KalmanModel, _newton

    model = _KalmanModel(1 - np.exp(-1 / 6.2), float(time_constant(1.2)), 7.5e-4, 4.3e-3, 0.001, 0.1, 1e-9)
    f, h, q, r = model.f, model.h, model.q, model.r
    p, gains = q.copy(), []
    for _ in range(8000):  # the recursion, written out here
        pred = f @ p @ f.T + q
        gains.append(pred @ h.T @ np.linalg.inv(h @ pred @ h.T + r))
        p = (np.eye(4) - gains[-1] @ h) @ pred
    for start in (gains[300], 0.5 * gains[-1]):  # unsettled, and a poorer but stabilizing gain
        newton, _ = _newton(f, h, q, r, start)
        np.testing.assert_allclose(newton, gains[-1], rtol=1e-9, atol=1e-13)


def test_walker_process_noise_is_a_white_acceleration_of_the_stated_size():
    """σ_w = 0.5 m/s² for 100 ticks: the velocity spread is σ_w dt √100 (the LIP's coupling adds a little)."""
    n, sigma = 4000, 0.5
    quiet, noisy = LipWalker(n=n, initial_velocity=0.3), LipWalker(n=n, initial_velocity=0.3)
    noisy.set_process_noise(sigma, seeds=range(n))
    for walker in (quiet, noisy):
        sensor = SensorChain([], 0.001)
        walker.reset(sensor)
        walker.advance(100, np.zeros((n, 1)), sensor)
    spread = np.std(noisy.state().velocity - quiet.state().velocity)
    assert spread == pytest.approx(sigma * 0.001 * 10, rel=0.05)  # measured 3.0 % above


def test_walker_process_noise_is_per_walker_and_repeats():
    scenario = case2("kalman", "walker.acceleration_std=0.2", "walker.steps=20")
    alone = simulate([scenario], "lip", seeds=[7])
    pair = simulate([scenario, scenario], "lip", seeds=[3, 7])
    np.testing.assert_array_equal(alone.velocity_final[:, 0], pair.velocity_final[:, 1])
    assert not np.allclose(pair.velocity_final[:, 0], pair.velocity_final[:, 1])
    np.testing.assert_array_equal(simulate([scenario], "lip", seeds=[7]).velocity_final, alone.velocity_final)
    quiet = simulate([case2("kalman", "walker.steps=20")], "lip", seeds=[7])
    assert np.abs(quiet.velocity_final - alone.velocity_final).max() > 1e-3


def test_process_noise_and_bias_filter_settings_are_checked():
    with pytest.raises(ConfigError) as info:
        load_scenario("case2").with_overrides(["walker.acceleration_std=-0.1"])
    assert info.value.field == "walker.acceleration_std"
    with pytest.raises(ConfigError) as info:
        load_scenario("mujoco/3d_nominal_v03").with_overrides(["walker.acceleration_std=0.1"])
    assert info.value.field == "walker.acceleration_std"
    with pytest.raises(ConfigError) as info:
        load_scenario("case2").with_overrides(["robot.kalman_bias_std=0.0"])
    assert info.value.field == "robot.kalman_bias_std"
