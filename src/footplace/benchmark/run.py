"""The Monte Carlo benchmark: every scenario × controller over S seeds.

:func:`run_benchmark` validates everything first (controllers, scenarios,
options, the executor), and only then creates the output directory:

.. code-block:: text

    OUT/parts/<controller>-<key>.parquet   one per batch task, for resuming
    OUT/results.parquet, OUT/results.csv   one row per scenario × controller × seed
    OUT/summary.csv                        median, p90, rates per scenario × controller
    OUT/leaderboard.md                     controllers ranked
    OUT/error_vs_lag.png, OUT/error_vs_noise.png, OUT/heatmap_true_error.png
    OUT/run.json                           what ran, where, how long

Seeds are ``0 .. S−1`` for every scenario and controller (the scenario's own
``seed`` is for single runs): the same noise, pushes and record losses face
every controller, so comparisons are paired. A rerun with the same inputs
skips every task whose part is already there (a killed sweep resumes);
results are bit-identical in-process, on a LocalCluster or on a remote
scheduler.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import footplace
from footplace.benchmark.errors import BenchmarkError
from footplace.benchmark.execute import DaskExecutor, InProcessExecutor, _pandas, read_part, write_part
from footplace.benchmark.figures import write_plots
from footplace.benchmark.points import ScenarioPoint, select_points
from footplace.benchmark.progress import Progress
from footplace.benchmark.report import leaderboard, summarize, tidy_table
from footplace.benchmark.tasks import DEFAULT_BATCH_SIZE, code_fingerprint, error_rows, normalize, plan_tasks
from footplace.errors import ConfigError, UnknownNameError

__all__ = ["DEFAULT_OUT", "DEFAULT_SEEDS", "BenchmarkResult", "resolve_methods", "run_benchmark"]

DEFAULT_SEEDS = 100
DEFAULT_OUT = "benchmark-results"


@dataclass(frozen=True)
class BenchmarkResult:
    """What a benchmark produced.

    Attributes:
        out: the output directory.
        table: the tidy per-seed table (pandas DataFrame).
        summary: per scenario × controller statistics (DataFrame).
        leaderboard: the markdown leaderboard.
        files: every file written (parts excluded).
        tasks: batch tasks of the sweep.
        computed: tasks run now.
        resumed: tasks read back from existing parts.
        lost: tasks the executor lost (error rows, no part; a rerun retries them).
        executor: where the tasks ran.
        elapsed: wall time of the whole call [s].
    """

    out: Path
    table: object
    summary: object
    leaderboard: str
    files: tuple[Path, ...]
    tasks: int
    computed: int
    resumed: int
    lost: int
    executor: str
    elapsed: float


def _split(values: Iterable[str] | str | None) -> list[str] | None:
    if values is None:
        return None
    if isinstance(values, str):
        values = [values]
    return [v.strip() for text in values for v in str(text).split(",") if v.strip()]


def resolve_methods(methods=None) -> list[str]:
    """Controller names, checked against the registry as it is now.

    Args:
        methods: names, each possibly comma-separated; None: every
            registered controller, in registration order.

    Raises:
        UnknownNameError: a name is not in ``footplace.control.POLICIES``.
    """
    from footplace.control import POLICIES

    names = _split(methods)
    if names is None:
        return list(POLICIES)
    if not names:
        raise ConfigError("--methods", methods, "selects no controller")
    for name in names:
        if name not in POLICIES:
            raise UnknownNameError("method", name, sorted(POLICIES))
    return list(dict.fromkeys(names))


def _check_policy_options(points: Iterable[ScenarioPoint], methods) -> None:
    """A scenario's ``[policy.METHOD]`` options must be ones the controller takes."""
    from footplace.control import make_policy

    seen = set()
    for point in points:
        for method in methods:
            options = point.scenario.policy_options(method)
            signature = (method, json.dumps(options, sort_keys=True))
            if not options or signature in seen:
                continue
            seen.add(signature)
            s = point.scenario
            try:
                make_policy(
                    method, com_height=s.model.com_height, step_time=s.walker.step_time, n=1, **options
                )
            except (UnknownNameError, ConfigError) as exc:
                raise ConfigError(f"{s.name}: policy.{method}", options, str(exc)) from None
            except Exception:  # a controller bug: reported per seed when the batch runs
                pass


def _count(name: str, value, minimum: int):
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(name, value, f"must be an integer >= {minimum}")
    return value


def _atomic(path: Path, write: Callable[[Path], None]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def run_benchmark(
    *,
    scenarios=None,
    methods=None,
    seeds: int = DEFAULT_SEEDS,
    out=DEFAULT_OUT,
    workers: int | None = None,
    scheduler: str | None = None,
    overrides: Iterable[str] = (),
    batch_size: int = DEFAULT_BATCH_SIZE,
    connect_timeout: float = 5.0,
    progress: bool = True,
    stream=None,
) -> BenchmarkResult:
    """Run every selected scenario × controller over ``seeds`` seeds and write the reports.

    Args:
        scenarios: globs over the shipped scenario names, or ``*.toml`` file
            globs (see :func:`~footplace.benchmark.points.select_points`);
            None: every shipped scenario.
        methods: controller names; None: every registered controller.
        seeds: seeds per scenario × controller (seeds 0 .. seeds−1).
        out: output directory.
        workers: 0 runs in this process; N > 0 starts a LocalCluster of N
            worker processes; None: one per core this process may use.
        scheduler: address of an existing Dask scheduler (excludes ``workers``).
        overrides: ``KEY=VALUE`` applied to every scenario (``--set``).
        batch_size: walkers per batch task aimed at.
        connect_timeout: seconds to wait for the scheduler [s].
        progress: draw a progress bar on ``stream`` (default stderr).

    Raises:
        FootplaceError: bad input (unknown controller or scenario, malformed
            or contradictory scenario, bad option), an unreachable scheduler
            or missing dependency (:class:`BenchmarkError`). Nothing is
            written to ``out`` then.
    """
    start = time.perf_counter()
    _pandas()
    overrides = list(overrides)
    seeds = _count("--seeds", seeds, 1)
    batch_size = _count("--batch-size", batch_size, 1)
    if workers is not None:
        _count("--workers", workers, 0)
    if scheduler is not None and workers is not None:
        raise ConfigError("--workers", workers, "cannot be combined with --scheduler")
    if not connect_timeout > 0:
        raise ConfigError("--connect-timeout", connect_timeout, "must be > 0")
    methods = resolve_methods(methods)
    points = select_points(scenarios, overrides)
    _check_policy_options(points, methods)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise BenchmarkError(f"output {str(out)!r} exists and is not a directory")
    parts_dir = out / "parts"

    tasks = plan_tasks(points, methods, range(seeds), batch_size=batch_size)
    frames = {}
    for task in tasks:
        frame = read_part(parts_dir / task.part_name, task)
        if frame is not None:
            frames[task.key] = frame
    resumed = len(frames)
    pending = [t for t in tasks if t.key not in frames]

    if scheduler is not None or (pending and workers != 0):
        executor = DaskExecutor(workers=workers, scheduler=scheduler, timeout=connect_timeout)
    else:
        executor = InProcessExecutor()
    lost = 0
    with executor:  # connects, or starts the cluster: the last check before writing
        try:
            parts_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BenchmarkError(f"cannot create {str(parts_dir)!r}: {exc.strerror}") from None
        pd = _pandas()
        bar = Progress(
            sum(t.walkers for t in pending), len(pending), enabled=progress and bool(pending), stream=stream
        )
        try:
            for task, result in executor.run(pending):
                if isinstance(result, BaseException) or result.fingerprint != code_fingerprint():
                    lost += 1
                    reason = (
                        f"task lost: {type(result).__name__}: {result}"
                        if isinstance(result, BaseException)
                        else "task lost: the worker ran other footplace code"
                    )
                    frames[task.key] = normalize(pd.DataFrame(error_rows(task, reason)))
                else:
                    write_part(parts_dir / task.part_name, result)
                    frames[task.key] = normalize(pd.DataFrame(result.rows))
                bar.update(task.walkers)
        finally:
            bar.close()

    names = [p.name for p in points]
    table = tidy_table([frames[t.key] for t in tasks], names, methods)
    summary = summarize(table)
    board = leaderboard(table, summary)
    files = []

    def emit(name, write):
        _atomic(out / name, write)
        files.append(out / name)

    emit("results.parquet", lambda p: table.to_parquet(p, index=False))
    emit("results.csv", lambda p: table.to_csv(p, index=False))
    emit("summary.csv", lambda p: summary.to_csv(p, index=False))
    emit("leaderboard.md", lambda p: p.write_text(board))
    files += write_plots(
        summary,
        out,
        names,
        methods,
        save=lambda fig, path: _atomic(path, lambda p: fig.savefig(p, dpi=110, format="png")),
    )
    elapsed = time.perf_counter() - start
    manifest = {
        "footplace": footplace.__version__,
        "code_fingerprint": code_fingerprint(),
        "scenarios": names,
        "controllers": methods,
        "seeds": seeds,
        "overrides": overrides,
        "batch_size": batch_size,
        "tasks": len(tasks),
        "computed": len(pending) - lost,
        "resumed": resumed,
        "lost": lost,
        "executor": executor.description,
        "elapsed_s": round(elapsed, 3),
    }
    emit("run.json", lambda p: p.write_text(json.dumps(manifest, indent=2) + "\n"))
    return BenchmarkResult(
        out=out,
        table=table,
        summary=summary,
        leaderboard=board,
        files=tuple(files),
        tasks=len(tasks),
        computed=len(pending) - lost,
        resumed=resumed,
        lost=lost,
        executor=executor.description,
        elapsed=elapsed,
    )
