"""Figures that show the finding (issue 10): style, labels, layout, data drawn, formats, results as data.

No pixels are compared: the tests read what each figure draws (line data,
scales, labels, extents after a draw) and check it against the run it plots.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from footplace.control import POLICIES
from footplace.errors import ConfigError
from footplace.experiments import evaluate, load_scenario, run_table_one, simulate
from footplace.plots import (
    ERROR_FLOOR,
    com_path,
    controller_style,
    figure_coefficients,
    figure_run,
    figure_velocity_and_coefficients,
    step_errors,
    write_figures,
)
from footplace.plots.style import OKABE_ITO


@pytest.fixture(scope="module")
def table():
    return run_table_one(trace=True)


def _names(table):
    return [s.name for s in table.scenarios]


def _drawn(fig):
    """Draw ``fig`` on an Agg canvas; return its renderer."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _assert_inside(fig):
    """Every axes with its labels, title, tick labels and legend lies inside the figure."""
    renderer = _drawn(fig)
    box = fig.bbox
    for ax in fig.axes:
        tight = ax.get_tightbbox(renderer)
        assert tight.x0 >= box.x0 - 1 and tight.y0 >= box.y0 - 1, (ax.get_title(), tight, box)
        assert tight.x1 <= box.x1 + 1 and tight.y1 <= box.y1 + 1, (ax.get_title(), tight, box)
    for text in fig.texts:
        extent = text.get_window_extent(renderer)
        assert box.x0 - 1 <= extent.x0 and extent.x1 <= box.x1 + 1


def _assert_labelled(fig):
    """Every axes has an x and a y label, each y label with a unit in brackets."""
    for ax in fig.axes:
        if ax.get_label() == "<colorbar>":
            continue
        assert ax.get_xlabel() or ax.get_shared_x_axes().get_siblings(ax) != [ax], ax.get_title()
        assert "[" in ax.get_ylabel() and "]" in ax.get_ylabel(), (ax.get_title(), ax.get_ylabel())


def _lines_by_label(ax):
    return {line.get_label(): line for line in ax.get_lines()}


# -- one style per controller ---------------------------------------------------
def test_every_builtin_controller_has_its_own_style_from_a_colour_blind_safe_palette():
    styles = {name: controller_style(name) for name in POLICIES}
    assert len(styles) >= 11
    assert len(set(styles.values())) == len(styles)  # no two controllers look alike
    assert len({s.marker for s in styles.values()}) == len(styles)  # even in black and white
    for name, style in styles.items():
        assert style.color in OKABE_ITO.values(), name
        assert style.color != OKABE_ITO["yellow"], name
    # same colour ⇒ a different line style (readable without markers)
    for a in styles:
        for b in styles:
            if a < b and styles[a].color == styles[b].color:
                assert styles[a].linestyle != styles[b].linestyle, (a, b)
    assert styles["lip"].color != styles["hlip"].color  # issue 10: lip hid under hlip


def test_a_plugin_controller_gets_a_stable_style_unlike_any_builtin():
    first, again = controller_style("mypkg.mod:MyPolicy"), controller_style("mypkg.mod:MyPolicy")
    assert first == again
    assert first.linestyle not in {controller_style(n).linestyle for n in POLICIES}


# -- the Table I figures --------------------------------------------------------
def test_fig5_shows_per_step_true_against_measured_error_on_a_log_axis(table):
    i = _names(table).index("case2")
    fig = figure_velocity_and_coefficients(table, i, "t", error_panel=True)
    titles = [ax.get_title() for ax in fig.axes]
    error_ax = fig.axes[[k for k, t in enumerate(titles) if "per-step error" in t][0]]
    assert error_ax.get_yscale() == "log"
    lines = _lines_by_label(error_ax)
    log = table.logs["online"].axis(0)
    true, measured = step_errors(log, i)
    np.testing.assert_allclose(lines["online estimation: true"].get_ydata(), np.clip(true, ERROR_FLOOR, None))
    np.testing.assert_allclose(
        lines["online estimation: measured"].get_ydata(), np.clip(measured, ERROR_FLOOR, None)
    )
    # the finding is visible: the measured error is > 10x below the true one at the end
    assert (
        lines["online estimation: true"].get_ydata()[-1]
        > 10 * lines["online estimation: measured"].get_ydata()[-1]
    )
    low, high = error_ax.get_ylim()
    assert low <= min(measured[-10:]) and high >= max(step_errors(table.logs["lip"].axis(0), i)[0])


def test_fig5_marks_touchdowns_in_the_zoomed_reading_error_panel(table):
    i = _names(table).index("case2")
    fig = figure_velocity_and_coefficients(table, i, "t", error_panel=True)
    ax = [a for a in fig.axes if "reading" in a.get_title()][0]
    assert ax.get_title().startswith("(b)")  # the README cites "Fig. 5b" for this sawtooth
    vertical = [
        line for line in ax.get_lines() if len(set(line.get_xdata())) == 1 and len(line.get_xdata()) == 2
    ]
    t_end = table.logs["online"].time_end
    low, high = ax.get_xlim()
    expected = t_end[(t_end >= low) & (t_end <= high)]
    assert sorted(float(line.get_xdata()[0]) for line in vertical) == pytest.approx(sorted(expected))


def test_fig3_draws_lip_and_online_distinguishably_where_they_coincide(table):
    i = _names(table).index("case1")
    fig = figure_velocity_and_coefficients(table, i, "t", error_panel=False)
    ax = fig.axes[0]
    lines = _lines_by_label(ax)
    lip, online = lines["LIP model: true ẋ"], lines["online estimation: true ẋ"]
    np.testing.assert_allclose(lip.get_ydata(), online.get_ydata(), atol=1e-9)  # Case 1: the same run
    assert lip.get_color() != online.get_color()
    assert lip.get_linewidth() > 2 * online.get_linewidth()  # wide underneath, thin dashed on top
    assert online.get_linestyle() != "-"
    lip_f, online_f = (
        lines["LIP model: true ẋ_f at touchdown"],
        lines["online estimation: true ẋ_f at touchdown"],
    )
    assert lip_f.get_markersize() > online_f.get_markersize()
    assert "coincide" in fig._suptitle.get_text()


def test_alpha3_and_beta3_have_their_own_labelled_axes(table):
    i = _names(table).index("case2")
    fig = figure_velocity_and_coefficients(table, i, "t", error_panel=True)
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    assert "α3 [m/s]" in ylabels and "β3 [m]" in ylabels
    alpha_ax = fig.axes[ylabels.index("α3 [m/s]")]
    beta_ax = fig.axes[ylabels.index("β3 [m]")]
    assert alpha_ax is not beta_ax
    log = table.logs["online"].axis(0)
    np.testing.assert_allclose(alpha_ax.get_lines()[0].get_ydata(), log.alpha[:, i, 2])
    np.testing.assert_allclose(beta_ax.get_lines()[0].get_ydata(), log.beta[:, i, 2])


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_table_figures_are_labelled_with_units_and_nothing_is_clipped(table, case):
    i = _names(table).index(case)
    fig = figure_velocity_and_coefficients(table, i, "Fig. — a long title", error_panel=case != "case1")
    _assert_labelled(fig)
    _assert_inside(fig)
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is not None:  # off the data: anchored right of the axes
            assert legend.get_bbox_to_anchor().x0 >= ax.bbox.x1 - 1


def test_fig4_labels_every_coefficient_with_its_unit(table):
    fig = figure_coefficients(table, _names(table).index("case1"), "Fig. 4")
    ylabels = sorted(ax.get_ylabel() for ax in fig.axes)
    assert ylabels == sorted(["α1 [1/s]", "α2 [–]", "α3 [m/s]", "β1 [s]", "β2 [s]", "β3 [m]"])
    _assert_inside(fig)


def test_write_figures_in_each_format(table, tmp_path):
    for fmt, magic in (("svg", b"<?xml"), ("pdf", b"%PDF")):
        paths = write_figures(table, tmp_path / fmt, fmt=fmt)
        assert [p.name for p in paths] == [f"fig{k}.{fmt}" for k in range(3, 8)]
        for p in paths:
            assert p.read_bytes()[:5].startswith(magic)
    with pytest.raises(ConfigError, match="--format"):
        write_figures(table, tmp_path / "x", fmt="jpg")


# -- one run: sagittal and 3D ------------------------------------------------------
def test_figure_run_sagittal_shows_both_velocities_and_the_error_panel():
    log = simulate(load_scenario("case2").with_overrides(["walker.steps=20"]), "lip", trace=True)
    fig = figure_run(log, "lip", "t")
    assert len(fig.axes) == 2 and fig.axes[1].get_yscale() == "log"
    lines = _lines_by_label(fig.axes[0])
    assert {"LIP model: true ẋ", "LIP model: measured ẋ", "target ẋ_d"} <= set(lines)
    _assert_labelled(fig)
    _assert_inside(fig)


def test_figure_run_3d_draws_a_top_view_from_the_trace_and_the_footholds():
    log = simulate(load_scenario("3d/turn").with_overrides(["walker.steps=20"]), "online", trace=True)
    path = com_path(log)
    jumps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert jumps.max() < 5 * np.median(jumps)  # continuous through every touchdown: no stance-frame jumps
    # the COM walks between its feet: each foothold within reach of the path
    assert np.all(np.min(np.linalg.norm(log.stance_foot[:, 0, None] - path[None], axis=-1), axis=1) < 0.5)
    fig = figure_run(log, "online", "t")
    top = [ax for ax in fig.axes if "top view" in ax.get_title()][0]
    lines = _lines_by_label(top)
    np.testing.assert_allclose(lines["COM path (true)"].get_xydata(), path)
    left = log.stance_side[:, 0] > 0
    np.testing.assert_allclose(lines["left foothold"].get_xydata(), log.stance_foot[left, 0])
    np.testing.assert_allclose(lines["right foothold"].get_xydata(), log.stance_foot[~left, 0])
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    assert "sagittal ẋ [m/s]" in ylabels and "lateral ẏ [m/s]" in ylabels
    _assert_inside(fig)


def test_figure_run_needs_a_trace():
    log = simulate(load_scenario("case1").with_overrides(["walker.steps=20"]), "lip")
    with pytest.raises(ConfigError, match="trace"):
        figure_run(log, "lip", "t")


# -- benchmark plots --------------------------------------------------------------
def _summary(pd, controllers, values, falls=None):
    rows = []
    for c in controllers:
        for v in values:
            fall = 0.0 if falls is None else falls.get((c, v), 0.0)
            err = math.nan if fall == 1.0 else 1e-3 * (1 + controllers.index(c)) * (1 + v * 100)
            rows.append(
                {
                    "scenario": f"sweeps/lag_tau{round(v * 1000)}ms",
                    "sweep": "lag",
                    "sweep_value": v,
                    "controller": c,
                    "fall_rate": fall,
                    "sse_true_median": err,
                    "sse_true_p90": err * 2,
                    "sse_true_median_all": math.inf if fall >= 0.5 else err,
                }
            )
    rows.append(dict(rows[0], scenario="case2", sweep="", sweep_value=math.nan))
    return pd.DataFrame(rows)


def test_heatmap_columns_in_numeric_order_and_rows_by_rank():
    pd = pytest.importorskip("pandas")
    from footplace.benchmark.figures import figure_heatmap, heatmap_order

    values = [0.0, 0.01, 0.02, 0.002, 0.03, 0.005]  # the order of the scenario list, not numeric
    controllers = ["worst", "middle", "best"]
    summary = _summary(pd, ["best", "middle", "worst"], values)  # errors: best < middle < worst
    names = [f"sweeps/lag_tau{round(v * 1000)}ms" for v in values]
    columns, rows = heatmap_order(summary, ["case2", *names], controllers)
    assert columns == ["case2"] + [f"sweeps/lag_tau{t}ms" for t in (0, 2, 5, 10, 20, 30)]
    assert rows == ["best", "middle", "worst"]
    fig = figure_heatmap(summary, ["case2", *names], controllers)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()][1:] == [
        f"lag_tau{t}ms" for t in (0, 2, 5, 10, 20, 30)
    ]
    assert [t.get_text() for t in ax.get_yticklabels()] == rows
    assert min(t.get_fontsize() for t in ax.texts) >= 7  # readable cell labels
    _assert_inside(fig)


@pytest.mark.parametrize(("rows", "long_names"), [(1, False), (2, False), (13, False), (6, True), (2, True)])
def test_both_heat_maps_say_how_their_rows_are_ordered_and_stay_inside_with_few_rows(rows, long_names):
    pd = pytest.importorskip("pandas")
    from footplace.benchmark.figures import figure_heatmap, figure_regret

    controllers = [f"controller_{i}" for i in range(rows)]
    summary = _summary(pd, controllers, [0.0, 0.01, 0.02])
    if long_names:  # a user's scenario files: column labels of 50 characters
        summary["scenario"] = summary["scenario"].map(lambda name: f"my_lab/{name:_<43}")
    names = sorted(set(summary["scenario"]))
    cells = [f"grid/{'x' * 45 if long_names else ''}{c}" for c in "abc"]
    ratios = pd.DataFrame(np.linspace(1.0, 30.0, 3 * rows).reshape(3, rows), index=cells, columns=controllers)
    for fig, order in ((figure_heatmap(summary, names, controllers), "best mean rank"),
                       (figure_regret(ratios), "smallest worst regret")):  # fmt: skip
        ax = fig.axes[0]
        assert f"{order} on top" in " ".join((ax.get_ylabel() + " " + ax.get_title()).split())
        assert ax.get_ylabel().startswith("controller")
        _assert_inside(fig)


def test_sweep_plot_marks_fallen_seeds_instead_of_dropping_them():
    pd = pytest.importorskip("pandas")
    from footplace.benchmark.figures import figure_sweep

    values = [0.0, 0.01, 0.02]
    summary = _summary(pd, ["lip", "online"], values, falls={("lip", 0.01): 0.3, ("lip", 0.02): 1.0})
    fig = figure_sweep(summary, "lag", xlabel="lag [ms]", scale=1000.0)
    error_ax, fall_ax = fig.axes
    assert error_ax.get_yscale() == "log"
    crosses = [line for line in error_ax.get_lines() if line.get_marker() == "x" and len(line.get_xdata())]
    assert [list(c.get_xdata()) for c in crosses] == [[10.0]]  # partly fallen: crossed
    lip_falls = [line for line in fall_ax.get_lines() if line.get_color() == controller_style("lip").color]
    np.testing.assert_allclose(lip_falls[0].get_ydata(), [0.0, 30.0, 100.0])  # all fell: still drawn
    assert "fell" in fall_ax.get_ylabel() and "%" in fall_ax.get_ylabel()
    _assert_labelled(fig)
    _assert_inside(fig)


def test_benchmark_write_plots_in_each_format(tmp_path):
    pd = pytest.importorskip("pandas")
    from footplace.benchmark.figures import write_plots

    summary = _summary(pd, ["lip", "online"], [0.0, 0.01])
    names = sorted(set(summary["scenario"]))
    paths = write_plots(summary, tmp_path, names, ["lip", "online"], fmt="svg")
    assert sorted(p.name for p in paths) == ["error_vs_lag.svg", "heatmap_true_error.svg"]
    assert all(p.read_bytes().startswith(b"<?xml") for p in paths)
    with pytest.raises(ConfigError):
        write_plots(summary, tmp_path, names, ["lip"], fmt="gif")


# -- results as data ----------------------------------------------------------------
def test_steplog_to_pandas_is_long_with_every_per_step_field():
    pytest.importorskip("pandas")
    log = simulate(load_scenario("3d/case2").with_overrides(["walker.steps=20"]), "online")
    frame = log.to_pandas()
    steps, n, d = log.velocity_final.shape
    assert len(frame) == steps * n * d
    expected = {"step", "walker", "axis", "time", "velocity_final", "measured_velocity_final", "alpha_3"}
    expected |= {"beta_3", "stance_side", "status", "stance_foot", "target_velocity"}
    assert expected <= set(frame.columns)
    y = frame[(frame["axis"] == "y") & (frame["step"] == 7)].iloc[0]
    assert y["velocity_final"] == log.velocity_final[7, 0, 1]
    assert y["alpha_3"] == log.alpha[7, 0, 1, 2]
    assert y["time"] == log.time_end[7]
    assert y["stance_side"] == log.stance_side[7, 0]
    sagittal = log.axis(0).to_pandas()
    assert len(sagittal) == steps * n and set(sagittal["axis"]) == {"x"}
    np.testing.assert_array_equal(sagittal["velocity_final"], log.velocity_final[:, 0, 0])


def test_metrics_to_pandas_one_row_per_walker():
    pytest.importorskip("pandas")
    log = simulate(load_scenario("case2").with_overrides(["walker.steps=20"]), "online")
    metrics = evaluate(log)
    frame = metrics.to_pandas()
    assert list(frame["walker"]) == [0]
    assert frame["sse_true"].iloc[0] == metrics.sse_true[0]
    assert set(metrics.__dataclass_fields__) <= set(frame.columns)


def test_to_pandas_without_pandas_names_the_extra(monkeypatch):
    import builtins

    from footplace.errors import FootplaceError

    real = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name == "pandas" or name.startswith("pandas."):
            raise ImportError("No module named 'pandas'")
        return real(name, *args, **kwargs)

    log = simulate(load_scenario("case1").with_overrides(["walker.steps=20"]), "lip")
    monkeypatch.setattr(builtins, "__import__", no_pandas)
    with pytest.raises(FootplaceError, match=r"footplace\[benchmark\]"):
        log.to_pandas()
    with pytest.raises(FootplaceError, match=r"Metrics.to_pandas needs pandas"):
        evaluate(log).to_pandas()
