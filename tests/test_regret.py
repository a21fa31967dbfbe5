"""The regret leaderboard (footplace.benchmark.regret) and the grid it ranks.

Tier 2: on a table made by hand, every ratio is the one computed here from
its definition (a controller's median over all seeds, a fall as ∞, over the
cell's best, floors applied), recovery time in a push cell, the worst and
geometric-mean rows, the falls; the shipped grid loads and is excluded
from the default benchmark.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pd = pytest.importorskip("pandas")

from footplace.benchmark.regret import ERROR_FLOOR, TOLERANCE, regret_board  # noqa: E402
from footplace.experiments import list_scenarios, load_scenario  # noqa: E402


def rows(scenario, controller, errors, *, recovery=None, fallen=(), step_time=0.5):
    out = []
    for seed, error in enumerate(errors):
        fell = seed in fallen
        out.append(
            {
                "scenario": scenario,
                "controller": controller,
                "seed": seed,
                "status": "fallen" if fell else "ok",
                "sse_true": math.nan if fell else error,
                "recovery_time": math.nan if fell or recovery is None else recovery[seed],
                "step_time": step_time,
            }
        )
    return out


@pytest.fixture
def table():
    data = []
    # an error cell: medians a 2e-3, b 3e-3, c ∞ (2 of 3 seeds fell)
    data += rows("cell/error", "a", [1e-3, 2e-3, 9e-3])
    data += rows("cell/error", "b", [3e-3, 3e-3, 3e-3])
    data += rows("cell/error", "c", [1e-4, 1e-4, 1e-4], fallen=(0, 1))
    # an exact cell: everything below the floor is equal
    data += rows("cell/exact", "a", [1e-12, 1e-12, 1e-12])
    data += rows("cell/exact", "b", [1e-15, 1e-15, 1e-15])
    data += rows("cell/exact", "c", [4e-6, 4e-6, 4e-6])
    # a push cell by recovery time: medians a 2.0 s, b 3.0 s, c never (NaN)
    data += rows("cell/push", "a", [1e-3] * 3, recovery=[1.0, 2.0, 5.0])
    data += rows("cell/push", "b", [1e-3] * 3, recovery=[3.0, 3.0, 3.0])
    data += rows("cell/push", "c", [1e-3] * 3, recovery=[math.nan, math.nan, 0.2])
    return pd.DataFrame(data)


def test_every_ratio_is_its_definition(table):
    text, ratios = regret_board(table, push_cells=["cell/push"])
    expected = {
        ("cell/error", "a"): 1.0,
        ("cell/error", "b"): 3e-3 / 2e-3,
        ("cell/error", "c"): math.inf,  # its median seed fell
        ("cell/exact", "a"): 1.0,  # both below the floor
        ("cell/exact", "b"): 1.0,
        ("cell/exact", "c"): 4e-6 / ERROR_FLOOR,
        ("cell/push", "a"): 1.0,
        ("cell/push", "b"): 3.0 / 2.0,
        ("cell/push", "c"): math.inf,  # median seed never recovered
    }
    for (cell, controller), value in expected.items():
        assert ratios.loc[cell, controller] == pytest.approx(value, rel=1e-12), (cell, controller)
    assert list(ratios.columns) == ["a", "b", "c"]  # ranked by worst regret
    lines = {
        line.split("|")[2].strip(): line
        for line in text.splitlines()
        if line.startswith("| ") and "`" in line
    }
    # a: worst 1, geomean 1, 3/3 within; b: worst 1.5 (two cells), geomean (1.5·1·1.5)^(1/3)
    assert "| 1.00 | 1.00 | 3/3 | 0/9 |" in lines["`a`"]
    assert f"| 1.50 | {(1.5 * 1.5) ** (1 / 3):.2f} | 1/3 | 0/9 |" in lines["`b`"]
    assert "| ∞ | ∞ | 0/3 | 2/9 |" in lines["`c`"]
    assert "(2 fell)" in text and "recovery" in text


def test_a_recovery_faster_than_one_step_counts_as_one_step(table):
    faster = table.copy()
    faster.loc[(faster.scenario == "cell/push") & (faster.controller == "b"), "recovery_time"] = 0.01
    faster.loc[(faster.scenario == "cell/push") & (faster.controller == "a"), "recovery_time"] = 0.3
    _, ratios = regret_board(faster, push_cells=["cell/push"])
    assert ratios.loc["cell/push", "a"] == ratios.loc["cell/push", "b"] == 1.0  # both below T = 0.5 s


def test_a_cell_where_every_controller_fell_is_unscored(table):
    fell = table.copy()
    mask = fell.scenario == "cell/error"
    fell.loc[mask, "status"] = "fallen"
    fell.loc[mask, "sse_true"] = math.nan
    text, ratios = regret_board(fell, push_cells=["cell/push"])
    assert ratios.loc["cell/error"].isna().all()
    assert "| 2/2 |" in next(line for line in text.splitlines() if "| `a` |" in line)  # 2 scored cells


def test_the_grid_is_shipped_and_kept_out_of_the_default_benchmark():
    from footplace.benchmark.points import select_points  # noqa: PLC0415

    names = [name for name in list_scenarios() if name.startswith("grid/")]
    assert len(names) == 24
    for name in names:
        load_scenario(name)  # every cell loads
    assert not any(p.name.startswith("grid/") for p in select_points())
    assert len(select_points("grid/case2_*")) == 4
    assert TOLERANCE == 1.25
    assert np.isclose(ERROR_FLOOR, 1e-6)
