"""The MuJoCo backend and its robots (optional extra ``footplace[mujoco]``; mujoco is imported lazily).

One backend (:class:`MujocoBackend`) walks a batch of any
:class:`~footplace.sim.mujoco.robots.Robot`: the code-generated biped, or a
humanoid from a robot spec (``footplace[humanoid]`` ships the Menagerie
models). Importing this package never imports mujoco; building a model or a
backend does, and raises :class:`~footplace.errors.ConfigError`
(``walker.backend``) if it is missing.
"""

from footplace.sim.mujoco.backend import (
    PLACEMENT_RECORDS,
    VELOCITY_SIGNALS,
    MujocoBackend,
    Push,
    TouchdownReport,
)
from footplace.sim.mujoco.robots.biped_model import BipedModel, biped_mjcf, compile_biped
from footplace.sim.mujoco.spec import ANKLE_MODES, HEIGHT_SIGNALS, BipedSpec, GaitSpec, PushSpec

__all__ = [
    "ANKLE_MODES",
    "HEIGHT_SIGNALS",
    "PLACEMENT_RECORDS",
    "VELOCITY_SIGNALS",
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
