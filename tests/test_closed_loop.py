"""Tier 3: the paper's four cases in closed loop (Table I)."""

import math

import numpy as np
import pytest

from footplace.experiments import PAPER, evaluate, load_scenario, run_table_one, simulate


@pytest.fixture(scope="module")
def table():
    return run_table_one(trace=False)


def _cell(table, case, method):
    i = [s.name for s in table.scenarios].index(case)
    return table.metrics[method].row(i), table.logs[method], i


def test_case1_both_methods_reach_the_target_exactly(table):
    for method in ("lip", "online"):
        m, _, _ = _cell(table, "case1", method)
        assert m["sse_true"] < 1e-9 and m["sse_measured"] < 1e-9
        assert m["convergence_time"] == pytest.approx(1.0)  # deadbeat: end of step 1


def test_case2_lip_row_is_calibrated_within_3_percent(table):
    m, _, _ = _cell(table, "case2", "lip")
    # the filter time constant is calibrated on this cell: measured 0.0822 vs 0.0817 (+0.6 %)
    assert m["sse_measured"] == pytest.approx(PAPER["case2"]["lip"]["sse"], rel=0.03)


@pytest.mark.parametrize(
    ("case", "rel"),
    [
        ("case3", 0.35),  # measured 0.0425 vs 0.0556 (−24 %)
        ("case4", 0.15),  # measured 0.2925 vs 0.28 (+4.5 %)
    ],
)
def test_lip_row_predicted_from_the_calibration(table, case, rel):
    m, _, _ = _cell(table, case, "lip")
    assert m["sse_measured"] == pytest.approx(PAPER[case]["lip"]["sse"], rel=rel)


@pytest.mark.parametrize("case", ["case2", "case3", "case4"])
def test_online_measured_error_20x_below_lip_and_no_worse_than_paper(table, case):
    online, _, _ = _cell(table, case, "online")
    lip, _, _ = _cell(table, case, "lip")
    assert online["sse_measured"] * 20 <= lip["sse_measured"]
    assert online["sse_measured"] <= PAPER[case]["online"]["sse"]
    assert not online["fell"] and not lip["fell"]


@pytest.mark.parametrize("case", ["case2", "case3", "case4"])
def test_online_alpha3_beta3_same_sign_and_order_as_paper(table, case):
    _, log, i = _cell(table, case, "online")
    log = log.axis(0)  # the sagittal axis: alpha, beta (steps, n, 3)
    for key, ours in (("alpha", log.alpha[-1, i, 2]), ("beta", log.beta[-1, i, 2])):
        theirs = PAPER[case]["online"][key][2]
        assert math.copysign(1, ours) == math.copysign(1, theirs)
        assert abs(math.log10(abs(ours / theirs))) < 1


@pytest.mark.parametrize("case", ["case2", "case3", "case4"])
def test_true_error_keeps_the_sensor_lag_floor(table, case):
    """The estimator drives the *measured* velocity to the target; the true one
    keeps the filter's lag bias (a few mm/s), well inside ±1 cm/s."""
    m, _, _ = _cell(table, case, "online")
    assert 1e-3 < m["sse_true"] < 1e-2
    assert m["convergence_time"] <= 12.0


def test_batch_equals_single_walker_runs():
    scenarios = [load_scenario(f"case{i}") for i in range(1, 5)]
    batch = simulate(scenarios, "online")
    for i, scenario in enumerate(scenarios):
        alone = simulate(scenario, "online")
        np.testing.assert_array_equal(
            batch.measured_velocity_final[:, i], alone.measured_velocity_final[:, 0]
        )
        np.testing.assert_array_equal(batch.beta[:, i], alone.beta[:, 0])


def test_noise_reaches_the_policy_and_depends_on_the_seed():
    scenario = load_scenario("case2").with_overrides(["sensor.snr_db=40", "sensor.lowpass_time_constant=0"])
    a, b = simulate([scenario, scenario], "lip", seeds=[1, 2]).axis(0).measured_velocity_final.T
    assert not np.array_equal(a, b)
    c = simulate(scenario, "lip", seeds=[1]).axis(0).measured_velocity_final[:, 0]
    np.testing.assert_array_equal(a, c)


def test_metrics_of_the_ideal_lip_case():
    log = simulate(load_scenario("case1"), "lip")
    m = evaluate(log).row(0)
    assert m["placement_error"] < 1e-12
    assert m["fell"] is False


def test_calibration_recovers_the_shipped_filter_time_constant():
    from footplace.experiments import calibrate_lowpass

    c = calibrate_lowpass(iterations=14)  # τ to ~1e-6 s
    assert c.time_constant == pytest.approx(c.shipped, rel=0.01)
    assert c.achieved == pytest.approx(c.target, rel=0.01)
    assert c.shipped_error == pytest.approx(c.target, rel=0.10)
