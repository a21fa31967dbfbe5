"""Figures 3-7 of the paper from a :class:`~footplace.experiments.TableOne`.

Rendered with matplotlib's Agg backend (no display needed).
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from footplace.experiments import TableOne  # noqa: E402

__all__ = ["figure_coefficients", "figure_run", "figure_velocity_and_coefficients", "write_figures"]

_COLORS = {"lip": "tab:red", "online": "tab:blue"}
_STRIDE = 5  # plot every 5th tick (5 ms at the paper's 1 ms tick): enough for a 0.5 s step
_LABELS = {"lip": "LIP model", "online": "online estimation"}


def _sagittal(log):
    """The sagittal view of a log (these figures study the sagittal axis)."""
    return log.axis(0) if log.velocity_final.ndim == 3 else log


def _velocity_panel(ax, logs: dict, i: int):
    logs = {method: _sagittal(log) for method, log in logs.items()}
    for method, log in logs.items():
        tr, k = log.trace, _STRIDE
        ax.plot(
            tr.time[::k],
            tr.velocity[::k, i],
            color=_COLORS.get(method),
            lw=0.8,
            label=f"{_LABELS.get(method, method)} (true)",
        )
        ax.plot(
            tr.time[::k],
            tr.measured_velocity[::k, i],
            color=_COLORS.get(method),
            lw=0.8,
            ls="--",
            alpha=0.7,
            label=f"{_LABELS.get(method, method)} (measured)",
        )
        ax.plot(log.time_end, log.velocity_final[:, i], "o", ms=2.5, color=_COLORS.get(method))
    log = next(iter(logs.values()))
    ax.step(
        log.time_end, log.target_velocity[:, i], where="pre", color="k", lw=0.8, label="target $\\dot x_d$"
    )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("COM velocity [m/s]")
    ax.legend(fontsize=7, ncol=2, loc="lower right")


def _coefficient_panels(axes, table: TableOne, i: int, method="online"):
    log = _sagittal(table.logs[method])
    t = log.time_end - log.time_end[0]  # coefficients held while planning each step
    for j in range(3):
        axes[0][j].plot(t, log.alpha[:, i, j], color="tab:blue")
        axes[0][j].set_title(f"$\\alpha_{j + 1}$", fontsize=9)
        axes[1][j].plot(t, log.beta[:, i, j], color="tab:green")
        axes[1][j].set_title(f"$\\beta_{j + 1}$", fontsize=9)
        axes[1][j].set_xlabel("time [s]")


def figure_coefficients(table: TableOne, i: int, title: str):
    """α and β of online estimation per step (Fig. 4)."""
    fig, axes = plt.subplots(2, 3, figsize=(10, 5), sharex=True)
    _coefficient_panels(axes, table, i)
    fig.suptitle(title)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.08, top=0.9, hspace=0.55, wspace=0.3)
    return fig


def figure_velocity_and_coefficients(table: TableOne, i: int, title: str, error_panel: bool):
    """Velocity, optionally measured-minus-true velocity, and α3/β3 (Figs. 3, 5-7)."""
    rows = 3 if error_panel else 2
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.8 * rows))
    _velocity_panel(axes[0], table.logs, i)
    axes[0].set_title("(a) velocity")
    if error_panel:
        ax = axes[1]
        for method, log in table.logs.items():
            log = _sagittal(log)
            tr, k = log.trace, _STRIDE
            ax.plot(
                tr.time[::k],
                tr.measured_velocity[::k, i] - tr.velocity[::k, i],
                color=_COLORS.get(method),
                lw=0.7,
                label=_LABELS.get(method, method),
            )
        ax.set_ylabel("$e_{\\dot x}$ = measured − true [m/s]")
        ax.set_xlabel("time [s]")
        ax.set_title("(b) effect of noise and filtering on the velocity reading")
        ax.legend(fontsize=7, loc="upper right")
    ax = axes[-1]
    log = _sagittal(table.logs["online"])
    ax.plot(log.time_end - log.time_end[0], log.alpha[:, i, 2], label="$\\alpha_3$ [m/s]")
    ax.plot(log.time_end - log.time_end[0], log.beta[:, i, 2], label="$\\beta_3$ [m]")
    ax.set_xlabel("time [s]")
    ax.set_title(f"({'c' if error_panel else 'b'}) online estimation: lumped error terms")
    ax.legend(fontsize=7, loc="center right")
    fig.suptitle(title)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.08, top=0.9, hspace=0.55, wspace=0.3)
    return fig


def write_figures(table: TableOne, out_dir) -> list[Path]:
    """Write ``fig3.png`` .. ``fig7.png`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = [s.name for s in table.scenarios]
    specs = {
        "fig3.png": lambda: figure_velocity_and_coefficients(
            table, names.index("case1"), "Fig. 3 — Case 1: LIP model vs online estimation", False
        ),
        "fig4.png": lambda: figure_coefficients(
            table, names.index("case1"), "Fig. 4 — Case 1: model coefficients α, β of online estimation"
        ),
        "fig5.png": lambda: figure_velocity_and_coefficients(
            table, names.index("case2"), "Fig. 5 — Case 2: 110 dB noise, filtering delay", True
        ),
        "fig6.png": lambda: figure_velocity_and_coefficients(
            table, names.index("case3"), "Fig. 6 — Case 3: + 10 % vertical COM offset (model)", True
        ),
        "fig7.png": lambda: figure_velocity_and_coefficients(
            table, names.index("case4"), "Fig. 7 — Case 4: −0.01 m COM reading offset", True
        ),
    }

    def render(names):
        for name in names:
            fig = specs[name]()
            fig.savefig(out / name, dpi=90)
            plt.close(fig)

    order = list(specs)
    _render_on_two_cores(render, order[1::2], order[0::2])
    return [out / name for name in order]


def _render_on_two_cores(render, first, second):
    """``render(first)`` in a forked child while this process does ``render(second)``.

    Rendering is matplotlib-bound and single-threaded; on a POSIX machine with
    more than one core a fork (no re-import, no pickling) halves the wall time.
    Elsewhere both halves render here. A failed child is re-done here.
    """
    if not hasattr(os, "fork") or (os.cpu_count() or 1) < 2:
        render(first + second)
        return
    pid = os.fork()
    if pid == 0:  # the child: render, then leave without running the parent's cleanup
        code = 0
        try:
            render(first)
        except BaseException:  # noqa: BLE001 - any failure is reported by the exit code
            code = 1
        os._exit(code)
    render(second)
    _, status = os.waitpid(pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        render(first)


def figure_run(log, method: str, title: str, i: int = 0):
    """Velocity (true, measured) of one simulated run with a tick trace."""
    fig, ax = plt.subplots(figsize=(9, 3.2))
    _velocity_panel(ax, {method: log}, i)
    ax.set_title(title)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.08, top=0.9, hspace=0.55, wspace=0.3)
    return fig
