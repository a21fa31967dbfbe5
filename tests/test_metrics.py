"""Metrics: settle time, recovery after command changes and pushes."""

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
