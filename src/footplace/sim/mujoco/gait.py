"""The swing foot's trajectory and the foothold it goes to: the gait every robot walks.

Pure functions of time and of the measured state (shared by every robot of
:mod:`footplace.sim.mujoco.robots`; the backend evaluates them, a robot's
controller only tracks the result).

Swing foot, world frame, phase σ = t / T_land with T_land = step_time −
touchdown_lead (t since the step began), from its lift-off point f_0:

* horizontal: f(t) = f_0 + (g − f_0) b(σ), b(σ) = 10σ³ − 15σ⁴ + 6σ⁵
  (min-jerk, zero velocity at both ends), towards the foothold g;
* vertical: z(t) = h_0 + h · 64σ³(1 − σ)³ + v_land T_land σ²(1 − σ) for σ ≤ 1
  (ż(0) = 0, z(1) = h_0, ż(1) = −v_land), then z = h_0 − v_land (t − T_land)
  until contact, no lower than h_0 − 2 cm (h_0: the tracked point's height
  when the foot stands on the floor).

The foothold g = x̂(T) + p: the placement p relative to x̂(T), the LIP
prediction of the measured COM at the step's end (eq. (1) about the stance
contact point, time constant T_c), :func:`predicted_com`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["FOOTHOLDS", "min_jerk", "predicted_com", "swing_height"]

FOOTHOLDS = ("predicted_com", "world")
"""How the swing foot tracks its foothold (``gait.foothold``):

* ``"predicted_com"``: g is re-aimed at every controller update from the
  newest measurement (x̂(T) predicted from time t to T);
* ``"world"``: g is fixed in the world when it is planned (at touchdown and
  at each re-plan), as a robot's swing controller does with a planned foothold.
"""


def min_jerk(phase):
    """Min-jerk blend b(σ) = 10σ³ − 15σ⁴ + 6σ⁵ and db/dσ = 30σ²(1 − σ)², σ clipped to [0, 1].

    Args:
        phase: σ, a float or an array [–].
    """
    if isinstance(phase, float):
        s = min(max(phase, 0.0), 1.0)
    else:
        s = np.clip(phase, 0.0, 1.0)
    s2 = s * s
    return s2 * s * (10.0 - 15.0 * s + 6.0 * s2), 30.0 * s2 * (1.0 - s) ** 2


def swing_height(t, land_time, foot_radius, clearance, landing_speed):
    """Swing-foot centre height and its rate, the vertical profile of :class:`GaitSpec` [m], [m/s].

    z = r + h · 64σ³(1 − σ)³ + v T σ²(1 − σ), σ = t / T (T = ``land_time``),
    so z(0) = z(1) = r, ż(0) = 0, ż(1) = −v; then z = r − v (t − T) for
    t > T, bounded below by r − 0.02.

    Args:
        t: time since the step began [s], a float.
        land_time: nominal contact time T [s].
        foot_radius: r [m].
        clearance: h [m].
        landing_speed: v [m/s], the descent speed at σ = 1.
    """
    if t > land_time:
        z = max(foot_radius - landing_speed * (t - land_time), foot_radius - 0.02)
        return z, (-landing_speed if z > foot_radius - 0.02 else 0.0)
    s = max(t / land_time, 0.0)
    one = 1.0 - s
    vt = landing_speed * land_time
    z = foot_radius + clearance * 64.0 * (s * one) ** 3 + vt * s * s * one
    dz = (clearance * 192.0 * (s * one) ** 2 * (1.0 - 2.0 * s) + vt * s * (2.0 - 3.0 * s)) / land_time
    return z, dz


def predicted_com(
    com: ArrayLike, velocity: ArrayLike, stance: ArrayLike, remaining: float, t_c: float
) -> NDArray[np.float64]:
    """x̂(T): the LIP prediction of the COM at the step's end, eq. (1) about the contact point [m].

    x̂ − p* = (x̃ − p*) cosh τ + x̃̇ T_c sinh τ, τ = (T − t) / T_c.

    Args:
        com: measured COM x̃, world ``(n, d)`` [m].
        velocity: measured velocity x̃̇ ``(n, d)`` [m/s].
        stance: the stance contact point p*, world ``(n, d)`` [m].
        remaining: T − t ≥ 0 [s].
        t_c: T_c [s].
    """
    tau = max(remaining, 0.0) / t_c
    return (
        stance + (np.asarray(com) - stance) * math.cosh(tau) + np.asarray(velocity) * (t_c * math.sinh(tau))
    )
