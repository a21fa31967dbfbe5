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
from footplace.estimation.tikhonov import tikhonov_solve

__all__ = ["FifoWindow", "WindowedTikhonov"]


class FifoWindow:
    """A batch of FIFO windows of ``k`` rows, each ``n_features`` wide.

    Attributes:
        features: ``(*batch_shape, k, n_features)``; unfilled rows are zero.
        targets: ``(*batch_shape, k)``.
        count: rows pushed so far, capped at k, ``batch_shape``.
    """

    def __init__(self, batch_shape: Iterable[int], k: int, n_features: int) -> None:
        self.k = positive_int("k", k)
        self.n_features = positive_int("n_features", n_features)
        self.batch_shape = tuple(batch_shape)
        self.features = np.zeros((*self.batch_shape, self.k, self.n_features))
        self.targets = np.zeros((*self.batch_shape, self.k))
        self.count = np.zeros(self.batch_shape, dtype=np.int64)

    def reset(self) -> None:
        """Empty every window."""
        self.features[...] = 0.0
        self.targets[...] = 0.0
        self.count[...] = 0

    def push_inplace(self, row: ArrayLike, target: ArrayLike, mask: ArrayLike | None = None) -> None:
        """Append one row per window (dropping the oldest), where ``mask`` holds.

        Args:
            row: ``(*batch_shape, n_features)``.
            target: ``batch_shape``.
            mask: optional boolean ``batch_shape``; False leaves that window as is.
        """
        if mask is None:
            self.features[..., :-1, :] = self.features[..., 1:, :]
            self.targets[..., :-1] = self.targets[..., 1:]
            self.features[..., -1, :] = row
            self.targets[..., -1] = target
            np.minimum(self.count + 1, self.k, out=self.count)
            return
        mask = np.asarray(mask, dtype=bool)
        shifted_f = np.empty_like(self.features)
        shifted_f[..., :-1, :] = self.features[..., 1:, :]
        shifted_f[..., -1, :] = row
        shifted_t = np.empty_like(self.targets)
        shifted_t[..., :-1] = self.targets[..., 1:]
        shifted_t[..., -1] = target
        np.copyto(self.features, shifted_f, where=mask[..., None, None])
        np.copyto(self.targets, shifted_t, where=mask[..., None])
        np.copyto(self.count, np.minimum(self.count + 1, self.k), where=mask)


class WindowedTikhonov:
    """Coefficients re-estimated by eq. (16) over a FIFO window, per batch element.

    Each batch element holds its own window and estimate. The estimate stays
    at the prior until the window holds ``min_rows`` rows (the paper uses the
    fixed model until the window is full, Sec. III-C step 1).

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
        self.window = FifoWindow(batch_shape, k, n)
        self.theta = self.prior.copy()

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
        self.window.push_inplace(row, target, mask)
        ready = self.ready
        all_ready = ready.all()
        if not all_ready and not ready.any():
            return
        theta = tikhonov_solve(
            self.window.features, self.window.targets, self.prior, self.row_weights, self.reg
        )
        if mask is not None:
            ready = ready & mask
            all_ready = ready.all()
        if all_ready:
            self.theta[...] = theta
        else:
            np.copyto(self.theta, theta, where=ready[..., None])
