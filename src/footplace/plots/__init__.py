"""Plots: the paper's figures (layer 7, imports everything below)."""

from footplace.plots.figures import (
    figure_coefficients,
    figure_run,
    figure_velocity_and_coefficients,
    write_figures,
)

__all__ = ["figure_coefficients", "figure_run", "figure_velocity_and_coefficients", "write_figures"]
