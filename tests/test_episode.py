"""The episode loop: one touchdown protocol for every backend, with optional re-planning."""

from __future__ import annotations

import numpy as np
import pytest

from footplace.control import LipPolicy, OnlineEstimationPolicy
from footplace.errors import ConfigError
from footplace.experiments import evaluate, load_scenario, simulate
from footplace.sensing import SensorChain
from footplace.sim import LipWalker, Status, run_episode


def replanned(name, method, period=0.05, lead=0.05, sets=()):
    scenario = load_scenario(name).with_overrides(
        [*sets, f"walker.replan_period={period}", f"walker.replan_lead={lead}"]
    )
    return evaluate(simulate(scenario, method))


def test_replanning_with_exact_sensing_changes_nothing_for_the_lip_policy():
    """Φ(−t) maps the fresh measurement back to the touchdown state exactly: the same plan."""
    once = simulate(load_scenario("case1"), "lip")
    scenario = load_scenario("case1").with_overrides(["walker.replan_period=0.05", "walker.replan_lead=0.05"])
    again = simulate(scenario, "lip")
    np.testing.assert_allclose(again.velocity_final, once.velocity_final, rtol=0, atol=1e-12)
    np.testing.assert_allclose(again.placement, once.placement, rtol=0, atol=1e-12)


def test_replanning_shortens_the_horizon_that_multiplies_the_filter_lag():
    # Case 2: the LIP policy's error comes from the lagged reading at touchdown (8.2e-2 m/s);
    # re-planning until 50 ms before touchdown reads fresher states (measured: 2.2e-2)
    once = evaluate(simulate(load_scenario("case2"), "lip"))
    fresh = replanned("case2", "lip")
    assert fresh.sse_measured[0] < 0.5 * once.sse_measured[0]


def test_replanning_is_configured_and_checked():
    with pytest.raises(ConfigError) as info:
        load_scenario("case1").with_overrides(["walker.replan_period=0.05", "walker.replan_lead=0.6"])
    assert info.value.field == "walker.replan_lead"
    with pytest.raises(ConfigError) as info:
        load_scenario("case1").with_overrides(["walker.replan_period=-1.0"])
    assert info.value.field == "walker.replan_period"


def test_a_policy_that_returns_nan_is_frozen_not_propagated():
    class NaNPolicy(LipPolicy):  # a buggy plan() that bypasses the base class's fallback
        def plan(self, touchdown, *args, **kwargs):
            out = np.array(super().plan(touchdown, *args, **kwargs))
            out[1] = np.nan
            return out

    walker = LipWalker(n=2, initial_velocity=0.3)
    log = run_episode(walker, NaNPolicy(n=2), SensorChain([], 0.001), 5, 0.5)
    assert log.status[0, 1] == Status.NONFINITE_PLACEMENT and log.status[-1, 0] == Status.WALKING
    assert np.isfinite(log.velocity_final).all()


def test_lost_records_never_reach_the_policy():
    walker = LipWalker(n=2, initial_velocity=0.2)
    lost = np.zeros((8, 2), bool)
    lost[:, 1] = True
    log = run_episode(walker, OnlineEstimationPolicy(n=2), SensorChain([], 0.001), 8, 0.5, lost_records=lost)
    alpha = log.alpha[-1]
    np.testing.assert_array_equal(alpha[1], LipPolicy(n=1).alpha0[0])  # never learned
    assert not np.array_equal(alpha[0], alpha[1])


def test_trace_has_every_tick_on_every_axis():
    walker = LipWalker(n=3, axes=2, initial_com_rel_stance=[0.0, -0.1])
    log = run_episode(walker, LipPolicy(n=3, axes=2), SensorChain([], 0.001), 2, [0.5, 0.0], trace=True)
    assert log.trace.velocity.shape == (1001, 3, 2)
    np.testing.assert_array_equal(log.trace.velocity[500], log.velocity_final[0])  # end of step 0


def test_turning_needs_two_axes_and_a_finite_rate():
    with pytest.raises(ConfigError) as info:
        run_episode(LipWalker(n=1), LipPolicy(n=1), SensorChain([], 0.001), 2, 0.5, yaw_rate=0.1)
    assert info.value.field == "walker.yaw_rate"
    with pytest.raises(ConfigError) as info:
        run_episode(
            LipWalker(n=1, axes=2), LipPolicy(n=1, axes=2), SensorChain([], 0.001), 2, 0.5, yaw_rate=np.nan
        )
    assert info.value.field == "walker.yaw_rate"
