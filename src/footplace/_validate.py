"""Small validators shared by every constructor (raise :class:`ConfigError`)."""

from __future__ import annotations

import math

import numpy as np

from footplace.errors import ConfigError

__all__ = ["coefficient_weights", "finite", "non_negative", "positive", "positive_int", "whole_ratio"]


def _describe(value: object) -> object:
    arr = np.asarray(value)
    return arr.item() if arr.ndim == 0 else arr.tolist()


def finite(field: str, value: object) -> np.ndarray:
    """Return ``value`` as a float array; raise if any element is not finite."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(field, value, "must be a number") from None
    if not np.all(np.isfinite(arr)):
        raise ConfigError(field, _describe(value), "must be finite")
    return arr


def positive(field: str, value: object) -> np.ndarray:
    """Return ``value`` as a float array; raise unless every element is > 0."""
    arr = finite(field, value)
    if not np.all(arr > 0):
        raise ConfigError(field, _describe(value), "must be > 0")
    return arr


def non_negative(field: str, value: object) -> np.ndarray:
    """Return ``value`` as a float array; raise unless every element is >= 0."""
    arr = finite(field, value)
    if not np.all(arr >= 0):
        raise ConfigError(field, _describe(value), "must be >= 0")
    return arr


def coefficient_weights(field: str, value: object, size: int = 3) -> np.ndarray:
    """A diagonal weight (e.g. Q of eq. (15)): ``size`` finite entries, each >= 0."""
    arr = non_negative(field, value)
    if arr.shape != (size,):
        raise ConfigError(field, _describe(value), f"needs {size} entries, one per coefficient")
    return arr


def whole_ratio(numerator: float, denominator: float) -> int | None:
    """``numerator / denominator`` if it is a whole number >= 1 (to 1e-9 relative), else None.

    E.g. ticks per step (``step_time / dt``) or ticks per sensor sample.
    """
    ratio = numerator / denominator
    count = round(ratio)
    if count < 1 or abs(ratio - count) > 1e-9 * ratio:
        return None
    return int(count)


def positive_int(field: str, value: object) -> int:
    """Return ``value`` as an int; raise unless it is an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            value = int(value)
        else:
            raise ConfigError(field, value, "must be an integer >= 1")
    if value < 1:
        raise ConfigError(field, value, "must be an integer >= 1")
    return int(value)
