"""Plots of a benchmark summary (matplotlib, no display needed; PNG, SVG or PDF).

- error against sensor lag, one line per controller (``sweep == "lag"``);
- error against noise SNR, one line per controller (``sweep == "noise"``);
  both with a lower panel of the share of seeds that fell, and a cross on
  every point whose median leaves fallen seeds out;
- heat map controllers × scenarios of the median true steady-state error
  over all seeds (log colour scale; a seed that fell counts as +inf, so a
  cell where most seeds fell is drawn as "fell"). Columns: the paper's
  cases, then each sweep in the numeric order of its value; rows: the
  controllers by mean rank over the scenarios (best on top).

Every controller keeps the style of :func:`footplace.plots.style.controller_style`.
"""

from __future__ import annotations

import math
import re
import textwrap
from pathlib import Path

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from footplace.control import SAME_AS_LIP
from footplace.plots.style import DPI, FORMATS, controller_style, figure_context

__all__ = ["FLOOR", "figure_heatmap", "figure_regret", "figure_sweep", "heatmap_order", "write_plots"]

FLOOR = 1e-6
"""Smallest error drawn on the log scales [m/s]; smaller ones (exact cases) are clipped to it."""

_LEGEND = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0}


def figure_sweep(
    summary, sweep: str, *, xlabel: str, scale: float = 1.0, invert_x: bool = False
) -> Figure | None:
    """Median (line) and p90 (dashed) true SSE against a sweep's value, per controller; falls below.

    The upper panel's statistics are over the seeds that walked to the end;
    a point where some seeds fell carries a black cross, one where every
    seed fell has no error to draw. The lower panel gives the share of seeds
    that fell (0 % for most), so no fall is silently dropped.

    Args:
        summary: :func:`~footplace.benchmark.report.summarize` output.
        sweep: the ``sweep`` to draw.
        xlabel: x-axis label.
        scale: multiplies the sweep value for display (e.g. 1000 for ms).
        invert_x: draw the x axis decreasing.

    Returns:
        the figure, or None if the summary has no point of that sweep.
    """
    rows = summary[(summary["sweep"] == sweep) & np.isfinite(summary["sweep_value"])]
    if rows.empty:
        return None
    controllers = list(dict.fromkeys(rows["controller"]))
    with figure_context():
        fig = Figure(figsize=(11.0, 7.0), layout="constrained")
        ax, fall_ax = fig.subplots(2, 1, sharex=True, height_ratios=[3.0, 1.0])
        crossed = False
        for controller in controllers:
            r = rows[rows["controller"] == controller].sort_values("sweep_value")
            x = r["sweep_value"].to_numpy(dtype=float) * scale
            median = np.clip(r["sse_true_median"].to_numpy(dtype=float), FLOOR, None)
            p90 = np.clip(r["sse_true_p90"].to_numpy(dtype=float), FLOOR, None)
            fall = r["fall_rate"].to_numpy(dtype=float)
            style = controller_style(controller)
            ax.plot(x, median, color=style.color, marker=style.marker, ls=style.linestyle, lw=1.6, ms=7,
                    mfc="none", mew=1.4, label=controller)  # fmt: skip
            ax.plot(x, p90, color=style.color, ls="--", lw=0.8, alpha=0.6)
            some = (fall > 0) & np.isfinite(median)
            if some.any():
                crossed = True
                ax.plot(x[some], median[some], ls="none", marker="x", ms=10, mew=1.6, color="black", zorder=5)
            fall_ax.plot(x, 100 * fall, color=style.color, marker=style.marker, ls=style.linestyle, lw=1.2,
                         ms=6, mfc="none")  # fmt: skip
        if crossed:
            ax.plot([], [], ls="none", marker="x", ms=10, mew=1.6, color="black", label="some seeds fell")
        ax.plot([], [], color="0.3", ls="--", lw=0.8, label="p90 (dashed)")
        ax.set_yscale("log")
        ax.set_ylabel("true steady-state error [m/s]")
        ax.set_title(f"{sweep} sweep: median (solid) and p90 (dashed) over the seeds that walked")
        ax.legend(ncol=1, **_LEGEND)
        fall_ax.set_ylabel("fell [% of seeds]")
        fall_ax.set_ylim(-5, 105)
        fall_ax.set_xlabel(xlabel)
        if invert_x:
            ax.invert_xaxis()
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
    return fig


def _natural(name: str):
    """Sort key reading runs of digits as numbers (``lag_tau10ms`` after ``lag_tau5ms``)."""
    return [(0, int(t), "") if t.isdigit() else (1, 0, t) for t in re.split(r"(\d+)", name)]


def heatmap_order(summary, scenarios, controllers) -> tuple[list[str], list[str]]:
    """Columns and rows of the heat map.

    Columns: scenarios outside any sweep first (in the given order), then the
    sweeps in order of first appearance, each by its numeric sweep value
    (names with numbers in natural order where a sweep has no value). Rows:
    controllers by mean rank of ``sse_true_median_all`` over the scenarios
    (ties: lower median of it, then the given order).
    """
    meta = summary.drop_duplicates("scenario").set_index("scenario")
    sweeps: dict[str, int] = {}
    keys = {}
    for position, name in enumerate(scenarios):
        sweep = str(meta["sweep"].get(name, "")) if name in meta.index else ""
        sweep = "" if sweep in ("nan", "None") else sweep
        value = float(meta["sweep_value"].get(name, math.nan)) if name in meta.index else math.nan
        group = sweeps.setdefault(sweep, len(sweeps)) if sweep else -1
        keys[name] = (group, position if not sweep else 0, value if math.isfinite(value) else math.inf,
                      _natural(name))  # fmt: skip
    columns = sorted(scenarios, key=keys.__getitem__)
    wide = summary.pivot(index="scenario", columns="controller", values="sse_true_median_all")
    wide = wide.reindex(index=list(scenarios), columns=list(controllers))
    ranks = wide.rank(axis=1, method="average").mean(axis=0)
    overall = wide.median(axis=0)
    given = {c: i for i, c in enumerate(controllers)}
    rows = sorted(
        controllers,
        key=lambda c: (
            float(ranks.get(c, math.inf)) if np.isfinite(ranks.get(c, math.inf)) else math.inf,
            float(overall.get(c, math.inf)) if np.isfinite(overall.get(c, math.inf)) else math.inf,
            given[c],
        ),
    )
    return columns, rows


def _cell(v: float) -> str:
    """A cell's label: two significant digits with a short exponent (``8.4e-5``)."""
    if math.isinf(v):
        return "fell"
    if v < FLOOR:
        return "≈0"
    mantissa, exponent = f"{v:.1e}".split("e")
    return f"{mantissa}e{int(exponent)}"


_TITLE_CHARS_PER_INCH = 9
_LONG_LABEL_ROWS = 6
"""Heat maps with fewer controller rows than this are too short for the row order in the y label."""


def _label_room(columns) -> float:
    """Height [in] the rotated column labels and the title take below and above the rows: 1.3 in
    plus 0.08 in a character of the longest label (the fixed 2.6 in held labels of 16 characters)."""
    return 1.3 + 0.08 * max((len(c) for c in columns), default=0)


def _row_order(ax, rows: int, order: str, title: str) -> None:
    """Label a heat map's controller rows and say how they are ordered: beside them, or in the title
    when the rows are too few to hold the sentence (it would run off the figure)."""
    if rows >= _LONG_LABEL_ROWS:
        ax.set_ylabel(f"controller ({order} on top)")
    else:
        ax.set_ylabel("controller")
        title = f"{title}; {order} on top"
    # a narrow figure (few cells) breaks the title rather than clip it: about 9 title characters
    # an inch; matplotlib's own wrap=True is not seen by the constrained layout
    ax.set_title(textwrap.fill(title, int(ax.figure.get_figwidth() * _TITLE_CHARS_PER_INCH)))


def figure_heatmap(summary, scenarios, controllers) -> Figure:
    """Controllers × scenarios heat map of ``sse_true_median_all`` (log colours).

    Columns and rows are ordered by :func:`heatmap_order`.
    """
    scenarios, controllers = heatmap_order(summary, list(scenarios), list(controllers))
    wide = summary.pivot(index="controller", columns="scenario", values="sse_true_median_all")
    wide = wide.reindex(index=controllers, columns=scenarios)
    values = wide.to_numpy(dtype=float)  # (controllers, scenarios)
    finite = values[np.isfinite(values)]
    vmax = max(float(finite.max()) if finite.size else 1.0, FLOOR * 10)
    vmin = max(min(float(finite.min()) if finite.size else FLOOR, vmax / 10), FLOOR)
    shown = np.where(np.isfinite(values), np.clip(values, vmin, None), np.nan)
    width = max(7.0, 0.56 * len(scenarios) + 3.5)
    columns = [s.removeprefix("sweeps/") for s in scenarios]
    height = max(3.0, 0.42 * len(controllers) + max(2.6, _label_room(columns)))
    with figure_context():
        fig = Figure(figsize=(width, height), layout="constrained")
        ax = fig.subplots()
        ax.grid(False)
        ax.set_facecolor("0.25")  # NaN cells: the median seed fell
        image = ax.imshow(
            np.ma.masked_invalid(shown), aspect="auto", cmap="viridis", norm=LogNorm(vmin=vmin, vmax=vmax)
        )
        for i in range(values.shape[0]):
            for j in range(values.shape[1]):
                v = values[i, j]
                if math.isnan(v):
                    continue
                dark = not np.isfinite(v) or v < math.sqrt(vmin * vmax)
                ax.text(j, i, _cell(v), ha="center", va="center", fontsize=7.5,
                        color="white" if dark else "black")  # fmt: skip
        sweeps = summary.drop_duplicates("scenario").set_index("scenario")["sweep"]
        groups = [str(sweeps.get(s, "")) for s in scenarios]
        for j in range(1, len(scenarios)):
            if groups[j] != groups[j - 1]:
                ax.axvline(j - 0.5, color="white", lw=2.0)
        ax.set_xticks(range(len(scenarios)), columns, rotation=90)
        labels = [f"{c} (= lip)" if c in SAME_AS_LIP else c for c in controllers]  # lip by construction
        ax.set_yticks(range(len(controllers)), labels)
        _row_order(
            ax,
            len(controllers),
            "best mean rank",
            "median true steady-state error over all seeds [m/s] (a fall counts as ∞)",
        )
        fig.colorbar(image, ax=ax, label="true SSE [m/s]", shrink=0.9)
    return fig


REGRET_CAP = 100.0
"""Regrets above this share the darkest colour of the regret heat map (their labels stay exact)."""


def _regret_label(v: float) -> str:
    """1.28, 12, 4e4: two decimals near the 1.25x line, fewer where only the size matters."""
    if math.isnan(v):
        return "–"
    if math.isinf(v):
        return "∞"
    return f"{v:.2f}" if v < 10 else f"{v:.0f}" if v < 1000 else f"{v:.0e}".replace("e+0", "e")


def figure_regret(ratios) -> Figure:
    """Controllers × cells heat map of the regret ρ (:mod:`footplace.benchmark.regret`; log colours).

    Args:
        ratios: ``(cells × controllers)`` DataFrame of ρ (NaN: unscored cell), the
            controllers in the order of the rows, top first.
    """
    from footplace.benchmark.regret import TOLERANCE

    controllers = list(ratios.columns)
    cells = list(ratios.index)
    values = ratios.reindex(columns=controllers).to_numpy(dtype=float).T  # (controllers, cells)
    finite = values[np.isfinite(values)]
    vmax = min(max(float(finite.max()) if finite.size else 10.0, 10.0), REGRET_CAP)
    shown = np.where(np.isfinite(values), np.clip(values, 1.0, vmax), np.nan)
    width = max(7.0, 0.56 * len(cells) + 3.5)
    columns = [c.removeprefix("grid/") for c in cells]
    height = max(3.0, 0.42 * len(controllers) + max(3.2, 0.6 + _label_room(columns)))
    with figure_context():
        fig = Figure(figsize=(width, height), layout="constrained")
        ax = fig.subplots()
        ax.grid(False)
        ax.set_facecolor("0.25")  # ρ = ∞ (the median seed fell) and unscored cells
        image = ax.imshow(
            np.ma.masked_invalid(shown), aspect="auto", cmap="magma_r", norm=LogNorm(vmin=1.0, vmax=vmax)
        )
        for i in range(values.shape[0]):
            for j in range(values.shape[1]):
                v = values[i, j]
                label = _regret_label(v)
                dark = not np.isfinite(v) or v > math.sqrt(vmax)
                ax.text(j, i, label, ha="center", va="center", fontsize=7.5,
                        fontweight="bold" if v <= TOLERANCE else "normal",
                        color="white" if dark else "black")  # fmt: skip
        ax.set_xticks(range(len(cells)), columns, rotation=90)
        labels = [f"{c} (= lip)" if c in SAME_AS_LIP else c for c in controllers]
        ax.set_yticks(range(len(controllers)), labels)
        _row_order(
            ax,
            len(controllers),
            "smallest worst regret",
            f"regret: score / best score in the cell (bold: within {TOLERANCE:g}x; ∞: the median seed fell "
            "or never recovered)",
        )
        fig.colorbar(image, ax=ax, label="regret ρ [–]", shrink=0.9)
    return fig


def write_plots(
    summary, out_dir, scenarios, controllers, *, save=None, fmt: str = "png", regret=None
) -> list[Path]:
    """Write the benchmark's plots into ``out_dir``; returns their paths.

    Args:
        regret: the ratios of the regret heat map (:func:`figure_regret`), drawn
            when there are two scenarios or more.
        save: ``(figure, path)`` → None, the writer (default ``figure.savefig``);
            the caller passes an atomic one.
        fmt: ``"png"``, ``"svg"`` or ``"pdf"`` (the files' ending).
    """
    from footplace.errors import ConfigError

    fmt = str(fmt).lower().lstrip(".")
    if fmt not in FORMATS:
        raise ConfigError("--format", fmt, f"must be one of {', '.join(FORMATS)}")
    out = Path(out_dir)
    save = save or (lambda fig, path: fig.savefig(path, dpi=DPI, format=path.suffix[1:]))
    figures = {
        "error_vs_lag": lambda: figure_sweep(
            summary, "lag", xlabel="sensor lag: filter τ + transport delay [ms]", scale=1000.0
        ),
        "error_vs_noise": lambda: figure_sweep(
            summary, "noise", xlabel="noise SNR [dB] (more noise →)", invert_x=True
        ),
        "heatmap_true_error": lambda: figure_heatmap(summary, scenarios, controllers),
        "heatmap_regret": lambda: (
            figure_regret(regret) if regret is not None and len(regret.index) >= 2 else None
        ),
    }
    written = []
    for name, make in figures.items():
        fig = make()
        if fig is not None:
            path = out / f"{name}.{fmt}"
            save(fig, path)
            written.append(path)
    return written
