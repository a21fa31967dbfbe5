"""The robot's own state estimators: the last stage of the sensor chain.

What a robot's estimator does is a property of the robot, chosen per
scenario (``[robot] state_estimator``) and the same for every controller:

* ``"lowpass"``: the first-order filter alone (the paper's "filtering delay";
  the chain of the first releases).
* ``"lag_compensated"``: the robot undoes its own filter's lag with its LIP
  model (:class:`LagCompensation`).
* ``"kalman"``: a steady-state Kalman filter on the LIP dynamics that models
  the robot's own filter (:class:`LipKalman`).
* ``"kalman_bias"``: the same filter with a COM position bias in its state
  (:class:`LipKalman` with ``bias_std``): a constant offset of the position
  reading is observable against the LIP dynamics, whose acceleration
  ω² (x − p*) is that of the true COM, not of the reading.

The estimators here know only design values of the robot: its filter's τ
and sample period, its model COM height (T_c), the noise of its sensors, and
the stance foot (its leg kinematics, told at every touchdown through
:meth:`~footplace.sensing.SensorChain.touchdown`). None knows the value of a
COM reading bias or a transport delay; ``kalman_bias`` estimates the first
(it knows only that the reading may have one), the delay stays in what they
all report.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import non_negative, non_negative_number, positive, positive_number
from footplace.errors import ConfigError
from footplace.models import lowpass_gain
from footplace.sensing.stages import Stage

__all__ = ["ESTIMATORS", "LagCompensation", "LipKalman", "effective_lag"]

ESTIMATORS = ("lowpass", "lag_compensated", "kalman", "kalman_bias")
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
    """A Kalman filter on the LIP, with the robot's own low-pass in its model.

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

    With ``bias_std`` (``"kalman_bias"``) the state gains b, an offset of the
    position reading (a COM bias: a wrong mass model, a misplaced IMU),
    modelled as a slow random walk, b_k = b_{k−1} + σ_b √T_s ξ_k, and read
    with the filter's output, z_x = y_x + b. It is observable: x drives the
    velocity through the LIP's ω² (x − p*), so a reading x + b predicts a
    velocity rate off by ω² b. The reported position is the bias-free x̂.
    This filter is the time-varying one: it starts from the reading (x̂ and
    ŷ_x at the biased reading, b̂ = 0), so its initial error lies along
    u = [1, 0, 1, 0, −1] b, and it starts with the covariance
    P_0 = P_∞ + σ_0² u uᵀ (P_∞ the steady state, σ_0 = :attr:`BIAS_PRIOR_STD`,
    the largest COM bias the robot expects) and runs the Riccati recursion
    every sample; its gain approaches the steady state's as b is learned (a
    steady-state gain from the start would take minutes to learn a
    centimetre). The covariance does not depend on the data, so it is
    computed once per distinct set of parameters, not per walker.

    Args:
        time_constant: the robot's filter τ [s], scalar or ``(n,)`` (0: none).
        sample_time: T_s [s].
        t_c: the robot's model T_c [s], scalar or ``(n,)``.
        noise_std: σ of [position [m], velocity [m/s]] per walker, ``(2, n)``
            or ``(2, d, n)`` (from the scenario's SNR: the robot knows its sensors).
        acceleration_std: σ_a [m/s²], scalar.
        axes: d.
        bias_std: σ_b of the bias random walk [m/√s], scalar or ``(n,)``;
            None: no bias state (``"kalman"``).
    """

    _ITERATIONS = 4000  # then Newton's method, if the recursion has not settled (the bias mode)
    _MEASUREMENT_STD = 1e-9  # σ_z [m, m/s]: the filter's output is read exactly
    BIAS_PRIOR_STD = 0.02
    """σ_0 of the bias at the start [m]: the largest COM reading offset the ``kalman_bias`` robot expects."""

    def __init__(
        self,
        time_constant: ArrayLike,
        sample_time: float,
        t_c: ArrayLike,
        noise_std: ArrayLike,
        acceleration_std: float = 0.1,
        axes: int = 1,
        bias_std: ArrayLike | None = None,
    ) -> None:
        super().__init__(axes)
        ts = positive_number("sensor.sample_time", sample_time)
        tau = np.atleast_1d(non_negative("robot.filter_time_constant", time_constant))
        t_c = np.atleast_1d(positive("model.time_constant", t_c))
        sigma_a = non_negative_number("robot.kalman_acceleration_std", acceleration_std)
        self.bias = bias_std is not None
        sigma_b = np.atleast_1d(positive("robot.kalman_bias_std", 1.0 if bias_std is None else bias_std))
        noise = non_negative("sensor.noise_std", noise_std)
        if noise.ndim == 2:
            noise = noise[:, None, :]
        n = max(tau.size, t_c.size, sigma_b.size, noise.shape[-1])
        try:
            noise = np.broadcast_to(noise, (2, self.axes, n))
            tau, t_c = np.broadcast_to(tau, (n,)), np.broadcast_to(t_c, (n,))
            sigma_b = np.broadcast_to(sigma_b, (n,))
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
        models: dict[tuple, int] = {}
        self._key = np.empty((self.axes, n), np.int64)  # which distinct model each walker and axis has
        for i in range(n):
            for axis in range(self.axes):
                key = (float(a[i]), float(t_c[i]), float(noise[0, axis, i]), float(noise[1, axis, i]))
                key += (float(sigma_b[i]) if self.bias else None,)
                self._key[axis, i] = models.setdefault(key, len(models))
        self._models = [
            _KalmanModel(*key[:4], ts, sigma_a, self._MEASUREMENT_STD, bias_std=key[4]) for key in models
        ]
        gains = np.stack([_steady_state(m, self._ITERATIONS)[0] for m in self._models])  # (U, states, 2)
        self.gain = self._per_walker(gains)  # K[state, measurement, axis, walker]
        self._state: NDArray[np.float64] | None = None

    def _per_walker(self, gains):
        """``(U, states, 2)`` gains of the distinct models as ``(states, 2, d, n)``."""
        if len(self._models) == 1:
            return np.broadcast_to(gains[0][:, :, None, None], (*gains.shape[1:], *self._key.shape))
        return gains.transpose(1, 2, 0)[:, :, self._key]

    def reset(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        d, n = self.axes, signal.shape[-1]
        signal = np.asarray(signal, dtype=float)
        self._state = np.zeros((5 if self.bias else 4, d, n))  # [x, ẋ, y_x, y_v(, b)], b̂ = 0
        self._state[0], self._state[1] = signal[:d], signal[d:]
        self._state[2], self._state[3] = signal[:d], signal[d:]
        self._stance_or_zero(n)
        self._out = np.array(signal)
        if self.bias:  # the time-varying filter: its gains from the first sample on
            self._sequences = [_gain_sequence(m, self.BIAS_PRIOR_STD, self._ITERATIONS) for m in self._models]
            self._sample = 0
        return self._out.copy()

    @property
    def bias_estimate(self) -> NDArray[np.float64] | None:
        """b̂ per axis and walker ``(d, n)`` [m] (None without a bias state)."""
        return None if not self.bias or self._state is None else self._state[4].copy()

    def _next_gain(self):
        """The time-varying gain of this sample, ``(5, 2, d, n)``."""
        k = self._sample
        self._sample += 1
        if len(self._sequences) == 1:  # one model: (5, 2, 1, 1) broadcasts over axes and walkers
            return self._sequences[0].gain(k)[:, :, None, None]
        return self._per_walker(np.stack([sequence.gain(k) for sequence in self._sequences]))

    def process(self, signal: NDArray[np.float64]) -> NDArray[np.float64]:
        d = self.axes
        stance = self._stance_or_zero(signal.shape[-1])
        x, v, yx, yv = self._state[:4]
        c, s12, s21 = self._phi
        a = self._a
        rel = x - stance
        x_pred = stance + c * rel + s12 * v
        v_pred = s21 * rel + c * v
        yx_pred = yx + a * (x_pred - yx)
        yv_pred = yv + a * (v_pred - yv)
        ex = signal[:d] - yx_pred  # innovation, (d, n)
        if self.bias:
            b = self._state[4]
            ex -= b  # z_x = y_x + b
            self.gain = self._next_gain()
        ev = signal[d:] - yv_pred
        k = self.gain
        x[...] = x_pred + k[0, 0] * ex + k[0, 1] * ev
        v[...] = v_pred + k[1, 0] * ex + k[1, 1] * ev
        yx[...] = yx_pred + k[2, 0] * ex + k[2, 1] * ev
        yv[...] = yv_pred + k[3, 0] * ex + k[3, 1] * ev
        if self.bias:
            b += k[4, 0] * ex + k[4, 1] * ev
        self._out[:d] = x
        self._out[d:] = v
        return self._out


class _KalmanModel:
    """The matrices of :class:`LipKalman`'s model for one walker and axis (state [x, ẋ, y_x, y_v(, b)]).

    Attributes:
        f: the transition, ``(m, m)``.
        h: the measurement, ``(2, m)``: z = [y_x (+ b), y_v].
        q: the process-noise covariance, ``(m, m)``.
        r: the measurement-noise covariance, ``(2, 2)``.
    """

    def __init__(self, a, t_c, sigma_x, sigma_v, ts, sigma_a, sigma_z, bias_std=None):
        x = ts / t_c
        ch, sh = np.cosh(x), np.sinh(x)
        phi = np.array([[ch, t_c * sh], [sh / t_c, ch]])
        m = 4 if bias_std is None else 5
        f = np.zeros((m, m))
        f[:2, :2] = phi
        f[2:4, :2] = a * phi
        f[2:4, 2:4] = (1 - a) * np.eye(2)
        g = np.zeros((m, 4))  # noise [e (acceleration), w_x, w_v, ξ (bias walk)] into the state
        g[:2, 0] = [ts**2 / 2, ts]
        g[2:4, 0] = a * g[:2, 0]
        g[2, 1] = g[3, 2] = a
        h = np.zeros((2, m))
        h[0, 2] = h[1, 3] = 1.0
        walk = 0.0
        if bias_std is not None:
            f[4, 4] = 1.0
            g[4, 3] = 1.0
            h[0, 4] = 1.0  # z_x = y_x + b
            walk = bias_std**2 * ts
        self.f, self.h = f, h
        self.q = g @ np.diag([sigma_a**2, sigma_x**2, sigma_v**2, walk]) @ g.T
        self.r = np.eye(2) * sigma_z**2
        self.key = (a, t_c, sigma_x, sigma_v, ts, sigma_a, sigma_z, bias_std)


_STEADY: dict[tuple, tuple] = {}  # steady states by model key: the covariance is data-free


def _steady_state(model, iterations):
    """(K ``(m, 2)``, posterior P ``(m, m)``) of the steady-state filter of ``model`` (cached).

    The Riccati recursion from P = Q for up to ``iterations`` samples; if it
    has not settled (a slow mode: the bias random walk), Newton's method
    from the gain reached (:func:`_newton`).
    """
    cache_key = (model.key, iterations)
    if cache_key not in _STEADY:
        f, h, q, r = model.f, model.h, model.q, model.r
        eye = np.eye(f.shape[0])
        p = q.copy() + eye * 1e-12
        gain = np.zeros((f.shape[0], 2))
        for _ in range(iterations):
            pred = f @ p @ f.T + q  # P⁻
            innovation = h @ pred @ h.T + r
            gain = pred @ h.T @ np.linalg.inv(innovation)
            updated = (eye - gain @ h) @ pred
            if np.allclose(updated, p, rtol=1e-12, atol=1e-30):
                p = updated
                break
            p = updated
        else:
            gain, pred = _newton(f, h, q, r, gain)
            p = (eye - gain @ h) @ pred
        if len(_STEADY) > 256:
            _STEADY.clear()
        _STEADY[cache_key] = (gain, p)
    return _STEADY[cache_key]


class _GainSequence:
    """The gains K_k, k = 0, 1, …, of a time-varying Kalman filter from covariance P_0, computed as needed.

    The Riccati recursion P⁻ = F P Fᵀ + Q, K = P⁻ Hᵀ (H P⁻ Hᵀ + R)⁻¹,
    P = (I − K H) P⁻ is data-free, so one sequence serves every walker (and
    every run) of the same model; it is computed a block of samples at a
    time and stops changing once the gain has settled.
    """

    _BLOCK = 1000

    def __init__(self, model, covariance):
        self.model = model
        self._covariance = covariance
        self._blocks: list[NDArray[np.float64]] = []  # (BLOCK, m, 2) each
        self._settled: NDArray[np.float64] | None = None

    def gain(self, k: int) -> NDArray[np.float64]:
        """K_k ``(m, 2)``."""
        block, offset = divmod(k, self._BLOCK)
        while block >= len(self._blocks) and self._settled is None:
            self._extend()
        if block >= len(self._blocks):
            return self._settled
        return self._blocks[block][offset]

    def _extend(self):
        f, h, q, r = self.model.f, self.model.h, self.model.q, self.model.r
        eye = np.eye(f.shape[0])
        p = self._covariance
        gains = np.empty((self._BLOCK, f.shape[0], 2))
        for i in range(self._BLOCK):
            pred = f @ p @ f.T + q
            gains[i] = pred @ h.T @ np.linalg.inv(h @ pred @ h.T + r)
            p = (eye - gains[i] @ h) @ pred
        self._covariance = p
        self._blocks.append(gains)
        if np.allclose(gains[-1], gains[0], rtol=1e-12, atol=0.0):
            self._settled = gains[-1]


_SEQUENCES: dict[tuple, _GainSequence] = {}  # by model key and prior: the covariance is data-free


def _gain_sequence(model, prior_std, iterations):
    """The :class:`_GainSequence` of ``model`` from P_0 = P_∞ + σ_0² u uᵀ (see :class:`LipKalman`), cached."""
    key = (model.key, prior_std, iterations)
    if key not in _SEQUENCES:
        along = np.array([1.0, 0.0, 1.0, 0.0, -1.0])  # the initial error's direction: x̂, ŷ_x and b̂ off by b
        start = _steady_state(model, iterations)[1] + prior_std**2 * np.outer(along, along)
        if len(_SEQUENCES) > 64:
            _SEQUENCES.clear()
        _SEQUENCES[key] = _GainSequence(model, start)
    return _SEQUENCES[key]


def _steady_gain(a, t_c, sigma_x, sigma_v, ts, sigma_a, sigma_z, iterations, bias_std=None):
    """Steady-state Kalman gain K ``(4, 2)`` (``(5, 2)`` with a bias) of :class:`LipKalman`'s model.

    One walker, one axis; state [x, ẋ, y_x, y_v] and, with ``bias_std``, b.
    """
    model = _KalmanModel(a, t_c, sigma_x, sigma_v, ts, sigma_a, sigma_z, bias_std)
    return _steady_state(model, iterations)[0]


def _newton(f, h, q, r, gain, iterations=40):
    """The steady-state gain and predicted covariance by Newton's method (Hewer 1971).

    From a stabilizing ``gain``.

    For a slow mode (the bias random walk) the plain Riccati recursion needs
    ~10⁵ samples to settle; Newton's method converges quadratically: with the
    gain K_j fixed, the predicted covariance solves the Stein equation
    P = A P Aᵀ + C, A = F (I − K_j H), C = F K_j R K_jᵀ Fᵀ + Q
    (:func:`_stein`), and K_{j+1} = P Hᵀ (H P Hᵀ + R)⁻¹. G. A. Hewer, "An
    iterative technique for the computation of the steady state gains for
    the discrete optimal regulator", IEEE TAC 16(4), 1971.

    Raises:
        ConfigError: the starting gain does not stabilize the filter (the
            model is not detectable).
    """
    eye = np.eye(f.shape[0])
    pred = None
    for _ in range(iterations):
        closed = f @ (eye - gain @ h)
        if np.max(np.abs(np.linalg.eigvals(closed))) >= 1.0:
            raise ConfigError("robot.state_estimator", "kalman_bias", "its model is not detectable here")
        updated = _stein(closed, f @ gain @ r @ gain.T @ f.T + q)
        gain = updated @ h.T @ np.linalg.inv(h @ updated @ h.T + r)
        if pred is not None and np.allclose(updated, pred, rtol=1e-14, atol=0.0):
            pred = updated
            break
        pred = updated
    return gain, pred


def _stein(a, c, iterations=80):
    """X = Σ_k A^k C (Aᵀ)^k, the solution of X = A X Aᵀ + C for ρ(A) < 1, by squaring (Smith's method)."""
    x, power = c.copy(), a.copy()
    for _ in range(iterations):
        updated = x + power @ x @ power.T
        power = power @ power
        if np.array_equal(updated, x):
            break
        x = updated
    return x
