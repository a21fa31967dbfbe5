"""footplace in a robot's own loop: a MuJoCo biped driven as if it were the robot.

Nothing here calls footplace's episode loop. The "robot" (the MuJoCo biped
with its low-level walking controller) owns time: every physics step its
COM reading goes to :class:`footplace.sim.RobotLoop` (``loop.sample``), and
at every touchdown the robot tells the loop where its stance foot is and
gets the next foothold back (``loop.touchdown``). What the loop reads is what
a robot's sensors give: the COM position and velocity estimate, the stance
foot from leg kinematics, the stance side; never the simulator's truth.

The loop's estimator is the robot's own first-order filter (τ = 6.2 ms). Fed
the same samples, the loop gives the placements footplace's own episode loop
gives (``tests/test_robot_loop.py``).

Run: ``python examples/robot_loop.py`` (needs ``footplace[mujoco]``).
"""

from __future__ import annotations

import numpy as np

from footplace.control import OnlineRobustPolicy, RobotKnowledge
from footplace.models import lateral_target_velocity, time_constant
from footplace.sim import RobotLoop
from footplace.sim.mujoco import GaitSpec, MujocoBackend

SPEED = 0.3  # [m/s]
WIDTH = 0.2  # step width [m]
FILTER = 0.0062  # the robot's COM filter time constant [s]


def targets(steps: int, gait: GaitSpec, side0: int = 1) -> np.ndarray:
    """ẋ_d for the end of each step k = 0 .. steps + 1, ``(steps + 2, 1, 2)``: forward, and the sway."""
    t_c = float(time_constant(gait.com_height))
    sides = side0 * (-1.0) ** np.arange(steps + 2)  # the stance side of step k
    out = np.zeros((steps + 2, 1, 2))
    out[..., 0] = SPEED
    out[..., 1] = lateral_target_velocity(
        np.zeros((steps + 2, 1)), WIDTH, sides[:, None], gait.step_time, t_c
    )
    return out


def make_robot(gait: GaitSpec) -> MujocoBackend:
    """The MuJoCo biped (3D) standing at the start of its walk."""
    t_c = float(time_constant(gait.com_height))
    sway = (WIDTH / 2) * (np.cosh(gait.step_time / t_c) - 1) / (t_c * np.sinh(gait.step_time / t_c))
    return MujocoBackend(
        1, variant="3d", gait=gait, initial_com_rel_stance=(0.0, -WIDTH / 2), initial_velocity=(SPEED, sway)
    )


def make_policy(gait: GaitSpec) -> OnlineRobustPolicy:
    return OnlineRobustPolicy(RobotKnowledge(com_height=gait.com_height, step_time=gait.step_time), axes=2)


class RobotSensors:
    """The robot's sensor driver: every sample the simulator produces goes to the loop, nothing else.

    (The MuJoCo backend ticks what it is given once per physics step; on a
    robot this is the sensor interrupt.)
    """

    def __init__(self, loop: RobotLoop) -> None:
        self.loop, self.dt, self.first = loop, loop.estimator.dt, None

    def reset(self, signal) -> None:  # the robot is standing: the loop is started by the robot's code
        self.first = np.array(signal)

    def tick(self, signal):
        d = self.loop.axes
        self.loop.sample(signal[:d].T, signal[d:].T)
        return self.output

    @property
    def output(self):
        return self.loop.estimator.output


def walk(steps: int = 20, gait: GaitSpec | None = None):
    """Walk ``steps`` steps; returns the placements ``(steps, 1, 2)`` [m] and the end velocities [m/s]."""
    gait = GaitSpec() if gait is None else gait
    robot = make_robot(gait)
    loop = RobotLoop.for_robot(make_policy(gait), dt=robot.dt, lowpass_time_constant=FILTER)
    sensors = RobotSensors(loop)
    goal = targets(steps, gait)
    robot.reset(sensors)  # the robot stands; its first reading
    d = loop.axes
    placement = loop.start(
        sensors.first[:d].T, sensors.first[d:].T, robot.stance_foot(), robot.stance_side, goal[1], goal[0]
    )
    placements, velocities = [], []
    for step in range(steps):
        placements.append(placement.copy())
        robot.touchdown(placement, sensors)  # the robot walks the step: ticks reach the loop as samples
        velocities.append(loop.measured()[1].copy())
        placement = loop.touchdown(
            robot.stance_foot(),
            robot.stance_side,
            goal[step + 2],
            walking=robot.status == 0,
            placement_recorded=robot.placement_recorded,  # the foothold it was sent to, as it measured it
        )
    return np.array(placements), np.array(velocities)


if __name__ == "__main__":
    p, v = walk(30)
    print("placement of the last step [m]:", p[-1, 0].round(4))
    print("mean forward velocity over the last 10 steps [m/s]:", float(v[-10:, 0, 0].mean().round(4)))
