"""A robot's own loop (issue 15): the same touchdown bookkeeping as the episode loop, the robot owning time.

``examples/robot_loop.py`` drives a MuJoCo biped through :class:`RobotLoop`,
reading only what the robot's sensors give; fed the same samples it must
give the placements :func:`run_episode` gives. Contracts: bad inputs are
typed errors; the standing start keeps step 0 from the policy, as the
episode loop does.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from footplace.control import LipPolicy, OnlineEstimationPolicy, RobotKnowledge
from footplace.errors import ConfigError
from footplace.sensing import SensorChain
from footplace.sim import LipWalker, RobotLoop, run_episode

ROOT = Path(__file__).resolve().parents[1]


def _example():
    spec = importlib.util.spec_from_file_location("robot_loop_example", ROOT / "examples" / "robot_loop.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_example_reproduces_the_episode_loop_on_a_mujoco_biped():
    pytest.importorskip("mujoco")
    example = _example()
    steps = 12
    placements, _ = example.walk(steps)
    gait = example.GaitSpec()
    robot = example.make_robot(gait)
    chain = SensorChain.from_parameters(
        1, robot.dt, seeds=[0], axes=2, lowpass_time_constant=example.FILTER
    )  # the loop's estimator: the robot's filter, no simulated noise
    log = run_episode(robot, example.make_policy(gait), chain, steps, example.targets(steps, gait)[:-1])
    np.testing.assert_array_equal(placements, log.placement)  # the same code, the same samples: bit for bit
    assert not log.fallen.any()


def test_the_loop_reproduces_the_episode_loop_on_the_lip_walker_with_replanning():
    """Sample by sample: the LIP walker's true signal fed to the loop, re-planned every 50 ms."""
    n, steps, dt = 3, 15, 0.001
    heights = np.array([1.2, 1.1, 1.3])
    knowledge = RobotKnowledge(com_height=1.2, step_time=0.5)
    targets = np.full((steps + 1, n, 1), 0.5)

    def chain():
        return SensorChain.from_parameters(n, dt, seeds=range(n), lowpass_time_constant=0.0062)

    walker = LipWalker(heights, 0.5, dt, n=n, initial_velocity=0.2)
    reference = run_episode(walker, OnlineEstimationPolicy(knowledge, n=n), chain(), steps, targets,
                            replan_period=0.05, replan_lead=0.05)  # fmt: skip

    walker = LipWalker(heights, 0.5, dt, n=n, initial_velocity=0.2)
    loop = RobotLoop(OnlineEstimationPolicy(knowledge, n=n), chain())

    class Sensors:  # the walker's ticks reach the loop as samples
        dt = walker.dt

        def reset(self, signal):
            self.first = np.array(signal)

        def tick(self, signal):
            loop.sample(signal[:1].T, signal[1:].T)
            return loop.estimator.output

        @property
        def output(self):
            return loop.estimator.output

    sensors = Sensors()
    walker.reset(sensors)
    placement = loop.start(sensors.first[:1].T, sensors.first[1:].T, walker.stance_foot(), None, 0.5, 0.5)
    ours = []
    for _ in range(steps):
        ours.append(placement.copy())  # the log holds the touchdown's plan; the re-plans steer the foot
        elapsed = 0
        for chunk in [50] * 9:  # re-plans at 50, 100, ... 450 ms; none in the last 50 ms
            walker.advance(chunk, placement, sensors)
            elapsed += chunk
            placement = loop.replan(elapsed * dt)
        walker.touchdown(placement, sensors)
        placement = loop.touchdown(walker.stance_foot(), None, 0.5)
    np.testing.assert_array_equal(np.array(ours).reshape(reference.placement.shape), reference.placement)



def test_bad_inputs_are_typed_errors():
    with pytest.raises(ConfigError) as err:
        RobotLoop("lip", SensorChain([], 0.001))
    assert err.value.field == "policy"
    with pytest.raises(ConfigError) as err:
        RobotLoop(LipPolicy(), object())
    assert err.value.field == "estimator"
    loop = RobotLoop.for_robot(LipPolicy(), dt=0.001)
    loop.start(0.0, 0.2, 0.0)
    with pytest.raises(ConfigError) as err:
        loop.sample(np.nan, 0.0)
    assert err.value.field == "sample"
