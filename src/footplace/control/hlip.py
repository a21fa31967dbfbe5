"""H-LIP stepping: a linear step-to-step map with deadbeat feedback.

X. Xiong and A. D. Ames, "3-D underactuated bipedal walking via H-LIP based
gait synthesis and stepping stabilization", IEEE T-RO 38(4), 2022. The
pre-impact state
x⁻ = [x − p*, ẋ]ᵀ (COM relative to the stance foot, velocity at the end of
single support) evolves step to step as

    x⁻_{k+1} = A x⁻_k + B u_k,
    A = Φ(T_S) [[1, T_D], [0, 1]],   B = Φ(T_S) [−1, 0]ᵀ,

with u the step length (new stance − old stance), T_S the single- and T_D
the double-support duration (constant velocity in double support), and Φ
the LIP transition matrix of eqs. (1)-(2). The control is

    u = u* + K (x⁻ − x*⁻),   K_deadbeat = [1, T_D + coth(λ T_S)/λ],

λ = 1/T_c, around the period-one (P1) orbit x*⁻ = [T_c ẋ_d tanh(λT_S/2), ẋ_d],
u* = 2 (x − p*)* + ẋ_d T_D, which ends every step at ẋ_d. On the lateral axis
the orbit is period-two (Xiong and Ames, Sec. IV): the sum of the P1 orbit at
the mean lateral velocity and the sway of step width w, whose pre-impact state
X_w (in the mirrored frame, where it is the same every step) solves
(I + A) X_w = B w (:func:`hlip_sway_orbit`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import finite, non_negative
from footplace.control.base import Policy
from footplace.errors import ConfigError
from footplace.models import periodic_gait, propagate, transition_matrix

__all__ = ["HlipOptions", "HlipPolicy", "hlip_deadbeat_gain", "hlip_step_matrices", "hlip_sway_orbit"]


def hlip_step_matrices(
    single_support_time: ArrayLike, double_support_time: ArrayLike, t_c: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(A, B) of the H-LIP step-to-step map, shapes ``(..., 2, 2)``, ``(..., 2)``."""
    phi = transition_matrix(single_support_time, t_c)  # (..., 2, 2)
    t_d = np.asarray(double_support_time, dtype=float)
    ds = np.zeros(phi.shape)
    ds[..., 0, 0] = ds[..., 1, 1] = 1.0
    ds[..., 0, 1] = t_d
    return phi @ ds, -phi[..., :, 0]


def hlip_deadbeat_gain(
    single_support_time: ArrayLike, double_support_time: ArrayLike, t_c: ArrayLike
) -> NDArray[np.float64]:
    """K_deadbeat = [1, T_D + T_c coth(T_S/T_c)], shape ``(..., 2)``: A + B K is nilpotent."""
    tau = np.asarray(single_support_time, dtype=float) / t_c
    k2 = np.asarray(double_support_time, dtype=float) + t_c / np.tanh(tau)
    return np.stack([np.ones_like(k2), k2], axis=-1)


def hlip_sway_orbit(
    step_width: ArrayLike, single_support_time: ArrayLike, double_support_time: ArrayLike, t_c: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pre-impact state X_w of the H-LIP's zero-mean lateral sway of step width w, mirrored [m], [m/s].

    Mirrored by the stance side, every step of the sway has the same
    pre-impact state X_w; the support exchange carries it into the next
    step's frame as −X_w (the side flips), and the step length there is w,
    so X_w = A (−X_w) + B w, i.e. (I + A) X_w = B w (A, B of
    :func:`hlip_step_matrices`). Without double support X_w = [−w/2, −S]
    with S = (w/2T_c) tanh(T_S/2T_c) (:func:`footplace.models.lateral_sway_velocity`):
    the step ends w/2 to the inside of its stance foot, swaying back.

    Returns:
        ``(com_rel_stance, velocity)`` at the end of single support, each
        broadcast over the inputs.
    """
    a, b = hlip_step_matrices(single_support_time, double_support_time, t_c)
    width = np.asarray(step_width, dtype=float)
    system = np.eye(2) + a  # (..., 2, 2)
    rhs = b * width[..., None]  # (..., 2)
    state = np.linalg.solve(system, rhs[..., None])[..., 0]
    return state[..., 0], state[..., 1]


@dataclass(frozen=True)
class HlipOptions:
    """Options of :class:`HlipPolicy` (see there)."""

    double_support_time: object = 0.0
    gain: object = None

    def __post_init__(self) -> None:
        t_d = non_negative("policy.double_support_time", self.double_support_time)
        if t_d.ndim > 1:
            raise ConfigError(
                "policy.double_support_time", t_d.tolist(), "must be a number or one per walker"
            )
        object.__setattr__(self, "double_support_time", t_d)
        if self.gain is not None:
            object.__setattr__(self, "gain", finite("policy.gain", self.gain))


class HlipPolicy(Policy):
    """H-LIP deadbeat stepping around the P1 orbit at ẋ_d.

    A step of the policy's model is double support (T_D, from touchdown)
    then single support (T_S = T − T_D). From the measured state at the
    touchdown starting step n the pre-impact state is predicted,
    x̂⁻ = Φ(T_S) [x̃_0 + x̃̇_0 T_D, x̃̇_0]ᵀ, the step length is
    u = u* + K (x̂⁻ − x*⁻(ẋ_d^{n+1})), and the placement relative to the COM
    at that impact is p^{n+1} = u − x̂⁻_1 (the foot lands u ahead of the
    old stance foot, the COM is x̂⁻_1 ahead of it).

    With T_D = 0 and the deadbeat K this is algebraically eq. (9) with the
    eq. (2) prediction — the LIP policy: p = T_c x̂̇_f coth τ − T_c ẋ_d csch τ
    (coth τ − tanh(τ/2) = csch τ). It differs when T_D > 0 or for another K.
    In eq. (20) form, on the predicted pre-impact velocity, the law is
    β = [K_2, (2 − K_1) T_c tanh(λT_S/2) + T_D − K_2, β3] (:attr:`beta`),
    β3 = u* − K_1 x*⁻_1 − K_2 x*⁻_2 of the orbit at ẋ_d = 0 (0 sagittally;
    laterally the sway's offset), plus a term (K_1 − 1) x̂⁻_1 that vanishes
    for the deadbeat K_1 = 1 and has no eq. (20) counterpart otherwise.

    Lateral axis: the same law in the mirrored frame, with the predicted
    pre-impact state carried into the next step's frame
    (:meth:`~footplace.control.Policy.next_start`), around the period-two
    orbit of Xiong and Ames for the commanded step width
    ``RobotKnowledge.step_width``: the P1 orbit at the mean lateral velocity
    ū = ẋ_d − σ X_w,2 plus the sway, x*⁻ = x*⁻_P1(ū) − σ X_w (step n's end,
    carried into step n+1's frame), u* = u*_P1(ū) + σ w, with X_w from
    :func:`hlip_sway_orbit` and σ the coming stance side in the policy's
    frame (:meth:`~footplace.control.Policy.next_side`). With T_D = 0 and
    the deadbeat K it is the LIP policy there too (the deadbeat law reaches
    ẋ_d from any state, whichever orbit it is written around); with another
    K the orbit is what makes the commanded gait a fixed point.

    Options (:class:`HlipOptions`):
        double_support_time: T_D [s], 0 ≤ T_D < T (default 0: the
            instantaneous support exchange of the LIP walker).
        gain: K = [K_1 [–], K_2 [s]], ``(2,)`` or ``(n, 2)``; default ``None``
            for K_deadbeat. Must make A + B K stable (spectral radius < 1).

    Raises:
        ConfigError: ``policy.hlip.double_support_time`` or ``policy.hlip.gain`` invalid.
    """

    name = "hlip"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law
    Options = HlipOptions

    def setup(self) -> None:
        o = self.options
        t_d = np.repeat(np.broadcast_to(o.double_support_time, (self.n,)), self.axes)
        if np.any(t_d >= self.step_time):
            raise ConfigError(
                "policy.double_support_time", o.double_support_time.tolist(), "must be < walker.step_time"
            )
        self.double_support_time = t_d
        self.single_support_time = self.step_time - t_d
        if o.gain is None:
            self.gain = hlip_deadbeat_gain(self.single_support_time, t_d, self.t_c)
        else:
            if o.gain.shape not in ((2,), (self.n, 2)):
                raise ConfigError("policy.gain", o.gain.tolist(), f"must have shape (2,) or ({self.n}, 2)")
            self.gain = np.repeat(np.broadcast_to(o.gain, (self.n, 2)), self.axes, axis=0)  # (n·d, 2)
            a, b = hlip_step_matrices(self.single_support_time, t_d, self.t_c)
            closed = a + b[..., :, None] * self.gain[..., None, :]  # A + B K, (n·d, 2, 2)
            if np.any(np.max(np.abs(np.linalg.eigvals(closed)), axis=-1) >= 1):
                raise ConfigError("policy.gain", o.gain.tolist(), "makes the H-LIP step-to-step map unstable")
        self._sway = hlip_sway_orbit(self.step_width, self.single_support_time, t_d, self.t_c)

    def orbit(self, target_velocity: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """P1 orbit at ẋ_d: (pre-impact COM rel. stance [m], step length u* [m])."""
        x_end = -periodic_gait(target_velocity, self.single_support_time, self.t_c)[0]
        return x_end, 2 * x_end + target_velocity * self.double_support_time

    def commanded_orbit(
        self, target_velocity: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The orbit ending step n+1 at ẋ_d, during :meth:`place`, folded.

        Returns:
            step n's pre-impact COM rel. stance [m] and velocity [m/s], carried
            into step n+1's frame, and the step length u* [m] (see the class
            docstring: P1 sagittally, period-two laterally).
        """
        side = self.next_side()
        sway_x, sway_v = self._sway
        mean = target_velocity - side * sway_v  # ū
        x_p1, u_p1 = self.orbit(mean)
        return x_p1 - side * sway_x, mean - side * sway_v, u_p1 + side * self.step_width

    def current_beta(self) -> NDArray[np.float64]:
        k1, k2 = self.gain[:, 0], self.gain[:, 1]
        x_end_per_velocity, _ = self.orbit(1.0)
        b2 = (2 - k1) * x_end_per_velocity + self.double_support_time - k2
        x_star, v_star, u_star = self.commanded_orbit(np.zeros(self.batch))
        b3 = u_star - k1 * x_star - k2 * v_star  # the placement at ẋ_d = 0 and x̂⁻ = 0
        return np.stack([k2, b2, b3], axis=-1)

    def place(
        self, x0: NDArray[np.float64], v0: NDArray[np.float64], vd: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        x_pre, v_pre = propagate(x0 + v0 * self.double_support_time, v0, self.single_support_time, self.t_c)
        x_pre, v_pre = self.next_start(x_pre), self.next_start(v_pre)
        x_star, v_star, u_star = self.commanded_orbit(vd)
        step = u_star + self.gain[:, 0] * (x_pre - x_star) + self.gain[:, 1] * (v_pre - v_star)
        return step - x_pre
