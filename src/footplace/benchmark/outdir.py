"""The output folder of a benchmark: one run at a time, outputs replaced all together.

:class:`OutLock` holds ``OUT/.lock`` for the whole run: a second benchmark
into the same folder says which process holds it and stops (exit 2). The
lock is an OS file lock (``flock``) that dies with its process, so the pid
left in the file by a killed run is a stale lock and is taken over; where
``flock`` is missing, a lock whose pid no longer runs is taken over.

:func:`publish` writes the final outputs into ``OUT/.staging-<pid>/`` and
moves them into place only when every one of them was written: a failed
write (full disk, permissions) leaves the previous run's outputs as they
were, never new files beside old ones. ``run.json`` is removed first and
moved in last, so a folder with a ``run.json`` holds one run's outputs.
"""

from __future__ import annotations

import errno
import os
import shutil
import stat
from collections.abc import Callable, Iterable
from pathlib import Path

from footplace.benchmark.errors import BenchmarkError
from footplace.plots.style import FORMATS

__all__ = ["FIGURES", "OUTPUTS", "OutLock", "publish"]

FIGURES = ("error_vs_lag", "error_vs_noise", "heatmap_true_error", "heatmap_regret")
"""The benchmark's figures, each written as ``NAME.png``, ``.svg`` or ``.pdf`` (``--format``)."""

OUTPUTS = (
    "results.parquet",
    "results.csv",
    "summary.csv",
    "leaderboard.md",
    "regret.md",
    "regret.csv",
    *(f"{name}.{fmt}" for name in FIGURES for fmt in FORMATS),
    "run.json",
)
"""Every final output a benchmark may write (a previous run's ones it did not write are removed,
whatever their format: a png run into a folder of svg figures leaves no svg)."""

_MANIFEST = "run.json"

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _holder(fd: int) -> int | None:
    """The pid written in the open lock file ``fd``, if any."""
    try:
        text = os.pread(fd, 32, 0).decode().strip()
    except (OSError, UnicodeDecodeError):
        return None
    return int(text) if text.isdigit() else None


class OutLock:
    """``OUT/.lock``, held by this process while it runs a benchmark into ``OUT``.

    Raises (on entering):
        BenchmarkError: another live process holds the lock, or the lock
            file cannot be created.
    """

    def __init__(self, out: Path):
        self.out = Path(out)
        self.path = self.out / ".lock"
        self._fd = None

    def _busy(self, pid) -> BenchmarkError:
        who = f"pid {pid}" if pid is not None else "another process"
        return BenchmarkError(
            f"another run holds {str(self.out)!r} ({who}); wait for it or use another --out"
        )

    def __enter__(self):
        flags = os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)
        try:  # never through a link: a symlinked (or hard-linked) .lock must not truncate its target
            fd = os.open(self.path, flags, 0o644)
        except OSError as exc:
            what = "is a symbolic link" if exc.errno == errno.ELOOP else exc.strerror
            raise BenchmarkError(f"cannot lock {str(self.out)!r}: {str(self.path)!r} {what}") from None
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode) or info.st_nlink != 1:
            os.close(fd)
            what = "is not a regular file" if not stat.S_ISREG(info.st_mode) else "has other hard links"
            raise BenchmarkError(f"cannot lock {str(self.out)!r}: {str(self.path)!r} {what}; remove it")
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                pid = _holder(fd)
                os.close(fd)
                raise self._busy(pid) from None
        else:  # pragma: no cover - not POSIX
            pid = _holder(fd)
            if pid is not None and pid != os.getpid() and _alive(pid):
                os.close(fd)
                raise self._busy(pid)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def __exit__(self, *exc):
        if self._fd is not None:
            try:
                os.ftruncate(self._fd, 0)
            finally:
                os.close(self._fd)  # releases the flock
                self._fd = None
        return False


def publish(out: Path, writers: Iterable[tuple[str, Callable[[Path], None]]], extra=None) -> list[Path]:
    """Write every ``(name, write)`` into a staging folder, then move all of them into ``out``.

    Args:
        out: the output folder (exists).
        writers: ``write(path)`` writes the output ``name`` at ``path``;
            ``run.json`` should come last.
        extra: ``write(folder) -> [paths]`` writing further outputs into the
            staging folder (the plots).

    Returns:
        the final paths, in order.

    Raises:
        BenchmarkError: a write failed (one line: which file and why); the
            previous outputs in ``out`` are untouched then.
    """
    out = Path(out)
    staging = out / f".staging-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    moving = False
    try:
        staging.mkdir()
        staged = []
        writers = list(writers)
        manifest = [w for w in writers if w[0] == _MANIFEST]
        for name, write in [w for w in writers if w[0] != _MANIFEST]:
            write(staging / name)
            staged.append(staging / name)
        if extra is not None:
            staged += [Path(p) for p in extra(staging)]
        for name, write in manifest:
            write(staging / name)
            staged.append(staging / name)
        written = {p.name for p in staged}
        moving = True
        if (out / _MANIFEST).exists():
            (out / _MANIFEST).unlink()
        for name in OUTPUTS:  # a previous run's output this run does not produce
            if name not in written and (out / name).is_file():
                (out / name).unlink()
        final = []
        for path in sorted(staged, key=lambda p: p.name == _MANIFEST):
            os.replace(path, out / path.name)
        for path in staged:
            final.append(out / path.name)
        return final
    except OSError as exc:
        where = exc.filename if exc.filename else out
        state = "outputs half moved, run.json absent" if moving else "the previous outputs are unchanged"
        raise BenchmarkError(
            f"cannot write the results into {str(out)!r}: {exc.strerror or exc} ({where}); {state}"
        ) from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)
