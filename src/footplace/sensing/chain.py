"""The sensor chain: stages run in order at the sensor sample rate.

Between samples the chain holds its last output (zero-order hold), so a
policy reading at touchdown sees the newest sample available then.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import finite, non_negative, positive_number, whole_ratio
from footplace.errors import ConfigError
from footplace.sensing.stages import Bias, LowPass, Stage, TransportDelay, WhiteNoise

__all__ = ["SensorChain", "noise_std_for_snr", "POSITION", "VELOCITY", "position_rows", "velocity_rows"]

POSITION, VELOCITY = 0, 1
"""Channel indices of the sagittal signal: COM position (world) [m], COM velocity [m/s].

On d axes the signal has 2d rows, the COM position per axis then the COM
velocity per axis: :func:`position_rows`, :func:`velocity_rows`; with d = 1
these are rows POSITION and VELOCITY."""


def position_rows(axes: int) -> slice:
    """Rows of the COM position [m] in a ``(2 d, n)`` signal."""
    return slice(0, axes)


def velocity_rows(axes: int) -> slice:
    """Rows of the COM velocity [m/s] in a ``(2 d, n)`` signal."""
    return slice(axes, 2 * axes)


def noise_std_for_snr(snr_db: ArrayLike, reference_rms: ArrayLike) -> NDArray[np.float64]:
    """Noise standard deviation giving ``snr_db`` against a signal's RMS.

    SNR = 20 log10(rms_signal / σ)  ⇒  σ = rms_signal · 10^(−SNR/20).
    ``snr_db = inf`` gives σ = 0 (no noise).

    Args:
        snr_db: signal-to-noise ratio [dB].
        reference_rms: RMS of the signal the noise is relative to [its unit].
    """
    snr = np.asarray(snr_db, dtype=float)
    if np.any(np.isnan(snr)):
        raise ConfigError("sensor.snr_db", snr.tolist(), "must be a number (inf for no noise)")
    return np.asarray(reference_rms, dtype=float) * 10.0 ** (-snr / 20.0)


class SensorChain:
    """Composable sensor stages run every ``sample_time`` of a ``dt`` simulation.

    Args:
        stages: the stages, applied in order.
        dt: simulation tick [s].
        sample_time: sensor sample period [s]; a whole multiple of ``dt``.
    """

    def __init__(self, stages: Iterable[Stage], dt: float, sample_time: float | None = None) -> None:
        self.stages = [s for s in stages if type(s) is not Stage]
        self.dt = positive_number("walker.dt", dt)
        sample_time = self.dt if sample_time is None else positive_number("sensor.sample_time", sample_time)
        self.ticks_per_sample = whole_ratio(sample_time, self.dt)
        if self.ticks_per_sample is None:
            raise ConfigError("sensor.sample_time", sample_time, f"must be a whole multiple of dt={self.dt}")
        self.sample_time = sample_time
        self.output: NDArray[np.float64] | None = None

    @classmethod
    def from_parameters(
        cls,
        n: int,
        dt: float,
        *,
        seeds: ArrayLike,
        axes: int = 1,
        noise_std: ArrayLike = (0.0, 0.0),
        lowpass_time_constant: ArrayLike = 0.0,
        transport_delay: ArrayLike = 0.0,
        com_position_bias: ArrayLike = 0.0,
        sample_time: float | None = None,
        estimator: str = "lowpass",
        model_time_constant: ArrayLike | None = None,
        acceleration_std: float = 0.1,
        estimator_time_constant: ArrayLike | None = None,
        bias_std: ArrayLike = 1e-4,
    ) -> SensorChain:
        """The chain noise → low-pass → transport delay → COM bias [→ estimator] on a ``(2 d, n)`` signal.

        Args:
            n: walkers.
            dt: simulation tick [s].
            seeds: per-walker noise seeds ``(n,)``.
            axes: d, horizontal axes of the signal.
            noise_std: σ of [position [m], velocity [m/s]]: ``(2,)``, ``(2, n)``
                (per walker) or ``(2, d, n)`` (per axis and walker).
            lowpass_time_constant: τ of :class:`LowPass` [s], scalar or ``(n,)``.
            transport_delay: pure delay [s], scalar or ``(n,)``.
            com_position_bias: constant offset of the COM position reading [m]:
                scalar, ``(n,)`` (d = 1), ``(d,)`` or ``(d, n)``.
            sample_time: sensor period [s] (default ``dt``).
            estimator: the robot's state estimator after the low-pass,
                ``"lowpass"`` (none), ``"lag_compensated"``, ``"kalman"`` or
                ``"kalman_bias"`` (:mod:`footplace.sensing.estimators`; they use
                the low-pass τ as the robot's design value and need
                ``model_time_constant``).
            model_time_constant: the robot's model T_c [s], scalar or ``(n,)``.
            acceleration_std: σ_a of the Kalman filter's process noise [m/s²].
            estimator_time_constant: the filter τ the estimator believes [s]
                (default: ``lowpass_time_constant``, the robot knows its filter).
            bias_std: σ_b of the ``"kalman_bias"`` filter's bias random walk
                [m/√s], scalar or ``(n,)``.
        """
        from footplace.sensing.estimators import ESTIMATORS, LagCompensation, LipKalman

        if estimator not in ESTIMATORS:
            raise ConfigError("robot.state_estimator", estimator, f"must be one of {', '.join(ESTIMATORS)}")
        if estimator != "lowpass" and model_time_constant is None:
            raise ConfigError("model_time_constant", None, f"is needed by the {estimator!r} estimator")
        ts = dt if sample_time is None else sample_time
        d = int(axes)
        noise_std = non_negative("sensor.noise_std", noise_std)
        try:  # scalar, (2,), (2, n) or (2, d, n): one σ per channel, per axis and walker optional
            if noise_std.ndim == 1:
                shaped = noise_std.reshape(2, 1, 1)
            elif noise_std.ndim == 2:
                shaped = noise_std.reshape(2, 1, -1)
            else:
                shaped = noise_std
            noise_std = np.broadcast_to(shaped, (2, d, n)).reshape(2 * d, n)
        except ValueError:
            raise ConfigError(
                "sensor.noise_std", noise_std.tolist(), f"must broadcast to (2, {n}) or (2, {d}, {n})"
            ) from None
        tau = non_negative("sensor.lowpass_time_constant", lowpass_time_constant)
        delay = non_negative("sensor.transport_delay", transport_delay)
        bias = finite("sensor.com_position_bias", com_position_bias)
        try:
            bias = np.broadcast_to(bias.reshape(d, -1) if bias.ndim == 1 and d > 1 else bias, (d, n))
        except ValueError:
            raise ConfigError(
                "sensor.com_position_bias", bias.tolist(), f"must broadcast to ({d}, {n})"
            ) from None
        stages: list[Stage] = []
        if np.any(noise_std > 0):
            stages.append(WhiteNoise(noise_std, seeds))
        if np.any(tau > 0):
            stages.append(LowPass(tau, ts))
        if np.any(delay > 0):
            stages.append(TransportDelay(delay, ts))
        if np.any(bias != 0):
            offset = np.zeros((2 * d, n))
            offset[position_rows(d)] = bias
            stages.append(Bias(offset))
        belief = tau if estimator_time_constant is None else estimator_time_constant
        if estimator == "lag_compensated":
            stages.append(LagCompensation(belief, ts, model_time_constant, axes=d))
        elif estimator in ("kalman", "kalman_bias"):
            noise = noise_std.reshape(2, d, n)
            bias = bias_std if estimator == "kalman_bias" else None
            stages.append(
                LipKalman(belief, ts, model_time_constant, noise, acceleration_std, axes=d, bias_std=bias)
            )
        return cls(stages, dt, ts)

    def touchdown(self, stance_foot: ArrayLike) -> None:
        """Tell every stage that the support changed: the new stance foot ``(n, d)`` world [m].

        Called by the episode loop after each touchdown and after reset; the
        robot's estimators use the stance foot (leg kinematics), the other
        stages ignore it.
        """
        for stage in self.stages:
            stage.touchdown(stance_foot)

    def reset(self, signal: ArrayLike) -> None:
        """Settle every stage at the true ``signal`` ``(channels, n)``."""
        out = np.array(signal, dtype=float)
        for stage in self.stages:
            out = stage.reset(out)
        self.output = np.array(out)
        self._held = self.output  # the held sample when no stage keeps one
        self._since_sample = 0

    def tick(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        """Advance one simulation tick with the true ``signal``; returns the held output."""
        self._since_sample += 1
        if self._since_sample >= self.ticks_per_sample:
            self._since_sample = 0
            out = signal
            for stage in self.stages:
                out = stage.process(out)
            if out is signal:  # no stage owns a copy: hold one, or the caller's next write shows through
                self._held[...] = signal
                out = self._held
            self.output = out
        return self.output
