"""The ``footplace`` command line.

    footplace reproduce [--out DIR]
    footplace simulate --scenario NAME_OR_FILE.toml --method lip|online
                       [--set KEY=VALUE ...] [--json] [--plot FILE]
    footplace scenarios

A user error (bad value, unknown name, malformed file) prints one line and
exits with status 2; no traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from footplace.errors import FootplaceError

__all__ = ["main"]


def _reproduce(args) -> int:
    from footplace.experiments import run_table_one
    from footplace.plots import write_figures

    start = time.perf_counter()
    table = run_table_one(trace=True)
    out = Path(args.out)
    files = table.write(out) + write_figures(table, out)
    print("Table I reproduced (measured = what the robot's sensors report; true = ground truth):\n")
    print(table.to_markdown())
    print(f"wrote {', '.join(str(f) for f in files)} in {time.perf_counter() - start:.2f} s")
    return 0


def _simulate(args) -> int:
    from footplace.experiments import evaluate, load_scenario, simulate
    from footplace.models import nominal_alpha, nominal_beta

    scenario = load_scenario(args.scenario).with_overrides(args.set or [])
    log = simulate(scenario, args.method, trace=bool(args.plot))
    metrics = evaluate(log).row(0)
    result = {
        "scenario": scenario.name,
        "method": args.method,
        "sse_true": metrics["sse_true"],
        "sse_measured": metrics["sse_measured"],
        "convergence_time": metrics["convergence_time"],
        "placement_error": metrics["placement_error"],
        "falls": int(metrics["fell"]),
        "alpha": [float(a) for a in log.alpha[-1, 0]],
        "beta": [float(b) for b in log.beta[-1, 0]],
        "alpha0": nominal_alpha(scenario.model.com_height, scenario.walker.step_time).tolist(),
        "beta0": nominal_beta(scenario.model.com_height, scenario.walker.step_time).tolist(),
        "steps": scenario.walker.steps,
    }
    if args.plot:
        from footplace.plots import figure_run

        fig = figure_run(log, args.method, f"{scenario.name}: {args.method}")
        fig.savefig(args.plot, dpi=90)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:>18}: {value}")
    return 0


def _scenarios(args) -> int:
    from footplace.experiments import list_scenarios, load_scenario

    for name in list_scenarios():
        print(f"{name:<28} {load_scenario(name).description}")
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="footplace", description="Robust foot-placement control for walking robots.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("reproduce", help="run the paper's Table I and write table.* and fig3..fig7.png")
    p.add_argument("--out", default="results", help="output directory (default: results)")
    p.set_defaults(run=_reproduce)

    p = sub.add_parser("simulate", help="run one scenario with one method")
    p.add_argument("--scenario", required=True, help="shipped scenario name (see `footplace scenarios`) or a .toml file")
    p.add_argument("--method", required=True, help="policy name, e.g. lip or online")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a field, e.g. walker.com_height=0.9")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="write a velocity plot (PNG)")
    p.set_defaults(run=_simulate)

    p = sub.add_parser("scenarios", help="list the shipped scenarios")
    p.set_defaults(run=_scenarios)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``footplace`` console script."""
    args = _parser().parse_args(argv)
    try:
        return args.run(args)
    except FootplaceError as exc:
        print(f"footplace: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
