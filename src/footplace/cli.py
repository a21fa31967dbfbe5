"""The ``footplace`` command line.

    footplace --version
    footplace reproduce [--out DIR] [--format png|svg|pdf]
    footplace simulate --scenario NAME_OR_FILE.toml --method NAME
                       [--set KEY=VALUE ...] [--seed N] [--json] [--plot FILE.png|.svg|.pdf]
                       [--steps-csv FILE]
    footplace scenarios
    footplace controllers
    footplace robots
    footplace calibrate
    footplace benchmark [--scenarios GLOB] [--methods NAME,...] [--seeds N] [--out DIR]
                        [--workers N | --scheduler ADDRESS] [--set KEY=VALUE ...] [--no-progress]
                        [--format png|svg|pdf]

``--method`` takes a built-in controller, one a package registers under the
``footplace.policies`` entry-point group, or an import path
``package.module:ClassName``.

A user error (bad value, unknown name, malformed file, an output path that
cannot be written) prints one line and exits with status 2, before any work
where it can be known before; no traceback. An unknown name close to a known
one is answered with "did you mean". Ctrl-C prints one line and exits with
status 130. ``reproduce`` writes into a temporary folder beside ``--out`` and
moves the files into place at the end, so it writes all of them or none.
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import os
import re
import sys
import time
from pathlib import Path

from footplace import __version__, _fork
from footplace._outputs import OutputFiles, OutputFolder, check_output_path
from footplace.errors import ConfigError, FootplaceError, UnknownNameError

__all__ = ["main"]

PLOT_FORMATS = (".png", ".svg", ".pdf")
"""File endings ``simulate --plot`` accepts; the ending picks the format."""

FIGURE_FORMATS = tuple(f[1:] for f in PLOT_FORMATS)
"""``--format`` of ``reproduce`` and ``benchmark``."""


def _save_figure(fig, path: Path) -> None:
    """``fig`` to ``path`` in the format its ending names."""
    from footplace.plots.style import DPI

    fig.savefig(path, dpi=DPI, format=path.suffix.lower()[1:])


def _reproduce(args) -> int:
    out = OutputFolder("--out", args.out, FIGURE_FORMATS)  # before any work
    try:
        from footplace.experiments import run_table_3d, run_table_one
        from footplace.plots import write_figure_3d, write_figures

        start = time.perf_counter()
        tables = {}

        def write_3d(stage):
            table3d = run_table_3d()
            return table3d, table3d.write(stage) + [write_figure_3d(table3d, stage, fmt=args.format)]

        def write_one(stage):
            table = run_table_one(trace=True)
            return table, table.write(stage) + write_figures(table, stage, fmt=args.format)

        def write(stage):  # the 3D table on the second core while Table I runs here
            (tables["3d"], files_3d), (tables["one"], files) = _fork.alongside(
                lambda: write_3d(stage), lambda: write_one(stage)
            )
            return files + files_3d

        files = out.write(write)
    finally:
        out.discard()
    print("Table I reproduced (measured = what the robot's sensors report; true = ground truth):\n")
    print(tables["one"].to_markdown())
    print("The four cases on the 3D LIP walker, per axis:\n")
    print(tables["3d"].to_markdown())
    print(f"wrote {', '.join(str(f) for f in files)} in {time.perf_counter() - start:.2f} s")
    return 0


# -- simulate ----------------------------------------------------------------
def _number(value: float) -> str:
    """A rounded number: three significant digits, exponent form below 0.01."""
    if value == 0:
        return "0"
    if abs(value) < 1e-2 or abs(value) >= 1e4:
        return f"{value:.2e}"
    return f"{value:.3g}"


def _vector(values) -> str:
    return "[" + ", ".join(_number(v) for v in values) + "]"


_FALL_REASONS = {
    1: "the COM left the walker's reach (|COM − stance foot| > walker.reach = {reach:g} m)",
    2: "the controller returned a non-finite placement",
    3: "the physics became unstable (MuJoCo reset the simulation)",
}

_MUJOCO_FALL = (
    "the robot fell: its COM dropped below gait.fall_height × gait.com_height = {height:.3g} m "
    "or its base tilted beyond gait.fall_tilt = {tilt:g} rad"
)
"""A MuJoCo fall: detected by height and tilt (not by ``walker.reach``)."""


def _fall(log, scenario) -> tuple[int | None, float | None, str | None]:
    """(step, time [s], reason) of walker 0's fall, or Nones if it kept walking.

    ``step`` counts from 1; ``time`` is the end of that step.
    """
    if not bool(log.fallen[0]):
        return None, None, None
    row = int(log.fall_step[0])
    code = int(log.status[row, 0])
    gait = scenario.gait
    if code == 1 and gait is not None:
        reason = _MUJOCO_FALL.format(height=gait.fall_height * gait.com_height, tilt=gait.fall_tilt)
    else:
        reason = _FALL_REASONS.get(code, f"status {code}").format(reach=scenario.walker.reach)
    return row + 1, float(log.time_end[row]), reason


def _json_ready(value):
    """``value`` with every non-finite float as None (JSON has no NaN or inf)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    return value


def _final_coefficients(coefficients, axis: int = 0) -> list[float]:
    """Walker 0's last coefficients, ``(steps, n, 3)`` or axis ``axis`` of ``(steps, n, d, 3)``."""
    final = coefficients[-1, 0]
    if final.ndim == 2:
        final = final[axis]
    return [float(c) for c in final]


def _simulate_rendered(scenario, method, trace):
    """Run ``scenario`` recording walker 0's frames → (log, a writer of the MP4 and filmstrip)."""
    from footplace.experiments.runner import build_batch, run_batch
    from footplace.sim.mujoco.render import FrameRecorder, write_render

    batch = build_batch([scenario], method)
    recorder = FrameRecorder.attach(batch.backend)
    log = run_batch(batch, trace=trace)
    return log, lambda video, strip: write_render(batch.backend, recorder, video, strip)


def _simulate(args) -> int:
    with OutputFiles() as outputs:  # every output path checked, and staged, before any work
        plot = steps_csv = render = None
        if args.plot is not None:
            plot = outputs.add(
                "--plot",
                args.plot,
                suffixes=PLOT_FORMATS,
                example="v.png",
                note="the ending picks the format",
            )
        if args.steps_csv is not None:
            steps_csv = outputs.add("--steps-csv", args.steps_csv)
        if args.render is not None:  # the path, the MP4 writer, an offscreen GL context
            from footplace.sim.mujoco.render import check_render_target

            render = check_render_target(str(check_output_path("--render", args.render)))
            staged_render = [outputs.add("--render", str(path)) for path in render]
        from footplace.experiments import load_scenario, simulate
        from footplace.experiments.metrics import check_run_length

        overrides = list(args.set or []) + ([f"seed={args.seed}"] if args.seed is not None else [])
        scenario = load_scenario(args.scenario).with_overrides(overrides)
        check_run_length(scenario.walker.steps)  # before any work
        if render is not None and scenario.walker.backend != "mujoco":
            raise ConfigError("--render", args.render, "needs a MuJoCo scenario (walker.backend = 'mujoco')")
        if render is None:
            log = simulate(scenario, args.method, trace=plot is not None)
        else:
            log, write_video = _simulate_rendered(scenario, args.method, trace=plot is not None)
        result = _simulate_result(args.method, scenario, log)
        if steps_csv is not None:
            from footplace.experiments.export import write_steps_csv

            width = scenario.walker.step_width
            outputs.write(steps_csv, lambda path: write_steps_csv(log, path, step_width=width))
        if plot is not None:
            from footplace.plots import figure_run

            figure = figure_run(log, args.method, f"{scenario.name}: {args.method}")
            outputs.write(plot, lambda path: _save_figure(figure, path))
        if render is not None:
            outputs.write(staged_render[0], lambda _: write_video(*staged_render))
            result["render"] = [str(path) for path in render]
        outputs.commit()
    if args.json:
        print(json.dumps(_json_ready(result), allow_nan=False))
    else:
        _print_result(result, scenario, log)
        if plot is not None:
            print(f"{'plot':>18}: {args.plot}")
        if render is not None:
            print(f"{'render':>18}: {render[0]} (filmstrip {render[1]})")
    return 0


def _simulate_result(method: str, scenario, log) -> dict:
    """What ``simulate`` reports of walker 0's run: metrics, fall, final and nominal coefficients."""
    from footplace.experiments import evaluate, recoveries
    from footplace.models import nominal_alpha, nominal_beta

    metrics = evaluate(log, step_width=[scenario.walker.step_width]).row(0)
    fall_step, fall_time, fall_reason = _fall(log, scenario)
    result = {
        "scenario": scenario.name,
        "method": method,
        "sse_true": metrics["sse_true"],
        "sse_measured": metrics["sse_measured"],
        "convergence_time": metrics["convergence_time"],
        "placement_error": metrics["placement_error"],
        "falls": int(metrics["fell"]),
        "fall_step": fall_step,
        "fall_time": fall_time,
        "fall_reason": fall_reason,
        "alpha": _final_coefficients(log.alpha),
        "beta": _final_coefficients(log.beta),
        "alpha0": nominal_alpha(scenario.model.com_height, scenario.walker.step_time).tolist(),
        "beta0": nominal_beta(scenario.model.com_height, scenario.walker.step_time).tolist(),
        "steps": scenario.walker.steps,
        "recovery_time": metrics["recovery_time"],
        "recoveries": [r.to_dict() for r in recoveries(log) if r.walker == 0],
    }
    if scenario.walker.axes > 1:  # per axis, next to the fields above (their norm over the axes)
        for key in ("sse_true_x", "sse_true_y", "sse_measured_x", "sse_measured_y", "step_width_error"):
            result[key] = metrics[key]
        # the coefficients per axis, named (alpha and beta above are the sagittal axis's, x)
        for axis, suffix in ((0, "x"), (1, "y")):
            result[f"alpha_{suffix}"] = _final_coefficients(log.alpha, axis)
            result[f"beta_{suffix}"] = _final_coefficients(log.beta, axis)
    return result


def _print_result(result: dict, scenario, log) -> None:
    """The human form of ``simulate``: rounded, with units; a fall as a fall."""
    fell = result["fall_step"] is not None

    def metric(key, unit):
        if fell:
            return "– (fell)"
        if result[key] is None:
            return "– (not defined here)" if key != "placement_error" else "– (no oracle for this backend)"
        return f"{_number(result[key])} {unit}"

    if fell:
        walked = (
            f"FELL in step {result['fall_step']} of {result['steps']} (by t = {result['fall_time']:.3g} s): "
        )
        walked += result["fall_reason"]
    else:
        walked = f"{result['steps']} steps ({float(log.time_end[-1]):.3g} s) without a fall"
    if fell:
        converged = "– (fell)"
    elif result["convergence_time"] is None:
        converged = "never (the true error did not settle within ±1 cm/s)"
    else:
        converged = f"{_number(result['convergence_time'])} s"
    rows = [
        (
            "scenario",
            f"{result['scenario']}" + (f" ({scenario.description})" if scenario.description else ""),
        ),
        ("method", result["method"]),
        ("walked", walked),
        ("sse_true", metric("sse_true", "m/s") + "  (true steady-state |ẋ_f − ẋ_d|)"),
        ("sse_measured", metric("sse_measured", "m/s") + "  (as the robot's sensors report it)"),
        ("convergence_time", converged),
        *(
            [
                ("sse_true_x, _y", f"{metric('sse_true_x', 'm/s')}, {metric('sse_true_y', 'm/s')}"),
                (
                    "sse_measured_x, _y",
                    f"{metric('sse_measured_x', 'm/s')}, {metric('sse_measured_y', 'm/s')}",
                ),
                ("step_width_error", metric("step_width_error", "m")),
            ]
            if "sse_true_y" in result
            else []
        ),
        ("placement_error", metric("placement_error", "m")),
        *([("recoveries", _recoveries_line(result["recoveries"]))] if result["recoveries"] else []),
    ]
    axes = ("_x", "_y") if "alpha_y" in result else ("",)  # 3D: each axis named (y: in the mirrored frame)
    for suffix in axes:
        key = "alpha" + suffix if suffix else "alpha"
        rows.append((key, f"{_vector(result[key])}  [1/s, –, m/s]; nominal {_vector(result['alpha0'])}"))
    for suffix in axes:
        key = "beta" + suffix if suffix else "beta"
        rows.append((key, f"{_vector(result[key])}  [s, s, m]; nominal {_vector(result['beta0'])}"))
    for key, value in rows:
        print(f"{key:>18}: {value}")


def _recoveries_line(events: list[dict]) -> str:
    """One line for ``simulate``: each push or command change, its outcome and time [s]."""
    words = {"recovered": "recovered in", "interrupted": "interrupted after", "failed": "not recovered in"}
    parts = []
    for e in events:
        outcome = words.get(e["outcome"], e["outcome"] + " after")
        parts.append(f"{e['kind']} at {e['time']:.3g} s: {outcome} {e['duration']:.3g} s")
    return "; ".join(parts)


def _calibrate(args) -> int:
    from footplace.experiments import calibrate_lowpass

    print(
        "calibrate: bisecting the low-pass time constant τ, simulating Case 2 with the LIP policy at each "
        "trial until its measured steady-state error matches Table I (a few seconds) …",
        file=sys.stderr,
        flush=True,
    )
    c = calibrate_lowpass()
    print(
        f"low-pass time constant matching the LIP row of Case 2 ({c.target:.3g} m/s): "
        f"tau = {c.time_constant * 1e3:.3f} ms gives {c.achieved:.4g} m/s; "
        f"shipped tau = {c.shipped * 1e3:.2f} ms gives {c.shipped_error:.4g} m/s "
        f"({c.shipped_error / c.target - 1:+.1%})"
    )
    return 0


def _noise_study(args) -> int:
    out = OutputFolder("--out", args.out)  # before any work
    try:
        from footplace._validate import positive_int
        from footplace.benchmark.checks import parse_limits
        from footplace.benchmark.noise import dask_jobs_runner
        from footplace.benchmark.run import check_where
        from footplace.experiments.noise_study import PARTS, check_parts, noise_study_jobs, run_noise_study

        seeds = positive_int("--seeds", args.seeds)
        parts = check_parts(args.part) if args.part else PARTS
        overrides = list(args.set or [])
        methods = None
        if args.methods:
            from footplace.benchmark.run import resolve_methods

            methods = resolve_methods(args.methods)
        noise_study_jobs(methods=methods, parts=parts, overrides=overrides)  # checked before any work
        limits = parse_limits(args.limit or [])
        workers, scheduler = check_where(args.workers, args.scheduler, 5.0, limits)
        runner = dask_jobs_runner(
            workers=workers,
            scheduler=scheduler,
            task_timeout=limits.task_timeout,
            progress=not args.no_progress,
        )
        print(f"noise-study: Case 2 at 20, 30, 40, 60 dB, parts {', '.join(parts)}, {seeds} seeds ...")
        sys.stdout.flush()
        start = time.perf_counter()
        study = run_noise_study(
            seeds=seeds, methods=methods, parts=parts, overrides=overrides, run_jobs=runner
        )
        files = out.write(study.write)
    finally:
        out.discard()
    print(study.to_markdown())
    print(f"wrote {', '.join(str(f) for f in files)} in {time.perf_counter() - start:.1f} s")
    return 0


def _scenarios(args) -> int:
    from footplace.experiments import list_scenarios, load_scenario

    for name in list_scenarios():
        print(f"{name:<28} {load_scenario(name).description}")
    return 0


def _robots(args) -> int:
    from footplace.experiments import list_scenarios, load_scenario
    from footplace.sim.mujoco.robots.humanoid_spec import list_humanoids, load_humanoid_spec

    walks: dict[str, list[str]] = {}
    for name in list_scenarios():
        robot = load_scenario(name).humanoid
        if robot is not None:
            walks.setdefault(robot.name, []).append(name)
    names = list_humanoids()
    width = max(len(name) for name in names)
    for name in names:
        spec = load_humanoid_spec(name)
        print(
            f"{name:<{width}}  {spec.model:<18} z_c {spec.com_height:g} m, T {spec.step_time:g} s, "
            f"w {spec.step_width:g} m  [{', '.join(walks.get(spec.name, [])) or 'no shipped scenario'}]"
        )
    return 0


def _summary(cls) -> str:
    """First line of a class docstring, Sphinx roles (``:class:`X```) reduced to their text."""
    doc = (cls.__doc__ or "").strip().splitlines()
    line = doc[0].strip() if doc else ""
    return re.sub(r":\w+:`~?([^`]+)`", r"\1", line)


def _controllers(args) -> int:
    from footplace.control.registry import POLICIES, available_policies, resolve_policy

    names = available_policies()  # built-ins, then plug-ins
    width = max(len(name) for name in names)
    for name, source in names.items():
        if name in POLICIES:
            summary = _summary(POLICIES[name])
        else:  # a plug-in is loaded to read its docstring; one that fails says so and the list goes on
            try:
                summary = _summary(resolve_policy(name))
            except FootplaceError as exc:
                summary = f"(plug-in that fails to load: {exc})"
        print(f"{name:<{width}}  {summary}  [{source}]")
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
            limits=args.limit or [],
            fmt=args.format,
        )
    except KeyboardInterrupt:
        print(f"footplace: interrupted; rerun the same command to resume ({args.out}/parts)", file=sys.stderr)
        return 130
    print(result.leaderboard)
    corrupt = f", {result.corrupt} corrupt parts recomputed" if result.corrupt else ""
    failed = f", {len(result.failed)} FAILED" if result.failed else ""
    files = ", ".join(str(f) for f in result.files)
    print(
        f"{len(result.table)} runs in {result.tasks} batches ({result.computed} computed, "
        f"{result.resumed} resumed{corrupt}{failed}) on {result.executor} in {result.elapsed:.1f} s; "
        f"wrote {files}"
    )
    if result.failed:
        print(
            f"footplace: error: {len(result.failed)} of {result.tasks} batches failed (error rows, "
            "no part stored; rerun the same command to retry them):",
            file=sys.stderr,
        )
        for line in result.failed[:10]:
            print(f"  {line}", file=sys.stderr)
        if len(result.failed) > 10:
            print(f"  … {len(result.failed) - 10} more in {args.out}/run.json", file=sys.stderr)
        return 1
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line, like every other error: exit 2."""

    def error(self, message: str):
        self.exit(2, f"footplace: error: {message} (see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="footplace", description="Robust foot-placement control for walking robots.")
    parser.add_argument("--version", action="version", version=f"footplace {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("reproduce", help="run the paper's Table I and write table.* and fig3..fig7.png")
    p.add_argument(
        "--out",
        default="results",
        metavar="DIR",
        help="output directory (default: results); written all or nothing, its parent must exist",
    )
    p.add_argument(
        "--format", choices=FIGURE_FORMATS, default="png", help="figure file format (default: png)"
    )
    p.set_defaults(run=_reproduce)

    p = sub.add_parser("simulate", help="run one scenario with one method")
    p.add_argument(
        "--scenario", required=True, help="shipped scenario name (see `footplace scenarios`) or a .toml file"
    )
    p.add_argument(
        "--method",
        required=True,
        help="controller: a name (see `footplace controllers`), e.g. lip or online, "
        "or an import path package.module:ClassName",
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a field, e.g. sensor.snr_db=40 or policy.online.k_fp=4 (repeatable)",
    )
    p.add_argument("--seed", type=int, metavar="N", help="the scenario's seed (same as --set seed=N)")
    p.add_argument(
        "--json", action="store_true", help="print one JSON object (raw numbers, null if undefined)"
    )
    p.add_argument(
        "--plot",
        metavar="FILE",
        help=f"write a velocity plot (a top view too on two axes); the ending ({', '.join(PLOT_FORMATS)}) "
        "picks the format",
    )
    p.add_argument(
        "--render",
        metavar="FILE.mp4",
        help="MuJoCo scenarios: write a video of the walk (offscreen, MUJOCO_GL=egl by default) "
        "and a filmstrip FILE_filmstrip.png of key frames",
    )
    p.add_argument(
        "--steps-csv",
        metavar="FILE",
        help="write every step (true and measured start/end velocity, target, placement, status) as CSV",
    )
    p.set_defaults(run=_simulate)

    p = sub.add_parser(
        "noise-study", help="Case 2 at realistic noise: every controller at every state estimator"
    )
    p.add_argument("--seeds", type=int, default=100, metavar="N", help="seeds per cell (default 100)")
    p.add_argument(
        "--out", default="noise-results", metavar="DIR", help="output folder (default noise-results)"
    )
    p.add_argument(
        "--part",
        action="append",
        metavar="PART",
        help="run only this part: levels (every estimator), bias (COM bias and process noise), "
        "sigma_a (the Kalman filters' σ_a); repeatable (default: all three)",
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a field of the study's scenario, e.g. walker.backend=mypkg.sim:MyWalker",
    )
    p.add_argument(
        "--methods",
        action="append",
        metavar="NAME",
        help="controllers (names or package.module:Class), repeatable or comma-separated "
        "(default: every built-in controller but those equal to lip)",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=float,
        default=None,
        help="Dask LocalCluster worker processes (default: one per core); 0 runs in this process",
    )
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="use an existing Dask scheduler, e.g. tcp://host:8786"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument(
        "--limit",
        action="append",
        metavar="NAME=VALUE",
        help="raise a resource limit, e.g. task_timeout=7200",
    )
    p.set_defaults(run=_noise_study)

    p = sub.add_parser("calibrate", help="re-derive the sensor filter's time constant (Table I, Case 2, LIP)")
    p.set_defaults(run=_calibrate)

    p = sub.add_parser("scenarios", help="list the shipped scenarios with their descriptions")
    p.set_defaults(run=_scenarios)

    p = sub.add_parser("controllers", help="list the registered controllers: name, summary, module")
    p.set_defaults(run=_controllers)

    p = sub.add_parser(
        "robots", help="list the shipped humanoid robot specs: name, Menagerie model, z_c, T, w, scenarios"
    )
    p.set_defaults(run=_robots)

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
        help="controllers (names or package.module:Class), repeatable or comma-separated "
        "(default: every built-in controller)",
    )
    p.add_argument(
        "--seeds", type=float, default=100, help="seeds per scenario and controller (default: 100)"
    )
    p.add_argument("--out", default="benchmark-results", help="output directory (default: benchmark-results)")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=float,
        default=None,
        help="Dask LocalCluster worker processes (default: one per core); 0 runs in this process",
    )
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="use an existing Dask scheduler, e.g. tcp://host:8786"
    )
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a field of every scenario")
    p.add_argument(
        "--batch-size", type=float, default=1000, help="walkers per batch aimed at (default: 1000)"
    )
    p.add_argument(
        "--connect-timeout",
        type=float,
        default=5.0,
        metavar="SECONDS",
        help="how long to wait for the scheduler (default: 5)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--format", choices=FIGURE_FORMATS, default="png", help="plot file format (default: png)")
    p.add_argument(
        "--limit",
        action="append",
        metavar="NAME=VALUE",
        help="raise a resource limit, e.g. ticks=1e8, seeds, runs, run_bytes, batch_steps, workers, "
        "task_timeout (seconds a batch may run, default 3600)",
    )
    p.set_defaults(run=_benchmark)
    return parser


def _did_you_mean(exc: UnknownNameError) -> str:
    """The message of ``exc`` with the closest known name suggested, if one is close."""
    if not isinstance(exc.name, str):
        return str(exc)
    close = difflib.get_close_matches(exc.name, [k for k in exc.known if isinstance(k, str)], n=1, cutoff=0.6)
    if not close:
        return str(exc)
    return f"unknown {exc.kind} {exc.name!r}; did you mean {close[0]!r}? known: {', '.join(exc.known)}"


def main(argv=None) -> int:
    """Entry point of the ``footplace`` console script.

    Returns:
        0 on success, 2 for a user error (one line on stderr), 130 on Ctrl-C.
    """
    args = _parser().parse_args(argv)
    try:
        try:
            status = args.run(args)
            sys.stdout.flush()  # a closed pipe (``| head``) surfaces here, not at exit
            return status
        except UnknownNameError as exc:
            print(f"footplace: error: {_did_you_mean(exc)}", file=sys.stderr)
            return 2
        except FootplaceError as exc:
            print(f"footplace: error: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(f"footplace: interrupted ({args.command}); nothing more was written", file=sys.stderr)
            return 130
    except BrokenPipeError:
        # The reader went away (``footplace scenarios | head``): stop quietly.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
        return 141  # 128 + SIGPIPE, as a shell reports a command killed by a closed pipe


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
