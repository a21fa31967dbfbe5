"""Sensing: the chain from the true state to what a policy sees (layer 4)."""

from footplace.sensing.chain import (
    POSITION,
    VELOCITY,
    SensorChain,
    noise_std_for_snr,
    position_rows,
    velocity_rows,
)
from footplace.sensing.stages import Bias, LowPass, Stage, TransportDelay, WhiteNoise

__all__ = [
    "POSITION",
    "VELOCITY",
    "Bias",
    "LowPass",
    "SensorChain",
    "Stage",
    "TransportDelay",
    "WhiteNoise",
    "noise_std_for_snr",
    "position_rows",
    "velocity_rows",
]
