"""The ALIP baseline (angular momentum about the contact point): its formula, and LIP on the LIP walker.

Needs no mujoco: on the exact LIP walker the ALIP law with the point-mass
angular momentum L = m z_c ẋ is eq. (2) followed by eq. (9), so it must
give the LIP policy's placements to rounding.
"""

from __future__ import annotations

import numpy as np
import pytest

from footplace.control import POLICIES, AlipPolicy, make_policy
from footplace.control.alip import alip_end_momentum, alip_placement
from footplace.experiments import load_scenario, simulate
from footplace.models import end_velocity, relative_placement_for_velocity, time_constant


def test_alip_is_registered():
    assert POLICIES["alip"] is AlipPolicy
    assert isinstance(make_policy("alip", axes=2, n=3), AlipPolicy)


def test_the_momentum_maps_are_the_lip_maps_times_the_height():
    rng = np.random.default_rng(7)
    x0, v0, vd = rng.normal(0.0, 0.1, 50), rng.normal(0.4, 0.2, 50), rng.normal(0.4, 0.2, 50)
    height, step_time = rng.uniform(0.8, 1.3, 50), 0.45
    t_c = time_constant(height)
    # L⁻ / m = H ẋ_f: the ALIP's end momentum is the LIP's end velocity (eq. 2) times the height
    end = alip_end_momentum(x0, height * v0, step_time, height, t_c)
    np.testing.assert_allclose(end, height * end_velocity(x0, v0, step_time, t_c), rtol=1e-13)
    # and its placement is eq. (9)
    p = alip_placement(end, height * vd, step_time, height, t_c)
    np.testing.assert_allclose(
        p, relative_placement_for_velocity(end / height, vd, step_time, t_c), rtol=0, atol=1e-13
    )
    # deadbeat on the ALIP: from x_c⁺ = −p the next step ends at L_des
    np.testing.assert_allclose(
        alip_end_momentum(-p, end, step_time, height, t_c), height * vd, rtol=0, atol=5e-15
    )  # measured 4.4e-16


@pytest.mark.parametrize("name", ["case1", "case2", "case3", "3d/case2", "3d/lateral_push"])
def test_alip_equals_lip_on_the_lip_walker(name):
    scenario = load_scenario(name).with_overrides(["walker.steps=20"])
    alip, lip = simulate(scenario, "alip"), simulate(scenario, "lip")
    np.testing.assert_allclose(alip.placement, lip.placement, rtol=0, atol=1e-12)
    np.testing.assert_allclose(alip.velocity_final, lip.velocity_final, rtol=0, atol=1e-12)
    assert np.abs(lip.placement).max() > 0.05  # a real walk, not zeros
