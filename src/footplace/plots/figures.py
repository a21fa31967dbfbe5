"""Figures 3-7 of the paper from a :class:`~footplace.experiments.TableOne`, and one run's figure.

Every time-series figure shows what the study claims: the velocity, the
per-step error |ẋ_f − ẋ_d| on a log axis for the TRUE velocity (solid,
filled markers) against the MEASURED one (dashed, hollow markers), so a
controller that only silences its sensors (measured ≈ 2e-4 m/s while the
truth stays ≈ 5e-3 m/s) is visible at a glance. Touchdowns are the step ends
(markers; vertical lines where the time axis is zoomed). Controllers keep the
style of :mod:`footplace.plots.style` in every figure.

Rendered with matplotlib's Agg backend (no display needed); figures are
:class:`matplotlib.figure.Figure` objects with constrained layout.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import NullLocator  # noqa: E402

from footplace._fork import alongside  # noqa: E402
from footplace.errors import ConfigError  # noqa: E402
from footplace.experiments import TableOne  # noqa: E402
from footplace.models import nominal_alpha, nominal_beta  # noqa: E402
from footplace.plots.style import (  # noqa: E402
    DPI,
    FORMATS,
    controller_label,
    controller_style,
    figure_context,
)

__all__ = [
    "ERROR_FLOOR",
    "com_path",
    "figure_coefficients",
    "figure_run",
    "figure_velocity_and_coefficients",
    "step_errors",
    "write_figures",
]

_STRIDE = 5  # plot every 5th tick (5 ms at the paper's 1 ms tick): enough for a 0.5 s step
ERROR_FLOOR = 1e-10
"""Smallest per-step error drawn on a log axis [m/s]; exact cases (≈ 1e-14, rounding) sit on it."""
ZOOM_STEPS = 10
"""Steps shown in the zoomed measured − true panel: the steady-state window of the metrics."""

_ALPHA_UNITS = ("1/s", "–", "m/s")
_BETA_UNITS = ("s", "s", "m")
_LEGEND = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0}


def _sagittal(log):
    """The sagittal view of a log (the Table I figures study the sagittal axis)."""
    return log.axis(0) if log.velocity_final.ndim == 3 else log


def step_errors(log, i: int = 0):
    """Per-step true and measured |ẋ_f − ẋ_d| of walker ``i``, ``(steps,)`` each [m/s].

    A sagittal view (``(steps, n)`` arrays) gives the absolute error; a log with
    axes (``(steps, n, d)``) gives the horizontal norm.
    """
    true = log.velocity_final[:, i] - log.target_velocity[:, i]
    measured = log.measured_velocity_final[:, i] - log.target_velocity[:, i]
    if true.ndim == 2:
        return np.linalg.norm(true, axis=-1), np.linalg.norm(measured, axis=-1)
    return np.abs(true), np.abs(measured)


def _method_line(method, rank: int, count: int):
    """Keyword arguments for the velocity line of the ``rank``-th of ``count`` methods.

    Of several, the first is drawn wide and light (underneath) and the others
    thin and dashed on top, so coinciding runs stay visible; one alone is solid.
    """
    style = controller_style(method)
    if count == 1:
        return {"color": style.color, "lw": 1.2}
    if rank == 0:
        return {"color": style.color, "lw": 3.2, "alpha": 0.45, "solid_capstyle": "butt"}
    return {"color": style.color, "lw": 1.1, "ls": (0, (5, 2))}


def _velocity_panel(ax, logs: dict, i: int, *, measured_lines: bool = False):
    """COM velocity: true trace per method, ẋ_f at every touchdown (filled true, hollow measured), target."""
    for rank, (method, log) in enumerate(logs.items()):
        log = _sagittal(log)
        style = controller_style(method)
        label = controller_label(method)
        tr, k = log.trace, _STRIDE
        if tr is not None:
            ax.plot(
                tr.time[::k],
                tr.velocity[::k, i],
                label=f"{label}: true ẋ",
                **_method_line(method, rank, len(logs)),
            )
            if measured_lines:
                ax.plot(
                    tr.time[::k],
                    tr.measured_velocity[::k, i],
                    color="0.15",
                    lw=0.8,
                    ls=(0, (2, 2)),
                    label=f"{label}: measured ẋ",
                )
        big = rank == 0 and len(logs) > 1  # the first method underneath, larger
        ax.plot(
            log.time_end,
            log.velocity_final[:, i],
            ls="none",
            marker=style.marker,
            ms=8 if big else 4,
            alpha=0.6 if big else 1.0,
            color=style.color,
            label=f"{label}: true ẋ_f at touchdown",
        )
        ax.plot(
            log.time_end,
            log.measured_velocity_final[:, i],
            ls="none",
            marker=style.marker,
            ms=11 if big else 6.5,
            mfc="none",
            mew=1.0,
            color=style.color,
            label=f"{label}: measured ẋ_f",
        )
    log = _sagittal(next(iter(logs.values())))
    ax.step(
        np.concatenate([[0.0], log.time_end]),
        np.concatenate([log.target_velocity[:1, i], log.target_velocity[:, i]]),
        where="pre",
        color="0.2",
        lw=1.0,
        label="target ẋ_d",
    )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("COM velocity ẋ [m/s]")
    ax.legend(**_LEGEND)


def _error_panel(ax, logs: dict, i: int):
    """Per-step |ẋ_f − ẋ_d| on a log axis, true (solid, filled) against measured (dashed, hollow)."""
    shown = []
    for rank, (method, log) in enumerate(logs.items()):
        big = (
            rank == 0 and len(logs) > 1
        )  # the first method underneath, larger: coinciding lines stay visible
        style = controller_style(method)
        label = controller_label(method)
        true, measured = step_errors(log, i)
        shown += [true[np.isfinite(true)], measured[np.isfinite(measured)]]
        t = log.time_end
        ax.plot(
            t, np.clip(true, ERROR_FLOOR, None), color=style.color, marker=style.marker, ms=8 if big else 4,
            lw=2.6 if big else 1.4, alpha=0.6 if big else 1.0, label=f"{label}: true",
        )  # fmt: skip
        ax.plot(
            t, np.clip(measured, ERROR_FLOOR, None), color=style.color, marker=style.marker,
            ms=11 if big else 6, mfc="none", lw=1.0, ls="--", label=f"{label}: measured",
        )  # fmt: skip
    ax.set_yscale("log")
    values = np.clip(np.concatenate(shown), ERROR_FLOOR, None)
    if values.size:
        low, high = float(values.min()) / 3, float(values.max()) * 3
        ax.set_ylim(low, high)
        if high / low > 1e3:  # unlabelled minor ticks over many decades: clutter, and slow to lay out
            ax.yaxis.set_minor_locator(NullLocator())
    floored = values.size and float(values.min()) <= ERROR_FLOOR
    ax.set_xlabel("time at touchdown [s]")
    ax.set_ylabel("|ẋ_f − ẋ_d| [m/s]")
    ax.legend(title=f"values < {ERROR_FLOOR:.0e} m/s drawn at it" if floored else None, **_LEGEND)


def _reading_error_panel(ax, logs: dict, i: int):
    """Measured − true velocity per tick over the last :data:`ZOOM_STEPS` steps, touchdowns marked."""
    log0 = _sagittal(next(iter(logs.values())))
    t_end = float(log0.time_end[-1])
    t_start = t_end - ZOOM_STEPS * float(log0.time_end[0])
    for rank, (method, log) in enumerate(logs.items()):
        log = _sagittal(log)
        tr = log.trace
        keep = tr.time >= t_start
        kw = _method_line(method, rank, len(logs))
        kw["lw"] = 3.0 if rank == 0 else 1.0
        ax.plot(tr.time[keep], tr.measured_velocity[keep, i] - tr.velocity[keep, i], **kw,
                label=controller_label(method))  # fmt: skip
    touchdowns = log0.time_end[log0.time_end >= t_start]
    for t in touchdowns:
        ax.axvline(t, color="0.5", lw=0.7, ls=":", zorder=0)
    ax.plot([], [], color="0.5", lw=0.7, ls=":", label="touchdown")
    ax.axhline(0.0, color="0.3", lw=0.6)
    ax.set_xlim(t_start, t_end)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("measured − true ẋ [m/s]")
    ax.legend(**_LEGEND)


def _lumped_panel(ax, log, i: int):
    """α3 [m/s] (left axis) and β3 [m] (right axis) of online estimation, per step."""
    log = _sagittal(log)
    t = log.time_end - log.time_end[0]  # coefficients held while planning each step
    c_alpha, c_beta = "#0072B2", "#D55E00"
    ax.plot(t, log.alpha[:, i, 2], color=c_alpha, marker="o", ms=3, lw=1.4, label="α3 (left axis)")
    ax.set_ylabel("α3 [m/s]", color=c_alpha)
    ax.tick_params(axis="y", colors=c_alpha)
    twin = ax.twinx()
    twin.grid(False)
    twin.plot(t, log.beta[:, i, 2], color=c_beta, marker="s", ms=3, lw=1.4, ls="--", label="β3 (right axis)")
    twin.set_ylabel("β3 [m]", color=c_beta)
    twin.tick_params(axis="y", colors=c_beta)
    ax.set_xlabel("time at planning [s]")
    lines = ax.get_lines() + twin.get_lines()
    ax.legend(lines, [line.get_label() for line in lines], loc="upper left", bbox_to_anchor=(1.09, 1.0))


def figure_coefficients(table: TableOne, i: int, title: str) -> Figure:
    """α and β of online estimation per step, against the LIP nominal α0, β0 (Fig. 4)."""
    log = _sagittal(table.logs["online"])
    scenario = table.scenarios[i]
    a0 = nominal_alpha(scenario.model.com_height, scenario.walker.step_time)
    b0 = nominal_beta(scenario.model.com_height, scenario.walker.step_time)
    t = log.time_end - log.time_end[0]
    with figure_context():
        fig = Figure(figsize=(12, 6.2), layout="constrained")
        axes = fig.subplots(2, 3, sharex=True)
        online = controller_style("online")
        for j in range(3):
            for row, (name, values, nominal, units) in enumerate(
                (("α", log.alpha, a0, _ALPHA_UNITS), ("β", log.beta, b0, _BETA_UNITS))
            ):
                ax = axes[row][j]
                ax.plot(t, values[:, i, j], color=online.color, marker=online.marker, ms=3, lw=1.3,
                        label="online estimate")  # fmt: skip
                ax.axhline(float(np.ravel(nominal)[j]), color="0.3", ls="--", lw=1.0, label="LIP nominal")
                ax.set_title(f"{name}{j + 1}")
                ax.set_ylabel(f"{name}{j + 1} [{units[j]}]")
                if row == 1:
                    ax.set_xlabel("time at planning [s]")
        handles, labels = axes[0][0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=2)
        fig.suptitle(title)
    return fig


def figure_velocity_and_coefficients(table: TableOne, i: int, title: str, error_panel: bool) -> Figure:
    """The Table I figure of scenario ``i`` (Figs. 3, 5-7).

    Panels: (a) velocity; with ``error_panel`` (b) measured − true velocity
    over the steady-state window, touchdowns marked; then the per-step
    |ẋ_f − ẋ_d| on a log axis, true against measured; last α3 and β3 of
    online estimation on twin axes.
    """
    panels = ["velocity", *(["reading"] if error_panel else []), "error", "lumped"]
    heights = {"velocity": 1.25, "reading": 0.9, "error": 1.1, "lumped": 0.85}
    with figure_context():
        fig = Figure(figsize=(12.5, 2.9 * len(panels)), layout="constrained")
        axes = fig.subplots(len(panels), 1, height_ratios=[heights[p] for p in panels])
        letters = "abcd"
        same = ""
        if not error_panel:
            true = [step_errors(log, i)[0] for log in table.logs.values()]
            if all(np.allclose(t, true[0], rtol=0, atol=1e-9) for t in true):
                same = "\nLIP (wide, light, large markers) and online (dashed, small markers) coincide"
                same += ": exact model, exact sensing"
        for k, (panel, ax) in enumerate(zip(panels, axes, strict=True)):
            tag = f"({letters[k]}) "
            if panel == "velocity":
                _velocity_panel(ax, table.logs, i)
                ax.set_title(tag + "COM velocity; markers: end-of-step velocity ẋ_f at each touchdown")
            elif panel == "reading":
                _reading_error_panel(ax, table.logs, i)
                ax.set_title(
                    tag + f"effect of noise and filtering on the velocity reading (last {ZOOM_STEPS} steps)"
                )
            elif panel == "error":
                _error_panel(ax, {m: _sagittal(log) for m, log in table.logs.items()}, i)
                ax.set_title(tag + "per-step error |ẋ_f − ẋ_d|: TRUE (solid) against MEASURED (dashed)")
            else:
                _lumped_panel(ax, table.logs["online"], i)
                ax.set_title(tag + "online estimation: lumped error terms α3, β3")
        fig.suptitle(title + same)
    return fig


def _check_format(fmt: str) -> str:
    fmt = str(fmt).lower().lstrip(".")
    if fmt not in FORMATS:
        raise ConfigError("--format", fmt, f"must be one of {', '.join(FORMATS)}")
    return fmt


def write_figures(table: TableOne, out_dir, fmt: str = "png") -> list[Path]:
    """Write ``fig3`` .. ``fig7`` (``.png``, ``.svg`` or ``.pdf`` by ``fmt``) into ``out_dir``.

    Raises:
        ConfigError: ``fmt`` is not one of :data:`~footplace.plots.style.FORMATS`.
    """
    fmt = _check_format(fmt)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = [s.name for s in table.scenarios]
    specs = {
        "fig3": lambda: figure_velocity_and_coefficients(
            table, names.index("case1"), "Fig. 3 — Case 1: LIP model vs online estimation", False
        ),
        "fig4": lambda: figure_coefficients(
            table, names.index("case1"), "Fig. 4 — Case 1: model coefficients α, β of online estimation"
        ),
        "fig5": lambda: figure_velocity_and_coefficients(
            table, names.index("case2"), "Fig. 5 — Case 2: 110 dB noise, filtering delay", True
        ),
        "fig6": lambda: figure_velocity_and_coefficients(
            table, names.index("case3"), "Fig. 6 — Case 3: + 10 % vertical COM offset (model)", True
        ),
        "fig7": lambda: figure_velocity_and_coefficients(
            table, names.index("case4"), "Fig. 7 — Case 4: −0.01 m COM reading offset", True
        ),
    }

    def render(names):
        for name in names:
            specs[name]().savefig(out / f"{name}.{fmt}", dpi=DPI, format=fmt)

    order = list(specs)
    _render_on_two_cores(render, order[1::2], order[0::2])
    return [out / f"{name}.{fmt}" for name in order]


def _render_on_two_cores(render, first, second):
    """``render(first)`` in a forked child while this process does ``render(second)``.

    Rendering is matplotlib-bound and single-threaded; on a POSIX machine with
    more than one core a fork (no re-import, no pickling) halves the wall time
    (:mod:`footplace._fork`: elsewhere both halves render here, and a failed
    child's half is re-done here).
    """
    alongside(lambda: render(first), lambda: render(second))


# -- one run (``footplace simulate --plot``) ------------------------------------
def _tick_steps(log):
    """Step index of every trace tick, ``(ticks + 1,)`` (tick 0 and the ticks of step s map to s)."""
    ticks = log.trace.time.shape[0] - 1
    per_step = ticks // log.time_end.shape[0]
    return np.clip((np.arange(ticks + 1) - 1) // per_step, 0, log.time_end.shape[0] - 1)


def _rotate_to_steps(log, world):
    """World-frame tick vectors ``(ticks + 1, n, 2)`` in the frame of the step each tick is in."""
    if not np.any(log.heading):
        return world
    psi = log.heading[_tick_steps(log)]  # (ticks + 1,)
    c, s = np.cos(psi)[:, None], np.sin(psi)[:, None]
    x, y = world[..., 0], world[..., 1]
    return np.stack([c * x + s * y, -s * x + c * y], axis=-1)  # Rᵀ(ψ) v


def com_path(log, i: int = 0):
    """World COM path of walker ``i`` from a 3D log's trace, ``(ticks + 1, 2)`` [m].

    COM = stance foot of the tick's step + the traced COM relative to it.
    """
    steps = _tick_steps(log)
    return log.stance_foot[steps, i] + log.trace.com_rel_stance[:, i]


def _figure_run_3d(log, method: str, title: str, i: int) -> Figure:
    style = controller_style(method)
    with figure_context():
        fig = Figure(figsize=(14, 8.5), layout="constrained")
        grid = fig.add_gridspec(3, 2, width_ratios=[1.0, 1.35])
        top = fig.add_subplot(grid[:, 0])
        path = com_path(log, i)
        feet = log.stance_foot[:, i]  # (steps, 2)
        left = log.stance_side[:, i] > 0
        top.plot(path[:, 0], path[:, 1], color=style.color, lw=1.2, label="COM path (true)")
        top.plot(feet[left, 0], feet[left, 1], ls="none", marker="^", ms=6, color="0.15",
                 label="left foothold")  # fmt: skip
        top.plot(feet[~left, 0], feet[~left, 1], ls="none", marker="v", ms=6, mfc="none", color="0.15",
                 label="right foothold")  # fmt: skip
        top.plot(*path[0], marker="o", ms=8, color=style.color, ls="none", label="start")
        span = np.ptp(np.concatenate([path, feet]), axis=0)  # (2,) extent [m]
        stretched = span[1] < 0.2 * span[0]
        if not stretched:
            top.set_aspect("equal", adjustable="datalim")
        top.set_xlabel("world x [m]")
        top.set_ylabel("world y [m]" + (" (stretched)" if stretched else ""))
        top.set_title("(a) top view" + (": y axis stretched to show the sway" if stretched else ""))
        top.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2)
        velocity = _rotate_to_steps(log, log.trace.velocity)
        measured = _rotate_to_steps(log, log.trace.measured_velocity)
        tr, k = log.trace, _STRIDE
        names = ("sagittal ẋ", "lateral ẏ")
        for a in range(2):
            ax = fig.add_subplot(grid[a, 1])
            ax.plot(tr.time[::k], velocity[::k, i, a], color=style.color, lw=1.2, label="true")
            ax.plot(tr.time[::k], measured[::k, i, a], color="0.15", lw=0.8, ls=(0, (2, 2)), label="measured")
            ax.plot(log.time_end, log.velocity_final[:, i, a], ls="none", marker=style.marker, ms=4,
                    color=style.color, label="true ẋ_f at touchdown")  # fmt: skip
            ax.step(log.time_end, log.target_velocity[:, i, a], where="pre", color="0.2", lw=1.0,
                    label="target at step end")  # fmt: skip
            ax.set_ylabel(f"{names[a]} [m/s]")
            ax.set_xlabel("time [s]")
            ax.set_title(f"({'bc'[a]}) {names[a].split()[0]} velocity, step frame")
            ax.legend(**_LEGEND)
        ax = fig.add_subplot(grid[2, 1])
        _error_panel(ax, {method: log}, i)
        ax.set_ylabel("‖ẋ_f − ẋ_d‖ [m/s]")
        ax.set_title("(d) per-step horizontal error, true against measured")
        fig.suptitle(title)
    return fig


def figure_run(log, method: str, title: str, i: int = 0) -> Figure:
    """One simulated run with a tick trace (``footplace simulate --plot``).

    A sagittal run: (a) velocity, true and measured, ẋ_f at each touchdown;
    (b) per-step |ẋ_f − ẋ_d|, true against measured, on a log axis. A run on
    two axes (``walker.axes = 2``): (a) a top view (COM path, footholds),
    (b, c) the sagittal and lateral velocity, (d) the per-step error norm.

    Raises:
        ConfigError: ``log`` has no tick trace (simulate with ``trace=True``).
    """
    if log.trace is None:
        raise ConfigError("log.trace", None, "is needed to plot a run (simulate with trace=True)")
    if log.velocity_final.ndim == 3 and log.axes == 2:
        return _figure_run_3d(log, method, title, i)
    log = _sagittal(log)
    with figure_context():
        fig = Figure(figsize=(12.5, 7.2), layout="constrained")
        axes = fig.subplots(2, 1, height_ratios=[1.2, 1.0])
        _velocity_panel(axes[0], {method: log}, i, measured_lines=True)
        axes[0].set_title("(a) COM velocity; markers: ẋ_f at each touchdown")
        _error_panel(axes[1], {method: log}, i)
        axes[1].set_title("(b) per-step error |ẋ_f − ẋ_d|: true (solid) against measured (dashed)")
        fig.suptitle(title)
    return fig


def figure_table_3d(table) -> Figure:
    """The 3D study (:func:`footplace.experiments.run_table_3d`): per-axis steady-state errors.

    One panel per axis; for each case, the table's methods side by side, the true
    error as a filled bar and the measured one as a hollow bar on a log axis
    (an exact case is drawn at :data:`ERROR_FLOOR`).
    """
    rows = table.rows()
    cases = list(dict.fromkeys(r["case"] for r in rows))
    methods = list(dict.fromkeys(r["method"] for r in rows))
    fig = Figure(figsize=(12, 4.8), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    width = 0.8 / (2 * len(methods))
    x = np.arange(len(cases))
    for ax, axis in zip(axes, ("x", "y"), strict=True):
        for j, method in enumerate(methods):
            style = controller_style(method)
            by_case = {r["case"]: r for r in rows if r["method"] == method}
            for k, kind in enumerate(("true", "measured")):
                values = [max(by_case[c][f"sse_{kind}_{axis}"] or ERROR_FLOOR, ERROR_FLOOR) for c in cases]
                offset = (2 * j + k - len(methods) + 0.5) * width
                ax.bar(
                    x + offset,
                    values,
                    width,
                    color=style.color if kind == "true" else "none",
                    edgecolor=style.color,
                    hatch=None if kind == "true" else "//",
                    label=f"{controller_label(method)}: {kind}",
                )
        ax.set_yscale("log")
        for i, c in enumerate(cases):
            if all((r[f"sse_true_{axis}"] or 0.0) < ERROR_FLOOR for r in rows if r["case"] == c):
                ax.annotate(f"exact\n(< {ERROR_FLOOR:g})", (x[i], ERROR_FLOOR * 3), ha="center", fontsize=9)
        ax.set_xticks(x, [c.split("/")[-1] for c in cases])
        ax.set_title(f"({'a' if axis == 'x' else 'b'}) {'sagittal' if axis == 'x' else 'lateral'} axis")
        ax.set_xlabel("case (3D LIP walker, step width 0.2 m)")
        ax.grid(True, axis="y", which="both", alpha=0.3)
    axes[0].set_ylabel("steady-state |ẋ_f − ẋ_d| [m/s] (last 10 steps)")
    axes[1].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9)
    fig.suptitle("3D study: the paper's four cases on both axes, true (filled) and measured (hatched)")
    return fig


def write_figure_3d(table, out_dir, fmt: str = "png") -> Path:
    """Write :func:`figure_table_3d` as ``fig3d`` (``.png``, ``.svg`` or ``.pdf``) into ``out_dir``.

    Raises:
        ConfigError: ``fmt`` is not one of :data:`~footplace.plots.style.FORMATS`.
    """
    fmt = _check_format(fmt)
    path = Path(out_dir) / f"fig3d.{fmt}"
    figure_table_3d(table).savefig(path, dpi=DPI, format=fmt)
    return path
