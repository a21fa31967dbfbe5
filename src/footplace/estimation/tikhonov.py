"""Weighted Tikhonov-regularised least squares, eqs. (15)-(17) and (22).

    min_θ ‖X θ − y‖²_P + ‖θ − θ0‖²_Q                                  (15)
    θ = θ0 + (XᵀPX + Q)⁻¹ XᵀP (y − X θ0)                               (16)

with P = G_P · diag(w_1 .. w_k), w_i = i (the newest row, last, heaviest),
and Q a per-coefficient diagonal (the paper's Q1 = Q2 = diag(0.1, 0.1, 0.001)).

Batch-native: ``features`` has shape ``(..., k, n)``; every other argument
broadcasts against it.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import non_negative_number, positive_int

__all__ = ["Scratch", "column_scales", "scale_from_max", "solve_scaled", "step_weights", "tikhonov_solve"]

_RIDGE = 1e-13  # relative ridge keeping a singular (Q = 0, rank-deficient) system solvable


def step_weights(k: int, gain: float = 0.1) -> NDArray[np.float64]:
    """Row weights diag(P) = G_P · [1, 2, ..., k], eq. (17); newest row last [–]."""
    k = positive_int("k", k)
    gain = non_negative_number("gain", gain)
    return gain * np.arange(1, k + 1, dtype=float)


def tikhonov_solve(
    features: ArrayLike, targets: ArrayLike, prior: ArrayLike, row_weights: ArrayLike, reg: ArrayLike
) -> NDArray[np.float64]:
    """Closed-form solution (16) of the regularised problem (15).

    The columns of X (and the residual) are equilibrated before the normal
    equations are formed, and a ridge of 1e-13 of the data term's trace is added, so
    windows with identical rows, all-zero columns, or magnitudes from 1e-150
    to 1e150 still give finite coefficients. Where the exact minimiser is
    itself not representable the result is the prior (a finite value).

    With S = diag(s) the column scales of X (max |X_ij| over rows i, 1 for
    an all-zero column) and s_r that of r = y − X θ0, the solve is done on
    X_s = X S⁻¹ and r_s = r / s_r:

        (X_sᵀ P X_s + Q S⁻² + ε I) δ_s = X_sᵀ P r_s,   θ = θ0 + s_r S⁻¹ δ_s,

    ε = 1e-13 · tr(X_sᵀ P X_s) (the data term only, so a large scaled Q of a
    tiny column cannot bias the other coefficients), which is eq. (16) when
    ε = 0. All the batch's systems go to one stacked ``np.linalg.solve``.

    Args:
        features: X, shape ``(..., k, n)``.
        targets: y, shape ``(..., k)``.
        prior: θ0, shape ``(..., n)``.
        row_weights: diag(P), shape ``(..., k)``, ≥ 0.
        reg: diag(Q), shape ``(..., n)``, ≥ 0.

    Returns:
        θ, shape ``(..., n)``.
    """
    features = np.asarray(features, dtype=float)
    col_scale = column_scales(features)  # s, (..., n)
    scaled = features / col_scale[..., None, :]  # X_s, (..., k, n), |X_s| <= 1
    weights = np.asarray(row_weights, dtype=float)[..., :, None]  # diag(P) as a column
    return solve_scaled(features, targets, prior, weights, reg, scaled, col_scale)


def column_scales(features: NDArray[np.float64]) -> NDArray[np.float64]:
    """s: max_i |X_ij| over the rows of ``features`` ``(..., k, n)`` (1 for an all-zero column), ``(..., n)``.

    Exact: a maximum does not round.
    """
    return scale_from_max(_max_abs_over_rows(features))


def scale_from_max(column_max: NDArray[np.float64]) -> NDArray[np.float64]:
    """s from max_i |X_ij|: the maximum, 1 where it is 0 (an all-zero column keeps scale 1)."""
    return column_max + (column_max == 0)


@dataclass
class Scratch:
    """Where :func:`solve_scaled` writes its large intermediate arrays (None: allocate each).

    A solve repeated on arrays of one shape at every step (a
    :class:`~footplace.estimation.WindowedTikhonov`) reuses them and so
    touches no fresh memory; the arithmetic is the same. Never read: every
    solve overwrites what it uses.
    """

    fitted: NDArray[np.float64] | None = None  # X θ0, (..., k, 1)
    residual: NDArray[np.float64] | None = None  # r = y − X θ0, (..., k)
    abs_residual: NDArray[np.float64] | None = None  # |r|, (..., k)
    weighted: NDArray[np.float64] | None = None  # P X_s, the transpose of X_sᵀ P, (..., k, n)
    scaled_residual: NDArray[np.float64] | None = None  # r_s, (..., k)
    normal: NDArray[np.float64] | None = None  # X_sᵀ P X_s + Q S⁻² + ε I, (..., n, n)
    rhs: NDArray[np.float64] | None = None  # X_sᵀ P r_s, (..., n, 1)

    @classmethod
    def for_shape(cls, batch_shape: tuple[int, ...], k: int, n: int) -> Scratch:
        """Every array allocated, for ``batch_shape`` windows of ``k`` rows and ``n`` coefficients."""
        rows, cols = (*batch_shape, k), (*batch_shape, n)
        return cls(
            fitted=np.empty((*rows, 1)),
            residual=np.empty(rows),
            abs_residual=np.empty(rows),
            weighted=np.empty((*rows, n)),
            scaled_residual=np.empty(rows),
            normal=np.empty((*cols, n)),
            rhs=np.empty((*cols, 1)),
        )

    def head(self, size: int) -> Scratch:
        """The first ``size`` entries of the leading batch axis of every array (views)."""
        return Scratch(**{f.name: getattr(self, f.name)[:size] for f in fields(self)})


_ALLOCATE = Scratch()


def solve_scaled(
    features: NDArray[np.float64],
    targets: ArrayLike,
    prior: ArrayLike,
    weights: NDArray[np.float64],
    reg: ArrayLike,
    scaled: NDArray[np.float64],
    col_scale: NDArray[np.float64],
    scratch: Scratch = _ALLOCATE,
) -> NDArray[np.float64]:
    """:func:`tikhonov_solve` given the column scales s and X_s = X S⁻¹ of ``features``.

    Args:
        features: X, ``(..., k, n)`` floats.
        targets, prior, reg: as for :func:`tikhonov_solve`.
        weights: diag(P) as a column ``(..., k, 1)``, or repeated over the
            columns ``(..., k, n)`` (contiguous: the product is then one loop).
        scaled: X_s, ``(..., k, n)``.
        col_scale: s, ``(..., n)`` (:func:`column_scales`).
        scratch: where the large intermediate arrays go (default: allocated).
    """
    s = scratch
    prior = np.asarray(prior, dtype=float)
    n = features.shape[-1]
    # residual of the prior, r = y − X θ0                        # (..., k)
    fitted = np.matmul(features, prior[..., None], out=s.fitted)
    residual = np.subtract(targets, fitted[..., 0], out=s.residual)
    res_scale = np.maximum.reduce(np.abs(residual, out=s.abs_residual), axis=-1, keepdims=True)  # s_r
    res_scale += res_scale == 0
    weighted_t = np.multiply(scaled, weights, out=s.weighted).mT  # X_sᵀ P, (..., n, k)
    normal = np.matmul(weighted_t, scaled, out=s.normal)  # X_sᵀ P X_s, (..., n, n), C-contiguous
    diag = reg / col_scale**2  # Q in scaled coordinates      # (..., n)
    normal_diag = normal.reshape(*normal.shape[:-2], n * n)[..., :: n + 1]  # its diagonal, a view
    trace = np.add.reduce(normal_diag, axis=-1, keepdims=True)
    normal_diag += diag + _RIDGE * trace + _TINY
    scaled_residual = np.divide(residual, res_scale, out=s.scaled_residual)  # r_s
    rhs = np.matmul(weighted_t, scaled_residual[..., None], out=s.rhs)  # X_sᵀ P r_s, (..., n, 1)
    delta = np.linalg.solve(normal, rhs)[..., 0] * (res_scale / col_scale)
    theta = prior + delta
    if not np.isfinite(theta).all():
        bad = ~np.isfinite(theta)
        theta = np.where(bad.any(axis=-1, keepdims=True), np.broadcast_to(prior, theta.shape), theta)
    return theta


_TINY = np.finfo(float).tiny


def _max_abs_over_rows(a):
    """max_i |a_ij| over the rows (axis −2) of ``a`` ``(..., k, m)``: ``(..., m)``."""
    a = np.abs(a)
    if a.size <= 4096:  # small batch: one reduction is the fewest calls
        return np.maximum.reduce(a, axis=-2)
    rows = a.shape[-2]  # large batch: halving elementwise maxima, in place, beat the reduction
    while rows > 1:
        half = rows // 2
        np.maximum(a[..., :half, :], a[..., rows - half : rows, :], out=a[..., :half, :])
        rows -= half
    return a[..., 0, :].copy()
