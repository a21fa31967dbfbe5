"""Linear Inverted Pendulum (LIP) maps, sagittal axis.

Plain functions on numpy arrays; every argument broadcasts over leading batch
axes, and a scalar is just batch shape ``()``. Units are SI throughout.

Frames and names (paper, Sec. II):

* ``com_rel_stance`` — COM position relative to the stance foot, x − p* [m].
* ``placement`` — next foothold relative to the COM at touchdown,
  p = p* − x [m] (positive: foot ahead of the COM), eq. (9).
* ``velocity`` — horizontal COM velocity ẋ [m/s].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "GRAVITY",
    "time_constant",
    "propagate",
    "transition_matrix",
    "end_velocity",
    "placement_for_velocity",
    "relative_placement_for_velocity",
    "nominal_alpha",
    "nominal_beta",
    "predicted_velocity_error",
    "placement_error",
    "periodic_gait",
    "gait_rms",
    "lateral_gait_rms",
    "lateral_target_velocity",
    "lateral_sway_velocity",
]

GRAVITY = 9.81
"""Gravitational acceleration g [m/s²] (the value the paper's numbers use)."""


def time_constant(com_height: ArrayLike, gravity: float = GRAVITY) -> NDArray[np.float64]:
    """LIP time constant T_c = sqrt(z_c / g) [s].

    Args:
        com_height: constant COM height z_c [m].
        gravity: gravitational acceleration g [m/s²].
    """
    return np.sqrt(np.asarray(com_height, dtype=float) / gravity)


def transition_matrix(duration: ArrayLike, t_c: ArrayLike) -> NDArray[np.float64]:
    """State-transition matrix of eqs. (1)-(2) over ``duration`` [s].

    [x_f − p*, ẋ_f]ᵀ = Φ [x_0 − p*, ẋ_0]ᵀ with, τ = t / T_c,
    Φ = [[cosh τ, T_c sinh τ], [sinh τ / T_c, cosh τ]].

    Returns:
        array of shape ``broadcast(duration, t_c).shape + (2, 2)``.
    """
    tau = np.asarray(duration, dtype=float) / t_c
    ch, sh = np.cosh(tau), np.sinh(tau)
    t_c = np.broadcast_to(t_c, ch.shape)
    row0 = np.stack([ch, t_c * sh], axis=-1)
    row1 = np.stack([sh / t_c, ch], axis=-1)
    return np.stack([row0, row1], axis=-2)


def propagate(
    com_rel_stance: ArrayLike, velocity: ArrayLike, duration: ArrayLike, t_c: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Propagate the LIP state over ``duration``, eqs. (1)-(2).

    x_f − p* = (x_0 − p*) cosh τ + ẋ_0 T_c sinh τ,
    ẋ_f = (x_0 − p*) sinh τ / T_c + ẋ_0 cosh τ,   τ = t / T_c.

    Args:
        com_rel_stance: x_0 − p* [m].
        velocity: ẋ_0 [m/s].
        duration: transition time t [s].
        t_c: time constant T_c [s].

    Returns:
        ``(com_rel_stance_f, velocity_f)`` [m], [m/s].
    """
    com_rel_stance, velocity = np.asarray(com_rel_stance, dtype=float), np.asarray(velocity, dtype=float)
    tau = np.asarray(duration, dtype=float) / t_c
    ch, sh = np.cosh(tau), np.sinh(tau)
    return com_rel_stance * ch + velocity * t_c * sh, com_rel_stance * sh / t_c + velocity * ch


def end_velocity(
    com_rel_stance: ArrayLike, velocity: ArrayLike, step_time: ArrayLike, t_c: ArrayLike
) -> NDArray[np.float64]:
    """End-of-step velocity, eq. (2) with t = T_step [m/s]."""
    return propagate(com_rel_stance, velocity, step_time, t_c)[1]


def relative_placement_for_velocity(
    velocity_initial: ArrayLike, target_velocity: ArrayLike, step_time: ArrayLike, t_c: ArrayLike
) -> NDArray[np.float64]:
    """Placement relative to the COM reaching ``target_velocity``, eq. (9).

    p = T_c ẋ_0 coth τ_s − T_c ẋ_d csch τ_s,   τ_s = T_step / T_c,

    where ẋ_0 is the velocity at the start of the step the foot will support.

    Args:
        velocity_initial: ẋ_0 of the coming step [m/s].
        target_velocity: ẋ_d at its end [m/s].
        step_time: T_step [s].
        t_c: T_c [s].

    Returns:
        p = p* − x_0 [m].
    """
    tau = np.asarray(step_time, dtype=float) / t_c
    velocity_initial, target_velocity = (
        np.asarray(velocity_initial, float),
        np.asarray(target_velocity, float),
    )
    return t_c * (velocity_initial / np.tanh(tau) - target_velocity / np.sinh(tau))


def placement_for_velocity(
    com_position: ArrayLike,
    velocity_initial: ArrayLike,
    target_velocity: ArrayLike,
    step_time: ArrayLike,
    t_c: ArrayLike,
) -> NDArray[np.float64]:
    """Absolute foothold reaching ``target_velocity``, eq. (7).

    p* = x_0 + T_c ẋ_0 coth τ_s − T_c ẋ_d csch τ_s   [m], same frame as x_0.
    """
    return np.asarray(com_position, dtype=float) + relative_placement_for_velocity(
        velocity_initial, target_velocity, step_time, t_c
    )


def nominal_alpha(
    com_height: ArrayLike, step_time: ArrayLike, gravity: float = GRAVITY
) -> NDArray[np.float64]:
    """Nominal velocity-map coefficients α0, eqs. (12)-(13).

    ẋ_f = α1 (−p) + α2 ẋ_0 + α3 with α0 = [sinh τ_s / T_c, cosh τ_s, 0].

    Args:
        com_height: model COM height z_c [m].
        step_time: T_step [s].

    Returns:
        array ``(..., 3)``: [1/s, –, m/s].
    """
    t_c = time_constant(com_height, gravity)
    tau = np.asarray(step_time, dtype=float) / t_c
    return np.stack([np.sinh(tau) / t_c, np.cosh(tau), np.zeros_like(tau)], axis=-1)


def nominal_beta(
    com_height: ArrayLike, step_time: ArrayLike, gravity: float = GRAVITY
) -> NDArray[np.float64]:
    """Nominal placement-map coefficients β0, eqs. (19)-(20).

    p^n = β1 ẋ_f^{n−1} + β2 ẋ_f^n + β3 with β0 = [T_c coth τ_s, −T_c csch τ_s, 0].

    Returns:
        array ``(..., 3)``: [s, s, m].
    """
    t_c = time_constant(com_height, gravity)
    tau = np.asarray(step_time, dtype=float) / t_c
    return np.stack([t_c / np.tanh(tau), -t_c / np.sinh(tau), np.zeros_like(tau)], axis=-1)


def predicted_velocity_error(
    com_error: ArrayLike, velocity_error: ArrayLike, look_ahead: ArrayLike, t_c: ArrayLike
) -> NDArray[np.float64]:
    """Error of the predicted end velocity from a state error, eq. (6).

    ê_ẋf = e_x0 sinh(τ_la) / T_c + e_ẋ0 cosh(τ_la),  τ_la = t_la / T_c   [m/s].
    """
    tau = np.asarray(look_ahead, dtype=float) / t_c
    com_error, velocity_error = np.asarray(com_error, dtype=float), np.asarray(velocity_error, dtype=float)
    return com_error * np.sinh(tau) / t_c + velocity_error * np.cosh(tau)


def placement_error(
    com_error: ArrayLike,
    velocity_error: ArrayLike,
    look_ahead: ArrayLike,
    step_time: ArrayLike,
    t_c: ArrayLike,
) -> NDArray[np.float64]:
    """Placement error caused by a state error, eq. (10).

    ê_p = coth(τ_s) sinh(τ_la) e_x0 + T_c coth(τ_s) cosh(τ_la) e_ẋ0   [m].
    """
    tau_s = np.asarray(step_time, dtype=float) / t_c
    return t_c / np.tanh(tau_s) * predicted_velocity_error(com_error, velocity_error, look_ahead, t_c)


def periodic_gait(
    velocity: ArrayLike, step_time: ArrayLike, t_c: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Start-of-step state of the period-one LIP gait at end velocity ``velocity``.

    A symmetric step starts at x_0 − p* = −T_c ẋ tanh(τ_s / 2) with ẋ_0 = ẋ
    and ends at +T_c ẋ tanh(τ_s / 2) with ẋ_f = ẋ; its placement relative to
    the COM is p = T_c ẋ tanh(τ_s / 2) (eq. (9) with ẋ_0 = ẋ_d = ẋ).

    Returns:
        ``(com_rel_stance, velocity)`` at the start of the step [m], [m/s].
    """
    tau = np.asarray(step_time, dtype=float) / t_c
    velocity = np.asarray(velocity, dtype=float)
    return -t_c * velocity * np.tanh(tau / 2), velocity


def gait_rms(
    velocity: ArrayLike, step_time: ArrayLike, t_c: ArrayLike, samples: int = 1000
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """RMS of the COM position (relative to stance) and velocity over the periodic gait.

    The reference signal power for a sensor SNR: mean-square over one step of
    the period-one gait at end velocity ``velocity`` (midpoint rule).

    Returns:
        ``(rms_com_rel_stance [m], rms_velocity [m/s])``.
    """
    x0, v0 = periodic_gait(velocity, step_time, t_c)
    t = (np.arange(samples) + 0.5) / samples  # fraction of the step, (samples,)
    duration = np.asarray(step_time, dtype=float)[..., None] * t
    x, v = propagate(
        np.asarray(x0)[..., None], np.asarray(v0)[..., None], duration, np.asarray(t_c)[..., None]
    )
    return np.sqrt(np.mean(x**2, axis=-1)), np.sqrt(np.mean(v**2, axis=-1))


def lateral_target_velocity(
    velocity: ArrayLike, step_width: ArrayLike, stance_side: ArrayLike, step_time: ArrayLike, t_c: ArrayLike
) -> NDArray[np.float64]:
    """End-of-step lateral velocity of the period-two LIP orbit [m/s].

    With alternating stance feet a steady lateral gait is period-two: the COM
    sways towards each stance foot. For the orbit with mean lateral velocity
    v_y and step width w (the lateral distance between consecutive footholds
    when v_y = 0), a step whose stance foot is on side s (+1 left, −1 right,
    y to the left) ends at

        ẏ_f = v_y − s (w / 2T_c) tanh(τ_s / 2),   τ_s = T / T_c.

    Derivation: the LIP is linear, so the orbit is the sum of the period-one
    gait at v_y (:func:`periodic_gait`) and the zero-mean sway. The sway step
    starts and ends at y − p* = −s w/2 (the COM between the feet, the
    step time-symmetric), so y(T) = y(0) in eq. (1) gives
    ẏ_0 = −y_0 tanh(τ_s/2)/T_c = s (w/2T_c) tanh(τ_s/2) and ẏ_f = −ẏ_0.
    This is the lateral period-two orbit of the H-LIP (Xiong and Ames,
    "3-D underactuated bipedal walking via H-LIP based gait synthesis and
    stepping stabilization", IEEE T-RO 38(4), 2022, Sec. IV) with
    instantaneous double support; footholds then alternate by
    ±w + v_y T.

    Args:
        velocity: mean lateral velocity v_y [m/s].
        step_width: w [m].
        stance_side: s, +1 or −1.
        step_time: T [s].
        t_c: T_c [s].
    """
    sway = lateral_sway_velocity(step_width, step_time, t_c)
    return np.asarray(velocity, dtype=float) - np.asarray(stance_side, dtype=float) * sway


def lateral_sway_velocity(step_width: ArrayLike, step_time: ArrayLike, t_c: ArrayLike) -> NDArray[np.float64]:
    """S = (w / 2T_c) tanh(τ_s / 2) [m/s]: the sway speed of the period-two orbit at the end of a step.

    The zero-mean part of :func:`lateral_target_velocity`: a step with its
    stance foot on side s ends at ẏ_f = v_y − s S and starts at v_y + s S.

    Args:
        step_width: w [m].
        step_time: T [s].
        t_c: T_c [s].
    """
    tau = np.asarray(step_time, dtype=float) / t_c
    return np.asarray(step_width, dtype=float) / (2 * t_c) * np.tanh(tau / 2)


def lateral_gait_rms(
    velocity: ArrayLike, step_width: ArrayLike, step_time: ArrayLike, t_c: ArrayLike, samples: int = 1000
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """RMS of the lateral COM position (relative to stance) and velocity over the period-two orbit.

    The lateral counterpart of :func:`gait_rms`, over a left and a right step
    of the orbit of :func:`lateral_target_velocity` (midpoint rule).

    Returns:
        ``(rms_com_rel_stance [m], rms_velocity [m/s])``.
    """
    velocity, step_width = np.asarray(velocity, dtype=float), np.asarray(step_width, dtype=float)
    t = (np.arange(samples) + 0.5) / samples
    duration = np.asarray(step_time, dtype=float)[..., None] * t
    squares = []
    for side in (1.0, -1.0):
        y_mean, v_mean = periodic_gait(velocity, step_time, t_c)
        y0 = y_mean - side * step_width / 2
        v0 = v_mean + side * lateral_sway_velocity(step_width, step_time, t_c)
        y, v = propagate(
            np.asarray(y0)[..., None], np.asarray(v0)[..., None], duration, np.asarray(t_c)[..., None]
        )
        squares.append((np.mean(y**2, axis=-1), np.mean(v**2, axis=-1)))
    return np.sqrt((squares[0][0] + squares[1][0]) / 2), np.sqrt((squares[0][1] + squares[1][1]) / 2)
