"""PNG plots of a benchmark summary (matplotlib, no display needed).

- error against sensor lag, one line per controller (``sweep == "lag"``);
- error against noise SNR, one line per controller (``sweep == "noise"``);
- heat map controllers × scenarios of the median true steady-state error
  over all seeds (log colour scale; a seed that fell counts as +inf, so a
  cell where most seeds fell is drawn as "fell").
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

__all__ = ["figure_heatmap", "figure_sweep", "write_plots"]

FLOOR = 1e-6
"""Smallest error drawn on the log scales [m/s]; smaller ones (exact cases) are clipped to it."""


_MARKERS = "osD^v<>pPX*h"


def _styles(controllers):
    """Colour and marker per controller, stable across the figures of one summary."""
    return {c: (f"C{i % 10}", _MARKERS[i % len(_MARKERS)]) for i, c in enumerate(controllers)}


def figure_sweep(
    summary, sweep: str, *, xlabel: str, scale: float = 1.0, invert_x: bool = False
) -> Figure | None:
    """Median (line) and p90 (dashed) true SSE against a sweep's value, per controller.

    Only seeds that walked to the end enter; a point where every seed fell
    is left out, and the fall rate is marked above the line when not zero.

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
    styles = _styles(list(dict.fromkeys(summary["controller"])))
    fig = Figure(figsize=(7.0, 4.2), layout="constrained")
    ax = fig.subplots()
    for controller in controllers:
        r = rows[rows["controller"] == controller].sort_values("sweep_value")
        x = r["sweep_value"].to_numpy() * scale
        median = np.clip(r["sse_true_median"].to_numpy(dtype=float), FLOOR, None)
        p90 = np.clip(r["sse_true_p90"].to_numpy(dtype=float), FLOOR, None)
        color, marker = styles[controller]
        ax.plot(x, median, "-", marker=marker, color=color, lw=1.4, ms=4, mfc="none", label=controller)
        ax.plot(x, p90, "--", color=color, lw=0.8, alpha=0.7)
        for xi, yi, fall in zip(x, median, r["fall_rate"].to_numpy(), strict=True):
            if fall > 0 and np.isfinite(yi):
                ax.annotate(
                    f"{fall:.0%} fell",
                    (xi, yi),
                    fontsize=6,
                    color=color,
                    textcoords="offset points",
                    xytext=(2, 4),
                )
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("true steady-state error [m/s]")
    ax.set_title(f"{sweep} sweep: median (solid) and p90 (dashed) over seeds that walked")
    if invert_x:
        ax.invert_xaxis()
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax.legend(fontsize=7, ncol=2)
    return fig


def figure_heatmap(summary, scenarios, controllers) -> Figure:
    """Controllers × scenarios heat map of ``sse_true_median_all`` (log colours)."""
    wide = summary.pivot(index="controller", columns="scenario", values="sse_true_median_all")
    wide = wide.reindex(index=controllers, columns=scenarios)
    values = wide.to_numpy(dtype=float)  # (controllers, scenarios)
    finite = values[np.isfinite(values)]
    vmax = max(float(finite.max()) if finite.size else 1.0, FLOOR * 10)
    vmin = max(min(float(finite.min()) if finite.size else FLOOR, vmax / 10), FLOOR)
    shown = np.where(np.isfinite(values), np.clip(values, vmin, None), np.nan)
    width = max(6.0, 0.32 * len(scenarios) + 2.5)
    height = max(2.5, 0.42 * len(controllers) + 2.2)
    fig = Figure(figsize=(width, height), layout="constrained")
    ax = fig.subplots()
    ax.set_facecolor("0.25")  # NaN cells: the median seed fell
    cmap = "viridis"
    image = ax.imshow(
        np.ma.masked_invalid(shown), aspect="auto", cmap=cmap, norm=LogNorm(vmin=vmin, vmax=vmax)
    )
    for i in range(values.shape[0]):
        for j in range(values.shape[1]):
            v = values[i, j]
            if math.isnan(v):
                continue
            text = "fell" if math.isinf(v) else f"{v:.0e}" if v >= FLOOR else "≈0"
            ax.text(
                j,
                i,
                text,
                ha="center",
                va="center",
                fontsize=5,
                color="white" if not np.isfinite(v) or v < math.sqrt(vmin * vmax) else "black",
            )
    ax.set_xticks(
        range(len(scenarios)), [s.removeprefix("sweeps/") for s in scenarios], rotation=90, fontsize=7
    )
    ax.set_yticks(range(len(controllers)), controllers, fontsize=8)
    ax.set_title("median true steady-state error over all seeds [m/s] (a fall counts as ∞)", fontsize=9)
    fig.colorbar(image, ax=ax, label="[m/s]", shrink=0.9)
    return fig


def write_plots(summary, out_dir, scenarios, controllers, *, save=None) -> list[Path]:
    """Write the benchmark's PNGs into ``out_dir``; returns their paths.

    Args:
        save: ``(figure, path)`` → None, the writer (default ``figure.savefig``);
            the caller passes an atomic one.
    """
    out = Path(out_dir)
    save = save or (lambda fig, path: fig.savefig(path, dpi=110))
    figures = {
        "error_vs_lag.png": figure_sweep(
            summary, "lag", xlabel="sensor lag: filter τ + transport delay [ms]", scale=1000.0
        ),
        "error_vs_noise.png": figure_sweep(
            summary, "noise", xlabel="noise SNR [dB] (more noise →)", invert_x=True
        ),
        "heatmap_true_error.png": figure_heatmap(summary, scenarios, controllers),
    }
    written = []
    for name, fig in figures.items():
        if fig is not None:
            save(fig, out / name)
            written.append(out / name)
    return written
