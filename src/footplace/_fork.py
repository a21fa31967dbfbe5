"""Work done in a forked child process while this one goes on: the second core of ``footplace reproduce``.

:func:`start` forks (no re-import, no pickling of the work: the child has
this process's memory) and returns a :class:`Forked`, whose
:meth:`~Forked.result` waits for the child and returns what it computed,
pickled back through a pipe. The child's outcome never decides the result:
where ``os.fork`` is missing or the machine has one core the work runs in
:meth:`~Forked.result`, here, and a child that fails, is killed or returns
nothing has its work re-done here, so an error surfaces in this process
with its own type and message.

The child leaves with :func:`os._exit`: it never runs this process's
cleanup (``atexit``, ``finally`` blocks above the fork, buffered output).
"""

from __future__ import annotations

import os
import pickle
import signal
from collections.abc import Callable
from typing import Generic, TypeVar

__all__ = ["Forked", "alongside", "start"]

T = TypeVar("T")
U = TypeVar("U")


def _forkable() -> bool:
    return hasattr(os, "fork") and (os.cpu_count() or 1) >= 2


class Forked(Generic[T]):
    """``work()`` running in a forked child (or deferred, where forking does not pay)."""

    def __init__(self, work: Callable[[], T]) -> None:
        self._work = work
        self._pid: int | None = None
        self._read = -1
        if not _forkable():
            return
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: compute, send, leave
            code = 1
            try:
                os.close(read)
                with os.fdopen(write, "wb") as pipe:
                    pickle.dump(work(), pipe, protocol=pickle.HIGHEST_PROTOCOL)
                code = 0
            except BaseException:  # noqa: BLE001 - reported by the exit code, re-done in the parent
                pass
            os._exit(code)
        os.close(write)
        self._pid, self._read = pid, read

    def result(self) -> T:
        """Wait for the child and return ``work()``'s value (computed here if the child did not)."""
        if self._pid is None:
            return self._work()
        try:
            with os.fdopen(self._read, "rb") as pipe:
                self._read = -1
                data = pipe.read()  # to the end: the child closes the pipe when it exits
            _, status = os.waitpid(self._pid, 0)
            self._pid = None
        finally:
            self.cancel()
        if os.waitstatus_to_exitcode(status) == 0 and data:
            return pickle.loads(data)
        return self._work()

    def cancel(self) -> None:
        """Stop the child if it still runs (this process gave up on it), and reap it."""
        if self._read >= 0:
            os.close(self._read)
            self._read = -1
        if self._pid is not None:
            pid, self._pid = self._pid, None
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(pid, 0)


def start(work: Callable[[], T]) -> Forked[T]:
    """Begin ``work()`` in a forked child; :meth:`Forked.result` gives its value."""
    return Forked(work)


def alongside(child_work: Callable[[], T], own_work: Callable[[], U]) -> tuple[T, U]:
    """``(child_work(), own_work())``, the first in a forked child while this process does the second.

    If ``own_work`` raises, the child is stopped and the error goes on.
    """
    child = start(child_work)
    try:
        own = own_work()
    except BaseException:
        child.cancel()
        raise
    return child.result(), own
