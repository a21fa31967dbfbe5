"""The biped's low-level walking controller, vectorised over ``n`` walkers in numpy.

Every tick, from the state after ``mj_step1`` (positions, velocities and the
position/velocity sensors current), it sets each actuated joint's servo
target u, and its feed-forward force, for MuJoCo's servos to hold during
``mj_step2``:

* Stance knee holds the whole-body COM height z_c. With c = −r_z/|r| the
  cosine of the stance leg (r = foot − hip) from the vertical, the knee force
  is F = k_p (z_c − z)/c − k_d ż/c + M_sup g / c, M_sup = M − m_shank − m_foot
  (servo u = q + (z_c − z)/c; the feed-forward carries the rest).
* Stance hip keeps the torso upright: τ = k_p θ + k_d θ̇ − τ_swing about
  pitch (θ the torso pitch, world y) and likewise about roll (3D); the
  reaction −τ on the torso is then −k_p θ − k_d θ̇ whatever the swing hip
  does (τ_swing its servo torque of the last tick).
* Swing leg follows the foot trajectory of :mod:`footplace.sim.mujoco.gait`
  (the backend's target and rate) by inverse kinematics of the roll-pitch-prismatic leg. In the torso frame
  the foot relative to the hip is r = L (−sin p, cos p sin ρ, −cos p cos ρ)
  (p hip pitch, ρ hip roll, L = leg_length + knee), so
  L = |r|, p = atan2(−r_x, sqrt(r_y² + r_z²)), ρ = atan2(r_y, −r_z), and,
  with e_p = ∂u/∂p (unit) and e_ρ = ∂u/∂ρ (norm cos p),
  L̇ = ṙ·u, ṗ = ṙ·e_p / L, ρ̇ = ṙ·e_ρ / (L cos² p).
  Feed-forward: k_d q̇_des plus the leg's gravity torque (leg COM at ℓ_c u
  from the hip), −m g ℓ_c u_x about pitch, m g ℓ_c u_y about roll,
  (m_shank + m_foot) g u_z along the knee.
"""

from __future__ import annotations

import numpy as np

__all__ = ["leg_ik", "torso_attitude"]


def leg_ik(r, r_dot):
    """Joint positions and rates placing the foot at ``r`` from the hip, torso frame.

    Args:
        r: foot − hip in the torso frame, ``(n, 3)`` [m].
        r_dot: its rate, ``(n, 3)`` [m/s].

    Returns:
        ``(roll, pitch, length, roll_rate, pitch_rate, length_rate)``, each
        ``(n,)`` [rad], [m], [rad/s], [m/s] (module docstring).
    """
    x, y, z = r[:, 0], r[:, 1], r[:, 2]
    lateral = np.sqrt(y * y + z * z)  # L cos p
    length = np.sqrt(x * x + lateral * lateral)
    pitch = np.arctan2(-x, lateral)
    roll = np.arctan2(y, -z)
    cp, sp = lateral / length, -x / length
    sr, cr = y / lateral, -z / lateral
    vx, vy, vz = r_dot[:, 0], r_dot[:, 1], r_dot[:, 2]
    length_rate = -sp * vx + cp * sr * vy - cp * cr * vz
    pitch_rate = (-cp * vx - sp * sr * vy + sp * cr * vz) / length
    roll_rate = (cr * vy + sr * vz) / (length * cp)
    return roll, pitch, length, roll_rate, pitch_rate, length_rate


def torso_attitude(quat):
    """Torso rotation matrix, pitch and roll from unit quaternions (w, x, y, z).

    R is the quadratic form of q (R₀₀ = w² + x² − y² − z², R₀₂ = 2(xz + wy), ...);
    pitch θ = atan2(R₀₂, R₂₂) (about y, positive leaning forward), roll
    ψ = atan2(−R₁₂, R₂₂) (about x); exact for a pure pitch or a pure roll.

    Args:
        quat: ``(n, 4)``.

    Returns:
        ``(R (n, 3, 3), pitch (n,), roll (n,))`` [–], [rad], [rad].
    """
    # entry by entry, elementwise: a walker's numbers never depend on its batch-mates (no BLAS)
    w, x, y, z = (quat[:, i] for i in range(4))
    rot = np.empty((len(quat), 3, 3))
    rot[:, 0, 0] = w * w + x * x - y * y - z * z
    rot[:, 0, 1] = 2.0 * (x * y - w * z)
    rot[:, 0, 2] = 2.0 * (x * z + w * y)
    rot[:, 1, 0] = 2.0 * (x * y + w * z)
    rot[:, 1, 1] = w * w - x * x + y * y - z * z
    rot[:, 1, 2] = 2.0 * (y * z - w * x)
    rot[:, 2, 0] = 2.0 * (x * z - w * y)
    rot[:, 2, 1] = 2.0 * (y * z + w * x)
    rot[:, 2, 2] = w * w - x * x - y * y + z * z
    return rot, np.arctan2(rot[:, 0, 2], rot[:, 2, 2]), np.arctan2(-rot[:, 1, 2], rot[:, 2, 2])
