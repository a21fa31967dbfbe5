"""The regret leaderboard: every controller against the best one in each cell.

A *cell* is one scenario. Its score for a controller is

* the median over **all** seeds of the true steady-state error
  ``sse_true`` [m/s], a seed that fell or failed counting as +inf
  (``sse_true_median_all`` of the summary); or, in a *push cell* (a
  scenario with pushes),
* the median over all seeds of ``recovery_time`` [s], the longest time from a
  push until the true error re-entered ±1 cm/s for good, a seed that fell,
  failed or never recovered counting as +inf.

A controller's regret in a cell is its score over the cell's best score,

    ρ = max(s, f) / max(s*, f),    s* = min over the controllers of s,

with a floor f below which scores are not told apart (1e-6 m/s for errors,
the same as the heat map's; one step time for recoveries, the resolution of
the metric): ρ = 1 for the best, ρ = ∞ where the controller's median seed
fell or never recovered, and the cell is unscored (ρ undefined) where every
controller's did. The board gives, per controller, its worst ρ and its
geometric mean over the scored cells, the cells within 1.25x of the best,
and its falls.
"""

from __future__ import annotations

import math

import numpy as np

from footplace.control import SAME_AS_LIP

__all__ = ["ERROR_FLOOR", "TOLERANCE", "cell_scores", "regret_board", "regret_ratios"]

ERROR_FLOOR = 1e-6
"""Errors below this are equal in the regret [m/s] (exact cases differ only by rounding there)."""

TOLERANCE = 1.25
"""A controller is "within" a cell when its regret is at most this."""


def _median_all(values, ok) -> float:
    v = np.where(ok & ~np.isnan(values), values, np.inf)
    return float(np.median(v)) if v.size else math.nan


def cell_scores(table, push_cells=()):
    """Scores ``(cells × controllers)`` and floors ``(cells,)`` from the per-seed ``table``.

    Args:
        table: the benchmark's tidy table (one row per scenario × controller × seed).
        push_cells: scenario names scored by recovery time.

    Returns:
        ``(scores, floors, kinds)``: a DataFrame indexed by scenario with one
        column per controller (in the table's order), a Series of floors and a
        Series of ``"error"`` / ``"recovery"``.
    """
    import pandas as pd

    push_cells = set(push_cells)
    scenarios = list(dict.fromkeys(table["scenario"]))
    controllers = list(dict.fromkeys(table["controller"]))
    scores = pd.DataFrame(np.nan, index=scenarios, columns=controllers)
    floors = pd.Series(ERROR_FLOOR, index=scenarios)
    kinds = pd.Series("error", index=scenarios)
    for (scenario, controller), group in table.groupby(["scenario", "controller"], sort=False):
        ok = (group["status"] == "ok").to_numpy()
        metric = "recovery_time" if scenario in push_cells else "sse_true"
        scores.loc[scenario, controller] = _median_all(group[metric].to_numpy(dtype=float), ok)
        if scenario in push_cells:
            floors[scenario] = float(group["step_time"].iloc[0])
            kinds[scenario] = "recovery"
    return scores, floors, kinds


def regret_ratios(scores, floors):
    """ρ per cell and controller (see the module docstring); NaN in unscored cells."""
    floor = floors.to_numpy(dtype=float)[:, None]
    values = np.maximum(scores.to_numpy(dtype=float), floor)
    best = np.nanmin(np.where(np.isnan(values), np.inf, values), axis=1, keepdims=True)
    with np.errstate(invalid="ignore"):
        ratio = values / best
    ratio = np.where(np.isfinite(best), ratio, np.nan)
    return scores.__class__(ratio, index=scores.index, columns=scores.columns)


def _fmt(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if math.isinf(value):
        return "∞"
    return f"{value:.2f}" if value < 100 else f"{value:.3g}"


def _summary_rows(table, ratios):
    rows = {}
    for controller in ratios.columns:
        r = ratios[controller].to_numpy(dtype=float)
        scored = r[~np.isnan(r)]
        status = table.loc[table["controller"] == controller, "status"]
        rows[controller] = {
            "worst": float(scored.max()) if scored.size else math.nan,
            "geomean": float(np.exp(np.mean(np.log(scored)))) if scored.size else math.nan,
            "within": int((scored <= TOLERANCE).sum()),
            "cells": int(scored.size),
            "falls": int((status == "fallen").sum()),
            "seeds": int(status.size),
        }
    return rows


def regret_board(table, push_cells=()) -> tuple[str, object]:
    """The markdown regret leaderboard and its ratios ``(cells × controllers)``, columns in rank order.

    Controllers are ordered by worst regret, then geometric mean, then the
    cells within 1.25x and the falls; the ones that are the LIP law by
    construction (:data:`~footplace.control.SAME_AS_LIP`) are marked. Below
    the ranking, every cell's ratios, the best score and which controller
    holds it.
    """
    scores, floors, kinds = cell_scores(table, push_cells)
    ratios = regret_ratios(scores, floors)
    rows = _summary_rows(table, ratios)

    def key(c):  # worst ρ, then geometric mean, then cells within, then falls; a LIP twin after LIP
        r = rows[c]
        worst, geo = (math.inf if math.isnan(r[k]) else r[k] for k in ("worst", "geomean"))
        return (worst, geo, -r["within"], r["falls"], c in SAME_AS_LIP)

    order = sorted(ratios.columns, key=key)
    seeds = sorted(set(table.groupby(["scenario", "controller"]).size()))
    seeds_text = str(seeds[0]) if len(seeds) == 1 else f"{seeds[0]}-{seeds[-1]}"
    lines = [
        "# Regret leaderboard",
        "",
        f"{len(order)} controllers × {len(scores)} cells × {seeds_text} seeds. Regret ρ: a controller's "
        "score over the best score in the cell (1: the best; ∞: its median seed fell or never recovered). "
        f"Score: the median true steady-state error over all seeds (a fall counts as ∞; errors below "
        f"{ERROR_FLOOR:g} m/s are equal), or in a push cell the median recovery time (never recovered or "
        "fell: ∞; times below one step are equal). Within: cells with ρ ≤ "
        f"{TOLERANCE:g}. Falls: fallen seeds over all seeds of all cells.",
        "",
        "| rank | controller | worst ρ | geometric mean ρ | within 1.25x | falls |",
        "|---:|---|---:|---:|---:|---:|",
    ]
    rank = 0
    for c in order:
        r = rows[c]
        twin = "lip" if c in SAME_AS_LIP else None
        if twin is None:
            rank += 1
        lines.append(
            f"| {rank if twin is None else '(= `lip`)'} | `{c}` | {_fmt(r['worst'])} | {_fmt(r['geomean'])} "
            f"| {r['within']}/{r['cells']} | {r['falls']}/{r['seeds']} |"
        )
    lines += [
        "",
        "## Every cell",
        "",
        "ρ per controller; (k fell): k of the cell's seeds fell.",
        "",
        "| cell | score | best | best score | " + " | ".join(f"`{c}`" for c in order) + " |",
        "|---|---|---|---:|" + "---:|" * len(order),
    ]
    for cell in scores.index:
        best_value = float(np.nanmin(np.maximum(scores.loc[cell].to_numpy(dtype=float), floors[cell])))
        winners = [c for c in order if ratios.loc[cell, c] == 1.0]
        unit = "s" if kinds[cell] == "recovery" else "m/s"
        best_text = "–" if not math.isfinite(best_value) else f"{best_value:.3g} {unit}"
        fell = table[(table["scenario"] == cell) & (table["status"] == "fallen")]["controller"].value_counts()
        cells = " | ".join(
            _fmt(float(ratios.loc[cell, c])) + (f" ({int(fell[c])} fell)" if c in fell else "") for c in order
        )
        best = ", ".join(f"`{w}`" for w in winners) or "–"
        lines.append(f"| {cell} | {kinds[cell]} | {best} | {best_text} | {cells} |")
    return "\n".join(lines) + "\n", ratios[order]
