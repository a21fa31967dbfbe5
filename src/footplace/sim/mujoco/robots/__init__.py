"""The robots the MuJoCo backend walks: each a model plus its low-level controller.

* :class:`BipedRobot`: the code-generated biped (:class:`~footplace.sim.mujoco.BipedSpec`);
* :class:`HumanoidRobot`: any MJCF humanoid with 6-DOF legs from a robot spec
  (:class:`HumanoidSpec`), e.g. the MuJoCo Menagerie's Unitree G1 and Booster T1.

Importing this package imports no mujoco.
"""

from footplace.sim.mujoco.robots.base import SENSORS, SIDES, BatchViews, Robot
from footplace.sim.mujoco.robots.biped import BipedRobot

__all__ = ["SENSORS", "SIDES", "BatchViews", "BipedRobot", "Robot"]
