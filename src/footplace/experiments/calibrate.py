"""Calibration of the sensor chain's one free parameter.

The paper does not say which filter makes its "filtering delay". footplace
uses a first-order low-pass (time constant τ) and sets τ on one cell of
Table I, the fixed-LIP row of Case 2 (8.17e-2 m/s measured steady-state
error); every other cell is then a prediction. The error grows
monotonically with τ over the bracket, so bisection finds it.
"""

from __future__ import annotations

from dataclasses import dataclass

from footplace.experiments.metrics import evaluate
from footplace.experiments.runner import simulate
from footplace.experiments.scenario import load_scenario
from footplace.experiments.table import PAPER

__all__ = ["Calibration", "calibrate_lowpass"]


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate_lowpass`.

    Attributes:
        time_constant: τ that reproduces the target [s].
        target: the paper's error being matched [m/s].
        achieved: the LIP policy's measured error at that τ [m/s].
        shipped: τ in the shipped scenario [s], and ``shipped_error`` its error [m/s].
    """

    time_constant: float
    target: float
    achieved: float
    shipped: float
    shipped_error: float


def _lip_error(scenario, tau):
    log = simulate(scenario.with_overrides([f"sensor.lowpass_time_constant={tau!r}"]), "lip")
    return float(evaluate(log).sse_measured[0])


def calibrate_lowpass(case="case2", bracket=(0.001, 0.02), iterations=30) -> Calibration:
    """Bisect τ so the LIP policy's measured error in ``case`` matches Table I.

    Args:
        case: a shipped scenario whose LIP cell is the target (``case2``).
        bracket: (low, high) τ [s] enclosing the answer.
        iterations: bisection steps (30: τ to ~1e-11 s).
    """
    scenario = load_scenario(case)
    target = PAPER[case]["lip"]["sse"]
    low, high = bracket
    for _ in range(iterations):
        mid = 0.5 * (low + high)
        if _lip_error(scenario, mid) < target:
            low = mid
        else:
            high = mid
    tau = 0.5 * (low + high)
    shipped = scenario.sensor.lowpass_time_constant
    return Calibration(tau, target, _lip_error(scenario, tau), shipped, _lip_error(scenario, shipped))
