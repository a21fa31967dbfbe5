"""Model maps: pure functions of the LIP model (layer 1, imports nothing above)."""

from footplace.models.lip import (
    GRAVITY,
    end_velocity,
    gait_rms,
    lateral_gait_rms,
    lateral_sway_velocity,
    lateral_target_velocity,
    nominal_alpha,
    nominal_beta,
    periodic_gait,
    placement_error,
    placement_for_velocity,
    predicted_velocity_error,
    propagate,
    relative_placement_for_velocity,
    time_constant,
    transition_matrix,
)
from footplace.models.lowpass import lowpass_gain

__all__ = [
    "GRAVITY",
    "end_velocity",
    "nominal_alpha",
    "nominal_beta",
    "periodic_gait",
    "gait_rms",
    "lateral_gait_rms",
    "lateral_target_velocity",
    "lateral_sway_velocity",
    "lowpass_gain",
    "placement_error",
    "placement_for_velocity",
    "predicted_velocity_error",
    "propagate",
    "relative_placement_for_velocity",
    "time_constant",
    "transition_matrix",
]
