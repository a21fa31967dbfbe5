"""Benchmark: Monte Carlo sweeps of every scenario × controller (layer 8).

Sits above ``experiments`` and ``plots``; nothing below imports it.
:func:`run_benchmark` is what ``footplace benchmark`` calls; the pieces
(scenario selection, task planning, executors, reports, plots) are usable
on their own.
"""

from footplace.benchmark.checks import Limits, check_points
from footplace.benchmark.errors import BenchmarkError, CorruptPartError
from footplace.benchmark.execute import DaskExecutor, InProcessExecutor, read_part, write_part
from footplace.benchmark.points import SWEEP_AXES, ScenarioPoint, SweepAxis, load_points_file, select_points
from footplace.benchmark.report import PAPER_CASES, leaderboard, summarize, tidy_table
from footplace.benchmark.run import (
    DEFAULT_OUT,
    DEFAULT_SEEDS,
    BenchmarkResult,
    resolve_methods,
    run_benchmark,
)
from footplace.benchmark.tasks import COLUMNS, DEFAULT_BATCH_SIZE, METRICS, Task, plan_tasks, run_task

__all__ = [
    "COLUMNS",
    "DEFAULT_BATCH_SIZE",
    "DEFAULT_OUT",
    "DEFAULT_SEEDS",
    "METRICS",
    "PAPER_CASES",
    "SWEEP_AXES",
    "BenchmarkError",
    "BenchmarkResult",
    "CorruptPartError",
    "DaskExecutor",
    "InProcessExecutor",
    "Limits",
    "ScenarioPoint",
    "SweepAxis",
    "Task",
    "check_points",
    "leaderboard",
    "load_points_file",
    "plan_tasks",
    "read_part",
    "resolve_methods",
    "run_benchmark",
    "run_task",
    "select_points",
    "summarize",
    "tidy_table",
    "write_part",
]
