"""Weighted Tikhonov-regularised least squares, eqs. (15)-(17) and (22).

    min_θ ‖X θ − y‖²_P + ‖θ − θ0‖²_Q                                  (15)
    θ = θ0 + (XᵀPX + Q)⁻¹ XᵀP (y − X θ0)                               (16)

with P = G_P · diag(w_1 .. w_k), w_i = i (the newest row, last, heaviest),
and Q a per-coefficient diagonal (the paper's Q1 = Q2 = diag(0.1, 0.1, 0.001)).

Batch-native: ``features`` has shape ``(..., k, n)``; every other argument
broadcasts against it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import non_negative_number, positive_int

__all__ = ["step_weights", "tikhonov_solve"]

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
    prior = np.asarray(prior, dtype=float)
    n = features.shape[-1]
    # residual of the prior, r = y − X θ0                        # (..., k)
    residual = targets - (features @ prior[..., None])[..., 0]
    col_scale = _max_abs_over_rows(features)  # s, (..., n)
    col_scale += col_scale == 0  # an all-zero column keeps scale 1
    res_scale = np.maximum.reduce(np.abs(residual), axis=-1, keepdims=True)  # s_r, (..., 1)
    res_scale += res_scale == 0
    xs = features / col_scale[..., None, :]  # X_s, (..., k, n), |xs| <= 1
    weighted_t = (xs * np.asarray(row_weights, dtype=float)[..., :, None]).mT  # X_sᵀ P, (..., n, k)
    normal = weighted_t @ xs  # X_sᵀ P X_s, (..., n, n), a new C-contiguous array
    diag = reg / col_scale**2  # Q in scaled coordinates      # (..., n)
    normal_diag = normal.reshape(*normal.shape[:-2], n * n)[..., :: n + 1]  # its diagonal, a view
    trace = np.add.reduce(normal_diag, axis=-1, keepdims=True)
    normal_diag += diag + _RIDGE * trace + _TINY
    rhs = weighted_t @ (residual / res_scale)[..., None]  # X_sᵀ P r_s, (..., n, 1)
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
    out = a[..., 0, :].copy()  # large batch: k − 1 elementwise maxima beat the reduction
    for i in range(1, a.shape[-2]):
        np.maximum(out, a[..., i, :], out=out)
    return out
