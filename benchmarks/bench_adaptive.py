"""What ``adaptive`` costs against the paper's ``online``: one touchdown at N = 1, and batched walking.

Issue 16's cost targets:

* the touchdown update (``observe(record)`` then ``plan(...)``) at N = 1
  within 2x of :class:`OnlineEstimationPolicy`'s, timed as in
  ``bench_touchdown.py`` (a Case 2 walk's records replayed, windows full);
* the batched Case 2 walker (``bench_walker.py``'s setting: 110 dB, 6.2 ms
  low-pass, 1 ms ticks) at N = 1000 and 10 000 within 10 % of its
  throughput under ``online``.

:class:`OnlineRobustPolicy` (``adaptive``'s estimator, without the blend) is
timed beside them. The walker runs are interleaved (online, robust,
adaptive, online, ...) and timed by this process's CPU time
(``time.process_time``, numpy and BLAS on one thread), so a load that comes
and goes on a shared machine falls on all three alike; the median of the
runs is reported. A measurement, not a test: it prints numbers and never
fails.

Usage::

    python benchmarks/bench_adaptive.py [--quick] [--json]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported: one core

import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _cli import run  # noqa: E402
from bench_touchdown import time_touchdown  # noqa: E402
from bench_walker import TARGET_VELOCITY, make_case2  # noqa: E402
from footplace.control import AdaptivePolicy, OnlineEstimationPolicy, OnlineRobustPolicy  # noqa: E402

CLASSES = (OnlineEstimationPolicy, OnlineRobustPolicy, AdaptivePolicy)
SIZES = ((1000, 30, 5), (10_000, 10, 3))  # (walkers, steps, interleaved runs)
QUICK_SIZES = ((1000, 5, 2),)


def walker_rates(n, steps, runs):
    """Walker-ticks per CPU second of each policy class on the same Case 2 batch, interleaved."""
    setups = {cls.__name__: make_case2(n, cls) for cls in CLASSES}
    seconds = {name: [] for name in setups}
    for walker, policy in setups.values():  # warm-up: buffers, caches
        walker.run(policy, 2, TARGET_VELOCITY)
    for _ in range(runs):
        for name, (walker, policy) in setups.items():
            policy.reset()
            start = time.process_time()
            log = walker.run(policy, steps, TARGET_VELOCITY)
            seconds[name].append(time.process_time() - start)
            if log.fallen.any():
                raise RuntimeError(f"a Case 2 walker fell under {name}: not a walk")
    ticks = n * steps * next(iter(setups.values()))[0].ticks_per_step
    return {name: ticks / statistics.median(s) for name, s in seconds.items()}


def measure(quick=False):
    number, repeat = (50, 20) if quick else (200, 200)
    touchdown = {cls.__name__: time_touchdown(cls, number, repeat)["touchdown"]["median"] for cls in CLASSES}
    walking = {n: walker_rates(n, steps, runs) for n, steps, runs in (QUICK_SIZES if quick else SIZES)}
    return {"touchdown_us": touchdown, "walker_ticks_per_cpu_s": walking}


def report(results):
    base = OnlineEstimationPolicy.__name__
    t = results["touchdown_us"]
    lines = ["Touchdown, N = 1: observe + plan [µs] (median), and its ratio to online"]
    lines += [f"  {name:24s}{us:9.1f}  {us / t[base]:5.2f}x" for name, us in t.items()]
    lines.append("Case 2 walker throughput [walker-ticks per CPU second], and its ratio to online")
    for n, rates in results["walker_ticks_per_cpu_s"].items():
        for name, rate in rates.items():
            lines.append(f"  N = {n:<6d} {name:24s}{rate:12.3g}  {rate / rates[base]:5.3f}")
    return "\n".join(lines)


if __name__ == "__main__":
    run(__doc__, measure, report)
