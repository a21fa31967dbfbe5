"""Plots: the paper's figures and one run's figure (layer 7, imports everything below)."""

from footplace.plots.figures import (
    ERROR_FLOOR,
    com_path,
    figure_coefficients,
    figure_run,
    figure_table_3d,
    figure_velocity_and_coefficients,
    step_errors,
    write_figure_3d,
    write_figures,
)
from footplace.plots.style import FORMATS, ControllerStyle, controller_label, controller_style

__all__ = [
    "ERROR_FLOOR",
    "FORMATS",
    "ControllerStyle",
    "com_path",
    "controller_label",
    "controller_style",
    "figure_coefficients",
    "figure_run",
    "figure_table_3d",
    "write_figure_3d",
    "figure_velocity_and_coefficients",
    "step_errors",
    "write_figures",
]
