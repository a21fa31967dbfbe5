"""3D walking on the LIP backend: the lateral axis through every layer (issue 6)."""

from __future__ import annotations

import numpy as np
import pytest

from footplace.control import POLICIES, LipPolicy, OnlineEstimationPolicy, StepRecord, Touchdown, make_policy
from footplace.errors import ConfigError, MeasurementError
from footplace.experiments import Scenario, evaluate, load_scenario, simulate
from footplace.models import lateral_target_velocity, propagate, time_constant
from footplace.sensing import SensorChain
from footplace.sim import Backend, LipWalker, run_episode

# Controllers whose law is exact on the ideal LIP in both axes. Raibert's fixed
# point is off the target on both axes (0.80 of it at the deadbeat gain).
EXACT_BOTH_AXES = sorted(set(POLICIES) - {"raibert"})
PAPER_MEASURED = {"3d/case2": 2.00e-4, "3d/case3": 2.80e-3, "3d/case4": 1.30e-3}
# measured online errors in 3D (README): Case 2 lateral 2.21e-4 exceeds the paper's
# sagittal 2.00e-4 by 10 % (the side-offset term's cost); tested at that real margin below
LATERAL_CASE2 = 2.3e-4


def run(name, method, **options):
    scenario = load_scenario(name)
    log = simulate(scenario, method, policy_options=options or None)
    return log, evaluate(log, step_width=[scenario.walker.step_width])


def test_lateral_target_is_the_period_two_orbit():
    t_c, step_time, width = time_constant(1.2), 0.5, 0.2
    end = lateral_target_velocity(0.0, width, 1, step_time, t_c)
    # a left-stance step starting with the COM w/2 right of the foot and the mirrored velocity
    y, v = propagate(-width / 2, -end, step_time, t_c)
    assert y == pytest.approx(-width / 2, abs=1e-12)  # time-symmetric: returns to w/2 right of the foot
    assert v == pytest.approx(end, abs=1e-12)
    assert end < 0  # sways back to the right at the end of a left step
    assert lateral_target_velocity(0.0, width, -1, step_time, t_c) == pytest.approx(-end)


@pytest.mark.parametrize("method", EXACT_BOTH_AXES)
def test_case1_3d_is_exact_in_both_axes(method):
    log, m = run("3d/case1", method)
    assert not m.fell[0]
    assert m.sse_true_x[0] <= 1e-9 and m.sse_true_y[0] <= 1e-9, (m.sse_true_x, m.sse_true_y)
    assert m.step_width_error[0] <= 1e-3  # the commanded 0.2 m step width, to 1 mm


@pytest.mark.parametrize("frame", ["stance", "world"])
@pytest.mark.parametrize("method, options", [("capture_point", {}), ("hlip", {"gain": [0.8, 0.3922778]})])
def test_orbit_laws_are_exact_in_3d_case1_with_the_commanded_step_width(method, options, frame):
    """Capture point and a non-deadbeat H-LIP are written around the commanded period-two orbit."""
    _, m = run("3d/case1", method, lateral_frame=frame, **options)
    # measured: capture point 8.0e-14 / 5.5e-15, H-LIP with K_1 = 0.8 7.8e-14 / 3.3e-15
    assert m.sse_true_x[0] <= 1e-12 and m.sse_true_y[0] <= 1e-12, (m.sse_true_x, m.sse_true_y)
    assert m.step_width_error[0] <= 1e-12


@pytest.mark.parametrize("method, options", [("capture_point", {}), ("hlip", {"gain": [0.8, 0.3922778]})])
def test_orbit_laws_need_the_step_width_they_are_told(method, options):
    """Told no step width, the law aims at the period-one orbit and misses the lateral sway."""
    import dataclasses

    from footplace.experiments.runner import build_batch, run_batch

    batch = build_batch([load_scenario("3d/case1")], method, policy_options=options)
    blind = make_policy(
        method, robot=dataclasses.replace(batch.robot, step_width=0.0), n=1, axes=2, **options
    )
    m = evaluate(run_batch(dataclasses.replace(batch, policy=blind)), step_width=[0.2])
    assert m.sse_true_x[0] <= 1e-12
    # capture point: S (1 − tanh(τ/2)) = 6.78e-2 m/s, the error of the period-one offset; H-LIP 9.4e-2
    assert m.sse_true_y[0] > 5e-2, m.sse_true_y


@pytest.mark.parametrize("name", sorted(PAPER_MEASURED))
def test_online_beats_lip_on_both_axes(name):
    _, lip = run(name, "lip")
    _, online = run(name, "online")
    assert not online.fell[0] and not lip.fell[0]
    for axis in ("x", "y"):
        ours = getattr(online, f"sse_measured_{axis}")[0]
        bound = LATERAL_CASE2 if (name, axis) == ("3d/case2", "y") else PAPER_MEASURED[name]
        assert ours <= bound, (axis, ours)
        assert ours * 10 <= getattr(lip, f"sse_measured_{axis}")[0], axis


def test_the_side_offset_absorbs_a_constant_lateral_bias():
    """Without the stance-side term a constant lateral COM offset alternates in the mirrored frame."""
    _, with_side = run("3d/case4", "online")
    _, without = run("3d/case4", "online", side_offset=False)
    assert with_side.sse_measured_y[0] <= 1.30e-3  # measured 6.4e-4
    assert without.sse_measured_y[0] > 0.1  # measured 0.22, LIP's 0.21


def test_frames_agree_with_the_side_offset_and_differ_without():
    _, stance = run("3d/case4", "online")
    _, world = run("3d/case4", "online", lateral_frame="world")
    assert world.sse_measured_y[0] == pytest.approx(stance.sse_measured_y[0], rel=1e-12)  # measured 8.6e-14
    _, stance = run("3d/case2", "online", side_offset=False)
    _, world = run("3d/case2", "online", side_offset=False, lateral_frame="world")
    assert world.sse_measured_y[0] > 10 * stance.sse_measured_y[0]  # the filter lag alternates in world


def test_sagittal_scenario_runs_on_one_axis_and_3d_case1_x_matches_it():
    sagittal = simulate(load_scenario("case1"), "lip")
    spatial = simulate(load_scenario("3d/case1"), "lip")
    assert sagittal.velocity_final.shape == (60, 1, 1) and spatial.velocity_final.shape == (60, 1, 2)
    # the LIP is isotropic and the axes decouple: the sagittal motion is the same
    np.testing.assert_allclose(  # measured: bit-identical
        spatial.velocity_final[..., 0], sagittal.velocity_final[..., 0], rtol=0, atol=1e-15
    )


def test_stance_side_alternates_and_feet_alternate_around_the_path():
    log, _ = run("3d/case1", "lip")
    np.testing.assert_array_equal(log.stance_side[:, 0], np.where(np.arange(60) % 2 == 0, 1, -1))
    feet_y = log.stance_foot[-10:, 0, 1]
    assert np.all(np.diff(np.sign(feet_y - feet_y.mean())) != 0)  # left, right, left, ...
    assert np.abs(np.diff(feet_y)) == pytest.approx(0.2, abs=1e-13)  # measured 9.7e-15


def test_lip_walker_is_a_backend():
    assert isinstance(LipWalker(n=2, axes=2), Backend)


def test_push_direction_reaches_the_lateral_axis():
    scenario = load_scenario("3d/case1")
    pushed = scenario.with_overrides(
        ["disturbance.push_count=1", "disturbance.push_direction=90.0", "disturbance.push_velocity=0.2"]
    )
    quiet = simulate(scenario, "lip")
    log = simulate(pushed, "lip")
    lateral = np.abs(log.velocity_final[..., 1] - quiet.velocity_final[..., 1]).max()
    sagittal = np.abs(log.velocity_final[..., 0] - quiet.velocity_final[..., 0]).max()
    assert lateral > 0.05 and sagittal < 1e-9


def test_turning_follows_the_commanded_heading():
    scenario = load_scenario("3d/turn")
    log = simulate(scenario, "lip_integral")
    feet = log.stance_foot[:, 0]
    chord = feet[2:] - feet[:-2]  # two steps: the chord's direction is the middle step's heading
    heading = np.unwrap(np.arctan2(chord[:, 1], chord[:, 0]))
    turned = heading[-1] - heading[-21]
    # measured: 5.9e-7 relative
    assert turned == pytest.approx(scenario.walker.yaw_rate * 20 * scenario.walker.step_time, rel=5e-6)


# -- bad input -----------------------------------------------------------------
@pytest.mark.parametrize(
    "assignment, field",
    [
        ("walker.target_velocity=[0.5, 0.1]", "walker.target_velocity"),
        ("sensor.com_position_bias=[0.0, 0.01]", "sensor.com_position_bias"),
        ("walker.step_width=0.2", "walker.step_width"),
        ("walker.yaw_rate=0.1", "walker.yaw_rate"),
    ],
)
def test_a_vector_or_3d_field_in_a_sagittal_scenario_is_rejected(assignment, field):
    with pytest.raises(ConfigError) as info:
        load_scenario("case1").with_overrides([assignment])
    assert info.value.field == field


@pytest.mark.parametrize(
    "assignment, field",
    [
        ("walker.step_width=-0.1", "walker.step_width"),
        ("walker.target_velocity=[0.5, 0.1, 0.0]", "walker.target_velocity"),
        ("walker.yaw_rate=nan", "walker.yaw_rate"),
        ("walker.yaw_rate=inf", "walker.yaw_rate"),
        ("walker.axes=3", "walker.axes"),
    ],
)
def test_bad_3d_fields_are_rejected(assignment, field):
    with pytest.raises(ConfigError) as info:
        load_scenario("3d/case1").with_overrides([assignment])
    assert info.value.field == field


def test_a_sagittal_policy_rejects_a_3d_touchdown_and_keeps_its_state():
    policy = OnlineEstimationPolicy(n=2)
    before = policy.estimator.theta.copy()
    with pytest.raises(MeasurementError) as info:
        policy.plan(Touchdown(np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2)), [1, -1]))
    assert info.value.field == "com_rel_stance"
    with pytest.raises(MeasurementError):
        policy.observe(StepRecord(np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2))))
    np.testing.assert_array_equal(policy.estimator.theta, before)


def test_a_mirrored_3d_policy_needs_the_stance_side():
    policy = LipPolicy(n=1, axes=2)
    with pytest.raises(MeasurementError) as info:
        policy.plan(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2)))
    assert info.value.field == "stance_side"
    with pytest.raises(MeasurementError):
        policy.plan(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2)), stance_side=[0])


def test_episode_rejects_a_policy_on_other_axes():
    walker = LipWalker(n=1, axes=2)
    with pytest.raises(ConfigError) as info:
        run_episode(walker, LipPolicy(n=1), SensorChain([], 0.001), 3, 0.5)
    assert info.value.field == "policy.axes"


def test_3d_scenario_round_trips_and_names_its_axes():
    scenario = load_scenario("3d/case4")
    assert scenario.walker.axes == 2 and scenario.sensor.com_position_bias == (-0.01, 0.01)
    again = Scenario.from_dict(scenario.to_dict())
    assert again == scenario


@pytest.mark.parametrize("frame", ["stance", "world"])
def test_every_controller_in_3d_plans_each_axis_as_in_1d(frame):
    """The LIP is isotropic: untrained, each axis of a 3D plan (either lateral frame; mirroring is
    a change of frame) is bit-identical to the 1D controller on that axis's measurements."""
    rng = np.random.default_rng(1)
    for method in POLICIES:
        policy = make_policy(method, n=3, axes=2, lateral_frame=frame)
        assert policy.alpha.shape == (3, 2, 3) and policy.beta.shape == (3, 2, 3)
        x0, v0, vd = rng.uniform(-0.6, 0.6, (3, 3, 2))  # (x0 | v0 | vd, walker, axis)
        out = policy.plan(Touchdown(x0, v0, vd, [1, -1, 1]))
        assert out.shape == (3, 2), method
        for axis in (0, 1):
            planar = make_policy(method, n=3).plan(x0[:, axis], v0[:, axis], vd[:, axis])
            np.testing.assert_array_equal(out[:, axis], planar, err_msg=f"{method} axis {axis}")
