"""Episode-loop throughput on the LIP backend: sagittal (d = 1) and 3D (d = 2), walker-ticks/s per core.

One walker-tick is one walker advanced by one ``dt`` on every axis: the
closed-form LIP step, the sensor chain (white noise → low-pass on 2d
channels) and, once per step, the online policy's touchdown update. The
setting is Case 2 (110 dB, 6.2 ms low-pass) at N = 10 000 walkers, run
through :func:`footplace.experiments.simulate`, as the benchmark does; the
3D scenario is ``3d/case2`` (step width 0.2 m). numpy is pinned to one
thread, so the figures are per core. A measurement, not a test.

Usage::

    python benchmarks/bench_episode.py [--walkers N] [--steps S] [--repeats R]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported: one core

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from footplace.experiments import build_batch, load_scenario, run_batch  # noqa: E402


def throughput(name: str, walkers: int, steps: int, repeats: int) -> float:
    """Median walker-ticks/s of ``repeats`` runs of scenario ``name``."""
    scenario = load_scenario(name).with_overrides([f"walker.steps={steps}"])
    rates = []
    for i in range(repeats + 1):  # the first run warms up
        batch = build_batch([scenario] * walkers, "online", seeds=list(range(walkers)))
        start = time.perf_counter()
        run_batch(batch)
        elapsed = time.perf_counter() - start
        if i:
            rates.append(walkers * steps * batch.backend.ticks_per_step / elapsed)
    return statistics.median(rates)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--walkers", type=int, default=10_000)
    parser.add_argument("--steps", type=int, default=6)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"episode loop, online policy, N = {args.walkers}, {args.steps} steps, median of {args.repeats}")
    for name, axes in (("case2", 1), ("3d/case2", 2)):
        rate = throughput(name, args.walkers, args.steps, args.repeats)
        print(f"  {name:<10} d = {axes}: {rate:.3g} walker-ticks/s per core")


if __name__ == "__main__":
    main()
