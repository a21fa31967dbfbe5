"""The benchmark's own error: it could not run (not: a controller misbehaved)."""

from __future__ import annotations

from footplace.errors import FootplaceError

__all__ = ["BenchmarkError"]


class BenchmarkError(FootplaceError):
    """The benchmark cannot run as asked.

    A missing optional dependency (``pip install 'footplace[benchmark]'``),
    an unreachable or worker-less Dask scheduler, workers running other
    footplace code than the client, or an unusable output directory. A
    controller that misbehaves is never this error: it is reported per seed
    in the results table.
    """
