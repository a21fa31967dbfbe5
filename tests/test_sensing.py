"""Tier 1-2 tests of the sensor chain (footplace.sensing)."""

from __future__ import annotations

import numpy as np
import pytest

from footplace.errors import ConfigError
from footplace.models import gait_rms, time_constant
from footplace.sensing import (
    POSITION,
    VELOCITY,
    Bias,
    LowPass,
    SensorChain,
    Stage,
    TransportDelay,
    WhiteNoise,
    noise_std_for_snr,
)


def run_stage(stage, inputs, initial=None):
    """Reset ``stage`` at ``initial`` (default: first input); feed it ``inputs`` (samples, channels, n)."""
    stage.reset(inputs[0] if initial is None else initial)
    return np.array([np.array(stage.process(u)) for u in inputs])


# -- LowPass -------------------------------------------------------------------------------------


@pytest.mark.parametrize(("tau", "ts"), [(0.02, 0.001), (0.05, 0.002), (0.003, 0.001)])
def test_lowpass_step_response_is_exact_at_samples(tau, ts):
    lp = LowPass(tau, ts)
    steady = lp.reset(np.zeros((1, 1)))
    np.testing.assert_array_equal(steady, np.zeros((1, 1)))
    samples = 200
    out = np.array([lp.process(np.ones((1, 1)))[0, 0] for _ in range(samples)])
    t = ts * np.arange(1, samples + 1)
    np.testing.assert_allclose(out, 1.0 - np.exp(-t / tau), rtol=1e-12, atol=1e-15)


def test_lowpass_ramp_lag_tends_to_time_constant():
    tau, slope = 0.02, 0.7
    for ts in (1e-3, 1e-4):
        lp = LowPass(tau, ts)
        lp.reset(np.zeros((1, 1)))
        k = int(round(30 * tau / ts))  # 30 time constants: transient gone
        for i in range(1, k + 1):
            y = lp.process(np.full((1, 1), slope * i * ts))[0, 0]
        lag = (slope * k * ts - y) / slope
        # exact steady lag of the sampled filter: ts / (exp(ts/τ) − 1) = τ − ts/2 + O(ts²)
        assert lag == pytest.approx(ts / np.expm1(ts / tau), rel=1e-9)
        assert abs(lag - tau) <= 0.51 * ts


def test_lowpass_per_walker_time_constants_and_passthrough():
    ts = 0.001
    taus = np.array([0.0, 0.01, 0.05])
    lp = LowPass(taus, ts)
    lp.reset(np.zeros((2, 3)))
    y = np.array(lp.process(np.ones((2, 3))))
    np.testing.assert_allclose(y[:, 0], 1.0)  # τ = 0 passes the signal through
    np.testing.assert_allclose(y[:, 1:], np.broadcast_to(1 - np.exp(-ts / taus[1:]), (2, 2)), rtol=1e-13)
    # reset settles at the signal: a constant input stays constant
    lp.reset(np.full((2, 3), 4.0))
    np.testing.assert_array_equal(lp.process(np.full((2, 3), 4.0)), np.full((2, 3), 4.0))


# -- TransportDelay ------------------------------------------------------------------------------


@pytest.mark.parametrize(("delay", "ts", "samples"), [(0.005, 0.001, 5), (0.0, 0.001, 0), (0.0074, 0.002, 4)])
def test_transport_delay_uniform(delay, ts, samples):
    stage = TransportDelay(delay, ts)
    np.testing.assert_array_equal(stage.samples, round(delay / ts))
    inputs = np.arange(1.0, 31.0)[:, None, None] * np.array([1.0, -2.0])[None, :, None]  # (30, 2, 1)
    initial = np.array([[0.5], [0.25]])
    out = run_stage(stage, inputs, initial)
    for k in range(30):
        expected = inputs[k - samples] if k >= samples else initial
        np.testing.assert_array_equal(out[k], expected)


def test_transport_delay_per_walker():
    ts = 0.001
    delays = np.array([0.0, 0.002, 0.0074, 0.0026])  # → 0, 2, 7, 3 samples
    stage = TransportDelay(delays, ts)
    np.testing.assert_array_equal(stage.samples, [0, 2, 7, 3])
    rng = np.random.default_rng(3)
    inputs = rng.normal(size=(25, 2, 4))
    initial = rng.normal(size=(2, 4))
    out = run_stage(stage, inputs, initial)
    for i, lag in enumerate([0, 2, 7, 3]):
        for k in range(25):
            expected = inputs[k - lag, :, i] if k >= lag else initial[:, i]
            np.testing.assert_array_equal(out[k, :, i], expected)


# -- Bias ----------------------------------------------------------------------------------------


def test_bias_adds_offset():
    offset = np.array([[-0.01, 0.02], [0.0, 0.0]])  # COM position offset per walker
    stage = Bias(offset)
    signal = np.array([[1.0, 2.0], [0.5, 0.6]])
    np.testing.assert_array_equal(stage.reset(signal), signal + offset)
    np.testing.assert_array_equal(stage.process(signal), signal + offset)
    np.testing.assert_array_equal(stage.process(2 * signal), 2 * signal + offset)


def test_identity_stage():
    signal = np.ones((2, 3))
    assert Stage().reset(signal) is signal
    assert Stage().process(signal) is signal


# -- WhiteNoise ----------------------------------------------------------------------------------


def noise_stream(std, seeds, samples, block=512, channels=2):
    stage = WhiteNoise(std, seeds, block=block)
    zero = np.zeros((channels, len(seeds)))
    stage.reset(zero)
    return np.array([np.array(stage.process(zero)) for _ in range(samples)])  # (samples, channels, n)


def test_white_noise_is_reproducible_per_walker():
    std = np.array([[0.01], [0.2]])
    batch = noise_stream(std, [11, 22, 33], 700, block=512)
    alone = noise_stream(std, [22], 700, block=7)  # a different batch and block size
    np.testing.assert_array_equal(batch[:, :, 1], alone[:, :, 0])
    reordered = noise_stream(std, [33, 11], 700, block=100)
    np.testing.assert_array_equal(batch[:, :, 2], reordered[:, :, 0])
    np.testing.assert_array_equal(batch[:, :, 0], reordered[:, :, 1])
    # different seeds give different streams
    assert not np.allclose(batch[:, :, 0], batch[:, :, 1])


def test_white_noise_reset_restarts_the_stream():
    stage = WhiteNoise([[0.1], [0.1]], [5], block=16)
    zero = np.zeros((2, 1))
    stage.reset(zero)
    first = np.array([np.array(stage.process(zero)) for _ in range(40)])
    stage.reset(zero)
    again = np.array([np.array(stage.process(zero)) for _ in range(40)])
    np.testing.assert_array_equal(first, again)


def test_white_noise_statistics():
    std = np.array([[0.01, 0.03], [0.2, 0.5]])  # (channels, n)
    samples = 40_000
    out = noise_stream(std, [1, 2], samples)
    np.testing.assert_allclose(out.std(axis=0), std, rtol=0.03)
    assert np.all(np.abs(out.mean(axis=0)) < 4 * std / np.sqrt(samples))
    corr = np.corrcoef(out[:, 0, 0], out[:, 0, 1])[0, 1]
    assert abs(corr) < 0.03
    white = np.corrcoef(out[1:, 1, 0], out[:-1, 1, 0])[0, 1]  # no correlation between samples
    assert abs(white) < 0.03


def test_white_noise_adds_to_signal():
    signal = np.array([[1.0], [2.0]])
    stage = WhiteNoise([[0.1], [0.1]], [9])
    stage.reset(signal)
    noisy = np.array(stage.process(signal))
    pure = noise_stream([[0.1], [0.1]], [9], 1)[0]
    np.testing.assert_allclose(noisy, signal + pure, rtol=1e-15)


def test_zero_std_noise_is_exact():
    np.testing.assert_array_equal(noise_stream(0.0, [4, 5], 20), 0.0)


# -- SNR -----------------------------------------------------------------------------------------


def test_noise_std_for_snr():
    assert noise_std_for_snr(20.0, 3.0) == pytest.approx(0.3, rel=1e-14)
    assert noise_std_for_snr(110.0, 0.5) == pytest.approx(0.5 * 10 ** (-5.5), rel=1e-14)
    assert noise_std_for_snr(np.inf, 0.5) == 0.0
    np.testing.assert_allclose(noise_std_for_snr([0.0, 40.0], [[1.0], [2.0]]), [[1.0, 0.01], [2.0, 0.02]])
    rms = np.array(gait_rms(0.5, 0.5, time_constant(1.2)))
    sigma = noise_std_for_snr(110.0, rms)
    np.testing.assert_allclose(20 * np.log10(rms / sigma), 110.0, rtol=1e-12)
    with pytest.raises(ConfigError) as info:
        noise_std_for_snr(np.nan, 1.0)
    assert "snr" in info.value.field


# -- SensorChain ---------------------------------------------------------------------------------


def test_chain_from_parameters_order_and_omission():
    full = SensorChain.from_parameters(
        2,
        0.001,
        seeds=[1, 2],
        noise_std=(1e-6, 1e-5),
        lowpass_time_constant=0.01,
        transport_delay=0.003,
        com_position_bias=-0.01,
    )
    assert [type(s) for s in full.stages] == [WhiteNoise, LowPass, TransportDelay, Bias]
    exact = SensorChain.from_parameters(2, 0.001, seeds=[1, 2])
    assert exact.stages == []
    only_lp = SensorChain.from_parameters(2, 0.001, seeds=[1, 2], lowpass_time_constant=[0.0, 0.01])
    assert [type(s) for s in only_lp.stages] == [LowPass]
    # the bias acts on the position channel only
    bias = SensorChain.from_parameters(2, 0.001, seeds=[1, 2], com_position_bias=-0.01).stages[0]
    np.testing.assert_array_equal(bias.offset[POSITION], [-0.01, -0.01])
    np.testing.assert_array_equal(bias.offset[VELOCITY], [0.0, 0.0])


def test_chain_equals_stages_composed_in_order():
    n, dt = 3, 0.001
    params = dict(
        noise_std=(1e-3, 2e-2),
        lowpass_time_constant=[0.005, 0.01, 0.02],
        transport_delay=0.004,
        com_position_bias=0.01,
    )
    chain = SensorChain.from_parameters(n, dt, seeds=[7, 8, 9], **params)
    stages = [
        WhiteNoise(np.array([[1e-3], [2e-2]]), [7, 8, 9]),
        LowPass(params["lowpass_time_constant"], dt),
        TransportDelay(0.004, dt),
        Bias(np.array([[0.01] * n, [0.0] * n])),
    ]
    rng = np.random.default_rng(0)
    signals = np.cumsum(rng.normal(scale=0.01, size=(200, 2, n)), axis=0)
    chain.reset(signals[0])
    out = signals[0]
    for stage in stages:
        out = stage.reset(out)
    np.testing.assert_allclose(chain.output, out, rtol=1e-15)
    for signal in signals:
        got = np.array(chain.tick(signal))
        out = signal
        for stage in stages:
            out = stage.process(out)
        np.testing.assert_array_equal(got, out)


def test_chain_filters_noise_after_adding_it():
    # noise → low-pass: the output noise is the filtered one, σ_y² = a σ² / (2 − a)
    dt, tau, sigma = 0.001, 0.01, 0.1
    chain = SensorChain.from_parameters(1, dt, seeds=[3], noise_std=(sigma, sigma), lowpass_time_constant=tau)
    chain.reset(np.zeros((2, 1)))
    out = np.array([np.array(chain.tick(np.zeros((2, 1)))) for _ in range(60_000)])[1000:]
    a = 1 - np.exp(-dt / tau)
    np.testing.assert_allclose(out.std(axis=0), sigma * np.sqrt(a / (2 - a)), rtol=0.06)


def test_chain_holds_between_samples():
    dt, tau = 0.001, 0.01
    chain = SensorChain.from_parameters(
        1, dt, seeds=[0], lowpass_time_constant=tau, transport_delay=0.004, sample_time=2 * dt
    )
    assert chain.ticks_per_sample == 2
    delay = chain.stages[1]
    np.testing.assert_array_equal(delay.samples, [2])  # 4 ms at 2 ms sampling
    np.testing.assert_allclose(chain.stages[0].gain, 1 - np.exp(-2 * dt / tau), rtol=1e-14)  # gain uses T_s
    chain.reset(np.zeros((2, 1)))
    outputs = np.array([np.array(chain.tick(np.ones((2, 1))))[0, 0] for _ in range(20)])
    # sample j (tick 2j) enters the filter; the delay shows it two samples (four ticks) later
    expected = np.zeros(20)
    for tick in range(1, 21):
        sample = tick // 2 - 2  # the latest filter output visible at this tick
        expected[tick - 1] = 0.0 if sample < 1 else 1 - np.exp(-2 * dt * sample / tau)
    np.testing.assert_allclose(outputs, expected, rtol=1e-13, atol=1e-15)
    np.testing.assert_array_equal(outputs[2::2], outputs[1:-1:2])  # tick 2j+1 shows what tick 2j showed


def test_exact_chain_passes_signal():
    chain = SensorChain([], 0.001)
    chain.reset(np.zeros((2, 2)))
    signal = np.array([[1.0, 2.0], [3.0, 4.0]])
    np.testing.assert_array_equal(chain.tick(signal), signal)


@pytest.mark.parametrize("sample_time", [0.0015, 0.0005, 0.00251])
def test_chain_rejects_sample_time_not_multiple_of_dt(sample_time):
    with pytest.raises(ConfigError) as info:
        SensorChain([], 0.001, sample_time=sample_time)
    assert info.value.field == "sensor.sample_time"
    with pytest.raises(ConfigError):
        SensorChain.from_parameters(1, 0.001, seeds=[0], lowpass_time_constant=0.01, sample_time=sample_time)


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: SensorChain([], 0.0), "walker.dt"),
        (lambda: SensorChain([], 0.001, sample_time=-0.002), "sensor.sample_time"),
        (lambda: LowPass(-0.01, 0.001), "sensor.lowpass_time_constant"),
        (lambda: LowPass(0.01, 0.0), "sensor.sample_time"),
        (lambda: TransportDelay(-0.001, 0.001), "sensor.transport_delay"),
        (lambda: Bias([np.nan, 0.0]), "sensor.bias"),
        (lambda: WhiteNoise(-0.1, [0]), "sensor.noise_std"),
        (lambda: WhiteNoise(0.1, [0], block=0), "block"),
        (lambda: SensorChain.from_parameters(1, 0.001, seeds=[0], noise_std=(-1.0, 0.0)), "sensor.noise_std"),
        (
            lambda: SensorChain.from_parameters(1, 0.001, seeds=[0], com_position_bias=np.inf),
            "sensor.com_position_bias",
        ),
    ],
)
def test_stage_validation(build, field):
    with pytest.raises(ConfigError) as info:
        build()
    assert info.value.field == field


def test_noise_std_that_does_not_broadcast_is_a_config_error():
    stage = WhiteNoise(np.ones((3, 1)), [0, 1])
    with pytest.raises(ConfigError) as info:
        stage.process(np.zeros((2, 2)))
    assert info.value.field == "sensor.noise_std"


def test_case2_noise_numbers_quoted_in_the_scenario_and_readme():
    """Gait RMS 0.060 m / 0.430 m/s; 110 dB is σ = 1.9e-7 m and 1.4e-6 m/s."""
    from footplace.models import gait_rms, time_constant
    from footplace.sensing import noise_std_for_snr

    rms = np.array(gait_rms(0.5, 0.5, time_constant(1.2)))
    np.testing.assert_allclose(rms, [0.060, 0.430], atol=5e-4)
    np.testing.assert_allclose(noise_std_for_snr(110.0, rms), [1.9e-7, 1.36e-6], rtol=0.01)
