"""Metrics that cannot lie: each test here turns red on one deliberate bug (issue 8).

The bugs, each put in once to see its test fail: the SSE over ``slice(-11, -1)``
instead of the last 10 steps; convergence on the measured error instead of the
true one; ``lip_integral`` integrating against the wrong step's target; the
oracle placement aimed at the target of step n instead of n+1; a convergence
time reported for a run that only enters the band at its end.
"""

from __future__ import annotations

import csv
import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from footplace.control import LipIntegralPolicy, StepRecord
from footplace.errors import ConfigError
from footplace.experiments import evaluate, load_scenario, simulate
from footplace.experiments.export import STEP_COLUMNS, steps_table
from footplace.models import propagate, time_constant


def case1_log(steps=30, **sets):
    scenario = load_scenario("case1").with_overrides(
        [f"walker.steps={steps}", *(f"{k}={v}" for k, v in sets.items())]
    )
    return scenario, simulate(scenario, "lip")


def with_errors(log, true_error, measured_error=None):
    """A copy of ``log`` whose end velocities are the target plus the given errors ``(steps,)``."""
    target = log.target_velocity
    true = target + np.asarray(true_error, dtype=float)[:, None, None]
    measured = target + np.asarray(true_error if measured_error is None else measured_error)[:, None, None]
    return dataclasses.replace(log, velocity_final=true, measured_velocity_final=measured)


def test_sse_is_the_mean_over_exactly_the_last_ten_steps():
    _, log = case1_log()
    error = np.zeros(30)
    error[-1] = 0.1  # only the very last step is off: the mean over the last 10 is 0.01
    error[-11] = 5.0  # the step just before the window must not count
    m = evaluate(with_errors(log, error))
    assert m.sse_true[0] == pytest.approx(0.01, rel=1e-12)
    assert m.sse_measured[0] == pytest.approx(0.01, rel=1e-12)


def test_convergence_is_judged_on_the_true_error_not_the_measured_one():
    _, log = case1_log()
    true = np.full(30, 0.05)  # never within ±1 cm/s
    measured = np.zeros(30)  # the sensors say it converged at once
    assert np.isnan(evaluate(with_errors(log, true, measured)).convergence_time[0])
    assert evaluate(with_errors(log, measured, true)).convergence_time[0] == pytest.approx(0.5)


def test_a_run_that_only_ends_in_the_band_never_converged():
    _, log = case1_log()
    error = np.full(30, 0.05)
    error[-3:] = 0.0  # the last three steps inside the band: not a settled run
    assert np.isnan(evaluate(with_errors(log, error)).convergence_time[0])
    error[-10:] = 0.0  # the minimum tail, ten steps: converged at the first of them
    assert evaluate(with_errors(log, error)).convergence_time[0] == pytest.approx(log.time_end[-10])


def test_a_run_shorter_than_twice_the_sse_window_is_refused():
    scenario, log = case1_log()
    short = dataclasses.replace(log, velocity_final=log.velocity_final[:19], time_end=log.time_end[:19])
    with pytest.raises(ConfigError) as info:
        evaluate(short)
    assert info.value.field == "walker.steps" and info.value.value == 19


def test_the_oracle_placement_reaches_the_next_steps_target():
    """With a command change, p_ideal of step n must reach the target of step n+1 (eq. (9))."""
    scenario = load_scenario("sweeps/command_steps").with_overrides(["walker.steps=30"])
    log = simulate(scenario, "lip")
    t_c = time_constant(scenario.walker.com_height)
    T = scenario.walker.step_time
    _, v_next = propagate(-log.placement_ideal[:-1], log.velocity_final[:-1], T, t_c)
    np.testing.assert_allclose(v_next, log.target_velocity[1:], rtol=0, atol=1e-12)
    assert np.any(log.target_velocity[1:] != log.target_velocity[:-1])  # the schedule does change


def test_the_integrator_sums_each_steps_error_against_that_steps_target():
    policy = LipIntegralPolicy(n=1, integral_gain=0.25, integral_limit=10.0)
    targets = [0.5, 0.6, 0.2, 0.4]
    finals = [0.45, 0.7, 0.1, 0.4]
    for target, final in zip(targets, finals, strict=True):
        policy.observe(StepRecord([0.0], [0.3], [final], [0.1], target_velocity=[target]))
    # the first record is skipped (the policy did not place the foot that began it)
    expected = sum(f - t for f, t in zip(finals[1:], targets[1:], strict=True))
    assert policy.integral[0] == pytest.approx(expected, abs=1e-15)


def test_the_episode_hands_each_record_the_target_of_its_own_step():
    scenario = load_scenario("sweeps/command_steps").with_overrides(["walker.steps=30"])
    log = simulate(scenario, "lip_integral")
    seen = []

    class Spy(LipIntegralPolicy):
        def observe(self, record, valid=None):
            seen.append(float(np.ravel(record.target_velocity)[0]))
            super().observe(record, valid)

    from footplace.control import POLICIES

    POLICIES["spy_integral"] = Spy
    try:
        simulate(scenario, "spy_integral")
    finally:
        del POLICIES["spy_integral"]
    np.testing.assert_array_equal(seen, log.target_velocity[:-1, 0, 0])  # record of step j → target j


def test_steps_table_recomputes_the_metrics():
    scenario = load_scenario("case2")
    log = simulate(scenario, "online")
    rows = steps_table(log)
    assert list(rows[0]) == list(STEP_COLUMNS)
    final = np.array([r["velocity_final_true"] for r in rows])
    target = np.array([r["target_velocity"] for r in rows])
    assert np.mean(np.abs(final - target)[-10:]) == pytest.approx(evaluate(log).sse_true[0], rel=1e-12)


def test_steps_csv_from_the_command_line(tmp_path):
    out = tmp_path / "steps.csv"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "footplace.cli",
            "simulate",
            "--scenario",
            "3d/case2",
            "--method",
            "lip",
            "--steps-csv",
            str(out),
            "--json",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    with open(out) as file:
        rows = list(csv.DictReader(file))
    assert len(rows) == 120 and {r["axis"] for r in rows} == {"x", "y"}
    y = [r for r in rows if r["axis"] == "y"]
    assert float(y[0]["target_velocity"]) == -float(y[1]["target_velocity"])  # the sway alternates
