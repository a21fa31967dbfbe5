"""The MuJoCo biped backend (optional extra ``footplace[mujoco]``; mujoco is imported lazily).

Importing this package never imports mujoco; building a model or a backend
does, and raises :class:`~footplace.errors.ConfigError` (``walker.backend``)
if it is missing.
"""

from footplace.sim.mujoco.backend import PLACEMENT_RECORDS, MujocoBackend, Push, TouchdownReport
from footplace.sim.mujoco.model import BipedModel, biped_mjcf, compile_biped
from footplace.sim.mujoco.spec import BipedSpec, GaitSpec, PushSpec

__all__ = [
    "PLACEMENT_RECORDS",
    "BipedModel",
    "BipedSpec",
    "GaitSpec",
    "MujocoBackend",
    "Push",
    "PushSpec",
    "TouchdownReport",
    "biped_mjcf",
    "compile_biped",
]
