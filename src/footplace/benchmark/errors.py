"""The benchmark's own error: it could not run (not: a controller misbehaved)."""

from __future__ import annotations

from footplace.errors import FootplaceError

__all__ = ["BenchmarkError", "CorruptPartError"]


class BenchmarkError(FootplaceError):
    """The benchmark cannot run as asked.

    A missing optional dependency (``pip install 'footplace[benchmark]'``),
    an unreachable or worker-less Dask scheduler, workers running other
    footplace code than the client, or an unusable output directory. A
    controller that misbehaves is never this error: it is reported per seed
    in the results table.
    """


class CorruptPartError(BenchmarkError):
    """A file under ``OUT/parts/`` is not a valid part of its task; the run recomputes it.

    Attributes:
        path: the part file.
        reason: what is wrong with it.
    """

    def __init__(self, path, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"corrupt part {str(path)!r}: {reason}")
