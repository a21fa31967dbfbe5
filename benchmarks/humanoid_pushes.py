"""The largest push each controller survives on a humanoid, found by bisection on the impulse.

The push is a horizontal force on the floating base held for ``--duration``
(0.1 s), its impulse J = F Δt [N·s] (ΔV = J / M on the whole robot: 33.3 kg
for the G1), at the same time for every seed (``--at``, mid-step). A
controller *survives* J when none of ``--seeds`` walks falls within
``walker.steps`` (30). Bisection between 0 and ``--max`` (40 N·s) in
``--iterations`` halvings (resolution max / 2^iterations); a controller that
survives ``--max`` is reported as "≥ max", one that falls without a push as
"falls unpushed" (``null`` in JSON).

Published anchors, for scale: an SRB-MPC + H-LIP controller recovers from
100 N held 0.2 s (20 N·s) at up to 0.5 m/s; MuJoCo Playground's G1 policies
are trained with kicks of 0.1-2 m/s on the base (3.3-67 N·s on 33.3 kg, as a
velocity change).

Usage::

    python benchmarks/humanoid_pushes.py [--scenario humanoid/g1_push_fwd] [--seeds 5]
        [--methods lip,online,...] [--json]

A measurement: it prints a table (or JSON lines) and never fails.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from footplace.control import POLICIES
from footplace.experiments import load_scenario
from footplace.experiments.runner import simulate

DIRECTIONS = {"forward": 0.0, "lateral": 90.0}


def survives(scenario, method, impulse, direction, seeds, duration, at):
    """True if no seed falls with a push of ``impulse`` [N·s] along ``direction`` [deg]."""
    pushed = scenario.with_overrides(
        [
            "push.count=1",
            f"push.force={impulse / duration}",
            f"push.duration={duration}",
            f"push.direction={direction}",
            f"push.window=[{at}, {at}]",
        ]
    )
    log = simulate([pushed] * seeds, method, seeds=list(range(seeds)))
    return not bool(log.fallen.any())


def largest_push(scenario, method, direction, seeds, duration, at, maximum, iterations):
    """The largest impulse [N·s] survived, by bisection (or ``maximum`` if that survives).

    ``(None, False)`` when a seed falls without any push: there is nothing to bisect.
    """
    if survives(scenario, method, maximum, direction, seeds, duration, at):
        return maximum, True
    if not survives(scenario, method, 0.0, direction, seeds, duration, at):
        return None, False
    low, high = 0.0, maximum
    for _ in range(iterations):
        mid = (low + high) / 2
        if survives(scenario, method, mid, direction, seeds, duration, at):
            low = mid
        else:
            high = mid
    return low, False


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default="humanoid/g1_push_fwd")
    parser.add_argument("--methods", default=",".join(POLICIES))
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--duration", type=float, default=0.1, help="push duration [s]")
    parser.add_argument("--at", type=float, default=4.3, help="push start [s] (mid-step 12 on the G1)")
    parser.add_argument("--max", type=float, default=40.0, help="largest impulse tried [N s]")
    parser.add_argument("--iterations", type=int, default=6)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario).with_overrides([f"walker.steps={args.steps}"])
    if not args.json:
        print(f"{scenario.name}: {args.seeds} seeds, {args.duration} s pushes at t = {args.at} s")
        print("| controller | forward [N·s] | lateral [N·s] |\n|---|---|---|")
    for method in [m.strip() for m in args.methods.split(",") if m.strip()]:
        start = time.process_time()
        row = {"scenario": scenario.name, "controller": method, "seeds": args.seeds}
        for name, direction in DIRECTIONS.items():
            impulse, capped = largest_push(
                scenario, method, direction, args.seeds, args.duration, args.at, args.max, args.iterations
            )
            row[name] = impulse
            row[f"{name}_capped"] = capped
        row["cpu_s"] = time.process_time() - start
        if args.json:
            print(json.dumps(row), flush=True)
        else:
            cells = [
                "falls unpushed" if row[k] is None else ("≥ " if row[f"{k}_capped"] else "") + f"{row[k]:.1f}"
                for k in DIRECTIONS
            ]
            print(f"| {method} | {cells[0]} | {cells[1]} |", flush=True)
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())
