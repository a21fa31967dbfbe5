"""The ``footplace`` command line.

    footplace reproduce [--out DIR]
    footplace simulate --scenario NAME_OR_FILE.toml --method lip|online
                       [--set KEY=VALUE ...] [--json] [--plot FILE]
    footplace scenarios
    footplace calibrate
    footplace benchmark [--scenarios GLOB] [--methods NAME,...] [--seeds N] [--out DIR]
                        [--workers N | --scheduler ADDRESS] [--set KEY=VALUE ...] [--no-progress]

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


def _calibrate(args) -> int:
    from footplace.experiments import calibrate_lowpass

    c = calibrate_lowpass()
    print(
        f"low-pass time constant matching the LIP row of Case 2 ({c.target:.3g} m/s): "
        f"tau = {c.time_constant * 1e3:.3f} ms gives {c.achieved:.4g} m/s; "
        f"shipped tau = {c.shipped * 1e3:.2f} ms gives {c.shipped_error:.4g} m/s "
        f"({c.shipped_error / c.target - 1:+.1%})"
    )
    return 0


def _scenarios(args) -> int:
    from footplace.experiments import list_scenarios, load_scenario

    for name in list_scenarios():
        print(f"{name:<28} {load_scenario(name).description}")
    return 0


def _benchmark(args) -> int:
    from footplace.benchmark import run_benchmark

    try:
        result = run_benchmark(
            scenarios=args.scenarios,
            methods=args.methods,
            seeds=args.seeds,
            out=args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            overrides=args.set or [],
            batch_size=args.batch_size,
            connect_timeout=args.connect_timeout,
            progress=not args.no_progress,
        )
    except KeyboardInterrupt:
        print(f"footplace: interrupted; rerun the same command to resume ({args.out}/parts)", file=sys.stderr)
        return 130
    print(result.leaderboard)
    lost = f", {result.lost} lost (rerun to retry)" if result.lost else ""
    files = ", ".join(str(f) for f in result.files)
    print(
        f"{len(result.table)} runs in {result.tasks} batches ({result.computed} computed, "
        f"{result.resumed} resumed{lost}) on {result.executor} in {result.elapsed:.1f} s; wrote {files}"
    )
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="footplace", description="Robust foot-placement control for walking robots."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("reproduce", help="run the paper's Table I and write table.* and fig3..fig7.png")
    p.add_argument("--out", default="results", help="output directory (default: results)")
    p.set_defaults(run=_reproduce)

    p = sub.add_parser("simulate", help="run one scenario with one method")
    p.add_argument(
        "--scenario", required=True, help="shipped scenario name (see `footplace scenarios`) or a .toml file"
    )
    p.add_argument("--method", required=True, help="policy name, e.g. lip or online")
    p.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="override a field, e.g. walker.com_height=0.9"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="write a velocity plot (PNG)")
    p.set_defaults(run=_simulate)

    p = sub.add_parser("calibrate", help="re-derive the sensor filter's time constant (Table I, Case 2, LIP)")
    p.set_defaults(run=_calibrate)

    p = sub.add_parser("scenarios", help="list the shipped scenarios")
    p.set_defaults(run=_scenarios)

    p = sub.add_parser(
        "benchmark",
        help="Monte Carlo sweep of scenarios x controllers; writes results, summary, leaderboard, plots",
    )
    p.add_argument(
        "--scenarios",
        action="append",
        metavar="GLOB",
        help="shipped scenario glob (case*, sweeps/lag_*) or *.toml file glob; repeatable or comma-separated "
        "(default: every shipped scenario)",
    )
    p.add_argument(
        "--methods",
        action="append",
        metavar="NAME",
        help="controllers, repeatable or comma-separated (default: every registered controller)",
    )
    p.add_argument("--seeds", type=int, default=100, help="seeds per scenario and controller (default: 100)")
    p.add_argument("--out", default="benchmark-results", help="output directory (default: benchmark-results)")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int,
        default=None,
        help="Dask LocalCluster worker processes (default: one per core); 0 runs in this process",
    )
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="use an existing Dask scheduler, e.g. tcp://host:8786"
    )
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a field of every scenario")
    p.add_argument("--batch-size", type=int, default=1000, help="walkers per batch aimed at (default: 1000)")
    p.add_argument(
        "--connect-timeout",
        type=float,
        default=5.0,
        metavar="SECONDS",
        help="how long to wait for the scheduler (default: 5)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(run=_benchmark)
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
