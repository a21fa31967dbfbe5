"""Step records of the exact LIP, shared by the estimator-controller tests."""

from __future__ import annotations

import numpy as np

from footplace.control import StepRecord
from footplace.models import end_velocity, periodic_gait, time_constant

STEP_TIME = 0.5  # [s]


def lip_records(
    rng, n, steps, com_height=1.2, noise=0.0, velocity_bias=0.0, com_bias=0.0, target_velocity=None
):
    """Records of exact LIP steps near the 0.5 m/s gait, optionally noisy or biased.

    x̃0 = −p̃ (as the walker measures it); the velocity readings carry white
    noise of std ``noise`` [m/s] and a constant ``velocity_bias`` [m/s]; a
    COM reading offset ``com_bias`` [m] puts the true COM at x̃0 − b from
    the foot (the foot lands relative to the measured COM, as in Case 4).
    ``target_velocity`` [m/s], if given, is each record's ẋ_d.
    """
    t_c = time_constant(com_height)
    x_gait, _ = periodic_gait(0.5, STEP_TIME, t_c)
    target = None if target_velocity is None else np.full(n, target_velocity)
    records = []
    for _ in range(steps):
        x0 = x_gait + rng.uniform(-0.01, 0.01, n)
        v0 = rng.uniform(0.45, 0.55, n)
        vf = end_velocity(x0, v0, STEP_TIME, t_c)
        v0_read = v0 + velocity_bias + noise * rng.standard_normal(n)
        vf_read = vf + velocity_bias + noise * rng.standard_normal(n)
        records.append(StepRecord(x0 + com_bias, v0_read, vf_read, -(x0 + com_bias), target_velocity=target))
    return records
