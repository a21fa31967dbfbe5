"""The robot's own state estimators: the last stage of the sensor chain.

What a robot's estimator does is a property of the robot, chosen per
scenario (``[robot] state_estimator``) and the same for every controller:

* ``"lowpass"``: the first-order filter alone (the paper's "filtering delay";
  the chain of the first releases).
* ``"lag_compensated"``: the robot undoes its own filter's lag with its LIP
  model (:class:`LagCompensation`).
* ``"kalman"``: a steady-state Kalman filter on the LIP dynamics that models
  the robot's own filter (:class:`LipKalman`).

Both estimators here know only design values of the robot: its filter's τ
and sample period, its model COM height (T_c), the noise of its sensors, and
the stance foot (its leg kinematics, told at every touchdown through
:meth:`~footplace.sensing.SensorChain.touchdown`). Neither knows a COM
reading bias or a transport delay: those stay in what they report.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import non_negative, non_negative_number, positive, positive_number
from footplace.errors import ConfigError
from footplace.models import lowpass_gain
from footplace.sensing.stages import Stage

__all__ = ["ESTIMATORS", "LagCompensation", "LipKalman", "effective_lag"]

ESTIMATORS = ("lowpass", "lag_compensated", "kalman")
"""Values of ``[robot] state_estimator``."""


def effective_lag(time_constant: ArrayLike, sample_time: ArrayLike) -> NDArray[np.float64]:
    """Lag of the sampled low-pass behind a ramp, τ_eff = T_s / (e^{T_s/τ} − 1) ≈ τ − T_s/2 [s].

    A ramp of slope r comes out r τ_eff late (:class:`~footplace.sensing.LowPass`); 0 for τ = 0.
    """
    tau = np.asarray(time_constant, dtype=float)
    safe = np.where(tau > 0, tau, 1.0)
    return np.where(tau > 0, sample_time / np.expm1(sample_time / safe), 0.0)


class _StanceAware(Stage):
    """A stage that needs the stance foot p* (world) of every walker and axis, ``(d, n)``."""

    def __init__(self, axes: int) -> None:
        self.axes = int(axes)
        self._stance: NDArray[np.float64] | None = None

    def touchdown(self, stance_foot: ArrayLike) -> None:
        """The new stance foot, ``(n, d)`` world [m] (called at every support exchange)."""
        self._stance = np.array(np.asarray(stance_foot, dtype=float).T)  # (d, n)

    def _stance_or_zero(self, n):
        if self._stance is None:
            self._stance = np.zeros((self.axes, n))
        return self._stance


class LagCompensation(_StanceAware):
    """Undo a known first-order filter's lag with the LIP model.

    A linear filter commutes with differentiation, so the filtered position's
    rate is the filtered velocity, and the filtered velocity's rate is the
    filtered acceleration, which for the LIP is ω² (x − p*) (ω = 1/T_c):

        x̂ = y_x + τ_eff y_v,
        v̂ = y_v + τ_eff ω² (y_x − y_p),

    with y the filter's outputs, y_p the stance foot p* passed through the
    same filter (it jumps at touchdown), and τ_eff = :func:`effective_lag`.
    Exact (to the sampled filter's ramp lag) on the LIP when T_c is the true
    one; a model-height error leaves a residual ∝ τ Δω². Noise passes with a
    gain of about 1 + τ/T_c on position, small for τ ≪ T_c.

    Args:
        time_constant: the robot's filter τ [s], scalar or ``(n,)``.
        sample_time: its sample period T_s [s].
        t_c: the robot's model T_c [s], scalar or ``(n,)``.
        axes: d.
    """

    def __init__(self, time_constant: ArrayLike, sample_time: float, t_c: ArrayLike, axes: int = 1) -> None:
        super().__init__(axes)
        tau = non_negative("robot.filter_time_constant", time_constant)
        ts = positive_number("sensor.sample_time", sample_time)
        self.lag = effective_lag(tau, ts)  # (n,) or ()
        self.gain = lowpass_gain(tau, ts)
        self.omega2 = 1.0 / np.asarray(positive("model.time_constant", t_c), dtype=float) ** 2
        self._filtered_stance: NDArray[np.float64] | None = None

    def reset(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        n = signal.shape[-1]
        self._out = np.array(signal, dtype=float)
        self._filtered_stance = None
        self._stance_or_zero(n)
        return self._out.copy()

    def touchdown(self, stance_foot: ArrayLike) -> None:
        super().touchdown(stance_foot)
        if self._filtered_stance is None:  # the first call (after reset): settled at the stance
            self._filtered_stance = self._stance.copy()

    def process(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        d = self.axes
        stance = self._stance_or_zero(signal.shape[-1])
        if self._filtered_stance is None:
            self._filtered_stance = stance.copy()
        self._filtered_stance += self.gain * (stance - self._filtered_stance)
        position, velocity = signal[:d], signal[d:]
        np.multiply(velocity, self.lag, out=self._out[:d])
        self._out[:d] += position
        np.subtract(position, self._filtered_stance, out=self._out[d:])
        self._out[d:] *= self.lag * self.omega2
        self._out[d:] += velocity
        return self._out


class LipKalman(_StanceAware):
    """A steady-state Kalman filter on the LIP, with the robot's own low-pass in its model.

    Per walker and axis the state is s = [x, ẋ, y_x, y_v]: the COM position
    (world) and velocity, and the two outputs of the robot's first-order
    filter, which is what the sensor chain reports. Over one sample T_s,

        [x, ẋ]_k = Φ(T_s) [x − p*, ẋ]_{k−1} + [p*, 0] + g e_k,
        y_k = (1 − a) y_{k−1} + a ([x, ẋ]_k + w_k),

    Φ the LIP transition of eqs. (1)-(2) with the robot's model T_c, p* the
    stance foot (a known input, told at every touchdown), e_k white
    acceleration noise (σ_a, the model's error and unmodelled forces) through
    g = [T_s²/2, T_s], w_k the sensors' white noise (σ of the position and
    velocity channels), a = 1 − e^{−T_s/τ}. The measurement is z_k = y_k (the
    filter's outputs, with a tiny σ_z for a well-posed filter). The gain K is
    the steady-state one, from iterating the Riccati recursion of the
    discrete Kalman filter (Kalman 1960; e.g. D. Simon, *Optimal State
    Estimation*, Wiley 2006, Sec. 7.3) to convergence; the dynamics are time
    invariant (the touchdown moves p*, an input, not the covariance), so the
    steady-state filter is the optimal one after its transient. The estimate
    [x̂, x̂̇] is reported.

    Args:
        time_constant: the robot's filter τ [s], scalar or ``(n,)`` (0: none).
        sample_time: T_s [s].
        t_c: the robot's model T_c [s], scalar or ``(n,)``.
        noise_std: σ of [position [m], velocity [m/s]] per walker, ``(2, n)``
            or ``(2, d, n)`` (from the scenario's SNR: the robot knows its sensors).
        acceleration_std: σ_a [m/s²], scalar.
        axes: d.
    """

    _ITERATIONS = 4000
    _MEASUREMENT_STD = 1e-9  # σ_z [m, m/s]: the filter's output is read exactly

    def __init__(
        self,
        time_constant: ArrayLike,
        sample_time: float,
        t_c: ArrayLike,
        noise_std: ArrayLike,
        acceleration_std: float = 0.1,
        axes: int = 1,
    ) -> None:
        super().__init__(axes)
        ts = positive_number("sensor.sample_time", sample_time)
        tau = np.atleast_1d(non_negative("robot.filter_time_constant", time_constant))
        t_c = np.atleast_1d(positive("model.time_constant", t_c))
        sigma_a = non_negative_number("robot.kalman_acceleration_std", acceleration_std)
        noise = non_negative("sensor.noise_std", noise_std)
        if noise.ndim == 2:
            noise = noise[:, None, :]
        n = max(tau.size, t_c.size, noise.shape[-1])
        try:
            noise = np.broadcast_to(noise, (2, self.axes, n))
            tau, t_c = np.broadcast_to(tau, (n,)), np.broadcast_to(t_c, (n,))
        except ValueError:
            raise ConfigError(
                "sensor.noise_std", noise.tolist(), f"must broadcast to (2, {self.axes}, {n})"
            ) from None
        self.sample_time = ts
        a = lowpass_gain(tau, ts)  # (n,)
        x = ts / t_c
        ch, sh = np.cosh(x), np.sinh(x)
        # per-walker transition coefficients (the same on every axis)
        self._phi = (ch, t_c * sh, sh / t_c)  # Φ11 = Φ22, Φ12, Φ21
        self._a = a
        gains = {}
        self.gain = np.empty((4, 2, self.axes, n))  # K[state, measurement]
        for i in range(n):
            for axis in range(self.axes):
                key = (float(a[i]), float(t_c[i]), float(noise[0, axis, i]), float(noise[1, axis, i]))
                if key not in gains:
                    gains[key] = _steady_gain(*key, ts, sigma_a, self._MEASUREMENT_STD, self._ITERATIONS)
                self.gain[:, :, axis, i] = gains[key]
        self._state: NDArray[np.float64] | None = None

    def reset(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        d, n = self.axes, signal.shape[-1]
        signal = np.asarray(signal, dtype=float)
        self._state = np.empty((4, d, n))
        self._state[0], self._state[1] = signal[:d], signal[d:]
        self._state[2], self._state[3] = signal[:d], signal[d:]
        self._stance_or_zero(n)
        self._out = np.array(signal)
        return self._out.copy()

    def process(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        d = self.axes
        stance = self._stance_or_zero(signal.shape[-1])
        x, v, yx, yv = self._state
        c, s12, s21 = self._phi
        a = self._a
        rel = x - stance
        x_pred = stance + c * rel + s12 * v
        v_pred = s21 * rel + c * v
        yx_pred = yx + a * (x_pred - yx)
        yv_pred = yv + a * (v_pred - yv)
        ex = signal[:d] - yx_pred  # innovation, (d, n)
        ev = signal[d:] - yv_pred
        k = self.gain
        x[...] = x_pred + k[0, 0] * ex + k[0, 1] * ev
        v[...] = v_pred + k[1, 0] * ex + k[1, 1] * ev
        yx[...] = yx_pred + k[2, 0] * ex + k[2, 1] * ev
        yv[...] = yv_pred + k[3, 0] * ex + k[3, 1] * ev
        self._out[:d] = x
        self._out[d:] = v
        return self._out


def _steady_gain(a, t_c, sigma_x, sigma_v, ts, sigma_a, sigma_z, iterations):
    """Steady-state Kalman gain K ``(4, 2)`` of :class:`LipKalman`'s model (one walker, one axis)."""
    x = ts / t_c
    ch, sh = np.cosh(x), np.sinh(x)
    phi = np.array([[ch, t_c * sh], [sh / t_c, ch]])
    f = np.zeros((4, 4))
    f[:2, :2] = phi
    f[2:, :2] = a * phi
    f[2:, 2:] = (1 - a) * np.eye(2)
    g = np.zeros((4, 3))  # noise [e (acceleration), w_x, w_v] into the state
    g[:2, 0] = [ts**2 / 2, ts]
    g[2:, 0] = a * g[:2, 0]
    g[2, 1] = g[3, 2] = a
    q = g @ np.diag([sigma_a**2, sigma_x**2, sigma_v**2]) @ g.T
    h = np.zeros((2, 4))
    h[0, 2] = h[1, 3] = 1.0
    r = np.eye(2) * sigma_z**2
    p = q.copy() + np.eye(4) * 1e-12
    gain = np.zeros((4, 2))
    for _ in range(iterations):
        pred = f @ p @ f.T + q  # P⁻
        innovation = h @ pred @ h.T + r
        gain = pred @ h.T @ np.linalg.inv(innovation)
        updated = (np.eye(4) - gain @ h) @ pred
        if np.allclose(updated, p, rtol=1e-12, atol=1e-30):
            break
        p = updated
    return gain
