"""Metrics: settle time, recovery after command changes and pushes."""

import dataclasses

import numpy as np
import pytest

from footplace.experiments import build_batch, evaluate, load_scenario, settle_time, simulate
from footplace.experiments.runner import run_batch


def test_settle_time_is_the_first_step_end_after_which_the_band_holds():
    t = np.array([0.5, 1.0, 1.5, 2.0, 2.5])
    err = np.array([[0.5, 0.0], [0.001, 0.0], [0.02, 0.0], [0.001, 0.0], [0.0, 0.3]])
    out = settle_time(err, t, tolerance=0.01)
    assert out[0] == 2.0 and np.isnan(out[1])


def _exact(*assignments):
    return load_scenario("case1").with_overrides(["walker.steps=40", *assignments])


def test_a_ramp_counts_as_one_command_change_measured_from_its_end():
    s = _exact('command.kind="ramp"', "command.times=[0.0, 5.0, 15.0]", "command.velocities=[0.2, 0.2, 0.8]")
    m = evaluate(simulate(s, "lip")).row(0)
    # the deadbeat LIP tracks every ramp step one step late, then is exact
    assert m["recovery_time"] == pytest.approx(0.5)
    assert m["sse_true"] < 1e-9


def test_command_steps_recovery_of_the_deadbeat_lip_is_one_step():
    s = _exact('command.kind="steps"', "command.times=[0.0, 8.0]", "command.velocities=[0.3, 0.7]")
    m = evaluate(simulate(s, "lip")).row(0)
    assert m["recovery_time"] == pytest.approx(0.5)


def test_push_recovery_is_finite_for_the_deadbeat_lip_and_nan_when_never_settled():
    s = _exact(
        "disturbance.push_count=2", "disturbance.push_velocity=0.3", "disturbance.push_window=[4.0, 14.0]"
    )
    batch = build_batch([s], "lip")
    m = evaluate(run_batch(batch), events=batch.push_times).row(0)
    assert 0 < m["recovery_time"] <= 1.5
    biased = s.with_overrides(["sensor.com_position_bias=-0.01"])
    batch = build_batch([biased], "lip")
    assert evaluate(run_batch(batch), events=batch.push_times).row(0)["recovery_time"] is None


def test_a_policy_believing_a_wrong_filter_is_configurable():
    right = load_scenario("case2")
    wrong = right.with_overrides(["model.filter_time_constant=0.0"])
    assert wrong.model.filter_time_constant == 0.0 and right.model.filter_time_constant is None
    err_right = evaluate(simulate(right, "online_lag")).row(0)["sse_true"]
    err_wrong = evaluate(simulate(wrong, "online_lag")).row(0)["sse_true"]
    assert err_right < 1e-3 < err_wrong


def test_the_recovery_table_counts_every_push_once_and_writes_no_nan(tmp_path):
    import json

    from footplace.experiments.recovery import run_recovery_table

    table = run_recovery_table(["sweeps/push_3x0p3"], methods=["lip", "online_robust"], seeds=4)
    by = {r["method"]: r for r in table.rows}
    for row in table.rows:
        assert row["pushes"] == 12  # 3 pushes × 4 seeds
        assert row["recovered"] + row["interrupted"] + row["failed"] + row["fell"] == 12
    # LIP's Case 2 error (8.8e-2 m/s, the filter's lag) never enters ±1 cm/s: no push recovers
    assert by["lip"]["recovered"] == 0 and by["lip"]["recovery_median"] is None
    assert by["online_robust"]["recovered"] >= 8 and by["online_robust"]["failed"] == 0
    text = table.to_markdown()
    assert "### `sweeps/push_3x0p3`" in text and "| `online_robust` | 12 |" in text
    files = table.write(tmp_path)
    assert sorted(f.name for f in files) == ["recovery.csv", "recovery.json", "recovery.md"]
    assert "NaN" not in (tmp_path / "recovery.json").read_text()
    json.loads((tmp_path / "recovery.json").read_text())


# -- per-event recoveries: order, kinds, falls, the JSON form ---------------------------------------


def _steady_log(steps=30):
    """A deadbeat LIP run of case1 (exact: zero true error at every step end)."""
    return simulate(load_scenario("case1").with_overrides([f"walker.steps={steps}"]), "lip")


def _with_target(log, target, error=0.0):
    """``log`` commanding ``target`` ``(steps, n, d)``, its end velocities ``target`` plus ``error``."""
    velocity = target + np.broadcast_to(error, target.shape)
    return dataclasses.replace(
        log, target_velocity=target, velocity_final=velocity, measured_velocity_final=velocity
    )


def test_recoveries_are_in_time_order_a_ramp_is_one_command_event_and_to_dict_names_them():
    from footplace.experiments import Outcome, recoveries

    log = _steady_log()
    target = log.target_velocity.copy()
    for s in (20, 21, 22):  # a three-step ramp: one command change, from the start of its last step
        target[s:] += 0.1
    error = np.zeros(30)
    error[22] = 0.05  # the ramp's end is off for one step: recovered at the end of step 23 (12 s)
    log = _with_target(log, target, error[:, None, None])
    got = recoveries(log, [[5.1]])  # a push in step 10, before the command change
    assert [(r.walker, r.kind, r.step, r.outcome) for r in got] == [
        (0, "push", 10, Outcome.RECOVERED),
        (0, "command", 22, Outcome.RECOVERED),
    ]
    assert [r.time for r in got] == [5.1, pytest.approx(11.0)]
    assert got[0].duration == pytest.approx(5.5 - 5.1) and got[1].duration == pytest.approx(12.0 - 11.0)
    assert got[0].to_dict() == {
        "kind": "push",
        "time": 5.1,
        "step": 10,
        "outcome": "recovered",
        "duration": got[0].duration,
    }
    failed = recoveries(_with_target(log, target, 0.05), [[5.1]])  # never back in the band
    assert [r.to_dict()["outcome"] for r in failed] == ["interrupted", "failed"]


def test_a_fall_ends_the_recovery_it_happens_in_and_never_the_one_before():
    from footplace.experiments import Outcome, recoveries

    log = _steady_log()
    error = np.zeros(30)
    error[10:] = 0.05  # never recovers
    log = _with_target(log, log.target_velocity, error[:, None, None])
    pushes = [[5.1, 8.1]]  # [s]: in steps 10 and 16

    def fell_in(step):
        status = log.status.copy()
        status[step:] = 1
        return recoveries(dataclasses.replace(log, status=status), pushes)

    in_step = fell_in(16)  # the step of push 2: push 1 was interrupted, push 2 ends in the fall
    assert [r.outcome for r in in_step] == [Outcome.INTERRUPTED, Outcome.FELL]
    assert in_step[1].duration == pytest.approx(8.5 - 8.1)  # to the end of the step it fell in
    later = fell_in(18)
    assert later[1].outcome == Outcome.FELL and later[1].duration == pytest.approx(9.5 - 8.1)
    first = recoveries(dataclasses.replace(log, status=np.ones_like(log.status)), [[0.2]])
    assert [(r.outcome, r.step) for r in first] == [(Outcome.FELL, 0)]  # fell in step 0
    assert first[0].duration == pytest.approx(0.5 - 0.2)
    assert first[0].to_dict()["outcome"] == "fell"
