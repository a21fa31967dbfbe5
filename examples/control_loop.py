"""The online-estimation policy in a robot's touchdown loop (README example).

The "robot" is an exact LIP stepped once per step, read through a biased,
noisy sensor, so the loop looks as it would on hardware: at every touchdown,
report the step just finished, then ask for the next foothold.
"""

import numpy as np

from footplace.control import OnlineEstimationPolicy, StepRecord
from footplace.models import propagate, time_constant

T, Z, TARGET = 0.5, 1.2, 0.5  # step time [s], COM height [m], target velocity [m/s]
policy = OnlineEstimationPolicy(com_height=Z, step_time=T)
rng = np.random.default_rng(0)
x0, v0, p = np.array([0.0]), np.array([0.2]), np.array([0.0])  # COM rel. stance, velocity, placement
last = None
for _step in range(30):
    x_meas, v_meas = x0 + 0.01, v0 + rng.normal(0.0, 1e-4, 1)  # what the robot's sensors say
    if last is not None:  # 1. the completed step, as measured
        policy.observe(StepRecord(last[0], last[1], velocity_final=v_meas, placement=last[2]))
    last = (x_meas, v_meas, p)
    p = policy.plan(x_meas, v_meas, TARGET)  # 2. next foothold, relative to the COM [m]
    _, v0 = propagate(x0, v0, T, time_constant(Z))  # the robot walks the step...
    x0 = -p  # ...and puts its foot down p ahead of its COM
print(f"end-of-step velocity {v0[0]:.4f} m/s (target {TARGET}), alpha {policy.alpha[0, 0].round(3)}")
