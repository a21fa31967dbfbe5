"""Wall time of ``footplace reproduce`` as a whole process (start-up included).

Runs the installed console script (the one beside this interpreter) several
times into a temporary directory and reports the median. Not a test: it
never fails on timing.

Usage::

    python benchmarks/bench_reproduce.py [--runs N]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def measure(runs=5):
    """Median, min and max wall seconds of ``footplace reproduce --out TMP``."""
    script = Path(sys.executable).with_name("footplace")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "footplace.cli"]
    times = []
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([*command, "reproduce", "--out", out], check=True, capture_output=True)  # warm-up
        for _ in range(runs):
            start = time.perf_counter()
            subprocess.run([*command, "reproduce", "--out", out], check=True, capture_output=True)
            times.append(time.perf_counter() - start)
    return {"median": statistics.median(times), "min": min(times), "max": max(times), "runs": runs}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    r = measure(parser.parse_args().runs)
    print(
        f"footplace reproduce: median {r['median']:.2f} s "
        f"(min {r['min']:.2f}, max {r['max']:.2f}, {r['runs']} runs)"
    )


if __name__ == "__main__":
    main()
