"""Simulation: the backend protocol, the LIP backend and the episode loop (layer 5).

A backend owns physics only (:class:`Backend`); :func:`run_episode` owns the
touchdown protocol for every backend. The MuJoCo biped lives in
``footplace.sim.mujoco`` (optional extra ``footplace[mujoco]``).
"""

from footplace.sim.backend import Backend, BackendSetup, Status, TrueState
from footplace.sim.episode import StepLog, TickTrace, run_episode
from footplace.sim.lip import LipWalker
from footplace.sim.robot_loop import RobotLoop
from footplace.sim.touchdown import Plan, StepBookkeeping
from footplace.sim.walker import SagittalWalker

__all__ = [
    "Backend",
    "BackendSetup",
    "LipWalker",
    "Plan",
    "RobotLoop",
    "SagittalWalker",
    "Status",
    "StepBookkeeping",
    "StepLog",
    "TickTrace",
    "TrueState",
    "run_episode",
]
