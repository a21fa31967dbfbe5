"""Estimation: regularised least squares over FIFO windows (layer 2)."""

from footplace.estimation.tikhonov import (
    Scratch,
    column_scales,
    scale_from_max,
    solve_scaled,
    step_weights,
    tikhonov_solve,
)
from footplace.estimation.window import FifoWindow, ScaledFifoWindow, WindowedTikhonov

__all__ = [
    "FifoWindow",
    "ScaledFifoWindow",
    "Scratch",
    "WindowedTikhonov",
    "column_scales",
    "scale_from_max",
    "solve_scaled",
    "step_weights",
    "tikhonov_solve",
]
