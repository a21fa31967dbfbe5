"""The 3D study beside Table I: the paper's four cases on the 3D LIP walker, per axis.

:func:`run_table_3d` simulates the shipped ``3d/case1`` .. ``3d/case4``
scenarios (the sensor chain of each case on both axes, a commanded step width
of 0.2 m, alternating stance feet) with the fixed LIP, capture point (the
model-based law written around the commanded orbit) and the paper's online
policy, and :class:`Table3D` renders the per-axis steady-state errors and the
step-width error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from footplace.experiments.metrics import Metrics, evaluate
from footplace.experiments.runner import simulate
from footplace.experiments.scenario import Scenario, load_scenario
from footplace.experiments.tables import write_table_files

__all__ = ["CASES_3D", "Table3D", "run_table_3d"]

CASES_3D = ("3d/case1", "3d/case2", "3d/case3", "3d/case4")
METHODS_3D = ("lip", "capture_point", "online")
COLUMNS = (
    "sse_true_x",
    "sse_true_y",
    "sse_measured_x",
    "sse_measured_y",
    "step_width_error",
)


@dataclass(frozen=True)
class Table3D:
    """Results of the 3D study: ``metrics[method]`` has one walker per case."""

    scenarios: tuple[Scenario, ...]
    metrics: dict[str, Metrics]

    def rows(self) -> list[dict]:
        """One row per case and method: the per-axis errors [m/s] and step-width error [m]."""
        out = []
        for i, scenario in enumerate(self.scenarios):
            for method in METHODS_3D:
                m = self.metrics[method].row(i)
                row = {"case": scenario.name, "description": scenario.description, "method": method}
                row.update({key: m[key] for key in COLUMNS})
                row["fell"] = bool(m["fell"])
                out.append(row)
        return out

    def to_markdown(self) -> str:
        head = (
            "| case | method | true x [m/s] | true y [m/s] | measured x [m/s] | measured y [m/s] "
            "| step width [m] |"
        )
        lines = [head, "|---|---|---|---|---|---|---|"]
        for row in self.rows():
            cells = [_fmt(row[key]) for key in COLUMNS]
            lines.append(f"| {row['case']} | {row['method']} | " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"

    def write(self, out_dir) -> list[Path]:
        """Write ``table3d.md``, ``table3d.csv`` and ``table3d.json`` into ``out_dir``."""
        return write_table_files(out_dir, "table3d", self.rows(), self.to_markdown())


def _fmt(value) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    return f"{value:.3g}"


def run_table_3d() -> Table3D:
    """Simulate the four 3D cases with each of :data:`METHODS_3D` (one batch per method)."""
    scenarios = tuple(load_scenario(name) for name in CASES_3D)
    widths = [s.walker.step_width for s in scenarios]
    metrics = {method: evaluate(simulate(scenarios, method), step_width=widths) for method in METHODS_3D}
    return Table3D(scenarios, metrics)
