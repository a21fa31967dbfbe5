"""Slow tier: 100-seed Monte Carlo checks of the paper's cases (``make test-slow``)."""

import numpy as np
import pytest

from footplace.experiments import PAPER, evaluate, load_scenario, simulate

pytestmark = pytest.mark.slow

SEEDS = np.arange(100)
CASES = ("case2", "case3", "case4")


def _metrics(case, method):
    return evaluate(simulate([load_scenario(case)] * len(SEEDS), method, seeds=SEEDS))


@pytest.mark.parametrize("case", CASES)
def test_best_variant_meets_the_true_error_and_convergence_goal_on_every_seed(case):
    m = _metrics(case, "online_lag")
    assert not m.fell.any()
    assert np.max(m.sse_true) <= 1e-3
    assert np.max(m.convergence_time) <= 4.0


@pytest.mark.parametrize("case", CASES)
def test_paper_method_is_no_worse_than_published_on_every_seed(case):
    online, lip = _metrics(case, "online"), _metrics(case, "lip")
    assert np.max(online.sse_measured) <= PAPER[case]["online"]["sse"]
    assert np.all(online.sse_measured * 20 <= lip.sse_measured)


@pytest.mark.parametrize("case", CASES)
def test_a_noisier_sensor_keeps_every_online_walker_up(case):
    scenario = load_scenario(case).with_overrides(["sensor.snr_db=40"])
    m = evaluate(simulate([scenario] * len(SEEDS), "online", seeds=SEEDS))
    assert not m.fell.any()
    assert np.median(m.sse_true) < 2e-2  # measured: 8.5e-3 / 9.3e-3 / 8.7e-3
