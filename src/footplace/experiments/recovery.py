"""The per-push recovery table: how every controller comes back from every push.

:func:`run_recovery_table` runs push scenarios over many seeds and judges
each push on its own (:func:`~footplace.experiments.metrics.recoveries`):
recovered (with the time it took), interrupted by the next push first (with
the time it had), not recovered by the end of the run, or a fall. A
steady-state error over the last steps mixes these; this table separates
them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from footplace.control import POLICIES, SAME_AS_LIP
from footplace.experiments.metrics import Outcome, recoveries
from footplace.experiments.runner import build_batch, run_batch
from footplace.experiments.scenario import load_scenario
from footplace.experiments.tables import write_table_files

__all__ = ["PUSH_SCENARIOS", "RecoveryTable", "run_recovery_table"]

PUSH_SCENARIOS = ("sweeps/push_3x0p3", "3d/lateral_push")
"""The default scenarios: three ±0.3 m/s sagittal pushes, three ±0.2 m/s lateral ones in 3D."""


@dataclass(frozen=True)
class RecoveryTable:
    """One row per scenario × controller; see :meth:`rows`."""

    rows: tuple[dict, ...]
    seeds: int

    def to_markdown(self) -> str:
        """One table per scenario: controllers × outcome counts and recovery times."""
        out = [
            f"{self.seeds} seeds per cell; each push judged on its own: recovered (the true end-of-step "
            "error back within ±1 cm/s for good before the next push), interrupted (the next push came "
            "first), not recovered by the end of the run, or fell. Recovery times of the recovered pushes "
            "[s]; for the interrupted ones, the time they had.\n"
        ]
        for scenario in dict.fromkeys(r["scenario"] for r in self.rows):
            out.append(f"\n### `{scenario}`\n")
            out.append(
                "| controller | pushes | recovered | interrupted | not recovered | fell "
                "| recovery median [s] | recovery p90 [s] | interrupted after, median [s] |"
            )
            out.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
            for r in (r for r in self.rows if r["scenario"] == scenario):
                cells = [
                    str(r["pushes"]),
                    str(r["recovered"]),
                    str(r["interrupted"]),
                    str(r["failed"]),
                    str(r["fell"]),
                    _fmt(r["recovery_median"]),
                    _fmt(r["recovery_p90"]),
                    _fmt(r["interrupted_after_median"]),
                ]
                out.append(f"| `{r['method']}` | " + " | ".join(cells) + " |")
        return "\n".join(out) + "\n"

    def write(self, out_dir) -> list[Path]:
        """``recovery.md``, ``recovery.csv``, ``recovery.json`` in ``out_dir``."""
        return write_table_files(out_dir, "recovery", list(self.rows), self.to_markdown())


def _fmt(value) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.2f}"


def _quantile(values, q):
    """The q-quantile of ``values``, None (JSON null) when there are none."""
    return float(np.quantile(values, q)) if values else None


def run_recovery_table(scenarios=PUSH_SCENARIOS, methods=None, seeds: int = 100) -> RecoveryTable:
    """Run every controller on each push scenario over ``seeds`` seeds (one batch per cell).

    Args:
        scenarios: scenario names.
        methods: controller names (default: every built-in one but those that
            are ``lip`` by construction, :data:`~footplace.control.SAME_AS_LIP`).
        seeds: seeds 0 .. seeds − 1 per cell.
    """
    methods = [m for m in POLICIES if m not in SAME_AS_LIP] if methods is None else list(methods)
    rows = []
    for name in scenarios:
        scenario = load_scenario(name)
        for method in methods:
            log = run_batch(build_batch([scenario] * seeds, method, seeds=range(seeds)))
            pushes = [r for r in recoveries(log) if r.kind == "push"]
            done = [r.duration for r in pushes if r.outcome == Outcome.RECOVERED]
            cut = [r.duration for r in pushes if r.outcome == Outcome.INTERRUPTED]
            rows.append(
                {
                    "scenario": name,
                    "method": method,
                    "pushes": len(pushes),
                    "recovered": len(done),
                    "interrupted": len(cut),
                    "failed": sum(r.outcome == Outcome.FAILED for r in pushes),
                    "fell": sum(r.outcome == Outcome.FELL for r in pushes),
                    "recovery_median": _quantile(done, 0.5),
                    "recovery_p90": _quantile(done, 0.9),
                    "interrupted_after_median": _quantile(cut, 0.5),
                }
            )
    return RecoveryTable(tuple(rows), seeds)
