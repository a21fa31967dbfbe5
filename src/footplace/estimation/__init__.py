"""Estimation: regularised least squares over FIFO windows (layer 2)."""

from footplace.estimation.tikhonov import step_weights, tikhonov_solve
from footplace.estimation.window import FifoWindow, WindowedTikhonov

__all__ = ["FifoWindow", "WindowedTikhonov", "step_weights", "tikhonov_solve"]
