"""ALIP foot placement: angular momentum about the contact point.

Y. Gong and J. W. Grizzle, "Zero dynamics, pendulum models, and angular
momentum in feedback control of bipedal locomotion", ASME J. Dyn. Syst.
Meas. Control 144(12), 2022; used on Cassie by G. Gibson, O. Dosunmu-Ogunbi,
Y. Gong and J. Grizzle, "Terrain-adaptive, ALIP-based bipedal locomotion
controller via model predictive control and virtual constraints", IROS 2022.

The ALIP (angular-momentum LIP) describes the COM relative to the stance
contact point, x_c [m], and the angular momentum about that point, L
[kg·m²/s], with the COM at height H (here z_c, the model COM height):

    ẋ_c = L / (m H),   L̇ = m g x_c.

Over a step of duration T from (x_c0, L_0), with ℓ = sqrt(g / H) = 1/T_c,

    L⁻ = m H ℓ sinh(ℓT) x_c0 + cosh(ℓT) L_0.

L about the contact point is continuous at an impact without vertical COM
velocity (the ALIP's assumption), so it starts the next step unchanged; the
next step, from x_c⁺ = −p (p: foothold − COM, eq. (9)'s placement), ends at
L_des when

    p = (cosh(ℓT) L⁻ − L_des) / (m H ℓ sinh(ℓT)).

What this controller measures. L is the COM's angular momentum about the
contact point, m H ẋ, plus the centroidal angular momentum of the body
about its own COM (torso pitch rate, swinging legs). A policy reads one
measured velocity ẋ̃, the same for every controller; this controller takes
L_0 = z_c ẋ̃ (per unit mass; L_des = m z_c ẋ_d, the mass cancels), so with
that L the law is eq. (2) followed by eq. (9) written in momentum, equal to
:class:`~footplace.control.LipPolicy` to rounding on any signal (tested to
1e-12 on the LIP walker). What makes it ALIP is the signal: a MuJoCo robot
measuring ``[robot] velocity_signal = "alip"`` reports L_p / (M z_c), the
real angular momentum about the stance contact point with the centroidal
part (:mod:`footplace.sim.mujoco.backend`), and this law on it is Gong and
Grizzle's. On the LIP walker (a point mass at a constant height) the two
signals are the same one. So ALIP against LIP is measured as the signal,
``lip`` on the COM velocity against ``alip`` (= ``lip``) on L_p
(``docs/humanoids.md``). Re-planning within a step, where ALIP's slowly
varying L pays off on Cassie, is the episode loop's ``walker.replan_period``,
open to every controller.

Axes: per axis, folded (the lateral L is taken with the sign of ẏ, so both
axes obey the same map); the end-of-step momentum is carried into the next
step's frame with :meth:`~footplace.control.Policy.next_start`. No options.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace.control.base import Policy

__all__ = ["AlipPolicy", "alip_end_momentum", "alip_placement"]


def alip_end_momentum(
    com_rel_stance: ArrayLike,
    momentum: ArrayLike,
    step_time: ArrayLike,
    com_height: ArrayLike,
    t_c: ArrayLike,
) -> NDArray[np.float64]:
    """L⁻ per unit mass at the end of a step [m²/s]: H ℓ sinh(ℓT) x_c0 + cosh(ℓT) L_0, ℓ = 1/T_c.

    Args:
        com_rel_stance: x_c0, COM − contact point at the step's start [m].
        momentum: L_0 / m about the contact point [m²/s].
        step_time: T [s].
        com_height: H [m].
        t_c: T_c = sqrt(H / g) [s].
    """
    tau = np.asarray(step_time, dtype=float) / t_c
    return com_height / t_c * np.sinh(tau) * com_rel_stance + np.cosh(tau) * momentum


def alip_placement(
    end_momentum: ArrayLike,
    target_momentum: ArrayLike,
    step_time: ArrayLike,
    com_height: ArrayLike,
    t_c: ArrayLike,
) -> NDArray[np.float64]:
    """Placement p = (cosh(ℓT) L⁻ − L_des) / (H ℓ sinh(ℓT)) [m] (momenta per unit mass [m²/s])."""
    tau = np.asarray(step_time, dtype=float) / t_c
    return (np.cosh(tau) * end_momentum - target_momentum) / (com_height / t_c * np.sinh(tau))


class AlipPolicy(Policy):
    """ALIP foot placement from the angular momentum about the contact point (the velocity signal's).

    L_0 = z_c x̃̇_0 (per unit mass), L⁻ by :func:`alip_end_momentum`, then
    p^{n+1} by :func:`alip_placement` with L_des = z_c ẋ_d^{n+1}; see the
    module docstring for the formula, its source and what L leaves out.
    """

    name = "alip"
    lip_fallback = True  # a built-in: an overflowed estimate falls back to the fixed LIP law

    def place(
        self, x0: NDArray[np.float64], v0: NDArray[np.float64], vd: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        height, t_c = self.com_height, self.t_c
        momentum = height * v0  # L_0 / m, point-mass part [m²/s]
        end = self.next_start(alip_end_momentum(x0, momentum, self.step_time, height, t_c))
        return alip_placement(end, height * vd, self.step_time, height, t_c)
