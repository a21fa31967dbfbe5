"""Every input path of the API gives a typed, one-line error, and a rejected call changes nothing.

Issue 9 ("Every input path gives a typed, one-line error", "Bounded
resources"): for every registered controller, on one and two axes, each bad
``observe``/``plan`` call raises a :class:`FootplaceError` naming the field,
and the policy's ``__dict__`` pickles to the same bytes before and after. A
finite but absurd record cannot make a policy plan beyond the robot's reach.
Configurations whose time or memory would be unbounded are refused before
anything is allocated, and no RuntimeWarning leaks on the way.
"""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest

from footplace._validate import ResourceLimits
from footplace.control import POLICIES, LipPolicy, Policy, RobotKnowledge, StepRecord, Touchdown
from footplace.errors import ConfigError, FootplaceError, MeasurementError, UnknownNameError
from footplace.experiments import Scenario, load_scenario
from footplace.experiments.runner import build_batch, run_batch
from footplace.sensing import SensorChain
from footplace.sim import LipWalker, SagittalWalker, run_episode

N = 3
METHODS = sorted(POLICIES)


@pytest.fixture(autouse=True)
def _warnings_are_errors():
    """No RuntimeWarning (overflow, invalid value) may leak from any rejected input."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


def one_line(exc: BaseException) -> str:
    text = str(exc)
    assert "\n" not in text and len(text) < 400, text
    return text


def assert_rejected(call, field: str, kind=FootplaceError):
    with pytest.raises(kind) as info:
        call()
    text = one_line(info.value)
    assert field in text, text
    return info.value


def record(n=N, d=1, side=True, **changes):
    shape = (n,) if d == 1 else (n, d)
    fields = {
        "com_rel_stance": np.full(shape, -0.1),
        "velocity_initial": np.full(shape, 0.4),
        "velocity_final": np.full(shape, 0.5),
        "placement": np.full(shape, 0.1),
        "target_velocity": np.full(shape, 0.5),
        "stance_side": np.ones(n) if (d > 1 and side) else None,
    }
    fields.update(changes)
    return StepRecord(**fields)


def touchdown(n=N, d=1, **changes):
    shape = (n,) if d == 1 else (n, d)
    fields = {
        "com_rel_stance": np.full(shape, -0.1),
        "velocity": np.full(shape, 0.4),
        "target_velocity": np.full(shape, 0.5),
        "stance_side": np.ones(n) if d > 1 else None,
    }
    fields.update(changes)
    return Touchdown(**fields)


def warmed(method, axes):
    """A policy that has learned a little (so its state is not the initial one)."""
    policy = POLICIES[method](n=N, axes=axes)
    for k in range(8):
        policy.observe(
            record(d=axes, velocity_final=np.full((N,) if axes == 1 else (N, axes), 0.5 + 0.01 * k))
        )
        policy.plan(touchdown(d=axes))
    return policy


def bad_values():
    """What numpy would quietly take for a float, and what is not finite."""
    return {
        "string": lambda shape: np.full(shape, "0.5"),
        "bool": lambda shape: np.ones(shape, dtype=bool),
        "complex": lambda shape: np.full(shape, 0.5 + 1j),
        "datetime64": lambda shape: np.full(shape, np.datetime64("2024-01-01")),
        "nan": lambda shape: np.full(shape, np.nan),
        "inf": lambda shape: np.full(shape, -np.inf),
        "huge int": lambda shape: [10**400] * shape[0],
        "wrong shape": lambda shape: np.zeros((shape[0] + 1, *shape[1:])),
        "ragged": lambda shape: [[0.1], [0.1, 0.2]],
        "none": lambda shape: None,
    }


def rejected_observes(axes):
    shape = (N,) if axes == 1 else (N, axes)
    calls = []
    for field in ("com_rel_stance", "velocity_initial", "velocity_final", "placement", "target_velocity"):
        for label, make in bad_values().items():
            if field == "target_velocity" and label == "none":
                continue  # an absent target is allowed (except by lip_integral, tested below)
            calls.append(
                (
                    f"{field}-{label}",
                    field,
                    lambda p, f=field, m=make: p.observe(record(d=axes, **{f: m(shape)})),
                )
            )
    for label, valid in {
        "shape": np.ones(N + 1, bool),
        "nan": np.array([1.0, np.nan, 1.0]),
        "float": np.array([1.0, 0.0, 1.0]),
        "string": np.array(["yes"] * N),
        "int 2": np.array([1, 2, 0]),
    }.items():
        calls.append((f"valid-{label}", "valid", lambda p, v=valid: p.observe(record(d=axes), v)))
    calls.append(("tuple record", "record", lambda p: p.observe(tuple(record(d=axes).__dict__.values()))))
    calls.append(("dict record", "record", lambda p: p.observe(dict(record(d=axes).__dict__))))
    if axes > 1:
        calls.append(("side 0", "stance_side", lambda p: p.observe(record(d=axes, stance_side=np.zeros(N)))))
        calls.append(("side missing", "stance_side", lambda p: p.observe(record(d=axes, side=False))))
    return calls


def rejected_plans(axes):
    shape = (N,) if axes == 1 else (N, axes)
    calls = []
    for field in ("com_rel_stance", "velocity", "target_velocity"):
        for label, make in bad_values().items():
            calls.append(
                (
                    f"{field}-{label}",
                    field,
                    lambda p, f=field, m=make: p.plan(touchdown(d=axes, **{f: m(shape)})),
                )
            )
    calls.append(
        ("tuple touchdown", "touchdown", lambda p: p.plan(tuple(touchdown(d=axes).__dict__.values())))
    )
    calls.append(
        (
            "overflow",
            "velocity",
            lambda p: p.plan(
                touchdown(d=axes, velocity=np.full(shape, 1e308), com_rel_stance=np.full(shape, 1e308))
            ),
        )
    )
    if axes > 1:
        calls.append(
            ("side 2", "stance_side", lambda p: p.plan(touchdown(d=axes, stance_side=np.full(N, 2))))
        )
    return calls


@pytest.mark.parametrize("axes", [1, 2])
@pytest.mark.parametrize("method", METHODS)
def test_rejected_calls_name_the_field_and_change_nothing(method, axes):
    policy = warmed(method, axes)
    before = pickle.dumps(policy.__dict__)
    for label, field, call in [*rejected_observes(axes), *rejected_plans(axes)]:
        with pytest.raises(MeasurementError) as info:
            call(policy)
        text = one_line(info.value)
        assert field in text, (label, text)
        assert pickle.dumps(policy.__dict__) == before, f"{method}: {label} changed the state"


def test_lip_integral_needs_the_target_and_changes_nothing():
    policy = warmed("lip_integral", 1)
    before = pickle.dumps(policy.__dict__)
    assert_rejected(lambda: policy.observe(record(target_velocity=None)), "record.target_velocity")
    assert pickle.dumps(policy.__dict__) == before


# -- the robot's reach -------------------------------------------------------------------------


@pytest.mark.parametrize("axes", [1, 2])
@pytest.mark.parametrize("method", METHODS)
def test_an_absurd_record_cannot_plan_beyond_the_reach(method, axes):
    policy = POLICIES[method](n=N, axes=axes)
    alone = POLICIES[method](n=1, axes=axes)  # walker 0 on its own
    shape = (N,) if axes == 1 else (N, axes)
    huge = np.full(shape, 1e300)
    huge[0] = 0.4  # walker 0 sees ordinary data
    for _ in range(10):
        policy.observe(record(d=axes, velocity_final=huge, placement=huge))
        alone.observe(record(n=1, d=axes, velocity_final=huge[:1], placement=huge[:1]))
        placement = policy.plan(touchdown(d=axes))
        # the absurd walkers 1, 2 leave walker 0's plan bit-identical to that of a batch of one
        np.testing.assert_array_equal(placement[0], alone.plan(touchdown(n=1, d=axes))[0])
        length = np.abs(placement) if axes == 1 else np.hypot(placement[:, 0], placement[:, 1])
        assert np.all(length <= policy.robot.max_placement * (1 + 1e-15))
        assert policy.clamped.shape == (N,) and policy.clamped.dtype == bool
    assert not policy.clamped[0]


class Far(LipPolicy):
    """Plans 3 m ahead and 4 m to the left, whatever the state."""

    def place(self, x0, v0, vd):
        far = np.where(np.arange(self.batch) % self.axes == 0, 3.0, 4.0)
        return np.where(np.arange(self.batch) // self.axes == 1, far, self.lip_placement(x0, v0, vd))


def test_the_clamp_keeps_the_direction_and_is_reported():
    policy = Far(n=N, axes=2, lateral_frame="world", max_placement=1.0)
    placement = policy.plan(touchdown(d=2))
    np.testing.assert_allclose(placement[1], [0.6, 0.8], rtol=1e-15)  # 5 m → 1 m, direction kept
    np.testing.assert_array_equal(policy.clamped, [False, True, False])
    exact = LipPolicy(n=N, axes=2, lateral_frame="world").plan(touchdown(d=2))
    np.testing.assert_array_equal(placement[[0, 2]], exact[[0, 2]])  # bit-identical below the reach
    policy.reset()
    np.testing.assert_array_equal(policy.clamped, False)


def test_the_episode_logs_the_clamp():
    walker = SagittalWalker(n=N)
    log = walker.run(Far(n=N, max_placement=1.0), 4, 0.5)
    assert log.placement_clamped.shape == (4, N)
    np.testing.assert_array_equal(log.placement_clamped[:2, 1], True)  # then it falls (frozen: not planned)
    np.testing.assert_array_equal(log.placement_clamped[:, [0, 2]], False)
    np.testing.assert_array_equal(np.abs(log.placement[:2, 1, 0]), 1.0)
    ordinary = walker.run(LipPolicy(n=N), 4, 0.5)
    np.testing.assert_array_equal(ordinary.placement_clamped, False)


@pytest.mark.parametrize("value", [0.0, -1.0, np.inf, np.nan, "1", True, 1 + 0j])
def test_max_placement_is_validated(value):
    assert_rejected(lambda: RobotKnowledge(max_placement=value), "model.max_placement", ConfigError)


# -- construction -------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [10**30, 10**400, 1e30, 10**7, 0, -1, 2.5, "3", True, None])
def test_batch_size_is_bounded_and_typed(n):
    if n is None:
        return
    assert_rejected(lambda: LipPolicy(n=n), "n=", ConfigError)
    assert_rejected(lambda: LipWalker(n=n), "n=", ConfigError)


def test_a_batch_above_the_default_is_allowed_with_raised_limits():
    policy = LipPolicy(n=2_000_000, limits=ResourceLimits(walkers=3_000_000))
    assert policy.n == 2_000_000


@pytest.mark.parametrize("method", METHODS)
def test_com_height_values_disagreeing_with_n(method):
    assert_rejected(lambda: POLICIES[method](com_height=[1.2, 1.3], n=3), "model.com_height", ConfigError)
    assert POLICIES[method](com_height=[1.2, 1.3]).n == 2  # n inferred from the array


@pytest.mark.parametrize(
    "value", ["0.5", True, 1.2 + 1j, np.datetime64("2024-01-01"), [1.2, "x"], 10**400, np.nan, [[1.2]]]
)
@pytest.mark.parametrize("field", ["com_height", "step_time", "filter_time_constant"])
def test_knowledge_refuses_what_is_not_a_real_number(field, value):
    assert_rejected(lambda: RobotKnowledge(**{field: value}), f"model.{field}", ConfigError)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"com_height": 1e-300}, "model.com_height=1e-300"),
        ({"com_height": 1e300}, "model.com_height=1e+300"),
        ({"com_height": 0.01, "step_time": 100.0}, "model.step_time=100"),
        ({"gravity": 1e-320}, "gravity=1e-320"),
        ({"gravity": 1e300}, "gravity="),
        ({"gravity": "9.81"}, "gravity="),
    ],
)
def test_model_ranges_are_checked_up_front(kwargs, field):
    assert_rejected(lambda: LipPolicy(**kwargs), field, ConfigError)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"com_height": 1e-300}, "walker.com_height=1e-300"),
        ({"com_height": 0.01, "step_time": 100.0, "dt": 0.5}, "walker.step_time=100"),
        ({"gravity": 1e-320}, "gravity=1e-320"),
        ({"com_height": "1.2"}, "walker.com_height"),
        ({"pushes": {"3": 0.1}}, "pushes"),
        ({"pushes": {3.0: 0.1}}, "pushes"),
        ({"pushes": {-1: 0.1}}, "pushes"),
        ({"pushes": {3: "0.1"}}, "pushes[3]"),
        ({"pushes": [(3, 0.1)]}, "pushes"),
    ],
)
def test_walker_ranges_and_pushes(kwargs, field):
    assert_rejected(lambda: LipWalker(**kwargs), field, ConfigError)


def test_sagittal_walker_string_push_key():
    walker = SagittalWalker(n=2)
    assert_rejected(lambda: walker.run(LipPolicy(n=2), 2, pushes={"a": 0.1}), "pushes", ConfigError)
    assert_rejected(
        lambda: walker.run(LipPolicy(n=2), 2, pushes={3: [0.1, 0.2, 0.3]}), "pushes[3]", ConfigError
    )


@pytest.mark.parametrize("method", METHODS)
def test_integer_options_are_bounded(method):
    cls = POLICIES[method]
    ints = [
        f.name
        for f in __import__("dataclasses").fields(cls.Options)
        if isinstance(f.default, int) and not isinstance(f.default, bool)
    ]
    for name in ints:
        assert_rejected(lambda name=name: cls(**{name: 10**9}), f"policy.{method}.{name}", ConfigError)
        assert_rejected(lambda name=name: cls(**{name: 1e9}), f"policy.{method}.{name}", ConfigError)


def test_unknown_option_names_the_policy():
    assert_rejected(lambda: LipPolicy(k_fp=4), "k_fp", UnknownNameError)


# -- run_episode --------------------------------------------------------------------------------


def episode(n=2, steps=3, **kwargs):
    walker = LipWalker(n=n)
    return run_episode(walker, LipPolicy(n=n), SensorChain([], walker.dt), steps, 0.5, **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"target_velocity": np.zeros((7, 5))}, "walker.target_velocity"),
        ({"target_velocity": "0.5"}, "walker.target_velocity"),
        ({"target_velocity": True}, "walker.target_velocity"),
        ({"target_velocity": 0.5 + 1j}, "walker.target_velocity"),
        ({"lost_records": np.zeros((4, 3), bool)}, "lost_records"),
        ({"lost_records": np.array([[np.nan, 0.0]] * 3)}, "lost_records"),
        ({"lost_records": np.array([[1, 2]] * 3)}, "lost_records"),
        ({"lost_records": "yes"}, "lost_records"),
        ({"yaw_rate": "0.1"}, "walker.yaw_rate"),
    ],
)
def test_run_episode_arguments(kwargs, field):
    walker = LipWalker(n=2)
    target = kwargs.pop("target_velocity", 0.5)
    assert_rejected(
        lambda: run_episode(walker, LipPolicy(n=2), SensorChain([], walker.dt), 3, target, **kwargs),
        field,
        ConfigError,
    )


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: run_episode(LipWalker(), LipPolicy(), SensorChain([], 0.001), 10**12, 0.5), "walker.steps"),
        (lambda: run_episode(LipWalker(), LipPolicy(), SensorChain([], 0.001), 1e12, 0.5), "walker.steps"),
        (lambda: run_episode(LipWalker(dt=1e-12), LipPolicy(), SensorChain([], 1e-12), 2, 0.5), "walker.dt"),
        (
            lambda: run_episode(
                LipWalker(n=100_000), LipPolicy(n=100_000), SensorChain([], 0.001), 1000, 0.5
            ),
            "n=",
        ),
        (
            lambda: run_episode(
                LipWalker(n=1000), LipPolicy(n=1000), SensorChain([], 0.001), 1000, 0.5, trace=True
            ),
            "trace",
        ),
    ],
)
def test_run_episode_refuses_unbounded_runs_before_allocating(make, field):
    assert_rejected(make, field, ConfigError)


def test_limits_can_be_raised_by_the_caller():
    limits = ResourceLimits(ticks=10**8)
    walker = LipWalker(step_time=0.5, dt=1e-5)
    with pytest.raises(ConfigError):
        run_episode(walker, LipPolicy(), SensorChain([], 1e-5), 201, 0.5)
    log = run_episode(walker, LipPolicy(step_time=0.5), SensorChain([], 1e-5), 1, 0.5, limits=limits)
    assert log.velocity_final.shape == (1, 1, 1)


# -- scenarios and build_batch ------------------------------------------------------------------


def scenario_with(*assignments):
    return load_scenario("case1").with_overrides(list(assignments))


@pytest.mark.parametrize(
    ("assignment", "field"),
    [
        ("walker.com_height=1e-300", "walker.com_height=1e-300"),
        ("model.com_height=1e-300", "model.com_height=1e-300"),
        ("sensor.snr_db=-inf", "sensor.snr_db=-inf"),
        ("sensor.snr_db=-1000", "sensor.snr_db"),
        ("sensor.transport_delay=0.0025", "sensor.transport_delay=0.0025"),
        ("walker.target_velocity='0.5'", "walker.target_velocity"),
        ("walker.com_height=true", "walker.com_height"),
    ],
)
def test_scenario_ranges_name_the_field(assignment, field):
    assert_rejected(lambda: scenario_with(assignment), field, ConfigError)


def test_tiny_height_with_long_steps_names_both():
    exc = assert_rejected(
        lambda: scenario_with("walker.com_height=0.01", "model.com_height=0.01", "walker.step_time=100"),
        "walker.com_height=0.01",
        ConfigError,
    )
    assert "walker.step_time=100" in str(exc)


@pytest.mark.parametrize(
    ("assignments", "field"),
    [
        (["walker.steps=1e12"], "walker.steps"),
        (["walker.steps=1000000000000"], "walker.steps"),
        (["walker.dt=1e-12"], "walker.dt"),
        (["disturbance.push_count=1000000000"], "disturbance.push_count"),
        (["sensor.transport_delay=1e6"], "sensor.transport_delay"),
        (["policy.online.k_fp=1e9"], "policy.online.k_fp"),
        (["policy.online.k_fp=1000000000"], "policy.online.k_fp"),
        (["policy.online.k_vel=0"], "policy.online.k_vel"),
        (["policy.nosuch.k=5"], "policy.nosuch"),
        (["policy.lip.k_fp=4"], "policy.lip.k_fp"),
        (["policy.online.limits=5"], "policy.online.limits"),
    ],
)
def test_build_batch_refuses_before_allocating(assignments, field):
    # a float step count (1e12) is refused by the scenario itself, an integer one by build_batch
    assert_rejected(lambda: build_batch([scenario_with(*assignments)], "online"), field, FootplaceError)


def test_ten_million_walkers_are_refused_before_allocating():
    scenario = load_scenario("case1")
    assert_rejected(lambda: build_batch([scenario] * 10**7, "lip"), "n=", ConfigError)


def test_options_of_another_known_controller_are_checked_but_not_used():
    scenario = scenario_with("policy.lip_integral.integral_gain=0.5")
    batch = build_batch([scenario], "online")  # valid options of a controller not run: ignored
    assert batch.policy.name == "online"


def test_build_batch_passes_raised_limits_to_the_policy():
    scenario = scenario_with("walker.steps=3", "policy.online.k_fp=20000")
    with pytest.raises(ConfigError):
        build_batch([scenario], "online")
    batch = build_batch([scenario], "online", limits=ResourceLimits(policy_int=30_000))
    assert batch.policy.k_fp == 20_000
    assert run_batch(batch).placement_clamped.shape == (3, 1)


# -- shipped names cannot be shadowed -----------------------------------------------------------


def test_a_local_file_named_like_a_shipped_scenario_does_not_shadow_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "case2").write_text("not toml [[[")
    (tmp_path / "sweeps" / "lag_tau5ms").mkdir(parents=True)
    assert load_scenario("case2").name == "case2"
    assert load_scenario("case2") == load_scenario("case2")
    assert load_scenario("sweeps/lag_tau5ms").name.endswith("lag_tau5ms")
    with pytest.raises(FootplaceError):
        load_scenario("./case2")  # a path is a path: the local file, which is not TOML
    (tmp_path / "case2.toml").write_text('name = "mine"\nseed = 7\n')
    assert load_scenario("case2.toml").name == "mine"
    from pathlib import Path

    with pytest.raises(FootplaceError):
        load_scenario(Path("case2"))  # a Path object is always a path


# -- public hook names ---------------------------------------------------------------------------


def test_every_registered_policy_uses_the_public_hook_names():
    old = ("_plan", "_observe", "_reset", "_build", "_alpha", "_beta")
    for cls in POLICIES.values():
        for klass in cls.__mro__:
            if klass.__module__.startswith("footplace."):
                assert not any(name in vars(klass) for name in old), klass


def test_the_old_hook_names_still_work_with_a_warning():
    with pytest.warns(DeprecationWarning, match="place"):

        class Old(Policy):
            name = "old"

            def _plan(self, x0, v0, vd):
                return 0.25 * np.ones_like(x0)

            def _observe(self, record, valid):
                self.seen = True

    policy = Old(n=2)
    np.testing.assert_array_equal(policy.plan(0.0, 0.0, 0.0), [0.25, 0.25])
    policy.observe(record(n=2))
    assert policy.seen


def test_scenario_without_policy_table_is_fine():
    assert Scenario().policy == {}


@pytest.mark.parametrize(
    ("assignment", "field"),
    [
        ("policy.online.n=3", "policy.online.n"),
        ("policy.online.com_height=1.0", "policy.online.com_height"),
        ("policy.online.step_time=0.4", "policy.online.step_time"),
        ("policy.online.k_fp=0", "policy.online.k_fp=0"),
        ("policy.online.gain_fp=[]", "policy.online.gain_fp"),
        ("policy.online_robust.gate_sigmas=[1, 2]", "policy.online_robust.gate_sigmas"),
    ],
)
def test_policy_tables_name_the_controller(assignment, field):
    method = assignment.split(".")[1]
    assert_rejected(lambda: build_batch([scenario_with(assignment)], method), field, FootplaceError)


@pytest.mark.parametrize(
    ("assignment", "field"),
    [
        ("seed=99999999999999999999", "seed"),
        ("command.times=5", "command.times"),
        ("name=123", "name"),
        ("description={a=1}", "description"),
        ("disturbance.push_window=5", "disturbance.push_window"),
        ("disturbance.push_count=1e9", "disturbance.push_count"),
    ],
)
def test_scenario_values_of_the_wrong_type(assignment, field):
    assert_rejected(lambda: scenario_with(assignment), field, FootplaceError)


def test_every_shipped_scenario_fits_the_default_limits():
    from footplace.experiments import list_scenarios
    from footplace.experiments.resources import check_batch

    for name in list_scenarios():
        check_batch([load_scenario(name)])


# -- issue 17: a record marked invalid changes nothing, not even later placements -------------
@pytest.mark.parametrize("axes", [1, 2])
@pytest.mark.parametrize("method", METHODS)
def test_a_record_marked_invalid_changes_no_later_placement(method, axes):
    """lip_integral counted an invalid first record as the walk's first step (4 mm later)."""
    seen, fresh = POLICIES[method](n=1, axes=axes), POLICIES[method](n=1, axes=axes)
    seen.observe(record(n=1, d=axes, velocity_final=np.full((1, axes), 7.0)), valid=[False])
    for k in range(12):
        step = record(n=1, d=axes, velocity_final=np.full((1, axes), 0.4 + 0.01 * k))
        seen.observe(step)
        fresh.observe(step)
    np.testing.assert_array_equal(seen.plan(touchdown(n=1, d=axes)), fresh.plan(touchdown(n=1, d=axes)))
