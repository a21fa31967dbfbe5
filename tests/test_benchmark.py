"""The Monte Carlo benchmark harness (``footplace benchmark``).

Contracts: the tidy table's shape and columns, bad input (exit 2, one line,
nothing written), sweep-file expansion. Closed loop, tiny: in-process and
distributed runs agree bit for bit, a killed sweep resumes computing only
what is missing, and a broken controller is reported per seed.
"""

from __future__ import annotations

import json
import logging
import math

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")
distributed = pytest.importorskip("dask.distributed")

from footplace.benchmark import COLUMNS, SWEEP_AXES, resolve_methods, select_points  # noqa: E402
from footplace.benchmark import execute as execute_module  # noqa: E402
from footplace.benchmark.points import load_points_file  # noqa: E402
from footplace.cli import main  # noqa: E402
from footplace.control import POLICIES, Policy  # noqa: E402
from footplace.errors import ConfigError, ScenarioError, UnknownNameError  # noqa: E402
from footplace.experiments import list_scenarios  # noqa: E402

# 2 scenarios × 2 methods × 3 seeds, 8 steps (4 s) each
TINY = ["--scenarios", "case1,case2", "--methods", "lip,online", "--seeds", "3", "--set", "walker.steps=20"]


def bench(out, *extra):
    code = main(["benchmark", *TINY, "--no-progress", "--out", str(out), *extra])
    assert code == 0
    return out


def table(out):
    return pd.read_parquet(out / "results.parquet")


@pytest.fixture(scope="module")
def cluster():
    """A 2-worker LocalCluster on 127.0.0.1, started by the test itself."""
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=":0",
        silence_logs=logging.ERROR,
    ) as local:
        yield local


# -- scenarios ---------------------------------------------------------------
def test_shipped_sweeps_are_listed_and_carry_their_factor():
    names = list_scenarios()
    sweeps = [n for n in names if n.startswith("sweeps/")]
    assert {"case1", "case2", "case3", "case4"} <= set(names)
    assert {n.split("/")[1].split("_")[0] for n in sweeps} == set(SWEEP_AXES)
    lag = select_points("sweeps/lag_*")
    assert [p.sweep for p in lag] == ["lag"] * 6
    assert sorted(p.sweep_value for p in lag) == pytest.approx([0, 0.002, 0.005, 0.01, 0.02, 0.03])
    noise = sorted(p.sweep_value for p in select_points("sweeps/noise_*"))
    assert noise == [20, 30, 40, 60, 80, 110]
    heights = sorted(p.sweep_value for p in select_points("sweeps/height_*"))
    assert heights == pytest.approx([-0.2, -0.1, 0, 0.1, 0.2])
    for point in select_points("sweeps/scale_*"):  # each run lasts 30 s
        walker = point.scenario.walker
        assert walker.steps * walker.step_time == pytest.approx(30.0)
        assert point.scenario.model.com_height == walker.com_height


def test_sweep_file_expands_into_points(tmp_path):
    path = tmp_path / "tau.toml"
    path.write_text(
        'base = "case2"\n[set]\nwalker.steps = 12\n'
        '[sweep]\nkey = "sensor.lowpass_time_constant"\nvalues = [0.0, 0.01]\n'
    )
    points = load_points_file(path)
    assert [p.name for p in points] == ["tau/lowpass_time_constant=0.0", "tau/lowpass_time_constant=0.01"]
    assert [p.sweep for p in points] == ["tau", "tau"]
    assert [p.sweep_value for p in points] == [0.0, 0.01]
    assert [p.scenario.sensor.lowpass_time_constant for p in points] == [0.0, 0.01]
    assert all(p.scenario.walker.steps == 12 for p in points)

    joint = tmp_path / "z.toml"
    joint.write_text(
        'base = "case1"\n[sweep]\nkeys = ["walker.com_height", "model.com_height"]\n'
        "values = [[0.8, 0.8], [1.0, 1.1]]\n"
    )
    points = select_points(str(joint))
    assert [(p.scenario.walker.com_height, p.scenario.model.com_height) for p in points] == [
        (0.8, 0.8),
        (1.0, 1.1),
    ]


@pytest.mark.parametrize(
    "text, error",
    [
        ("base = 'case2'\n[sweep\nkey = 'sensor.snr_db'\n", ScenarioError),  # not TOML
        ("base = 'case2'\nbogus = 1\n[sweep]\nkey = 'sensor.snr_db'\nvalues = [40]\n", UnknownNameError),
        ("base = 'case2'\n[sweep]\nkey = 'sensor.nope'\nvalues = [40]\n", UnknownNameError),
        ("base = 'case2'\n[sweep]\nkey = 'sensor.snr_db'\nvalues = [40, 'loud']\n", ConfigError),
        ("base = 'case2'\n[sweep]\nkey = 'sensor.snr_db'\nvalues = []\n", ConfigError),
        ("base = 'case2'\n[sweep]\nkey = 'sensor.snr_db'\nvalues = [40, 40]\n", ScenarioError),
        (
            "base = 'case2'\n[set]\n'sensor.snr_db' = 30\n[sweep]\nkey = 'sensor.snr_db'\nvalues = [40]\n",
            ScenarioError,
        ),  # contradictory: set and swept
        ("base = 'case9'\n[sweep]\nkey = 'sensor.snr_db'\nvalues = [40]\n", UnknownNameError),
        ("base = 'case2'\n[sweep]\nkey = 'walker.dt'\nvalues = [0.0007]\n", ConfigError),  # dt must divide T
    ],
)
def test_malformed_sweep_file_raises(tmp_path, text, error):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(error):
        load_points_file(path)


def test_default_methods_follow_the_registry(monkeypatch):
    class Extra(Policy):
        name = "extra_for_test"

        def place(self, x0, v0, vd):
            return self.lip_placement(x0, v0, vd)

    monkeypatch.setitem(POLICIES, Extra.name, Extra)
    assert resolve_methods() == list(POLICIES)
    assert "extra_for_test" in resolve_methods()
    assert resolve_methods(["lip,extra_for_test", "lip"]) == ["lip", "extra_for_test"]


# -- closed loop -------------------------------------------------------------
def test_in_process_and_distributed_runs_are_bit_identical(tmp_path, cluster):
    local = bench(tmp_path / "local", "--workers", "0")
    remote = bench(tmp_path / "remote", "--scheduler", cluster.scheduler_address)
    a, b = table(local), table(remote)
    assert list(a.columns) == list(COLUMNS)
    assert len(a) == 2 * 2 * 3
    assert a.groupby(["scenario", "controller"]).size().tolist() == [3, 3, 3, 3]
    assert (a["status"] == "ok").all()
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    for name in ("results.csv", "summary.csv", "leaderboard.md"):
        assert (local / name).read_bytes() == (remote / name).read_bytes(), name
    assert "true SSE" in (local / "leaderboard.md").read_text()
    assert (local / "heatmap_true_error.png").stat().st_size > 0
    summary = pd.read_csv(local / "summary.csv")
    assert {"sse_true_median", "sse_true_p90", "fall_rate"} <= set(summary.columns)
    # Case 1 is exact: LIP is deadbeat, on target from the end of its second step (1 s) on
    case1 = a[(a["scenario"] == "case1") & (a["controller"] == "lip")]
    assert (case1["convergence_time"] == 1.0).all()


def test_results_do_not_depend_on_the_batching(tmp_path):
    # a walker's result depends only on its own scenario and seed (runner contract)
    whole = bench(tmp_path / "whole", "--workers", "0")
    split = bench(tmp_path / "split", "--workers", "0", "--batch-size", "2")
    assert len(list((split / "parts").iterdir())) > len(list((whole / "parts").iterdir()))
    pd.testing.assert_frame_equal(table(whole), table(split), check_exact=True)


@pytest.mark.parametrize(
    ("scenarios", "methods"),
    [
        ("3d/*", "lip,online"),  # mixed batches, a turning walker, an estimator
        ("mujoco/planar_push_fwd150,mujoco/3d_nominal_v03", "lip"),
    ],
)
def test_results_are_bit_identical_in_batches_of_one(scenarios, methods):
    """Issue 17: 3D rows differed by 2.4e-14 (BLAS rotations, pairwise means) with --batch-size 1."""
    from footplace.benchmark.tasks import plan_tasks, run_task

    points = select_points(scenarios, ["walker.steps=20"])
    frames = {}
    for size in (1000, 1):
        tasks = plan_tasks(points, methods.split(","), range(2), batch_size=size)
        frame = pd.concat([pd.DataFrame(run_task(t).rows) for t in tasks])
        frames[size] = frame.sort_values(["scenario", "controller", "seed"]).reset_index(drop=True)
    assert len(frames[1]) == len(points) * len(methods.split(",")) * 2
    assert frames[1000]["status"].eq("ok").all()
    pd.testing.assert_frame_equal(frames[1000], frames[1], check_exact=True)


def test_a_killed_sweep_resumes_computing_only_what_is_missing(tmp_path, monkeypatch):
    out = bench(tmp_path / "out", "--workers", "0", "--batch-size", "3")
    parts = sorted((out / "parts").glob("*.parquet"))
    assert len(parts) == 4  # 2 methods × 6 walkers in batches of 3
    first = table(out)
    removed = parts[1]
    removed.unlink()
    stamps = {p: p.stat().st_mtime_ns for p in parts if p != removed}

    ran = []
    real = execute_module.run_task

    def counting(task):
        ran.append(task.part_name)
        return real(task)

    monkeypatch.setattr(execute_module, "run_task", counting)
    bench(out, "--workers", "0", "--batch-size", "3")
    assert ran == [removed.name]
    assert removed.exists()
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    pd.testing.assert_frame_equal(first, table(out), check_exact=True)
    manifest = json.loads((out / "run.json").read_text())
    assert (manifest["computed"], manifest["resumed"]) == (1, 3)


class NaNPolicy(Policy):
    """A broken controller: every placement is NaN."""

    name = "broken_nan"

    def place(self, x0, v0, vd):
        return np.full(self.batch, np.nan)

    def plan(self, touchdown, *args, **kwargs):  # bypasses the base class's LIP fallback
        return np.full((self.n, self.axes), np.nan)


class RaisingPolicy(Policy):
    """A broken controller: planning raises."""

    name = "broken_raise"

    def place(self, x0, v0, vd):
        raise RuntimeError("boom")


def test_broken_controllers_are_reported_per_seed(tmp_path, monkeypatch, capfd):
    monkeypatch.setitem(POLICIES, NaNPolicy.name, NaNPolicy)
    monkeypatch.setitem(POLICIES, RaisingPolicy.name, RaisingPolicy)
    out = tmp_path / "out"
    code = main(
        [
            "benchmark",
            "--scenarios",
            "case1",
            "--methods",
            "lip,broken_nan,broken_raise",
            "--seeds",
            "3",
            "--set",
            "walker.steps=20",
            "--workers",
            "0",
            "--no-progress",
            "--out",
            str(out),
        ]
    )
    assert code == 1  # a batch that raised fails the run (a non-finite placement does not)
    err = capfd.readouterr().err
    assert "1 of 3 batches failed" in err and "broken_raise batch" in err and "broken_nan" not in err
    t = table(out)
    by = {c: t[t["controller"] == c] for c in ("lip", "broken_nan", "broken_raise")}
    assert by["lip"]["status"].tolist() == ["ok"] * 3
    assert by["broken_nan"]["status"].tolist() == ["nonfinite"] * 3
    assert by["broken_nan"]["sse_true"].isna().all()
    assert by["broken_raise"]["status"].tolist() == ["error"] * 3
    assert by["broken_raise"]["error"].str.contains("RuntimeError: boom").all()
    summary = pd.read_csv(out / "summary.csv").set_index("controller")
    assert summary.loc["broken_nan", "nonfinite_rate"] == 1.0
    assert summary.loc["broken_raise", "error_rate"] == 1.0
    board = (out / "leaderboard.md").read_text()
    assert board.index("`lip`") < board.index("`broken_nan`")  # broken ones rank last
    assert math.isinf(summary.loc["broken_nan", "sse_true_median_all"])


# -- bad input ---------------------------------------------------------------
@pytest.mark.parametrize(
    "args, message",
    [
        (["--methods", "lip,nope"], "unknown method 'nope'"),
        (["--scenarios", "case9*"], "unknown scenario 'case9*'"),
        (["--scenarios", "{tmp}/missing/*.toml"], "no scenario file matches"),
        (["--scenarios", "{tmp}/bad.toml"], "malformed TOML"),
        (["--scenarios", "{tmp}/contradictory.toml"], "both in [set] and swept"),
        (["--set", "walker.nope=1"], "unknown key 'walker.nope'"),
        (["--seeds", "0"], "--seeds=0"),
        (["--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "1"], "cannot reach the Dask scheduler"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capfd, args, message):
    (tmp_path / "bad.toml").write_text("base = 'case2'\n[sweep\n")
    (tmp_path / "contradictory.toml").write_text(
        "base = 'case2'\n[set]\n'sensor.snr_db' = 30\n[sweep]\nkey = 'sensor.snr_db'\nvalues = [40]\n"
    )
    out = tmp_path / "out"
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    where = [] if "--scheduler" in args else ["--workers", "0"]
    code = main(["benchmark", "--seeds", "2", *where, *args, "--out", str(out)])
    captured = capfd.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("footplace: error:") and message in lines[0]
    assert captured.out == ""
    assert not out.exists()


def test_own_local_cluster_matches_in_process(tmp_path):
    local = bench(tmp_path / "local", "--workers", "0")
    cluster = bench(tmp_path / "cluster", "--workers", "2")
    pd.testing.assert_frame_equal(table(local), table(cluster), check_exact=True)
    assert json.loads((cluster / "run.json").read_text())["executor"].startswith("Dask LocalCluster of 2")


def test_points_that_cannot_share_a_batch_are_planned_apart():
    """Every field build_batch needs shared (yaw rate, estimator, re-planning, axes ...) splits batches."""
    from footplace.benchmark.points import select_points
    from footplace.benchmark.tasks import plan_tasks
    from footplace.experiments import build_batch

    points = select_points(["3d/case1", "3d/turn", "case2", "case1"])
    tasks = plan_tasks(points, ["lip"], range(2))
    assert sorted(len(t.points) for t in tasks) == [1, 1, 2]  # case1 and case2 share one
    for task in tasks:  # and every batch builds
        build_batch([p.scenario for p in task.points for _ in range(2)], "lip")


def test_laws_that_are_lip_by_construction_are_shown_but_not_ranked():
    """H-LIP without double support and ALIP on the point-mass momentum are LIP: marked, not ranked."""
    from footplace.benchmark.report import _section

    def score(value):
        return {
            "sse_true_median": value,
            "sse_true_p90": value,
            "sse_measured_median": value,
            "convergence_median": 1.0,
            "fall_rate": 0.0,
            "bug_rate": 0.0,
        }

    scores = {
        "lip": score(0.1),
        "alip": score(0.1),
        "hlip": score(0.1),
        "online": score(0.01),
        "raibert": score(1.0),
    }
    rows = {
        line.split(" | ")[1]: line.split(" | ")[0].lstrip("| ")
        for line in _section("t", scores).splitlines()[4:]
    }
    assert rows["`alip`"] == rows["`hlip`"] == "(= `lip`)"
    assert (rows["`online`"], rows["`lip`"], rows["`raibert`"]) == ("1", "2", "3")
