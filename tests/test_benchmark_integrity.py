"""A benchmark result cannot be silently wrong (issue 9), tiny runs.

Contracts: a damaged part is recomputed and counted, never reused with
other numbers; a batch that raised is not stored, fails the run (exit 1)
and is retried on resume; a configuration error is exit 2 before any work
and writes nothing; one run at a time per output folder; the final outputs
are replaced all together; absurd counts and addresses are one-line errors;
Ctrl-C during a Dask run is one line and exit 130.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")
pytest.importorskip("dask.distributed")

from footplace.benchmark import execute as execute_module  # noqa: E402
from footplace.benchmark.errors import CorruptPartError  # noqa: E402
from footplace.benchmark.execute import read_part  # noqa: E402
from footplace.benchmark.outdir import OutLock  # noqa: E402
from footplace.benchmark.points import select_points  # noqa: E402
from footplace.benchmark.tasks import plan_tasks  # noqa: E402
from footplace.cli import main  # noqa: E402
from footplace.control import POLICIES, Policy  # noqa: E402

# 2 scenarios × 2 methods × 3 seeds, 8 steps (4 s) each: 2 batches
SCENARIOS, METHODS, SEEDS, STEPS = "case1,case2", "lip,online", 3, "walker.steps=20"
TINY = ["--scenarios", SCENARIOS, "--methods", METHODS, "--seeds", str(SEEDS), "--set", STEPS]


def bench(out, *extra):
    assert main(["benchmark", *TINY, "--workers", "0", "--no-progress", "--out", str(out), *extra]) == 0
    return out


def table(out):
    return pd.read_parquet(out / "results.parquet")


def tiny_tasks():
    return plan_tasks(select_points(SCENARIOS, [STEPS]), METHODS.split(","), range(SEEDS))


def one_error_line(capfd, *needles):
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("footplace: error:"), err
    for needle in needles:
        assert needle in err[0], err
    return err[0]


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    """One tiny in-process benchmark, shared (read-only) by the corrupt-part tests."""
    return bench(tmp_path_factory.mktemp("first") / "out")


# -- corrupt parts -----------------------------------------------------------
def test_a_flipped_byte_is_rejected_or_reads_back_the_same_numbers(first_run, tmp_path):
    task = next(t for t in tiny_tasks() if t.method == "online")
    source = first_run / "parts" / task.part_name
    good = read_part(source, task)
    assert good is not None and len(good) == task.walkers
    data = source.read_bytes()
    copy = tmp_path / task.part_name
    outcomes = {"rejected": 0, "same": 0}
    for offset in range(0, len(data), 7):
        flipped = bytearray(data)
        flipped[offset] ^= 0xFF
        copy.write_bytes(bytes(flipped))
        try:
            frame = read_part(copy, task)
        except CorruptPartError:
            outcomes["rejected"] += 1
            continue
        pd.testing.assert_frame_equal(frame, good, check_exact=True)  # never other numbers
        outcomes["same"] += 1
    assert outcomes["rejected"] > 0 and sum(outcomes.values()) == len(range(0, len(data), 7))


def _rewrite(path, edit):
    """Rewrite a part as a *valid* parquet file with edited rows and the original metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    original = pq.read_table(path)
    frame = edit(original.to_pandas())
    table = pa.Table.from_pandas(frame, preserve_index=False)
    pq.write_table(table.replace_schema_metadata(original.schema.metadata), path)


@pytest.mark.parametrize(
    "damage, reason",
    [
        ("value", "checksum mismatch"),  # a valid file, same key and rows, one number changed
        ("column", "unreadable"),  # a column missing: raised KeyError before
        ("truncated", "unreadable"),
        ("directory", "not a regular file"),
    ],
)
def test_a_corrupt_part_is_recomputed_and_the_run_says_so(first_run, tmp_path, capfd, damage, reason):
    import shutil

    out = tmp_path / "out"
    shutil.copytree(first_run, out)
    capfd.readouterr()
    task = next(t for t in tiny_tasks() if t.method == "online")
    part = out / "parts" / task.part_name
    if damage == "value":
        _rewrite(part, lambda f: f.assign(sse_true=f["sse_true"] * 50))
    elif damage == "column":
        _rewrite(part, lambda f: f.drop(columns=["sse_true"]))
    elif damage == "truncated":
        part.write_bytes(part.read_bytes()[:-100])
    else:
        part.unlink()
        part.mkdir()
    if damage != "directory":
        with pytest.raises(CorruptPartError, match=reason):
            read_part(part, task)
    if damage == "directory":  # a directory cannot be replaced by a part: exit 2, no traceback
        assert main(["benchmark", *TINY, "--workers", "0", "--no-progress", "--out", str(out)]) == 2
        err = capfd.readouterr().err.strip().splitlines()
        assert len(err) == 2 and "corrupt part" in err[0] and reason in err[0], err
        assert err[1].startswith("footplace: error: cannot store part"), err
        return
    bench(out)
    captured = capfd.readouterr()
    warnings = [line for line in captured.err.splitlines() if "corrupt part" in line]
    assert len(warnings) == 1 and reason in warnings[0] and task.part_name in warnings[0]
    assert "(1 computed, 1 resumed, 1 corrupt parts recomputed)" in captured.out
    assert json.loads((out / "run.json").read_text())["corrupt"] == 1
    pd.testing.assert_frame_equal(table(out), table(first_run), check_exact=True)
    assert read_part(part, task) is not None  # replaced by a valid part
    capfd.readouterr()
    bench(out)  # and now it is reused
    assert "(0 computed, 2 resumed)" in capfd.readouterr().out


# -- failed batches ----------------------------------------------------------
class FlakyPolicy(Policy):
    """Plans like LIP, but raises MemoryError while ``FAIL`` is set (a batch that ran out of memory)."""

    name = "flaky_memory"
    FAIL = True

    def place(self, x0, v0, vd):
        if FlakyPolicy.FAIL:
            raise MemoryError("Unable to allocate 7.28 TiB")
        return self.lip_placement(x0, v0, vd)


class NaNPolicy(Policy):
    """Every placement is NaN: the one per-seed status a run reports without failing."""

    name = "nan_for_test"

    def place(self, x0, v0, vd):
        return np.full(self.batch, np.nan)

    def plan(self, touchdown, *args, **kwargs):  # bypasses the base class's LIP fallback
        return np.full((self.n, self.axes), np.nan)


def test_a_failed_batch_is_not_stored_fails_the_run_and_is_retried(tmp_path, capfd, monkeypatch):
    monkeypatch.setitem(POLICIES, FlakyPolicy.name, FlakyPolicy)
    monkeypatch.setattr(FlakyPolicy, "FAIL", True)
    out = tmp_path / "out"
    args = ["benchmark", "--scenarios", "case1", "--methods", "lip,flaky_memory", "--seeds", "2"]
    args += ["--set", "walker.steps=20", "--workers", "0", "--no-progress", "--out", str(out)]
    assert main(args) == 1
    captured = capfd.readouterr()
    assert "1 FAILED" in captured.out
    err = captured.err.strip().splitlines()
    assert err[0].startswith("footplace: error: 1 of 2 batches failed"), err
    assert len(err) == 2 and "flaky_memory batch flaky_memory-" in err[1] and "MemoryError" in err[1]
    assert "case1 seeds 0-1" in err[1]
    parts = sorted(p.name for p in (out / "parts").iterdir())
    assert len(parts) == 1 and parts[0].startswith("lip-")  # the failure is not a part
    t = table(out)
    assert t[t["controller"] == "flaky_memory"]["status"].tolist() == ["error"] * 2
    assert json.loads((out / "run.json").read_text())["failed"] == [err[1].strip()]

    ran = []
    real = execute_module.run_task
    monkeypatch.setattr(execute_module, "run_task", lambda task: ran.append(task.method) or real(task))
    monkeypatch.setattr(FlakyPolicy, "FAIL", False)
    assert main(args) == 0
    assert ran == ["flaky_memory"]  # retried; the good batch resumed
    assert "(1 computed, 1 resumed)" in capfd.readouterr().out
    assert (table(out)["status"] == "ok").all()


def test_a_nonfinite_placement_is_reported_per_seed_without_failing(tmp_path, monkeypatch):
    monkeypatch.setitem(POLICIES, NaNPolicy.name, NaNPolicy)
    out = tmp_path / "out"
    code = main(
        ["benchmark", "--scenarios", "case1", "--methods", "lip,nan_for_test", "--seeds", "2"]
        + ["--set", "walker.steps=20", "--workers", "0", "--no-progress", "--out", str(out)]
    )
    assert code == 0
    t = table(out)
    assert t[t["controller"] == "nan_for_test"]["status"].tolist() == ["nonfinite"] * 2
    assert len(list((out / "parts").iterdir())) == 2  # a stored result, not a failure


# -- configuration errors inside a batch -------------------------------------
@pytest.mark.parametrize(
    "args, field",
    [
        (["--set", "walker.steps=1e12"], "walker.steps="),
        (["--scenarios", "{tmp}/steps.toml"], "walker.steps="),
        (["--set", "policy.online.n=3"], "policy.online.n="),
        (["--set", "policy.online.com_height=0.9"], "policy.online.com_height="),
        (["--set", "policy.online.k_fp=1000000000"], "policy.online.k_fp="),
        (["--set", "walker.dt=1e-12"], "walker.dt="),
        (["--set", "sensor.transport_delay=1e6"], "sensor.transport_delay="),
        (["--set", "disturbance.push_count=1000000000"], "disturbance.push_count="),
        (["--set", "policy.online.gain_fp=-1"], "gain_fp"),  # the controller's own check, at build
    ],
)
def test_a_configuration_error_exits_2_before_any_work(tmp_path, capfd, monkeypatch, args, field):
    (tmp_path / "steps.toml").write_text(
        'base = "case1"\n[sweep]\nkey = "walker.steps"\nvalues = [8, 1e12]\n'
    )
    ran = []
    monkeypatch.setattr(execute_module, "run_task", lambda task: ran.append(task))
    out = tmp_path / "out"
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    base = ["benchmark", "--scenarios", "case1", "--methods", "lip,online", "--seeds", "2"]
    start = time.perf_counter()
    code = main([*base, "--workers", "0", *args, "--out", str(out)])
    assert code == 2
    one_error_line(capfd, field)
    assert time.perf_counter() - start < 10
    assert ran == [] and not out.exists()


def test_limits_are_overridable(tmp_path, capfd):
    out = tmp_path / "out"
    base = ["benchmark", "--scenarios", "case1", "--methods", "lip", "--seeds", "2", "--workers", "0"]
    base += ["--no-progress", "--set", "walker.steps=20", "--out", str(out)]
    assert main([*base, "--limit", "ticks=1000"]) == 2  # 20 steps × 500 ticks
    one_error_line(capfd, "walker.steps=20", "--limit ticks")
    assert main([*base, "--limit", "nosuch=1"]) == 2
    one_error_line(capfd, "unknown limit 'nosuch'")
    assert not out.exists()
    assert main([*base, "--limit", "ticks=10000"]) == 0


# -- one run per folder ------------------------------------------------------
def test_a_second_run_into_a_held_folder_says_who_holds_it(tmp_path, capfd):
    out = tmp_path / "out"
    out.mkdir()
    with OutLock(out):
        assert main(["benchmark", *TINY, "--workers", "0", "--no-progress", "--out", str(out)]) == 2
        one_error_line(capfd, f"another run holds {str(out)!r} (pid {os.getpid()})")
        assert sorted(p.name for p in out.iterdir()) == [".lock"]  # nothing computed or written
    bench(out)  # released


def test_a_stale_lock_is_taken_over(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "out"
    out.mkdir()
    (out / ".lock").write_text(f"{dead.pid}\n")
    bench(out)
    assert (out / "run.json").exists()


@pytest.mark.parametrize("link", ["symbolic", "hard"])
def test_a_linked_lock_never_truncates_its_target(link, tmp_path, capfd):
    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    (os.symlink if link == "symbolic" else os.link)(victim, out / ".lock")
    assert main(["benchmark", *TINY, "--workers", "0", "--no-progress", "--out", str(out)]) == 2
    one_error_line(capfd, ".lock", "symbolic link" if link == "symbolic" else "hard links")
    assert victim.read_text() == "precious\n"
    assert sorted(p.name for p in out.iterdir()) == [".lock"]  # nothing computed or written


def test_a_png_run_leaves_no_svg_figure_of_an_earlier_run(tmp_path):
    out = bench(tmp_path / "out", "--format", "svg")
    assert {p.suffix for p in out.iterdir() if p.name.startswith("heatmap")} == {".svg"}
    (out / "error_vs_lag.svg").write_text("a figure this selection no longer draws")
    bench(out, "--format", "png")
    figures = sorted(p.name for p in out.iterdir() if p.suffix in (".png", ".svg", ".pdf"))
    assert figures == ["heatmap_regret.png", "heatmap_true_error.png"]


# -- nothing half-written ----------------------------------------------------
def test_a_failing_write_leaves_the_previous_outputs_untouched(tmp_path, capfd, monkeypatch):
    out = bench(tmp_path / "out")
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and p.name != ".lock"}
    assert {"results.csv", "run.json", "heatmap_true_error.png"} <= set(before)

    def full_disk(summary, folder, *args, **kwargs):
        (Path(folder) / "heatmap_true_error.png").write_bytes(b"half")
        raise OSError(errno.ENOSPC, "No space left on device", str(Path(folder) / "heatmap_true_error.png"))

    from footplace.benchmark import run as run_module

    monkeypatch.setattr(run_module, "write_plots", full_disk)
    capfd.readouterr()
    code = main(
        ["benchmark", *TINY[:-4], "--seeds", "2", "--set", STEPS, "--workers", "0", "--no-progress"]
        + ["--out", str(out)]
    )
    assert code == 2
    one_error_line(capfd, "No space left on device", "previous outputs are unchanged")
    after = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and p.name != ".lock"}
    assert after == before  # no new results.csv beside an old plot
    assert not [p for p in out.iterdir() if p.name.startswith(".staging")]


# -- bounds and quiet stderr -------------------------------------------------
@pytest.mark.parametrize(
    "args, message",
    [
        (["--seeds", "1e9"], "--seeds=1000000000: above the limit"),
        (["--seeds", "1e6", "--limit", "seeds=1e9"], "= 4000000 runs, above the limit"),
        (["--seeds", "2.5"], "--seeds=2.5: must be an integer"),
        (["--workers", "4096"], "--workers=4096: more than the"),
        (["--batch-size", "0"], "--batch-size=0"),
        (["--scheduler", ""], "--scheduler='': must be a Dask scheduler address"),
        (["--scheduler", "not a url"], "not a Dask scheduler address"),
        (["--connect-timeout", "1e9"], "--connect-timeout=1000000000.0"),
    ],
)
def test_absurd_counts_and_addresses_are_one_line_errors(tmp_path, capfd, monkeypatch, args, message):
    started = []
    monkeypatch.setattr(execute_module.DaskExecutor, "__enter__", lambda self: started.append(self))
    out = tmp_path / "out"
    base = ["benchmark", "--scenarios", "case1,case2", "--methods", "lip,online", "--seeds", "2"]
    code = main([*base, *args, "--out", str(out)])
    assert code == 2
    one_error_line(capfd, message)
    assert started == [] and not out.exists()  # no LocalCluster for --scheduler ''


def _cli(*args, extra_path=None, **kwargs):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([*([extra_path] if extra_path else []), *sys.path])}
    return subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys; from footplace.cli import main; sys.exit(main(sys.argv[1:]))",
            *args,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        **kwargs,
    )


def test_a_bad_scheduler_address_prints_one_line_and_nothing_later(tmp_path):
    start = time.perf_counter()
    process = _cli("benchmark", *TINY, "--scheduler", "not a url", "--out", str(tmp_path / "out"))
    out, err = process.communicate(timeout=60)
    assert process.returncode == 2
    assert err.strip().splitlines() == [
        "footplace: error: --scheduler='not a url': not a Dask scheduler address: "
        "missing port number in address 'not a url'"
    ]
    assert time.perf_counter() - start < 8  # no Client.__del__ waiting 10 s at exit


def test_ctrl_c_during_a_dask_run_is_one_line_and_exit_130(tmp_path):
    out = tmp_path / "out"
    process = _cli(
        "benchmark", "--scenarios", "case2", "--methods", "online", "--seeds", "400", "--batch-size", "4",
        "--set", "walker.steps=200", "--workers", "1", "--no-progress", "--out", str(out),
        start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + 40
    while not (out / "parts").exists() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.1)
    assert process.poll() is None, process.communicate()
    time.sleep(1.0)
    os.killpg(process.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130
    assert err.strip().splitlines() == [
        f"footplace: interrupted; rerun the same command to resume ({out}/parts)"
    ], err


@pytest.mark.parametrize("delay", [1.0, 2.0])
def test_ctrl_c_while_the_local_cluster_starts_is_exit_130(tmp_path, delay):
    """A Ctrl-C in the seconds a LocalCluster takes to start was swallowed (the run went on, exit 0).

    The work outlasts the delay (about 40 s uninterrupted) so that on a fast
    machine the Ctrl-C still lands before the run ends, in the start or just after.
    """
    out = tmp_path / "out"
    process = _cli(
        "benchmark", "--scenarios", "case1", "--methods", "lip", "--seeds", "1000", "--batch-size", "4",
        "--set", "walker.steps=200", "--workers", "2", "--out", str(out),
        start_new_session=True,
    )  # fmt: skip
    first = process.stderr.readline()  # "benchmark: starting Dask LocalCluster …", printed before it starts
    assert first.startswith("benchmark: starting Dask LocalCluster"), first
    time.sleep(delay)
    os.killpg(process.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    *progress, last = err.strip().splitlines()  # the progress bar, if the run had begun
    assert last == f"footplace: interrupted; rerun the same command to resume ({out}/parts)", err
    assert all(line.startswith("benchmark: ") for line in progress), err  # no traceback, no other message
    assert not (out / "run.json").exists()


# -- a batch that hangs ----------------------------------------------------------------------
class SleepyPolicy(Policy):
    """Plans like LIP, but its planning hook sleeps for an hour while ``SLEEP`` is set."""

    name = "sleepy_for_test"
    SLEEP = True

    def place(self, x0, v0, vd):
        end = time.monotonic() + 3600
        while SleepyPolicy.SLEEP and time.monotonic() < end:
            time.sleep(0.05)
        return self.lip_placement(x0, v0, vd)


def test_a_batch_that_hangs_times_out_fails_the_run_and_is_retried(tmp_path, capfd, monkeypatch):
    monkeypatch.setitem(POLICIES, SleepyPolicy.name, SleepyPolicy)
    monkeypatch.setattr(SleepyPolicy, "SLEEP", True)
    out = tmp_path / "out"
    args = ["benchmark", "--scenarios", "case1", "--methods", f"lip,{SleepyPolicy.name}", "--seeds", "2"]
    args += ["--set", "walker.steps=20", "--workers", "0", "--no-progress", "--out", str(out)]
    start = time.perf_counter()
    assert main([*args, "--limit", "task_timeout=1.5"]) == 1
    assert time.perf_counter() - start < 20
    err = capfd.readouterr().err.strip().splitlines()
    assert err[0].startswith("footplace: error: 1 of 2 batches failed"), err
    assert len(err) == 2 and "sleepy_for_test batch" in err[1], err
    assert "task timeout of 1.5 s" in err[1] and "--limit task_timeout" in err[1]
    assert [p.name[:4] for p in (out / "parts").iterdir()] == ["lip-"]  # the timed-out batch is not stored
    assert set(table(out).query("controller == 'sleepy_for_test'")["status"]) == {"error"}

    monkeypatch.setattr(SleepyPolicy, "SLEEP", False)  # fixed: the rerun retries it
    assert main(args) == 0
    assert "(1 computed, 1 resumed)" in capfd.readouterr().out


def test_a_hanging_batch_on_a_dask_worker_times_out(tmp_path):
    (tmp_path / "sleepy_plugin.py").write_text(
        "import time\nfrom footplace.control import Policy\n\n\n"
        "class Sleepy(Policy):\n    name = 'sleepy'\n\n"
        "    def place(self, x0, v0, vd):\n        time.sleep(3600)\n"
    )
    out = tmp_path / "out"
    process = _cli(
        "benchmark", "--scenarios", "case1", "--methods", "sleepy_plugin:Sleepy", "--seeds", "1",
        "--set", "walker.steps=20", "--workers", "1", "--no-progress", "--limit", "task_timeout=2",
        "--out", str(out), extra_path=str(tmp_path),
    )  # fmt: skip
    _, err = process.communicate(timeout=90)
    assert process.returncode == 1, err
    lines = err.strip().splitlines()
    assert lines[0].startswith("footplace: error: 1 of 1 batches failed"), lines
    assert "task timeout of 2 s" in lines[1], lines
    assert not list((out / "parts").iterdir())
