"""What a robot gives the MuJoCo backend: its compiled model and its low-level controller.

The backend (:class:`~footplace.sim.mujoco.MujocoBackend`) owns the gait:
step timing, the foothold and the swing foot's trajectory, touchdown,
support exchange, falls, pushes and the signals the sensor chain measures.
A :class:`Robot` owns the body: the model (with the sensors the backend
reads, :data:`SENSORS`), how it stands at the start, and the controller
that turns "hold the stance, put the swing foot here" into actuator
commands. The backend never names a robot; adding a robot means adding a
spec, adding a kind of robot means adding a file in this package.

Legs are indexed 0 left (y > 0), 1 right, everywhere.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["SENSORS", "BatchViews", "Robot", "SIDES"]

SIDES = ("left", "right")
"""Leg order everywhere: index 0 left (y > 0), 1 right."""

SENSORS = (
    "com",
    "com_vel",
    "angmom",
    "foot_pos_left",
    "foot_pos_right",
    "foot_vel_left",
    "foot_vel_right",
    "touch_left",
    "touch_right",
)
"""Sensors every robot's model carries for the backend, by these names:

* ``com``, ``com_vel``: the whole-body COM (``subtreecom`` of the root body)
  and its velocity (``subtreelinvel``) [m], [m/s];
* ``angmom``: the whole-body angular momentum about the COM
  (``subtreeangmom``), world frame [kg·m²/s];
* ``foot_pos_SIDE``, ``foot_vel_SIDE``: the foot's tracked point (the point
  the swing trajectory moves; its floor projection is the contact point, the
  LIP pivot) [m], [m/s];
* ``touch_SIDE``: the normal contact force under the foot [N].
"""


@dataclass(frozen=True)
class BatchViews:
    """The live ``(n, ...)`` arrays of a ``mujoco.batch.Batch`` the backend and its robot share.

    Attributes:
        batch: the persistent batch.
        qpos, qvel, ctrl, xfrc_applied, sensordata, time, actuator_force: bound fields.
    """

    batch: Any
    qpos: NDArray[np.float64]
    qvel: NDArray[np.float64]
    ctrl: NDArray[np.float64]
    xfrc_applied: NDArray[np.float64]
    sensordata: NDArray[np.float64]
    time: NDArray[np.float64]
    actuator_force: NDArray[np.float64]


class Robot(ABC):
    """One kind of robot: a compiled MuJoCo model and the low-level controller that walks it.

    Attributes:
        name: what the robot is called in keys and messages.
        axes: d, horizontal axes it walks on (1 planar, 2 3D).
        model: the compiled ``mujoco.MjModel`` (with :data:`SENSORS`).
        dt: physics step [s].
        gravity: g [m/s²].
        mass: total mass M [kg].
        foot_height: height of the tracked foot point above the floor when the
            foot stands flat [m] (a sphere foot's radius; 0 for a sole point).
        base_body: the body whose tilt makes a fall, that pushes act on and the
            camera follows.
        sensor: ``{name: slice}`` into ``sensordata``.
        starts_standing: the robot's start is a double-support stance that
            step 0 walks out of (a humanoid), not a state of the gait (the
            biped is put on the gait's orbit); the episode loop then keeps
            step 0's record from the policy.
    """

    name: str
    axes: int
    model: Any
    dt: float
    gravity: float
    mass: float
    foot_height: float
    base_body: int
    sensor: dict[str, slice]
    starts_standing: bool = False

    @property
    @abstractmethod
    def key(self) -> tuple:
        """What two batches must share to run this robot in one backend."""

    def check_gait(self, gait: Any) -> None:  # noqa: B027 -- optional: a robot without limits accepts every gait
        """Raise a :class:`~footplace.errors.ConfigError` if ``gait`` does not fit this robot."""

    @abstractmethod
    def attach(self, views: BatchViews, gait: Any) -> None:
        """Take the batch's arrays (bind or expand what the controller needs) and the gait; called once."""

    @abstractmethod
    def reset(
        self, initial_com_rel_stance: NDArray[np.float64], initial_velocity: NDArray[np.float64]
    ) -> None:
        """Stand every robot on its left foot at its initial state, ``(n, d)`` each [m], [m/s].

        Writes ``qpos``/``qvel`` (a robot may also run physics to get there);
        the backend then computes the forward stages and sets the time to 0.
        """

    @abstractmethod
    def set_roles(self, stance: NDArray[np.intp], which: NDArray[np.bool_]) -> None:
        """Give robots ``which`` their stance-leg and swing-leg gains for stance legs ``stance`` ``(n,)``."""

    def begin_step(self, stance: NDArray[np.intp]) -> None:  # noqa: B027 -- optional
        """A new step begins with stance legs ``stance`` ``(n,)`` (index what the step reuses)."""

    @abstractmethod
    def controls(
        self,
        stance: NDArray[np.intp],
        target: NDArray[np.float64],
        target_rate: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Actuator commands ``ctrl`` and their rates ``(n, nu)`` for the coming control period.

        Args:
            stance: stance leg per robot, ``(n,)``.
            target: the swing foot's tracked point, world ``(n, 3)`` [m].
            target_rate: its velocity ``(n, 3)`` [m/s].

        Between updates MuJoCo runs ``ctrl + rate · (t − t_0)``.
        """

    def after_chunk(self) -> None:  # noqa: B027 -- optional
        """The physics of one control period has run (read what the next update needs)."""

    @abstractmethod
    def upright(self, fall_tilt: float) -> NDArray[np.bool_]:
        """``(n,)``: the base is tilted by at most ``fall_tilt`` [rad] from upright."""
