"""Run every benchmark and print one markdown table with the machine it ran on.

The goals are those of the performance issue; a number short of its goal is
printed as it is. Nothing here fails on timing.

Usage::

    python benchmarks/run_all.py [--quick]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported: one core

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

import bench_reproduce  # noqa: E402
import bench_touchdown  # noqa: E402
import bench_walker  # noqa: E402


def cpu_model():
    """The CPU model name from /proc/cpuinfo (or what the platform module knows)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_lines():
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return [
        f"- CPU: {cpu_model()}",
        f"- cores: {os.cpu_count()} ({usable} usable by this process); numpy single-threaded"
        " (BLAS threads = 1)",
        f"- numpy {np.__version__}, Python {platform.python_version()} ({platform.python_implementation()})",
    ]


def table(walker, touchdown, reproduce):
    rows = [("quantity", "N", "measured", "goal"), ("---", "---:", "---:", "---:")]
    for n, r in walker["vectorised"].items():
        goal = "≥ 3e7" if n == walker["ratio_n"] else ""
        rows.append(("walker-ticks/s per core, SagittalWalker", str(n), f"{r['rate_median']:.3g}", goal))
    for n, r in walker["noise_off"].items():
        rate = f"{r['rate_median']:.3g}"
        rows.append(("walker-ticks/s per core, same with the noise off", str(n), rate, ""))
    scalar = walker["scalar"]["rate_median"]
    rows.append(("walker-ticks/s per core, scalar Python loop", "1", f"{scalar:.3g}", ""))
    costs = walker["noise_costs"]
    rows.append(
        ("one Gaussian draw, numpy SFC64 per walker [ns]", "", f"{costs['numpy_sfc64_float32_ns']:.1f}", "")
    )
    rows.append(
        ("one Gaussian draw, random.gauss (scalar loop) [ns]", "", f"{costs['random_gauss_ns']:.0f}", "")
    )
    ratio = f"{walker['ratio']:.1f}x"
    rows.append((f"ratio SagittalWalker (N={walker['ratio_n']}) / scalar loop", "", ratio, "≥ 100x"))
    for name, r in touchdown.items():
        latency = f"{r['touchdown']['median']:.1f}"
        name, _, batch = name.partition(", N=")
        goal = "" if batch else "≤ 20"
        rows.append((f"touchdown observe + plan, {name} [µs]", batch or "1", latency, goal))
    rows.append(("`footplace reproduce`, whole process [s]", "", f"{reproduce['median']:.2f}", "< 2"))
    return ["| " + " | ".join(row) + " |" for row in rows]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps and repetitions (a smoke run)")
    args = parser.parse_args()
    walker = bench_walker.measure(args.quick)
    touchdown = bench_touchdown.measure(args.quick)
    reproduce = bench_reproduce.measure(2 if args.quick else 5)
    lines = ["## footplace benchmarks", "", *machine_lines(), "", *table(walker, touchdown, reproduce), ""]
    lines.append(
        "Case 2: COM height 1.2 m (true and model), T = 0.5 s, dt = 1 ms, target 0.5 m/s, "
        "110 dB sensor noise, 6.2 ms low-pass. Medians over repeated runs."
    )
    lines.append(
        "Scalar loop check (noise off, LIP policy): "
        f"max |Δẋ_f| = {walker['check_max_abs_velocity_difference']:.1e} m/s against SagittalWalker."
    )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
