"""Fixed-size FIFO windows of regression rows and the windowed estimator.

Sec. III-C, step 2: the dataset is updated at each touchdown and only the
last k rows are kept (first in, first out). Row ``k − 1`` is the newest, so
it meets the heaviest weight w_k = k of eq. (17).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import non_negative, positive_int
from footplace.errors import ConfigError
from footplace.estimation.tikhonov import Scratch, column_scales, scale_from_max, solve_scaled

__all__ = ["FifoWindow", "ScaledFifoWindow", "WindowedTikhonov"]

ROWWISE_SIZE = 65536
"""Windows of more entries (batch × k × n) than this keep their scaled rows up to date row by row."""

PART_BYTES = 1 << 20
"""Such windows are solved in parts of about this many bytes of features."""


class FifoWindow:
    """A batch of FIFO windows of ``k`` rows, each ``n_features`` wide.

    The rows live in buffers of k + ``slack`` rows, along which the window
    moves on by one row per push; at their end its newest k − 1 rows are
    moved back to their start. With ``slack`` 0 (the default) every push
    shifts the window by one row; with ``slack`` m > 0 a push writes one row
    and the window is moved once every m + 1 pushes (for large batches, where
    the shift is a pass over all the rows).

    Args:
        batch_shape: the batch axes.
        k: rows per window.
        n_features: columns per row.
        slack: buffer rows beyond k.

    Attributes:
        features: ``(*batch_shape, k, n_features)``, oldest row first; unfilled
            rows are zero (the buffer itself without slack, else a view of it).
        targets: ``(*batch_shape, k)``, likewise.
        count: rows pushed so far, capped at k, ``batch_shape``.
    """

    def __init__(self, batch_shape: Iterable[int], k: int, n_features: int, slack: int = 0) -> None:
        self.k = positive_int("k", k)
        self.n_features = positive_int("n_features", n_features)
        self.batch_shape = tuple(batch_shape)
        if isinstance(slack, bool) or not isinstance(slack, (int, np.integer)) or slack < 0:
            raise ConfigError("slack", slack, "must be an integer >= 0")
        self.slack = int(slack)
        self._length = self.k + self.slack
        self._rows = np.zeros((*self.batch_shape, self._length, self.n_features))
        self._row_targets = np.zeros((*self.batch_shape, self._length))
        self.count = np.zeros(self.batch_shape, dtype=np.int64)
        self._start = 0  # the buffer row of every window's oldest row

    @property
    def features(self) -> NDArray[np.float64]:
        """The rows, ``(*batch_shape, k, n_features)``, oldest first (a view of the buffer)."""
        return self._rows[..., self._start : self._start + self.k, :] if self.slack else self._rows

    @property
    def targets(self) -> NDArray[np.float64]:
        """The targets, ``(*batch_shape, k)``, oldest first (a view of the buffer)."""
        return self._row_targets[..., self._start : self._start + self.k] if self.slack else self._row_targets

    def _move_to_start(self) -> None:
        """The window's newest k − 1 rows to the first buffer rows."""
        first, rows = self._start + 1, self.k - 1
        if self._rows.size <= ROWWISE_SIZE:  # small: numpy copies an overlapping source itself
            self._rows[..., :rows, :] = self._rows[..., first : first + rows, :]
            self._row_targets[..., :rows] = self._row_targets[..., first : first + rows]
        else:
            _move_rows_to_start(self._rows, first, rows)
            _move_rows_to_start(self._row_targets[..., None], first, rows)

    def _kept(self, mask: ArrayLike | None) -> NDArray[np.bool_] | None:
        """The windows a push with ``mask`` leaves as they are, ``batch_shape`` (None: it pushes them all)."""
        return None if mask is None else ~np.broadcast_to(np.asarray(mask, dtype=bool), self.batch_shape)

    def reset(self) -> None:
        """Empty every window."""
        self._rows[...] = 0.0
        self._row_targets[...] = 0.0
        self.count[...] = 0
        self._start = 0

    def push_inplace(self, row: ArrayLike, target: ArrayLike, mask: ArrayLike | None = None) -> None:
        """Append one row per window (dropping the oldest), where ``mask`` holds.

        Args:
            row: ``(*batch_shape, n_features)``.
            target: ``batch_shape``.
            mask: optional boolean ``batch_shape``; False leaves that window as is.
        """
        kept = self._kept(mask)
        if kept is not None and kept.any():  # the windows that stay as they are
            kept_rows, kept_targets = self.features[kept], self.targets[kept]  # (m, k, n), (m, k)
        if self._start + self.k < self._length:
            self._start += 1
        else:  # at the end of the buffers (with no slack: at every push)
            self._move_to_start()
            self._start = 0
        newest = self._start + self.k - 1
        self._rows[..., newest, :] = row
        self._row_targets[..., newest] = target
        if kept is None:
            np.minimum(self.count + 1, self.k, out=self.count)
            return
        np.copyto(self.count, np.minimum(self.count + 1, self.k), where=~kept)
        if kept.any():  # their old rows again, in the moved window
            self.features[kept] = kept_rows
            self.targets[kept] = kept_targets


class ScaledFifoWindow(FifoWindow):
    """A :class:`FifoWindow` that also keeps its rows equilibrated as eq. (16)'s solve uses them.

    With s_j = max_i |X_ij| over the window's k rows (unfilled rows count as
    0; 1 for an all-zero column, :func:`~footplace.estimation.tikhonov.column_scales`)
    and X_s = X S⁻¹, a push changes s only where the new row exceeds it or
    the window's largest entry leaves it (then that window's maximum is taken
    again), and X_s only in its new row, except in a window whose scale
    changed (divided again). The numbers are those of computing s and X_s
    afresh, exactly: a maximum and a division depend on nothing else.

    Attributes:
        column_max: max_i |X_ij|, ``(*batch_shape, n_features)``.
        column_scale: s, ``(*batch_shape, n_features)``.
        scaled: X_s, ``(*batch_shape, k, n_features)``.
    """

    def __init__(self, batch_shape: Iterable[int], k: int, n_features: int, slack: int = 8) -> None:
        self._scaled_rows = np.zeros((*tuple(batch_shape), k + slack, n_features))
        super().__init__(batch_shape, k, n_features, slack)
        self.column_max = np.zeros((*self.batch_shape, self.n_features))
        self.column_scale = np.ones_like(self.column_max)

    @property
    def scaled(self) -> NDArray[np.float64]:
        """X_s, ``(*batch_shape, k, n_features)``, a view like :attr:`features`."""
        return self._scaled_rows[..., self._start : self._start + self.k, :]

    def _move_to_start(self) -> None:
        super()._move_to_start()
        _move_rows_to_start(self._scaled_rows, self._start + 1, self.k - 1)

    def reset(self) -> None:
        self._scaled_rows[...] = 0.0
        super().reset()
        self.column_max[...] = 0.0
        self.column_scale[...] = 1.0

    def push_inplace(self, row: ArrayLike, target: ArrayLike, mask: ArrayLike | None = None) -> None:
        oldest = np.abs(self.features[..., 0, :])  # the row that leaves
        super().push_inplace(row, target, mask)
        newest = np.abs(self.features[..., -1, :])
        kept = self._kept(mask)
        self._update_column_max(oldest, newest, kept)
        previous_scale = self.column_scale
        self.column_scale = scale_from_max(self.column_max)
        np.divide(self.features[..., -1, :], self.column_scale, out=self.scaled[..., -1, :])
        again = self.column_scale != previous_scale  # (*batch_shape, n_features)
        if kept is not None:
            again |= kept[..., None]  # moved: divided again, to the numbers they held
        windows = np.logical_or.reduce(again, axis=-1)
        changed = np.count_nonzero(windows)
        if changed > windows.size // 8:  # many (a gait speeding up): those columns of every window
            columns = np.logical_or.reduce(again.reshape(-1, self.n_features), axis=0)
            for j in np.flatnonzero(columns):
                np.divide(self.features[..., j], self.column_scale[..., j, None], out=self.scaled[..., j])
        elif changed:
            self.scaled[windows] = self.features[windows] / self.column_scale[windows][..., None, :]

    def _update_column_max(self, oldest, newest, kept):
        """:attr:`column_max` after a push, from |oldest row| (gone) and |newest row| (come)."""
        largest = self.column_max
        grows = newest >= largest  # the new row holds the maximum
        stays = (newest < largest) & (oldest < largest)  # the maximum is still in the window
        if kept is not None:  # a window that was not pushed keeps its maximum
            grows &= ~kept[..., None]
            stays |= kept[..., None]
        largest = np.where(grows, newest, largest)
        lost = ~np.logical_and.reduce(grows | stays, axis=-1)  # its maximum left the window (or a NaN)
        if lost.any():
            largest[lost] = np.maximum.reduce(np.abs(self.features[lost]), axis=-2)
        self.column_max = largest


def _move_rows_to_start(buffer: NDArray[np.float64], first: int, rows: int) -> None:
    """``buffer[..., first : first + rows, :]`` to ``buffer[..., :rows, :]``.

    In blocks of ``first`` rows, which do not overlap: numpy would first copy
    an overlapping source, a pass over a large buffer.
    """
    for start in range(0, rows, first):
        stop = min(start + first, rows)
        buffer[..., start:stop, :] = buffer[..., first + start : first + stop, :]


class WindowedTikhonov:
    """Coefficients re-estimated by eq. (16) over a FIFO window, per batch element.

    Each batch element holds its own window and estimate. The estimate stays
    at the prior until the window holds ``min_rows`` rows (the paper uses the
    fixed model until the window is full, Sec. III-C step 1).

    A large batch (more than :data:`ROWWISE_SIZE` window entries) keeps its
    rows in a :class:`ScaledFifoWindow` and is solved a part of the leading
    axis at a time (:data:`PART_BYTES`): the same numbers, with less memory
    traffic per push.

    Args:
        prior: θ0, ``(*batch_shape, n)``.
        row_weights: diag(P) for a full window, ``(..., k)`` broadcasting to the batch.
        reg: diag(Q), ``(..., n)``.
        min_rows: rows needed before estimating, broadcasting to the batch.
    """

    def __init__(
        self, prior: ArrayLike, row_weights: ArrayLike, reg: ArrayLike, min_rows: ArrayLike | None = None
    ) -> None:
        self.prior = np.array(prior, dtype=float)
        self.row_weights = non_negative("row_weights", row_weights)
        self.reg = non_negative("reg", reg)
        batch_shape = self.prior.shape[:-1]
        n = self.prior.shape[-1]
        k = self.row_weights.shape[-1]
        if self.reg.shape[-1] != n:
            raise ConfigError("reg", self.reg.tolist(), f"needs {n} entries, one per coefficient")
        self.min_rows = np.broadcast_to(k if min_rows is None else np.asarray(min_rows), batch_shape)
        if np.any(self.min_rows < 1) or np.any(self.min_rows > k):
            raise ConfigError("min_rows", np.asarray(min_rows).tolist(), f"must lie in 1..{k}")
        entries = int(np.prod(batch_shape, dtype=np.int64)) * k * n
        rowwise = bool(batch_shape) and entries > ROWWISE_SIZE
        self.window = (ScaledFifoWindow if rowwise else FifoWindow)(batch_shape, k, n)
        self.theta = self.prior.copy()
        # diag(P) repeated over the columns, contiguous: P X_s is then one loop
        self._weights = np.ascontiguousarray(
            np.broadcast_to(self.row_weights[..., :, None], (*self.row_weights.shape[:-1], k, n))
        )
        if rowwise:  # solved a part of the leading axis at a time: (slice, its scratch) per part
            lead, per_lead = batch_shape[0], int(np.prod(batch_shape[1:], dtype=np.int64)) * k * n * 8
            size = max(1, min(lead, PART_BYTES // per_lead))
            whole = Scratch.for_shape((size, *batch_shape[1:]), k, n)
            self._parts = [
                (slice(start, start + size), whole.head(min(size, lead - start)))
                for start in range(0, lead, size)
            ]
        else:
            self._scratch = Scratch.for_shape(batch_shape, k, n)  # the solve's intermediate arrays

    def reset(self) -> None:
        """Empty the windows and return the estimate to the prior."""
        self.window.reset()
        self.theta[...] = self.prior

    @property
    def ready(self) -> NDArray[np.bool_]:
        """Boolean ``batch_shape``: the window holds enough rows to estimate."""
        return self.window.count >= self.min_rows

    def update_inplace(self, row: ArrayLike, target: ArrayLike, mask: ArrayLike | None = None) -> None:
        """Push one row per element and re-solve (16) where ready."""
        window = self.window
        window.push_inplace(row, target, mask)
        ready = self.ready
        all_ready = ready.all()
        if not all_ready and not ready.any():
            return
        if isinstance(window, ScaledFifoWindow):  # a large window: its scales kept up to date
            theta = self._solve_in_parts(window)
        else:
            features, targets = window.features, window.targets
            col_scale = column_scales(features)
            scaled = features / col_scale[..., None, :]
            theta = solve_scaled(
                features, targets, self.prior, self._weights, self.reg, scaled, col_scale, self._scratch
            )
        if mask is not None:
            ready = ready & mask
            all_ready = ready.all()
        if all_ready:
            self.theta[...] = theta
        else:
            np.copyto(self.theta, theta, where=ready[..., None])

    def _solve_in_parts(self, window: ScaledFifoWindow) -> NDArray[np.float64]:
        """Eq. (16) for a large window, a part of the leading batch axis at a time.

        Each part's intermediate arrays stay in the cache between the steps of
        the solve; every window's numbers are those of one solve of the batch.
        """
        theta = np.empty_like(self.theta)
        for part, scratch in self._parts:
            theta[part] = solve_scaled(
                window.features[part],
                window.targets[part],
                self.prior[part],
                _leading_part(self._weights, part, self.theta.ndim + 1),
                _leading_part(self.reg, part, self.theta.ndim),
                window.scaled[part],
                window.column_scale[part],
                scratch,
            )
        return theta


def _leading_part(values: NDArray[np.float64], part: slice, ndim: int) -> NDArray[np.float64]:
    """``values[part]`` if ``values`` (``ndim`` axes) runs along the batch's leading axis, else all of it."""
    return values[part] if values.ndim == ndim and values.shape[0] != 1 else values
