"""Table I of the paper: four cases × {fixed LIP, online estimation}.

:func:`run_table_one` simulates the shipped ``case1`` .. ``case4`` scenarios
(each method as one batch of four walkers), and :class:`TableOne` renders
the measured cells beside the paper's, with the issue's acceptance checks.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

from footplace.experiments.metrics import Metrics, evaluate
from footplace.experiments.runner import simulate
from footplace.experiments.scenario import Scenario, load_scenario
from footplace.models import nominal_alpha, nominal_beta
from footplace.sim import StepLog

__all__ = ["CASES", "METHODS", "PAPER", "TableOne", "run_table_one"]

CASES = ("case1", "case2", "case3", "case4")
METHODS = ("lip", "online")

# Table I as printed; Case 1's LIP β2 is printed "-1.78", a misprint of -0.178
# (paper-notes.md), corrected here.
PAPER = {
    "case1": {
        "lip": {"sse": 0.0, "alpha": (5.63, 2.21, 0.0), "beta": (0.392, -0.178, 0.0)},
        "online": {"sse": 0.0, "alpha": (5.63, 2.21, -2.42e-4), "beta": (0.392, -0.178, -4.37e-5)},
    },
    "case2": {
        "lip": {"sse": 8.17e-2, "alpha": (5.63, 2.21, 0.0), "beta": (0.392, -0.178, 0.0)},
        "online": {"sse": 2.00e-4, "alpha": (5.63, 2.21, 2.00e-2), "beta": (0.392, -0.178, 3.66e-3)},
    },
    "case3": {
        "lip": {"sse": 5.56e-2, "alpha": (4.98, 2.08, 0.0), "beta": (0.418, -0.201, 0.0)},
        "online": {"sse": 2.80e-3, "alpha": (4.98, 2.08, 1.84e-2), "beta": (0.418, -0.201, 2.88e-3)},
    },
    "case4": {
        "lip": {"sse": 0.280, "alpha": (5.63, 2.21, 0.0), "beta": (0.392, -0.176, 0.0)},
        "online": {"sse": 1.30e-3, "alpha": (5.63, 2.21, 7.51e-2), "beta": (0.392, -0.176, 1.24e-2)},
    },
}

LIP_TOLERANCE = 0.35
"""Accepted relative deviation of the LIP row in Cases 2-4 (the issue's ±35 %)."""


@dataclass(frozen=True)
class TableOne:
    """Results of the Table I study.

    Attributes:
        scenarios: the four cases, in order.
        logs: ``{method: StepLog}`` (walker i = case i+1), with tick traces.
        metrics: ``{method: Metrics}``.
    """

    scenarios: tuple[Scenario, ...]
    logs: dict[str, StepLog]
    metrics: dict[str, Metrics]

    def rows(self) -> list[dict]:
        """One dict per case × method: our cells, the paper's, and the checks."""
        rows = []
        for i, scenario in enumerate(self.scenarios):
            for method in METHODS:
                m, log = self.metrics[method].row(i), self.logs[method]
                paper = PAPER.get(scenario.name, {}).get(method)
                alpha, beta = log.alpha[-1, i, 0], log.beta[-1, i, 0]
                row = {
                    "case": scenario.name,
                    "description": scenario.description,
                    "method": method,
                    "sse_measured": m["sse_measured"],
                    "sse_true": m["sse_true"],
                    "convergence_time": m["convergence_time"],
                    "placement_error": m["placement_error"],
                    "fell": m["fell"],
                    "alpha": [float(a) for a in alpha],
                    "beta": [float(b) for b in beta],
                    "alpha0": nominal_alpha(scenario.model.com_height, scenario.walker.step_time).tolist(),
                    "beta0": nominal_beta(scenario.model.com_height, scenario.walker.step_time).tolist(),
                    "paper_sse": None if paper is None else paper["sse"],
                    "paper_alpha": None if paper is None else list(paper["alpha"]),
                    "paper_beta": None if paper is None else list(paper["beta"]),
                }
                row["check"] = _check(row)
                rows.append(row)
        return rows

    def to_markdown(self) -> str:
        """The table as GitHub markdown, ours beside the paper's."""
        head = (
            "| case | method | SSE measured [m/s] | paper | ours/paper | SSE true [m/s] "
            "| conv. [s] | placement err. [m] | α (ours) | α (paper) | β (ours) | β (paper) | check |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
        )
        lines = []
        for r in self.rows():
            ratio = "" if not r["paper_sse"] else f"{r['sse_measured'] / r['paper_sse']:.2f}"
            cells = [
                r["case"],
                r["method"],
                _fmt(r["sse_measured"]),
                _fmt(r["paper_sse"]),
                ratio,
                _fmt(r["sse_true"]),
                _fmt(r["convergence_time"], ".1f"),
                _fmt(r["placement_error"]),
                *(_vec(r[key]) for key in ("alpha", "paper_alpha", "beta", "paper_beta")),
                r["check"],
            ]
            lines.append("| " + " | ".join(cells) + " |")
        return head + "\n".join(lines) + "\n"

    def to_csv(self) -> str:
        """Flat CSV, one row per case × method (vectors as three columns)."""
        buffer = io.StringIO()
        rows = self.rows()
        flat = []
        for r in rows:
            f = {k: v for k, v in r.items() if not isinstance(v, list)}
            for key in ("alpha", "beta", "alpha0", "beta0", "paper_alpha", "paper_beta"):
                for j in range(3):
                    f[f"{key}{j + 1}"] = None if r[key] is None else r[key][j]
            flat.append(f)
        writer = csv.DictWriter(buffer, fieldnames=list(flat[0]))
        writer.writeheader()
        writer.writerows(flat)
        return buffer.getvalue()

    def write(self, out_dir) -> list[Path]:
        """Write ``table.md``, ``table.csv`` and ``table.json`` into ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        files = {
            "table.md": self.to_markdown(),
            "table.csv": self.to_csv(),
            "table.json": json.dumps(self.rows(), indent=2) + "\n",
        }
        for name, text in files.items():
            (out / name).write_text(text)
        return [out / name for name in files]


def _check(row) -> str:
    """The issue's expectations for this cell: 'ok', a reason, or '' (none apply)."""
    paper = row["paper_sse"]
    if paper is None or row["fell"]:
        return "fell" if row["fell"] else ""
    if row["method"] == "lip":
        if paper == 0:
            return "ok" if row["sse_measured"] < 1e-9 else "not zero"
        dev = row["sse_measured"] / paper - 1
        return "ok" if abs(dev) <= LIP_TOLERANCE else f"off by {dev:+.0%}"
    problems = []
    if paper == 0:
        if row["sse_measured"] > 1e-9:
            problems.append("not zero")
    else:
        if row["sse_measured"] > paper:
            problems.append("worse than paper")
        for key in ("alpha", "beta"):
            ours, theirs = row[key][2], row[f"paper_{key}"][2]
            same_sign = math.copysign(1, ours) == math.copysign(1, theirs)
            same_order = ours != 0 and abs(math.log10(abs(ours) / abs(theirs))) < 1
            if not (same_sign and same_order):
                problems.append(f"{key}3 sign/order")
    return "ok" if not problems else ", ".join(problems)


def _fmt(value, spec=".3g") -> str:
    if value is None:
        return "–"
    if isinstance(value, float) and value != 0 and spec == ".3g":
        return f"{value:.3g}" if 1e-3 <= abs(value) < 1e3 else f"{value:.2e}"
    return format(value, spec)


def _vec(values) -> str:
    if values is None:
        return "–"
    return "[" + ", ".join(_fmt(float(v)) for v in values) + "]"


def run_table_one(*, trace=True) -> TableOne:
    """Simulate Table I: each method on the four shipped cases as one batch."""
    scenarios = tuple(load_scenario(name) for name in CASES)
    logs = {m: simulate(scenarios, m, trace=trace) for m in METHODS}
    metrics = {m: evaluate(log) for m, log in logs.items()}
    return TableOne(scenarios, logs, metrics)
