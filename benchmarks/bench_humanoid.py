"""Humanoid throughput: bare ``mj_step`` of a Menagerie model against the full walking loop, per core.

One robot-tick is one humanoid advanced by one physics step (2 ms on the G1
and the T1). Side by side:

* **bare mj_step**: the physics alone, from the walking start (after the
  double-support start), controls held: a Python loop of ``mujoco.mj_step``
  on one ``MjData``, and ``mujoco.batch.Batch.step(nstep=...)`` on N
  simulations (a C loop, no Python per tick);
* **full loop**: :class:`footplace.sim.mujoco.MujocoBackend` with the
  :class:`~footplace.sim.mujoco.robots.HumanoidRobot` walking under the LIP
  placement law at 0.3 m/s: the whole-body controller (numpy, vectorised
  over N) every ``control_period``, the swing trajectory, the ALIP velocity
  signal through the sensor chain every tick, contact and fall detection.

Every batch runs on one thread (``nthread=1``; BLAS pinned to one thread)
and is timed by this process's CPU time (``time.process_time``, best of 3),
so the figures are per core and hold on a machine other jobs share. The
reference (100 %) is the faster bare-physics figure at the same N. Targets
(issue 13): N = 32 at ≥ 50 % of bare ``mj_step`` throughput; N = 1 at ≥ 5x
real time. A measurement, not a test: it prints numbers and never fails.

Usage::

    python benchmarks/bench_humanoid.py [--robot g1] [--quick] [--json] [--control-ticks K]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported: one core

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

_clock = time.process_time  # CPU time of this single-threaded process [s]
_REPEATS = 3

from footplace.models import end_velocity, lateral_target_velocity, relative_placement_for_velocity  # noqa: E402
from footplace.sensing import SensorChain  # noqa: E402
from footplace.sim.mujoco import GaitSpec, MujocoBackend  # noqa: E402
from footplace.sim.mujoco.robots.humanoid import HumanoidRobot  # noqa: E402
from footplace.sim.mujoco.robots.humanoid_spec import load_humanoid_spec  # noqa: E402

SPEED = 0.3  # target speed [m/s]


def _backend(spec, n, control_ticks):
    t_c = math.sqrt(spec.com_height / 9.81)
    half = spec.step_width / 2
    gait = GaitSpec(
        com_height=spec.com_height,
        step_time=spec.step_time,
        control_period=control_ticks * spec.timestep,
        reach=0.5,
    )
    return MujocoBackend(
        n,
        robot=HumanoidRobot(spec),
        gait=gait,
        initial_com_rel_stance=(0.0, -half),
        initial_velocity=(0.0, half / t_c * math.tanh(spec.step_time / (2 * t_c))),
        velocity_signal="alip",
        nthread=1,
    )


def _placement(backend, sensor, step):
    out = sensor.output
    v_end = end_velocity(out[:2].T - backend.stance_foot(), out[2:].T, backend.step_time, backend.t_c)
    side = 1.0 if step % 2 == 0 else -1.0
    width = backend.robot.spec.step_width
    lateral = lateral_target_velocity(0.0, width, -side, backend.step_time, backend.t_c)
    target = np.broadcast_to(np.array([SPEED, lateral]), v_end.shape)
    return relative_placement_for_velocity(v_end, target, backend.step_time, backend.t_c)


def full_loop(spec, n, steps, control_ticks):
    """Robot-ticks per CPU second of the walking backend (best of 3), and the robots still walking."""
    backend = _backend(spec, n, control_ticks)
    sensor = SensorChain([], backend.dt)
    best = math.inf
    for _ in range(_REPEATS):
        backend.reset(sensor)  # the start is not timed: it is the same for every run length
        start = _clock()
        for step in range(steps):
            backend.touchdown(_placement(backend, sensor, step), sensor)
        best = min(best, _clock() - start)
    walking = int((backend.status == 0).sum())
    return n * steps * backend.ticks_per_step / best, walking


def bare(spec, n, ticks):
    """Robot-ticks per CPU second of bare physics from the walking start (MjData loop, or Batch.step)."""
    import mujoco

    backend = _backend(spec, n, 1)
    backend.reset(SensorChain([], backend.dt))
    model = backend.model
    best = math.inf
    if n == 1:
        data = backend._batch.get_data(0)
        state = (data.qpos.copy(), data.qvel.copy(), data.ctrl.copy())
        for _ in range(_REPEATS):
            data.qpos[:], data.qvel[:], data.ctrl[:] = state
            start = _clock()
            for _ in range(ticks):
                mujoco.mj_step(model, data)
            best = min(best, _clock() - start)
    else:
        batch = backend._batch
        for _ in range(_REPEATS):
            start = _clock()
            batch.step(nstep=ticks)
            best = min(best, _clock() - start)
    return n * ticks / best


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robot", default="g1", help="a shipped robot spec (g1, t1, berkeley)")
    parser.add_argument("--quick", action="store_true", help="fewer steps (noisier figures)")
    parser.add_argument("--json", action="store_true", help="one JSON line per row")
    parser.add_argument("--control-ticks", type=int, default=1, help="physics steps per controller update")
    args = parser.parse_args(argv)
    spec = load_humanoid_spec(args.robot)
    steps = 6 if args.quick else 20
    real = 1.0 / spec.timestep  # ticks per second of real time
    rows = []
    for n in (1, 32):
        physics = bare(spec, n, 500 if args.quick else 2000)
        walk, walking = full_loop(spec, n, steps, args.control_ticks)
        rows.append(
            {
                "robot": spec.name,
                "n": n,
                "control_ticks": args.control_ticks,
                "bare_ticks_per_s": physics,
                "loop_ticks_per_s": walk,
                "loop_share_of_bare": walk / physics,
                "loop_real_time_factor_per_robot": walk / n / real,
                "loop_real_time_factor_batch": walk / real,
                "walking": walking,
            }
        )
    for row in rows:
        if args.json:
            print(json.dumps(row))
        else:
            print(
                f"{row['robot']} N={row['n']:>2} (controller every {row['control_ticks']} tick): "
                f"bare {row['bare_ticks_per_s']:9.0f} robot-ticks/s, loop {row['loop_ticks_per_s']:9.0f} "
                f"= {100 * row['loop_share_of_bare']:5.1f} % of bare, "
                f"{row['loop_real_time_factor_batch']:6.2f}x real time for the batch "
                f"({row['walking']}/{row['n']} walking)"
            )


if __name__ == "__main__":
    main()
