"""Where the tasks run: in this process, or on Dask distributed.

Both executors yield ``(task, TaskResult)`` as tasks finish, in any order;
``(task, exception)`` when the infrastructure (not the controller: that is
caught inside :func:`~footplace.benchmark.tasks.run_task`) lost a task. The
results are the same numbers either way: every task is a pure function of
its specification.

Part files (``OUT/parts/<method>-<key>.parquet``) store one task's rows;
:func:`write_part` writes a temporary file then renames it, so a part is
either complete or absent, and :func:`read_part` only accepts a part whose
stored key matches the task's.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from footplace.benchmark.errors import BenchmarkError
from footplace.benchmark.tasks import Task, TaskResult, code_fingerprint, normalize, run_task

__all__ = ["DaskExecutor", "InProcessExecutor", "read_part", "write_part"]

_KEY = b"footplace.task"


def _pandas():
    try:
        import pandas as pd
        import pyarrow  # noqa: F401
    except ImportError as exc:
        raise BenchmarkError(
            f"the benchmark needs pandas and pyarrow ({exc.name} is missing): "
            "pip install 'footplace[benchmark]'"
        ) from None
    return pd


def write_part(path: Path, result: TaskResult) -> None:
    """Store ``result`` at ``path`` atomically (temporary file, then rename)."""
    pd = _pandas()
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(normalize(pd.DataFrame(result.rows)), preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), _KEY: result.key.encode()})
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def read_part(path: Path, task: Task):
    """The stored rows of ``task`` as a normalized frame, or None if absent or not this task's."""
    if not path.is_file():
        return None
    _pandas()
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except Exception:  # a damaged part is recomputed
        return None
    if (table.schema.metadata or {}).get(_KEY) != task.key.encode() or table.num_rows != task.walkers:
        return None
    return normalize(table.to_pandas())


def machine_cores() -> int:
    """Cores this process may use (its CPU affinity where the OS tells it, else ``os.cpu_count()``)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except (AttributeError, OSError):
        return os.cpu_count() or 1


class InProcessExecutor:
    """Run the tasks one after the other in this process (``--workers 0``)."""

    description = "in-process"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def run(self, tasks) -> Iterator[tuple[Task, TaskResult | BaseException]]:
        """Yield each task with its result, in order."""
        for task in tasks:
            yield task, run_task(task)


@contextmanager
def _quiet(name="distributed", level=logging.CRITICAL):
    logger = logging.getLogger(name)
    old = logger.level
    logger.setLevel(level)
    try:
        yield
    finally:
        logger.setLevel(old)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


class DaskExecutor:
    """Run the tasks on Dask distributed.

    Args:
        workers: start a ``LocalCluster`` of this many single-threaded worker
            processes (default :func:`machine_cores`); ignored with ``scheduler``.
        scheduler: address of an existing scheduler (``tcp://host:8786``).
        timeout: seconds to wait for the scheduler and its first worker.

    Entering the context connects (or starts the cluster) and checks that the
    workers run the same footplace code as this process; every failure there
    is a :class:`BenchmarkError`.
    """

    def __init__(self, *, workers: int | None = None, scheduler: str | None = None, timeout: float = 5.0):
        self.workers = workers if workers is not None else machine_cores()
        self.scheduler = scheduler
        self.timeout = float(timeout)
        self.client = None
        self.cluster = None

    @property
    def description(self) -> str:
        if self.scheduler:
            return f"Dask scheduler {self.scheduler}"
        return f"Dask LocalCluster of {self.workers} worker processes"

    def __enter__(self):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError as exc:
            raise BenchmarkError(
                f"running on Dask needs dask[distributed] ({exc.name} is missing): "
                "pip install 'footplace[benchmark]', or run in-process with --workers 0"
            ) from None
        try:
            if self.scheduler:
                with _quiet():
                    try:
                        self.client = Client(self.scheduler, timeout=self.timeout, set_as_default=False)
                    except Exception as exc:
                        raise BenchmarkError(
                            f"cannot reach the Dask scheduler at {self.scheduler!r}: {_first_line(exc)}"
                        ) from None
            else:
                try:
                    self.cluster = LocalCluster(
                        n_workers=self.workers,
                        threads_per_worker=1,
                        processes=True,
                        host="127.0.0.1",
                        dashboard_address=":0",  # no fixed port: other clusters may run
                        silence_logs=logging.ERROR,
                    )
                    self.client = Client(self.cluster, set_as_default=False)
                except Exception as exc:
                    raise BenchmarkError(f"cannot start a Dask LocalCluster: {_first_line(exc)}") from None
            try:
                self.client.wait_for_workers(1, timeout=self.timeout)
            except Exception:
                raise BenchmarkError(
                    f"{self.description} has no workers (waited {self.timeout:g} s)"
                ) from None
            ours = code_fingerprint()
            try:
                theirs = self.client.run(code_fingerprint)
            except Exception as exc:
                raise BenchmarkError(f"the Dask workers cannot run footplace: {_first_line(exc)}") from None
            stale = sorted(w for w, f in theirs.items() if f != ours)
            if stale:
                raise BenchmarkError(
                    f"{len(stale)} Dask worker(s) run other footplace code than this process, e.g. {stale[0]}"
                )
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc):
        with _quiet():
            if self.client is not None:
                self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        self.client = self.cluster = None
        return False

    def run(self, tasks) -> Iterator[tuple[Task, TaskResult | BaseException]]:
        """Submit every task (largest first) and yield them as they finish."""
        from dask.distributed import as_completed

        tasks = list(tasks)
        futures = {}
        for task in tasks:
            future = self.client.submit(run_task, task, key=f"footplace-{task.key}", priority=task.walkers)
            futures[future] = task
        try:
            for future in as_completed(futures, loop=self.client.loop):
                task = futures[future]
                try:
                    yield task, future.result()
                except Exception as exc:  # a lost worker, not a controller bug
                    yield task, exc
                finally:
                    future.release()
        finally:
            for future in futures:
                future.cancel()
