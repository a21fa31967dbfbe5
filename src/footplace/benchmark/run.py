"""The Monte Carlo benchmark: every scenario × controller over S seeds.

:func:`run_benchmark` validates everything first (controllers, scenarios,
options, the executor), and only then creates the output directory:

.. code-block:: text

    OUT/parts/<controller>-<key>.parquet   one per batch task, for resuming
    OUT/results.parquet, OUT/results.csv   one row per scenario × controller × seed
    OUT/summary.csv                        median, p90, rates per scenario × controller
    OUT/leaderboard.md                     controllers ranked
    OUT/regret.md, OUT/regret.csv          each controller's score over the best in every scenario
    OUT/error_vs_lag.png, OUT/error_vs_noise.png, OUT/heatmap_true_error.png (or .svg, .pdf)
    OUT/heatmap_regret.png                 the regrets (two scenarios or more)
    OUT/run.json                           what ran, where, how long

Before any work every point is checked against the :class:`~footplace.benchmark.checks.Limits`
and built with every controller (:func:`~footplace.benchmark.checks.check_points`):
a configuration error is a :class:`ConfigError` and nothing is written. The
run then holds ``OUT/.lock`` (a second run into OUT stops), reuses only parts
whose key and checksum match (a corrupt part is recomputed and counted in
:attr:`BenchmarkResult.corrupt`), stores only successful batches (a failed one
is listed in :attr:`BenchmarkResult.failed` and retried by a rerun), and
moves the final outputs into place together (:func:`~footplace.benchmark.outdir.publish`).

Seeds are ``0 .. S−1`` for every scenario and controller (the scenario's own
``seed`` is for single runs): the same noise, pushes and record losses face
every controller, so comparisons are paired. A rerun with the same inputs
skips every task whose part is already there (a killed sweep resumes);
results are bit-identical in-process, on a LocalCluster or on a remote
scheduler.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import footplace
from footplace._outputs import check_output_path
from footplace.benchmark.checks import Limits, check_points, parse_limits
from footplace.benchmark.errors import BenchmarkError, CorruptPartError
from footplace.benchmark.execute import (
    DaskExecutor,
    InProcessExecutor,
    _pandas,
    check_address,
    machine_cores,
    read_part,
    write_part,
)
from footplace.benchmark.figures import write_plots
from footplace.benchmark.outdir import OutLock, publish
from footplace.benchmark.points import select_points
from footplace.benchmark.progress import Progress, starting
from footplace.benchmark.regret import regret_board
from footplace.benchmark.report import leaderboard, summarize, tidy_table
from footplace.benchmark.tasks import (
    DEFAULT_BATCH_SIZE,
    code_fingerprint,
    error_rows,
    normalize,
    plan_tasks,
    task_backends,
    task_code,
)
from footplace.control.registry import plugin_fingerprint
from footplace.errors import ConfigError
from footplace.plots.style import DPI, FORMATS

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
        regret: the markdown regret leaderboard (:mod:`footplace.benchmark.regret`).
        files: every file written (parts excluded).
        tasks: batch tasks of the sweep.
        computed: tasks run now that succeeded (stored as parts).
        resumed: tasks read back from valid existing parts.
        corrupt: parts found damaged (or another task's) and recomputed.
        failed: one line per task whose batch raised or that the executor
            lost: error rows in the table, no part stored, retried by a
            rerun. A run with failed tasks has failed (the CLI exits 1).
        executor: where the tasks ran.
        elapsed: wall time of the whole call [s].
    """

    out: Path
    table: object
    summary: object
    leaderboard: str
    regret: str
    files: tuple[Path, ...]
    tasks: int
    computed: int
    resumed: int
    corrupt: int
    failed: tuple[str, ...]
    executor: str
    elapsed: float

    @property
    def lost(self) -> int:
        """How many tasks failed (see :attr:`failed`)."""
        return len(self.failed)

    @property
    def ok(self) -> bool:
        """Every task succeeded."""
        return not self.failed


def _split(values: Iterable[str] | str | None) -> list[str] | None:
    if values is None:
        return None
    if isinstance(values, str):
        values = [values]
    return [v.strip() for text in values for v in str(text).split(",") if v.strip()]


def resolve_methods(methods=None) -> list[str]:
    """Controller names, each checked with :func:`~footplace.control.registry.resolve_policy`.

    Args:
        methods: names, each possibly comma-separated: built-in, entry-point
            (``footplace.policies``) or ``package.module:Class``; None: every
            built-in controller, in registration order.

    Raises:
        UnknownNameError: a name is neither built in nor registered.
        ConfigError: an import path that does not give a policy.
    """
    from footplace.control import POLICIES
    from footplace.control.registry import resolve_policy

    names = _split(methods)
    if names is None:
        return list(POLICIES)
    if not names:
        raise ConfigError("--methods", methods, "selects no controller")
    for name in names:
        resolve_policy(name)
    return list(dict.fromkeys(names))


def _count(name: str, value, minimum: int, maximum: int | None = None, limit: str = ""):
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(name, value, f"must be an integer >= {minimum}")
    if maximum is not None and value > maximum:
        raise ConfigError(name, value, f"above the limit of {maximum} (raise it with --limit {limit}=N)")
    return value


def check_where(workers, scheduler, connect_timeout, limits: Limits):
    """``(workers, scheduler)`` checked: not both, workers within the cores (and ``limits``), a valid address.

    Raises:
        ConfigError: naming ``--workers``, ``--scheduler`` or ``--connect-timeout``.
    """
    if scheduler is not None and workers is not None:
        raise ConfigError("--workers", workers, "cannot be combined with --scheduler")
    if workers is not None:
        cores = machine_cores() if limits.workers is None else int(limits.workers)
        workers = _count("--workers", workers, 0)
        if workers > cores:
            raise ConfigError(
                "--workers",
                workers,
                f"more than the {cores} cores this process may use (raise it with --limit workers=N, "
                "or use --scheduler for a larger cluster)",
            )
    if scheduler is not None:
        scheduler = check_address(scheduler)
    if (
        isinstance(connect_timeout, bool)
        or not isinstance(connect_timeout, (int, float))
        or not 0 < connect_timeout <= limits.connect_timeout
    ):
        raise ConfigError(
            "--connect-timeout", connect_timeout, f"must be > 0 and <= {limits.connect_timeout:g} [s]"
        )
    return workers, scheduler


def _remove_if_unused(out: Path, fresh: bool) -> None:
    """Undo creating ``out`` when a run stops before storing anything in it."""
    if not fresh:
        return
    for path in (out / ".lock", out / "parts", out):
        try:
            if path.is_dir():
                path.rmdir()  # only if empty
            elif path.exists():
                path.unlink()
        except OSError:
            return


def _read_parts(tasks, parts_dir: Path):
    frames, corrupt = {}, []
    for task in tasks:
        try:
            frame = read_part(parts_dir / task.part_name, task)
        except CorruptPartError as exc:
            corrupt.append(exc)
            continue
        if frame is not None:
            frames[task.key] = frame
    return frames, corrupt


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
    limits=None,
    fmt: str = "png",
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
            worker processes (at most the cores this process may use); None:
            one per core.
        scheduler: address of an existing Dask scheduler (excludes ``workers``).
        overrides: ``KEY=VALUE`` applied to every scenario (``--set``).
        batch_size: walkers per batch task aimed at.
        connect_timeout: seconds to wait for the scheduler [s].
        progress: draw a progress bar on ``stream``.
        stream: where the progress bar and the warnings go (default stderr):
            a line when corrupt parts are recomputed.
        limits: :class:`~footplace.benchmark.checks.Limits`, a mapping or
            ``NAME=VALUE`` strings overriding its defaults (``--limit``).
        fmt: the plots' file format, ``"png"``, ``"svg"`` or ``"pdf"`` (``--format``).

    Returns:
        the result; :attr:`BenchmarkResult.failed` lists batches that raised
        (then the run has failed, though its other results were written).

    Raises:
        FootplaceError: bad input (unknown controller or scenario, malformed
            or contradictory scenario, bad option, a point that does not
            build, a run above the limits), another run holding ``out``, an
            unreachable scheduler or a missing dependency
            (:class:`BenchmarkError`). Nothing is written to ``out`` then.
    """
    start = time.perf_counter()
    _pandas()
    stream = sys.stderr if stream is None else stream
    limits = parse_limits(limits)
    fmt = str(fmt).lower().lstrip(".")
    if fmt not in FORMATS:
        raise ConfigError("--format", fmt, f"must be one of {', '.join(FORMATS)}")
    overrides = list(overrides)
    seeds = _count("--seeds", seeds, 1, limits.seeds, "seeds")
    batch_size = _count("--batch-size", batch_size, 1)
    workers, scheduler = check_where(workers, scheduler, connect_timeout, limits)
    methods = resolve_methods(methods)
    points = select_points(scenarios, overrides)
    runs = len(points) * len(methods) * seeds
    if runs > limits.runs:
        raise ConfigError(
            "--seeds",
            seeds,
            f"{len(points)} scenarios × {len(methods)} controllers × {seeds} seeds = {runs} runs, above the "
            f"limit of {limits.runs} (raise it with --limit runs=N)",
        )
    check_points(points, methods, limits)
    out = check_output_path("--out", out)  # a name too long, a symbolic-link loop
    if out.exists() and not out.is_dir():
        raise BenchmarkError(f"output {str(out)!r} exists and is not a directory")
    parts_dir = out / "parts"
    tasks = plan_tasks(
        points, methods, range(seeds), batch_size=batch_size, max_batch_steps=limits.batch_steps
    )

    fresh = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BenchmarkError(f"cannot create {str(out)!r}: {exc.strerror}") from None
    stored = False
    try:
        with OutLock(out):
            frames, corrupt = _read_parts(tasks, parts_dir)
            if corrupt:
                shown = "; ".join(f"{Path(e.path).name}: {e.reason}" for e in corrupt[:3])
                more = f"; … {len(corrupt) - 3} more" if len(corrupt) > 3 else ""
                stream.write(
                    f"footplace: warning: {len(corrupt)} corrupt part(s) under {str(parts_dir)!r} "
                    f"are recomputed ({shown}{more})\n"
                )
                stream.flush()
            resumed = len(frames)
            pending = [t for t in tasks if t.key not in frames]
            if scheduler is not None or (pending and workers != 0):
                executor = DaskExecutor(
                    workers=workers,
                    scheduler=scheduler,
                    timeout=connect_timeout,
                    task_timeout=limits.task_timeout,
                )
            else:
                executor = InProcessExecutor(task_timeout=limits.task_timeout)
            failed = []
            pd = _pandas()
            if isinstance(executor, DaskExecutor) and scheduler is None:  # a LocalCluster takes seconds
                starting(
                    executor.description,
                    len(pending),
                    sum(t.walkers for t in pending),
                    enabled=progress and bool(pending),
                    stream=stream,
                )
            with executor:  # connects, or starts the cluster: the last check before writing
                try:
                    parts_dir.mkdir(parents=True, exist_ok=True)
                except OSError as exc:
                    raise BenchmarkError(f"cannot create {str(parts_dir)!r}: {exc.strerror}") from None
                bar = Progress(
                    sum(t.walkers for t in pending),
                    len(pending),
                    enabled=progress and bool(pending),
                    stream=stream,
                )
                try:
                    for task, result in executor.run(pending):
                        if isinstance(result, BaseException):
                            reason = f"lost by the executor: {type(result).__name__}: {result}"
                        elif result.fingerprint != task_code(task.method, task_backends(task.points)):
                            reason = "lost: the worker ran other footplace or plug-in code"
                        else:
                            reason = result.error
                        if reason:
                            reason = " ".join(reason.split())
                            failed.append(f"{task.describe()}: {reason}")
                            frames[task.key] = normalize(pd.DataFrame(error_rows(task, reason)))
                        else:
                            try:
                                write_part(parts_dir / task.part_name, result)
                            except OSError as exc:
                                raise BenchmarkError(
                                    f"cannot store part {str(parts_dir / task.part_name)!r}: "
                                    f"{exc.strerror or exc}"
                                ) from None
                            stored = True
                            frames[task.key] = normalize(pd.DataFrame(result.rows))
                        bar.update(task.walkers)
                finally:
                    bar.close()

            names = [p.name for p in points]
            table = tidy_table([frames[t.key] for t in tasks], names, methods)
            summary = summarize(table)
            board = leaderboard(table, summary)
            push_cells = [p.name for p in points if _pushed(p.scenario)]
            regret_text, ratios = regret_board(table, push_cells)
            computed = len(pending) - len(failed)
            elapsed = time.perf_counter() - start
            manifest = {
                "footplace": footplace.__version__,
                "code_fingerprint": code_fingerprint(),
                "plugin_fingerprints": {m: plugin_fingerprint(m) for m in methods if plugin_fingerprint(m)},
                "scenarios": names,
                "controllers": methods,
                "seeds": seeds,
                "overrides": overrides,
                "batch_size": batch_size,
                "tasks": len(tasks),
                "computed": computed,
                "resumed": resumed,
                "corrupt": len(corrupt),
                "failed": failed,
                "executor": executor.description,
                "elapsed_s": round(elapsed, 3),
            }
            stored = True  # the parts stay even if writing the reports fails
            files = publish(
                out,
                [
                    ("results.parquet", lambda p: table.to_parquet(p, index=False)),
                    ("results.csv", lambda p: table.to_csv(p, index=False)),
                    ("summary.csv", lambda p: summary.to_csv(p, index=False)),
                    ("leaderboard.md", lambda p: p.write_text(board)),
                    ("regret.md", lambda p: p.write_text(regret_text)),
                    ("regret.csv", lambda p: ratios.rename_axis("scenario").to_csv(p)),
                    ("run.json", lambda p: p.write_text(json.dumps(manifest, indent=2) + "\n")),
                ],
                extra=lambda folder: write_plots(
                    summary,
                    folder,
                    names,
                    methods,
                    save=lambda fig, path: fig.savefig(path, dpi=DPI, format=fmt),
                    fmt=fmt,
                    regret=ratios,
                ),
            )
    except BaseException:
        if not stored:
            _remove_if_unused(out, fresh)
        raise
    return BenchmarkResult(
        out=out,
        table=table,
        summary=summary,
        leaderboard=board,
        regret=regret_text,
        files=tuple(files),
        tasks=len(tasks),
        computed=computed,
        resumed=resumed,
        corrupt=len(corrupt),
        failed=tuple(failed),
        executor=executor.description,
        elapsed=elapsed,
    )


def _pushed(scenario) -> bool:
    """Whether ``scenario`` pushes its walkers (a LIP walker's disturbance or a MuJoCo push)."""
    return scenario.disturbance.push_count > 0 or (scenario.push is not None and scenario.push.count > 0)
