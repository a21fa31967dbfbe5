"""Latency of one touchdown for a single walker (N = 1), in microseconds.

At each touchdown a policy takes in the step just completed and plans the
next placement: ``policy.observe(record)`` then ``policy.plan(x̃_0, x̃̇_0,
ẋ_d)``. This times that pair for :class:`LipPolicy` and
:class:`OnlineEstimationPolicy` once the online estimator's windows are full
(both stages re-estimated by eq. (16) at every call), as the median over many
``timeit`` repetitions. The records are those of a Case 2 walk (110 dB noise,
6.2 ms low-pass), replayed in a loop.

numpy runs single-threaded here. This is a measurement, not a test: it
prints numbers and never fails on timing.

Usage::

    python benchmarks/bench_touchdown.py [--quick] [--json]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported: one core

import itertools  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import timeit  # noqa: E402
from dataclasses import astuple  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _cli import run  # noqa: E402
from bench_walker import COM_HEIGHT, STEP_TIME, TARGET_VELOCITY, make_case2  # noqa: E402
from footplace.control import LipPolicy, OnlineEstimationPolicy, StepRecord  # noqa: E402

NUMBER, REPEAT = 200, 200  # calls per timing, timings (the median is reported)
QUICK_NUMBER, QUICK_REPEAT = 50, 20
BATCH = 1000  # a batch size where the per-call overhead is amortised


def case2_records(steps=40):
    """(StepRecord, x̃_0, x̃̇_0, ẋ_d) of every touchdown of a Case 2 walk, N = 1."""
    walker, policy = make_case2(1, LipPolicy)
    log = walker.run(policy, steps, TARGET_VELOCITY).axis(0)  # the sagittal view, (steps, n)
    rows = []
    for s in range(1, steps - 1):  # the record of step s − 1, then the plan during step s
        record = StepRecord(
            log.measured_com_rel_stance[s - 1],
            log.measured_velocity_initial[s - 1],
            log.measured_velocity_initial[s],  # measured at the touchdown ending step s − 1
            log.placement[s - 2] if s >= 2 else -log.measured_com_rel_stance[0],
        )
        x0, v0 = log.measured_com_rel_stance[s], log.measured_velocity_initial[s]
        rows.append((record, x0, v0, log.target_velocity[s + 1]))
    return rows


def time_touchdown(policy_class, number=NUMBER, repeat=REPEAT, n=1):
    """Median, min and max of one observe + plan [µs] for a batch of ``n``, and of each alone."""
    policy = policy_class(com_height=COM_HEIGHT, step_time=STEP_TIME, n=n)
    rows = case2_records()
    if n > 1:  # the same walk for every walker of the batch (the four measured fields; no target needed)
        rows = [
            (StepRecord(*(np.repeat(f, n) for f in astuple(rec)[:4])), *(np.repeat(a, n) for a in rest))
            for rec, *rest in rows
        ]
    for record, *_ in rows:  # fill every window
        policy.observe(record)
    cycle = itertools.cycle(rows)

    def touchdown():
        record, x0, v0, vd = next(cycle)
        policy.observe(record)
        policy.plan(x0, v0, vd)

    def observe():
        policy.observe(next(cycle)[0])

    def plan():
        _, x0, v0, vd = next(cycle)
        policy.plan(x0, v0, vd)

    def loop_only():
        next(cycle)

    results = {}
    for name, fn in (("touchdown", touchdown), ("observe", observe), ("plan", plan), ("loop", loop_only)):
        per_call = [t / number * 1e6 for t in timeit.repeat(fn, number=number, repeat=repeat)]
        results[name] = {"median": statistics.median(per_call), "min": min(per_call), "max": max(per_call)}
    return results


def measure(quick=False):
    """Touchdown latencies of both policies, as a dict."""
    number, repeat = (QUICK_NUMBER, QUICK_REPEAT) if quick else (NUMBER, REPEAT)
    classes = (LipPolicy, OnlineEstimationPolicy)
    results = {cls.__name__: time_touchdown(cls, number, repeat) for cls in classes}
    batch = time_touchdown(OnlineEstimationPolicy, max(number // 10, 5), repeat, n=BATCH)
    results[f"OnlineEstimationPolicy, N={BATCH}"] = batch
    return results


def report(results):
    lines = [
        "Touchdown latency, N = 1: observe(record) + plan(...), µs (median of timeit repetitions)",
        f"{'':26s}{'observe+plan':>14s}{'(min .. max)':>20s}{'observe':>10s}{'plan':>8s}",
    ]
    for name, r in results.items():
        t = r["touchdown"]
        lines.append(
            f"{name:26s}{t['median']:14.1f}{t['min']:11.1f} .. {t['max']:<6.1f}"
            f"{r['observe']['median']:9.1f}{r['plan']['median']:8.1f}"
        )
    loop = max(r["loop"]["median"] for r in results.values())
    lines.append(f"(the replay loop itself costs {loop:.2f} µs a call and is included)")
    return "\n".join(lines)


if __name__ == "__main__":
    run(__doc__, measure, report)
