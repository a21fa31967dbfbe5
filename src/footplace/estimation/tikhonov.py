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

from footplace._validate import non_negative, positive_int

__all__ = ["step_weights", "tikhonov_solve"]

_RIDGE = 1e-13  # relative ridge keeping a singular (Q = 0, rank-deficient) system solvable


def step_weights(k, gain=0.1):
    """Row weights diag(P) = G_P · [1, 2, ..., k], eq. (17); newest row last [–]."""
    k = positive_int("k", k)
    gain = float(non_negative("gain", gain))
    return gain * np.arange(1, k + 1, dtype=float)


def tikhonov_solve(features, targets, prior, row_weights, reg):
    """Closed-form solution (16) of the regularised problem (15).

    The columns of X (and the residual) are equilibrated before the normal
    equations are formed, and a ridge of 1e-13 of their trace is added, so
    windows with identical rows, all-zero columns, or magnitudes from 1e-150
    to 1e150 still give finite coefficients. Where the exact minimiser is
    itself not representable the result is the prior (a finite value).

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
    # residual of the prior, r = y − X θ0                        # (..., k)
    residual = targets - (features @ prior[..., None])[..., 0]
    col_scale = np.max(np.abs(features), axis=-2)  # (..., n)
    col_scale = np.where(col_scale > 0, col_scale, 1.0)
    res_scale = np.max(np.abs(residual), axis=-1, keepdims=True)  # (..., 1)
    res_scale = np.where(res_scale > 0, res_scale, 1.0)
    xs = features / col_scale[..., None, :]  # (..., k, n), |xs| <= 1
    weighted = xs * np.asarray(row_weights, dtype=float)[..., :, None]
    normal = np.swapaxes(weighted, -1, -2) @ xs  # XᵀPX, (..., n, n)
    diag = reg / col_scale**2  # Q in scaled coordinates      # (..., n)
    trace = np.trace(normal, axis1=-2, axis2=-1)[..., None] + np.sum(diag, axis=-1, keepdims=True)
    idx = np.arange(normal.shape[-1])
    normal[..., idx, idx] += diag + _RIDGE * trace + np.finfo(float).tiny
    rhs = (np.swapaxes(weighted, -1, -2) @ (residual / res_scale)[..., None])  # (..., n, 1)
    delta = np.linalg.solve(normal, rhs)[..., 0] * (res_scale / col_scale)
    theta = prior + delta
    bad = ~np.isfinite(theta)
    if bad.any():
        theta = np.where(bad.any(axis=-1, keepdims=True), np.broadcast_to(prior, theta.shape), theta)
    return theta

