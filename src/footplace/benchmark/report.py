"""From per-seed rows to the tidy table, the summary and the leaderboard.

Statistics across seeds:

- ``<metric>_median``, ``<metric>_p90``: over the seeds that walked to the
  end (status ``ok``); a time that never came (never converged, never
  recovered) counts as +inf, so a median of ``inf`` means most of those
  seeds never got there.
- ``fall_rate``: share of seeds that fell; ``nonfinite_rate`` and
  ``error_rate``: shares frozen for a non-finite placement or lost to an
  exception (controller bugs, reported rather than crashing the sweep).
- ``sse_true_median_all``: median true steady-state error over *all* seeds,
  a seed that did not walk to the end counting as +inf: a controller cannot
  look good by falling. Rankings and the heat map use this one.
"""

from __future__ import annotations

import math

import numpy as np

from footplace.benchmark.tasks import BOOLEAN_METRICS, METRICS, normalize
from footplace.control import SAME_AS_LIP

__all__ = ["PAPER_CASES", "leaderboard", "quantile", "summarize", "tidy_table"]

PAPER_CASES = ("case2", "case3", "case4")
"""The paper's Table I cases with sensor imperfections: the leaderboard's first ranking."""

FLOAT_METRICS = tuple(m for m in METRICS if m not in BOOLEAN_METRICS)


def quantile(values, q: float) -> float:
    """Linear-interpolation quantile where NaN counts as +inf; NaN for no values."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return math.nan
    v = np.where(np.isnan(v), np.inf, v)
    if np.isfinite(v).all():
        return float(np.quantile(v, q))
    s = np.sort(v)
    position = q * (s.size - 1)
    low = int(math.floor(position))
    frac = position - low
    if frac == 0.0:
        return float(s[low])
    if not np.isfinite(s[low + 1]):
        return math.inf
    return float(s[low] + frac * (s[low + 1] - s[low]))


def tidy_table(frames, scenarios, controllers):
    """Concatenate task frames into one row per scenario × controller × seed.

    Rows are ordered by ``scenarios`` (names), then ``controllers``, then seed,
    whatever order the tasks finished in.
    """
    import pandas as pd

    table = normalize(pd.concat(list(frames), ignore_index=True))
    scenario_rank = {name: i for i, name in enumerate(scenarios)}
    controller_rank = {name: i for i, name in enumerate(controllers)}
    order = np.lexsort(
        (
            table["seed"].to_numpy(),
            table["controller"].map(controller_rank).to_numpy(),
            table["scenario"].map(scenario_rank).to_numpy(),
        )
    )
    return table.iloc[order].reset_index(drop=True)


def summarize(table):
    """One row per scenario × controller: seeds, rates, median and p90 of every metric."""
    import pandas as pd

    rows = []
    for (scenario, controller), group in table.groupby(["scenario", "controller"], sort=False):
        ok = group[group["status"] == "ok"]
        status = group["status"]
        row = {
            "scenario": scenario,
            "sweep": group["sweep"].iloc[0],
            "sweep_value": group["sweep_value"].iloc[0],
            "controller": controller,
            "com_height": group["com_height"].iloc[0],
            "step_time": group["step_time"].iloc[0],
            "seeds": len(group),
            "fall_rate": float((status == "fallen").mean()),
            "nonfinite_rate": float((status == "nonfinite").mean()),
            "error_rate": float((status == "error").mean()),
            "sse_true_median_all": quantile(_penalized(group, "sse_true"), 0.5),
        }
        for name in FLOAT_METRICS:
            values = ok[name].to_numpy(dtype=float)
            row[f"{name}_median"] = quantile(values, 0.5)
            row[f"{name}_p90"] = quantile(values, 0.9)
        rows.append(row)
    return pd.DataFrame(rows)


def _penalized(frame, metric):
    """``metric`` per seed, +inf where the seed did not walk to the end (or the metric is undefined)."""
    values = frame[metric].to_numpy(dtype=float)
    return np.where((frame["status"] == "ok").to_numpy() & ~np.isnan(values), values, np.inf)


def _fmt(value, digits=3) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if math.isinf(value):
        return "∞"
    if value == 0:
        return "0"
    if 1e-2 <= abs(value) < 1e3:
        return f"{value:.{digits}g}"
    return f"{value:.{digits - 1}e}"


def _pct(value) -> str:
    if value == 0:
        return "0"
    return f"{100 * value:.1f} %" if value >= 0.001 else f"{100 * value:.2f} %"


def _scores(table, controllers):
    """Per controller, pooled over the rows of ``table``."""
    out = {}
    for controller in controllers:
        rows = table[table["controller"] == controller]
        if rows.empty:
            continue
        status = rows["status"]
        out[controller] = {
            "sse_true_median": quantile(_penalized(rows, "sse_true"), 0.5),
            "sse_true_p90": quantile(_penalized(rows, "sse_true"), 0.9),
            "sse_measured_median": quantile(_penalized(rows, "sse_measured"), 0.5),
            "convergence_median": quantile(_penalized(rows, "convergence_time"), 0.5),
            "fall_rate": float((status == "fallen").mean()),
            "bug_rate": float(status.isin(["nonfinite", "error"]).mean()),
        }
    return out


def _order(scores):
    return sorted(
        scores,
        key=lambda c: (scores[c]["sse_true_median"], scores[c]["sse_true_p90"], scores[c]["fall_rate"]),
    )


UNRANKED = dict.fromkeys(SAME_AS_LIP, "lip")
"""Controllers shown but not ranked, and the one they equal
(:data:`footplace.control.SAME_AS_LIP`): ranking them would count one law
several times."""


def _section(title, scores, extra=None):
    extra = extra or {}
    extra_head = "".join(f" {h} |" for h in extra)
    lines = [
        f"## {title}",
        "",
        "| rank | controller | true SSE median [m/s] | true SSE p90 [m/s] | measured SSE median [m/s] "
        "| convergence median [s] | fall rate | non-finite / error |" + extra_head,
        "|---:|---|---:|---:|---:|---:|---:|---:|" + "---:|" * len(extra),
    ]
    rank = 0
    for controller in _order(scores):
        s = scores[controller]
        twin = UNRANKED.get(controller)
        if twin is None:
            rank += 1
        cells = [
            str(rank) if twin is None else f"(= `{twin}`)",
            f"`{controller}`",
            _fmt(s["sse_true_median"]),
            _fmt(s["sse_true_p90"]),
            _fmt(s["sse_measured_median"]),
            _fmt(s["convergence_median"]),
            _pct(s["fall_rate"]),
            _pct(s["bug_rate"]),
            *(column[controller] for column in extra.values()),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def leaderboard(table, summary, *, paper_cases=PAPER_CASES) -> str:
    """The markdown leaderboard: controllers ranked on the paper's cases and on every scenario.

    Ranked by the median true steady-state error pooled over seeds and
    scenarios, a seed that fell or failed counting as +inf (then by p90, then
    by fall rate). The all-scenario table adds each controller's mean rank
    over the scenarios (by ``sse_true_median_all``) and its wins (scenarios
    where it is best).
    """
    controllers = list(dict.fromkeys(table["controller"]))
    scenarios = list(dict.fromkeys(table["scenario"]))
    seeds = sorted(set(table.groupby(["scenario", "controller"]).size()))
    seeds_text = str(seeds[0]) if len(seeds) == 1 else f"{seeds[0]}-{seeds[-1]}"
    parts = [
        "# footplace benchmark leaderboard",
        "",
        f"{len(controllers)} controllers × {len(scenarios)} scenarios × {seeds_text} seeds. "
        "SSE: steady-state error |ẋ_f − ẋ_d| of the end-of-step velocity, mean over the last 10 steps, "
        "true (ground truth) and measured (what the robot's sensors report). Medians and p90 are pooled "
        "over seeds and scenarios; a seed that fell or failed counts as an infinite error (a median of ∞: "
        "at least half the seeds did; a p90 of ∞: at least a tenth). Convergence: first step end after "
        "which the true error stays within ±1 cm/s (∞: never). Non-finite / error: seeds lost to a "
        "controller bug (a non-finite placement or an exception).",
        "",
    ]
    paper = [c for c in paper_cases if c in scenarios]
    if paper:
        rows = table[table["scenario"].isin(paper)]
        parts.append(_section(f"Paper cases ({', '.join(paper)})", _scores(rows, controllers)))
    wide = summary.pivot(index="scenario", columns="controller", values="sse_true_median_all")
    wide = wide.reindex(index=scenarios, columns=controllers)
    ranks = wide.rank(axis=1, method="average")
    best = wide.min(axis=1)
    wins = {c: str(int(((wide[c] == best) & np.isfinite(best)).sum())) for c in controllers}
    mean_rank = {c: f"{ranks[c].mean():.2f}" for c in controllers}
    parts.append(
        _section(
            f"All {len(scenarios)} scenarios",
            _scores(table, controllers),
            {"mean rank": mean_rank, "wins": wins},
        )
    )
    return "\n".join(parts)
