"""MuJoCo biped throughput: bare ``mj_step`` against the full walking loop, per core.

One walker-tick is one biped advanced by one 1 ms physics step. Side by side:

* **bare mj_step**: the physics alone, from the walking start state, with the
  controls held: a Python loop of ``mujoco.mj_step`` on one ``MjData``, and
  ``mujoco.batch.Batch.step(nstep=...)`` on N simulations (a C loop, no
  Python per tick);
* **full loop**: :class:`footplace.sim.mujoco.MujocoBackend` walking under the
  LIP placement law, with everything a run needs: the low-level controller
  (numpy, vectorised over N), the sensor chain ticked every tick, contact
  detection, fall checks. Two designs of the controller's loop:
  ``control_period = 1 ms`` (the controller between ``mj_step1`` and
  ``mj_step2`` every tick, ``Batch.step(stage=mjSTAGE_VEL)``) and
  ``control_period = 5 ms`` (the default: one controller update, then
  ``Batch.rollout`` steps the servos' extrapolated targets through 5 ticks
  in C; MuJoCo's servos hold the 1 kHz loop).

Every batch runs on one thread (``nthread=1``; BLAS pinned to one thread) and
is timed by this process's CPU time (``time.process_time``, best of 3 runs),
so the figures are per core and hold on a machine other jobs share. The
reference (100 %) is the faster of the two bare-physics figures. Targets of
issue 7: batched (N ≥ 32) full loop ≥ 50 % of bare ``mj_step``; N = 1 at
≥ 20x real time. This is a measurement, not a
test: it prints numbers and never fails on timing.

With ``--controllers SEEDS`` it measures controllers instead of speed: on
the shipped ``mujoco/`` scenarios (3D nominal walks at 0.3 and 0.5 m/s, the
same with the model COM height +10 %, and the pushes), the per-axis
end-of-step velocity error (mean |ẋ_f − ẋ_d| over the last 10 steps; median
and max over the seeds), the fall rate, and after a push the recovery steps:
steps after the pushed one until |ẋ_f − ẋ_d| stays within 0.02 m/s
(:func:`recovery_steps`). One JSON line per scenario × controller.

Usage::

    python benchmarks/bench_mujoco.py [--quick] [--json]
    python benchmarks/bench_mujoco.py --controllers 20 [--scenarios NAME,...] [--set KEY=VALUE ...]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported: one core

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

_clock = time.process_time  # CPU time of this single-threaded process [s]
_REPEATS = 3

from footplace.models import end_velocity, relative_placement_for_velocity  # noqa: E402
from footplace.sensing import SensorChain  # noqa: E402
from footplace.sim.mujoco import GaitSpec, MujocoBackend  # noqa: E402

SPEED = 0.5  # target and initial speed [m/s]


def _backend(n, variant, control_period):
    gait = GaitSpec(control_period=control_period)
    if variant == "3d":
        return MujocoBackend(
            n,
            variant="3d",
            gait=gait,
            initial_com_rel_stance=(0.0, -0.1),
            initial_velocity=(SPEED, 0.174),
            nthread=1,
        )
    return MujocoBackend(n, variant="planar", gait=gait, initial_velocity=SPEED, nthread=1)


def _placement(backend, sensor):
    d = backend.axes
    out = sensor.output
    v_end = end_velocity(out[:d].T - backend.stance_foot(), out[d:].T, backend.step_time, backend.t_c)
    target = np.zeros((backend.n, d))
    target[:, 0] = SPEED
    if d == 2:
        target[:, 1] = backend.stance_side * 0.174
    return relative_placement_for_velocity(v_end, target, backend.step_time, backend.t_c)


def full_loop(n, variant, control_period, steps):
    """Walker-ticks per second of the walking backend (best of 3 runs)."""
    backend = _backend(n, variant, control_period)
    sensor = SensorChain([], backend.dt)
    best = 0.0
    for _ in range(_REPEATS):
        backend.reset(sensor)
        start = _clock()
        for _ in range(steps):
            backend.touchdown(_placement(backend, sensor), sensor)
        elapsed = _clock() - start
        best = max(best, n * steps * backend.ticks_per_step / elapsed)
    if not (backend.status == 0).all():
        raise SystemExit(f"benchmark walk fell ({variant}, n={n}): numbers would be meaningless")
    return best


def bare_step(n, variant, ticks):
    """Walker-ticks per second of bare physics from the walking start state, controls held.

    Returns ``(python_mj_step, batch_step)``; the first is for one MjData.
    """
    import mujoco

    backend = _backend(n, variant, 0.005)
    sensor = SensorChain([], backend.dt)
    backend.reset(sensor)
    backend.advance(1, _placement(backend, sensor), sensor)  # controls of the walking start
    model = backend.layout.model
    data = backend._batch.get_data(0)
    qpos, qvel, ctrl = data.qpos.copy(), data.qvel.copy(), data.ctrl.copy()
    best_py = 0.0
    for _ in range(_REPEATS):
        data.qpos[:], data.qvel[:], data.ctrl[:] = qpos, qvel, ctrl
        mujoco.mj_forward(model, data)
        start = _clock()
        for _ in range(ticks):
            mujoco.mj_step(model, data)
        best_py = max(best_py, ticks / (_clock() - start))
    batch = mujoco.batch.Batch(model, nsim=n, nthread=1, persistent=True)
    best_batch = 0.0
    for _ in range(_REPEATS):
        batch.qpos[:], batch.qvel[:], batch.ctrl[:] = qpos, qvel, ctrl
        batch.forward()
        start = _clock()
        batch.step(nstep=ticks)
        best_batch = max(best_batch, n * ticks / (_clock() - start))
    return best_py, best_batch


NOMINAL = ("3d_nominal_v03", "3d_nominal_v05", "3d_height_p10_v03", "3d_height_p10_v05")
PUSHES = ("3d_push_fwd150", "3d_push_fwd300", "3d_push_back150", "3d_push_lat100", "3d_push_lat200")
RECOVERY_BAND = 0.02  # |ẋ_f − ẋ_d| band that counts as recovered [m/s]


def recovery_steps(log, push_times, band=RECOVERY_BAND):
    """Steps after the pushed one until the end-of-step error |ẋ_f − ẋ_d| stays within ``band``.

    0: the pushed step itself ends within the band; NaN: never back for good,
    or the walker fell. ``push_times`` ``(n, 1)`` [s].
    """
    error = np.linalg.norm(log.velocity_final - log.target_velocity, axis=-1)  # (steps, n)
    step_time = float(log.time_end[0])
    out = np.full(error.shape[1], np.nan)
    for i in range(error.shape[1]):
        if log.fallen[i]:
            continue
        pushed = int(push_times[i, 0] // step_time)
        inside = error[pushed:, i] <= band
        held = np.flip(np.logical_and.accumulate(np.flip(inside)))
        if held.any():
            out[i] = float(np.argmax(held))
    return out


def controller_table(seeds=20, methods=None, overrides=(), scenarios=None):
    """End-of-step error per axis on the nominal walks; recovery and falls after pushes ."""
    from footplace.control import POLICIES
    from footplace.experiments import evaluate, load_scenario
    from footplace.experiments.runner import build_batch, run_batch

    methods = sorted(POLICIES) if methods is None else methods
    rows = []
    for name in NOMINAL + PUSHES if scenarios is None else scenarios:
        scenario = load_scenario(f"mujoco/{name}").with_overrides(list(overrides))
        for method in methods:
            if name in NOMINAL and method not in (
                "lip",
                "capture_point",
                "alip",
                "online",
                "online_rls",
                "online_robust",
            ):
                continue
            batch = build_batch([scenario] * seeds, method, seeds=np.arange(seeds))
            with np.errstate(all="ignore"):
                log = run_batch(batch)
            m = evaluate(log, events=batch.push_times)
            row = {"scenario": name, "method": method, "fall_rate": float(np.mean(m.fell))}
            walking = ~m.fell
            for axis, values in (("x", m.sse_true_x), ("y", m.sse_true_y)):
                row[f"err_{axis}_median"] = float(np.median(values[walking])) if walking.any() else None
                row[f"err_{axis}_max"] = float(np.max(values[walking])) if walking.any() else None
            if name in PUSHES:
                rec = recovery_steps(log, batch.push_times)
                row["recovered"] = int(np.isfinite(rec).sum())
                row["recovery_steps_median"] = float(np.nanmedian(rec)) if np.isfinite(rec).any() else None
                row["recovery_steps_max"] = float(np.nanmax(rec)) if np.isfinite(rec).any() else None
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps (noisier numbers)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--controllers",
        type=int,
        metavar="SEEDS",
        help="instead: every controller on the shipped MuJoCo nominal and push scenarios over SEEDS seeds",
    )
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="with --controllers")
    parser.add_argument("--scenarios", help="with --controllers: comma-separated names under mujoco/")
    args = parser.parse_args(argv)
    if args.controllers:
        names = None if args.scenarios is None else args.scenarios.split(",")
        controller_table(args.controllers, overrides=args.set, scenarios=names)
        return
    steps = 3 if args.quick else 8
    results = {}
    for variant in ("planar", "3d"):
        ticks = 400
        bare_py, bare_batch = bare_step(32, variant, ticks)
        row = {"bare_mj_step_python": bare_py, "bare_batch_step_n32": bare_batch}
        for n in (1, 32, 64):
            for period in (0.001, 0.005):
                if args.quick and n == 64:
                    continue
                rate = full_loop(n, variant, period, steps if n == 1 else max(2, steps // 2))
                row[f"full_n{n}_control{int(period * 1000)}ms"] = rate
        results[variant] = row
    if args.json:
        print(json.dumps(results, indent=1))
        return
    for variant, row in results.items():
        bare = max(row["bare_batch_step_n32"], row["bare_mj_step_python"])
        print(f"\n{variant}: walker-ticks per second per core (1 tick = 1 ms of simulated time)")
        for key, label in (
            ("bare_mj_step_python", "bare mj_step, Python loop, 1 MjData"),
            ("bare_batch_step_n32", "bare Batch.step(nstep), N=32"),
        ):
            print(f"  {label:44s} {row[key]:10.0f}   ({100 * row[key] / bare:5.1f} %)")
        for key, rate in row.items():
            if not key.startswith("full"):
                continue
            n = int(key.split("_")[1][1:])
            label = f"full loop N={n}, control every {key.split('control')[1]}"
            extra = f"   {rate / 1000.0:6.1f}x real time" if n == 1 else ""
            print(f"  {label:44s} {rate:10.0f}   ({100 * rate / bare:5.1f} %){extra}")


if __name__ == "__main__":
    main()
