"""The realistic-noise study: Case 2 at robot-grade sensor noise, every controller at every knowledge level.

The paper ranks at 110 dB (σ_v = 1.4e-6 m/s); a robot's COM velocity estimate
is noisy to 1e-2 m/s or worse, 20-40 dB here. This study runs the paper's
Case 2 (exact model, the 6.2 ms filter) at several SNRs, for every
controller, with each of the robot's state estimators (``[robot]
state_estimator``: the same for every controller in a column — what the
robot knows about itself is a property of the robot), planning once per
step as the paper does and re-planning during the step. H-LIP without double
support, and ALIP on the point-mass angular momentum, are algebraically the
LIP policy: they are left out (:data:`LEFT_OUT`).

For each cell: the median over seeds of the true and the measured
steady-state error (mean |ẋ_f − ẋ_d| over the last 10 steps, a fallen seed
counting as infinite), the fraction of seeds that converged (held ±1 cm/s to
the end, at least the last 10 steps) and the fall rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from footplace.control import POLICIES, SAME_AS_LIP
from footplace.experiments.metrics import evaluate
from footplace.experiments.runner import simulate
from footplace.experiments.scenario import load_scenario
from footplace.experiments.tables import write_table_files
from footplace.sensing.estimators import ESTIMATORS

__all__ = ["NoiseStudy", "run_noise_study", "NOISE_LEVELS"]

NOISE_LEVELS = (20.0, 30.0, 40.0, 60.0)
"""SNRs of the study [dB]."""

REPLAN = (0.0, 0.05)
"""Re-planning periods compared [s] (0: once per step); re-planning stops 50 ms before touchdown."""

LEFT_OUT = SAME_AS_LIP
"""Controllers the study leaves out, and why: each would repeat the ``lip`` rows to rounding."""


@dataclass(frozen=True)
class NoiseStudy:
    """Rows of the study: one per SNR × estimator × re-planning × controller."""

    rows: tuple[dict, ...]
    seeds: int

    def to_markdown(self) -> str:
        """One table per SNR and re-planning setting: controllers × estimators, ranked per estimator."""
        out = [
            f"Case 2, {self.seeds} seeds; median true SSE [m/s] (rank within the column) / converged %; "
            "a fallen seed counts as ∞.\n"
        ]
        snrs = sorted({r["snr_db"] for r in self.rows}, reverse=True)
        for snr in snrs:
            for replan in sorted({r["replan_period"] for r in self.rows}):
                cell = [r for r in self.rows if r["snr_db"] == snr and r["replan_period"] == replan]
                levels = [e for e in ESTIMATORS if any(r["estimator"] == e for r in cell)]
                methods = sorted({r["method"] for r in cell})
                ranks = {}
                for level in levels:
                    column = sorted(
                        (r for r in cell if r["estimator"] == level), key=lambda r: _key(r["true_median"])
                    )
                    for rank, r in enumerate(column, 1):
                        ranks[(level, r["method"])] = rank
                plan = "once per step" if replan == 0 else f"re-planned every {replan * 1e3:.0f} ms"
                out.append(f"\n### {snr:g} dB, {plan}\n")
                out.append("| controller | " + " | ".join(levels) + " |")
                out.append("|---|" + "---:|" * len(levels))
                for method in methods:
                    cells = []
                    for level in levels:
                        r = next(r for r in cell if r["estimator"] == level and r["method"] == method)
                        fell = f" / {100 * r['fall_rate']:.0f} % fell" if r["fall_rate"] > 0 else ""
                        cells.append(
                            f"{_fmt(r['true_median'])} ({ranks[(level, method)]}) / "
                            f"{100 * r['converged']:.0f} %{fell}"
                        )
                    out.append(f"| `{method}` | " + " | ".join(cells) + " |")
        return "\n".join(out) + "\n"

    def write(self, out_dir) -> list[Path]:
        """``noise.md``, ``noise.csv``, ``noise.json`` in ``out_dir``."""
        return write_table_files(out_dir, "noise", list(self.rows), self.to_markdown())


def _key(value):
    return math.inf if value is None or not math.isfinite(value) else value


def _fmt(value) -> str:
    return "∞" if value is None or not math.isfinite(value) else f"{value:.2e}"


def _median(values, fell) -> float:
    return float(np.median(np.where(fell, np.inf, values)))


def run_noise_study(
    seeds: int = 100,
    snrs=NOISE_LEVELS,
    estimators=ESTIMATORS,
    replan=REPLAN,
    methods=None,
    scenario: str = "case2",
) -> NoiseStudy:
    """Run the study (one batch of ``seeds`` walkers per cell)."""
    methods = sorted(set(POLICIES) - set(LEFT_OUT)) if methods is None else list(methods)
    base = load_scenario(scenario)
    rows = []
    for snr in snrs:
        for estimator in estimators:
            for period in replan:
                sets = [
                    f"sensor.snr_db={float(snr)}",
                    f"robot.state_estimator={estimator!r}".replace("'", '"'),
                    f"walker.replan_period={float(period)}",
                    "walker.replan_lead=0.05",
                ]
                point = base.with_overrides(sets)
                for method in methods:
                    log = simulate([point] * seeds, method, seeds=list(range(seeds)))
                    m = evaluate(log)
                    rows.append(
                        {
                            "scenario": scenario,
                            "snr_db": float(snr),
                            "estimator": estimator,
                            "replan_period": float(period),
                            "method": method,
                            "true_median": _median(m.sse_true, m.fell),
                            "measured_median": _median(m.sse_measured, m.fell),
                            "converged": float(np.mean(np.isfinite(m.convergence_time))),
                            "fall_rate": float(np.mean(m.fell)),
                        }
                    )
    return NoiseStudy(tuple(rows), seeds)
