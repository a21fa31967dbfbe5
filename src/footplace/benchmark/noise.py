"""The noise study's cells as benchmark batches: on Dask workers, with the benchmark's progress bar.

:func:`dask_jobs_runner` gives :func:`footplace.experiments.run_noise_study`
a ``run_jobs`` that turns each (cell, controller) job into the benchmark's
batch tasks (:func:`~footplace.benchmark.tasks.plan_tasks`), runs them with
the benchmark's executors (a ``LocalCluster`` of ``workers`` processes, an
existing scheduler, or in process with ``workers = 0``; the same task
timeout) and draws the same progress bar. A batch that fails fails the
study (a :class:`~footplace.benchmark.errors.BenchmarkError`, exit 1): the
study has no parts to resume from, it is rerun whole.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from footplace.benchmark.errors import BenchmarkError
from footplace.benchmark.execute import DaskExecutor, InProcessExecutor
from footplace.benchmark.points import ScenarioPoint
from footplace.benchmark.progress import Progress, starting
from footplace.benchmark.tasks import plan_tasks, task_backends, task_code

__all__ = ["dask_jobs_runner"]

_LABEL = "noise-study"


def dask_jobs_runner(
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    connect_timeout: float = 5.0,
    task_timeout: float | None = None,
    progress: bool = True,
    stream=None,
):
    """A ``run_jobs(jobs, seeds)`` for :func:`~footplace.experiments.run_noise_study` on Dask (or in process).

    Args:
        workers: LocalCluster worker processes (default: one per core); 0 runs in this process.
        scheduler: an existing Dask scheduler's address instead.
        connect_timeout: seconds to wait for the scheduler and its first worker.
        task_timeout: longest a batch may run [s].
        progress: draw the progress bar on ``stream`` (default stderr).
    """
    stream = sys.stderr if stream is None else stream

    def run_jobs(jobs, seeds: int) -> list[dict]:
        tasks, owner = [], []
        for index, job in enumerate(jobs):  # each job its own point (a unique name), one or more batches
            point = ScenarioPoint(dataclasses.replace(job.scenario, name=f"{job.scenario.name}#{index}"))
            for task in plan_tasks([point], [job.method], range(seeds)):
                tasks.append(task)
                owner.append(index)
        if scheduler is not None or workers != 0:
            executor = DaskExecutor(
                workers=workers, scheduler=scheduler, timeout=connect_timeout, task_timeout=task_timeout
            )
            if scheduler is None:
                starting(
                    executor.description,
                    len(tasks),
                    sum(t.walkers for t in tasks),
                    enabled=progress,
                    stream=stream,
                    label=_LABEL,
                )
        else:
            executor = InProcessExecutor(task_timeout=task_timeout)
        results: dict[int, dict] = {}
        failed = []
        with executor:
            bar = Progress(
                sum(t.walkers for t in tasks), len(tasks), enabled=progress, stream=stream, label=_LABEL
            )
            try:
                by_key = {t.key: i for t, i in zip(tasks, owner, strict=True)}
                for task, result in executor.run(tasks):
                    if isinstance(result, BaseException):
                        failed.append(f"{task.describe()}: lost by the executor: {type(result).__name__}")
                    elif result.fingerprint != task_code(task.method, task_backends(task.points)):
                        failed.append(f"{task.describe()}: the worker ran other footplace or plug-in code")
                    elif result.error:
                        failed.append(f"{task.describe()}: {' '.join(result.error.split())}")
                    else:
                        rows = results.setdefault(by_key[task.key], {})
                        for name in ("sse_true", "sse_measured", "convergence_time", "fell"):
                            rows.setdefault(name, []).extend(result.rows[name])
                    bar.update(task.walkers)
            finally:
                bar.close()
        if failed:
            raise BenchmarkError(f"{len(failed)} batch(es) failed, the study is not written: {failed[0]}")
        return [
            {
                "sse_true": np.asarray(results[i]["sse_true"], dtype=float),
                "sse_measured": np.asarray(results[i]["sse_measured"], dtype=float),
                "convergence_time": np.asarray(results[i]["convergence_time"], dtype=float),
                "fell": np.asarray(results[i]["fell"], dtype=bool),
            }
            for i in range(len(jobs))
        ]

    return run_jobs
