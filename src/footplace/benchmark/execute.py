"""Where the tasks run: in this process, or on Dask distributed.

Both executors yield ``(task, TaskResult)`` as tasks finish, in any order;
``(task, exception)`` when the infrastructure (not the controller: that is
caught inside :func:`~footplace.benchmark.tasks.run_task`) lost a task. The
results are the same numbers either way: every task is a pure function of
its specification.

Part files (``OUT/parts/<method>-<key>.parquet``) store one task's rows;
:func:`write_part` writes a temporary file then renames it, so a part is
either complete or absent. Its metadata carries the task's key and a
SHA-256 of its rows (:func:`rows_checksum`); :func:`read_part` accepts a
part only when both match, and raises :class:`CorruptPartError` for any
other file there (unreadable, truncated, a flipped bit, another task's), so
the run recomputes it and says so. Only successful batches are stored.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from footplace.benchmark.errors import BenchmarkError, CorruptPartError
from footplace.benchmark.tasks import (
    COLUMNS,
    Task,
    TaskResult,
    code_fingerprint,
    error_rows,
    normalize,
    run_task,
    task_backends,
    task_code,
)

__all__ = ["DaskExecutor", "InProcessExecutor", "read_part", "rows_checksum", "run_within", "write_part"]

_KEY = b"footplace.task"
_CHECKSUM = b"footplace.sha256"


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


def _canonical(value):
    if value is None or value is getattr(_pandas(), "NA", None):
        return None
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    if hasattr(value, "item"):  # numpy scalar
        return _canonical(value.item())
    return value


def rows_checksum(frame) -> str:
    """SHA-256 of a normalized frame's content: every column, in order, as exact JSON.

    Floats are written by ``repr`` (exact round trip), NaN and missing
    values by name, so the digest depends on the numbers, not on the file
    layout that stored them.
    """
    frame = normalize(frame)
    content = {name: [_canonical(v) for v in frame[name].tolist()] for name in COLUMNS}
    text = json.dumps(content, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def write_part(path: Path, result: TaskResult) -> None:
    """Store ``result`` at ``path`` atomically (temporary file, then rename), with its checksum.

    Raises:
        BenchmarkError: ``result`` is a failed batch (never stored).
    """
    if result.failed:
        raise BenchmarkError(f"a failed batch is not stored as a part ({path.name}: {result.error})")
    pd = _pandas()
    import pyarrow as pa
    import pyarrow.parquet as pq

    frame = normalize(pd.DataFrame(result.rows))
    table = pa.Table.from_pandas(frame, preserve_index=False)
    metadata = {
        **(table.schema.metadata or {}),
        _KEY: result.key.encode(),
        _CHECKSUM: rows_checksum(frame).encode(),
    }
    table = table.replace_schema_metadata(metadata)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        pq.write_table(table, tmp, write_page_checksum=True)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def read_part(path: Path, task: Task):
    """The stored rows of ``task`` as a normalized frame, or None if there is no part.

    Raises:
        CorruptPartError: a file is there but is not a valid part of ``task``
            (unreadable, another task's key, wrong row count, checksum mismatch).
    """
    if not path.exists() and not path.is_symlink():
        return None
    _pandas()
    import pyarrow.parquet as pq

    if not path.is_file():
        raise CorruptPartError(path, "not a regular file")
    try:
        table = pq.read_table(path, page_checksum_verification=True)
        metadata = table.schema.metadata or {}
        if metadata.get(_KEY) != task.key.encode():
            raise CorruptPartError(path, "its key is not the task's")
        if table.num_rows != task.walkers:
            raise CorruptPartError(path, f"{table.num_rows} rows, the task has {task.walkers}")
        frame = normalize(table.to_pandas())
        if metadata.get(_CHECKSUM) != rows_checksum(frame).encode():
            raise CorruptPartError(path, "checksum mismatch")
    except CorruptPartError:
        raise
    except Exception as exc:  # any damage: unreadable, missing columns, bad types
        raise CorruptPartError(path, f"unreadable ({type(exc).__name__})") from None
    return frame


def machine_cores() -> int:
    """Cores this process may use (its CPU affinity where the OS tells it, else ``os.cpu_count()``)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def run_within(task: Task, timeout: float | None = None) -> TaskResult:
    """:func:`~footplace.benchmark.tasks.run_task` on a thread of its own, for at most ``timeout`` s.

    A batch still running after ``timeout`` seconds (a controller that hangs
    or sleeps) is a failed result, reported like a batch that raised: never
    stored, retried by a rerun. Its thread cannot be killed: it is asked to
    stop (an asynchronous ``TimeoutError``, which ends a Python loop) and
    left behind as a daemon thread. None: no timeout (the call runs here).
    """
    if timeout is None:
        return run_task(task)
    box = {}

    def target():
        try:
            box["result"] = run_task(task)
        except BaseException as exc:  # handed to the caller's thread
            box["error"] = exc

    thread = threading.Thread(target=target, name=f"footplace-task-{task.key[:12]}", daemon=True)
    thread.start()
    thread.join(timeout)
    if thread.is_alive():
        _ask_to_stop(thread)
        message = (
            f"TimeoutError: the batch ran longer than the task timeout of {timeout:g} s "
            "(raise it with --limit task_timeout=SECONDS)"
        )
        code = task_code(task.method, task_backends(task.points))
        return TaskResult(task.key, code, error_rows(task, message), error=message)
    if "error" in box:
        raise box["error"]
    return box["result"]


def _ask_to_stop(thread: threading.Thread) -> None:
    """Raise TimeoutError in ``thread`` at its next Python instruction (CPython)."""
    try:
        import ctypes

        ctypes.pythonapi.PyThreadState_SetAsyncExc(
            ctypes.c_ulong(thread.ident), ctypes.py_object(TimeoutError)
        )
    except (ImportError, AttributeError):  # pragma: no cover - not CPython
        pass


class InProcessExecutor:
    """Run the tasks one after the other in this process (``--workers 0``).

    Args:
        task_timeout: longest a batch may run [s] (:func:`run_within`); None: no limit.
    """

    description = "in-process"

    def __init__(self, task_timeout: float | None = None) -> None:
        self.task_timeout = task_timeout

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def run(self, tasks) -> Iterator[tuple[Task, TaskResult | BaseException]]:
        """Yield each task with its result, in order."""
        for task in tasks:
            yield task, run_within(task, self.task_timeout)


@contextmanager
def _quiet(name="distributed", level=logging.CRITICAL):
    logger = logging.getLogger(name)
    old = logger.level
    logger.setLevel(level)
    try:
        yield
    finally:
        logger.setLevel(old)


def _workers_ignore_sigint() -> None:
    """Make the worker processes a LocalCluster starts from now on ignore Ctrl-C; this process does not.

    Ctrl-C reaches the whole process group; the client alone handles it and
    closes the cluster, so the workers must print no KeyboardInterrupt
    traceback. Ignoring SIGINT here while the cluster starts (the workers
    inherit SIG_IGN across exec) lost a Ctrl-C pressed in those seconds: the
    run went on and exited 0. Instead the workers are forked from
    multiprocessing's fork server (``distributed.worker.multiprocessing-method
    = forkserver``, for as long as the executor runs), started here, once per
    process, with SIGINT ignored for the instant of its spawn: every worker
    it forks inherits SIG_IGN, and this process keeps its own handler. Call
    in the main thread only (signal handlers are set there).

    Returns the configuration context to leave when the cluster is closed.
    """
    import multiprocessing

    import dask

    if "forkserver" not in multiprocessing.get_all_start_methods():  # pragma: no cover - not POSIX
        return None
    import multiprocessing.forkserver

    from distributed.utils import get_mp_context

    config = dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"})
    get_mp_context()  # sets the fork server's preload (distributed) before it starts
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        multiprocessing.forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, old)
    return config


@contextmanager
def _sigint_after():
    """A Ctrl-C inside the block is held, then raised as KeyboardInterrupt when the block ends.

    For the seconds a LocalCluster takes to start: interrupting its
    construction leaves processes that print tracebacks at exit; after it,
    the cluster is closed in order. In the main thread only (elsewhere
    Ctrl-C does not arrive).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pressed = []
    old = signal.signal(signal.SIGINT, lambda signum, frame: pressed.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        if pressed:
            raise KeyboardInterrupt


def check_address(address: str) -> str:
    """``address`` stripped, if Dask can parse it as a scheduler address.

    Raises:
        BenchmarkError: empty, or not an address (``tcp://host:8786``).
    """
    if not isinstance(address, str) or not address.strip():
        raise BenchmarkError(
            f"--scheduler={address!r}: must be a Dask scheduler address, e.g. tcp://host:8786"
        )
    address = address.strip()
    try:
        from distributed.comm import get_address_host_port

        get_address_host_port(address)
    except ImportError:
        return address
    except Exception as exc:
        raise BenchmarkError(
            f"--scheduler={address!r}: not a Dask scheduler address: {_first_line(exc)}"
        ) from None
    return address


def _silence_partial_client(exc: BaseException) -> None:
    """Mark a Client whose constructor raised as closed, so its ``__del__`` prints nothing later."""
    tb = exc.__traceback__
    while tb is not None:
        candidate = tb.tb_frame.f_locals.get("self")
        if type(candidate).__name__ == "Client" and hasattr(candidate, "status"):
            try:
                candidate.status = "closed"
            except Exception:  # nothing more to silence
                pass
        tb = tb.tb_next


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
        task_timeout: longest a batch may run [s] (:func:`run_within`); None: no limit.

    Entering the context connects (or starts the cluster) and checks that the
    workers run the same footplace code as this process; every failure there
    is a :class:`BenchmarkError`.
    """

    def __init__(
        self,
        *,
        workers: int | None = None,
        scheduler: str | None = None,
        timeout: float = 5.0,
        task_timeout: float | None = None,
    ):
        self.workers = workers if workers is not None else machine_cores()
        self.scheduler = None if scheduler is None else check_address(scheduler)
        self.timeout = float(timeout)
        self.task_timeout = task_timeout
        self.client = None
        self.cluster = None
        self._config = None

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
                        _silence_partial_client(exc)
                        raise BenchmarkError(
                            f"cannot reach the Dask scheduler at {self.scheduler!r}: {_first_line(exc)}"
                        ) from None
            else:
                try:
                    if threading.current_thread() is threading.main_thread():
                        self._config = _workers_ignore_sigint()
                    with _sigint_after():  # a half-built cluster cannot be closed cleanly
                        self.cluster = LocalCluster(
                            n_workers=self.workers,
                            threads_per_worker=1,
                            processes=True,
                            host="127.0.0.1",
                            dashboard_address=":0",  # no fixed port: other clusters may run
                            silence_logs=logging.CRITICAL,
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
        if self._config is not None:
            self._config.__exit__(None, None, None)
            self._config = None
        return False

    def run(self, tasks) -> Iterator[tuple[Task, TaskResult | BaseException]]:
        """Submit every task (largest first) and yield them as they finish."""
        from dask.distributed import as_completed

        tasks = list(tasks)
        futures = {}
        for task in tasks:
            future = self.client.submit(
                run_within, task, self.task_timeout, key=f"footplace-{task.key}", priority=task.walkers
            )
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
