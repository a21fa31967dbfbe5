"""The realistic-noise study: Case 2 at robot-grade sensor noise, every controller at every knowledge level.

The paper ranks at 110 dB (σ_v = 1.4e-6 m/s); a robot's COM velocity estimate
is noisy to 1e-2 m/s or worse, 20-40 dB here. This study runs the paper's
Case 2 (exact model, the 6.2 ms filter) at several SNRs, for every
controller, in three parts (:data:`PARTS`):

* ``levels``: with each of the robot's state estimators (``[robot]
  state_estimator``: the same for every controller in a column — what the
  robot knows about itself is a property of the robot), planning once per
  step as the paper does and re-planning during the step;
* ``bias``: the two Kalman levels, re-planned, with Case 4's 1 cm COM reading
  bias (:data:`BIAS`) and with process noise in the walker
  (``walker.acceleration_std`` = :data:`PROCESS_STD`, unmodelled forces), each
  alone and both together;
* ``sigma_a``: the Kalman filters' σ_a (``robot.kalman_acceleration_std``)
  varied around its default (:data:`SIGMA_A`), with the bias and the process
  noise, for the controllers of :data:`SIGMA_A_METHODS`.

H-LIP without double support, and ALIP on the point-mass angular momentum,
are algebraically the LIP policy: they are left out (:data:`LEFT_OUT`).

For each cell: the median over seeds of the true and the measured
steady-state error (mean |ẋ_f − ẋ_d| over the last 10 steps, a fallen seed
counting as infinite), the fraction of seeds that converged (held ±1 cm/s to
the end, at least the last 10 steps) and the fall rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from footplace.control import POLICIES, SAME_AS_LIP
from footplace.errors import ConfigError
from footplace.experiments.metrics import evaluate
from footplace.experiments.runner import simulate
from footplace.experiments.scenario import Scenario, load_scenario
from footplace.experiments.tables import write_table_files
from footplace.sensing.estimators import ESTIMATORS

__all__ = [
    "NOISE_LEVELS",
    "PARTS",
    "NoiseJob",
    "NoiseStudy",
    "check_parts",
    "noise_study_jobs",
    "run_jobs_in_process",
    "run_noise_study",
]

NOISE_LEVELS = (20.0, 30.0, 40.0, 60.0)
"""SNRs of the study [dB]."""

REPLAN = (0.0, 0.05)
"""Re-planning periods compared [s] (0: once per step); re-planning stops 50 ms before touchdown."""

LEFT_OUT = SAME_AS_LIP
"""Controllers the study leaves out, and why: each would repeat the ``lip`` rows to rounding."""

PARTS = ("levels", "bias", "sigma_a")
"""The study's parts (see the module docstring)."""

BIAS = -0.01
"""The COM reading bias of the ``bias`` and ``sigma_a`` parts [m]: Case 4's."""

PROCESS_STD = 0.1
"""The walker's process noise σ_w of those parts [m/s²]: the Kalman filters' default σ_a, so matched."""

SIGMA_A = (0.01, 0.1, 1.0)
"""The Kalman filters' σ_a of the ``sigma_a`` part [m/s²] (0.1: the default)."""

SIGMA_A_METHODS = ("capture_point", "lip", "lip_integral", "online_robust")
"""The controllers of the ``sigma_a`` part: the best fixed models, the integrator, the robust estimator."""

KALMANS = ("kalman", "kalman_bias")
"""The estimators of the ``bias`` and ``sigma_a`` parts."""

DEFAULT_SIGMA_A = 0.1
"""The default of ``robot.kalman_acceleration_std`` [m/s²], the σ_a of every part but ``sigma_a``."""


@dataclass(frozen=True)
class NoiseStudy:
    """Rows of the study: one per cell (SNR, estimator, re-planning, bias, σ_w, σ_a) × controller."""

    rows: tuple[dict, ...]
    seeds: int
    parts: tuple[str, ...] = PARTS

    def _cells(self, **settings):
        return [r for r in self.rows if all(r[k] == v for k, v in settings.items())]

    def to_markdown(self) -> str:
        """The ``levels`` tables, then the ``bias`` and the ``sigma_a`` tables, for the parts that ran."""
        out = [
            f"Case 2, {self.seeds} seeds; median true SSE [m/s] (rank within the column) / converged %; "
            "a fallen seed counts as ∞.\n"
        ]
        out += self._levels_markdown()
        out += self._bias_markdown()
        out += self._sigma_markdown()
        return "\n".join(out) + "\n"

    def _levels_markdown(self):
        if "levels" not in self.parts:
            return []
        out = []
        base = {"bias": 0.0, "process_std": 0.0, "kalman_acceleration_std": DEFAULT_SIGMA_A}
        snrs = sorted({r["snr_db"] for r in self._cells(**base)}, reverse=True)
        for snr in snrs:
            for replan in sorted({r["replan_period"] for r in self._cells(**base, snr_db=snr)}):
                cell = self._cells(**base, snr_db=snr, replan_period=replan)
                levels = [e for e in ESTIMATORS if any(r["estimator"] == e for r in cell)]
                plan = "once per step" if replan == 0 else f"re-planned every {replan * 1e3:.0f} ms"
                out.append(f"\n### {snr:g} dB, {plan}\n")
                out += _ranked_table(cell, lambda r: r["estimator"], levels)
        return out

    def _bias_markdown(self):
        if "bias" not in self.parts:
            return []
        cell = self._cells(kalman_acceleration_std=DEFAULT_SIGMA_A, replan_period=REPLAN[-1])
        cell = [r for r in cell if r["estimator"] in KALMANS]
        conditions = sorted({(r["bias"], r["process_std"]) for r in cell}, key=lambda c: (c[0] != 0, c[1]))
        out = [
            "\n## Bias and process noise (re-planned every 50 ms)\n",
            f"Columns: the estimator, and what the walk adds to Case 2: b, a COM reading bias of {BIAS:g} m "
            f"(Case 4's); σ_w, process noise in the walker of {PROCESS_STD:g} m/s²; –, neither. "
            f"The Kalman filters' σ_a = {DEFAULT_SIGMA_A:g} m/s².\n",
        ]

        def label(estimator, bias, process):
            added = ", ".join(name for name, on in (("b", bias != 0), ("σ_w", process != 0)) if on)
            return f"`{estimator}`: {added or '–'}"

        def column(r):
            return label(r["estimator"], r["bias"], r["process_std"])

        for snr in sorted({r["snr_db"] for r in cell}, reverse=True):
            at = [r for r in cell if r["snr_db"] == snr]
            present = {column(r) for r in at}
            columns = [label(e, b, w) for e in KALMANS for b, w in conditions]
            out.append(f"\n### {snr:g} dB\n")
            out += _ranked_table(at, column, [c for c in columns if c in present])
        return out

    def _sigma_markdown(self):
        if "sigma_a" not in self.parts:
            return []
        cell = [r for r in self.rows if r["bias"] == BIAS and r["process_std"] == PROCESS_STD]
        sigmas = sorted({r["kalman_acceleration_std"] for r in cell})
        out = [
            f"\n## The Kalman filters' σ_a (re-planned, b = {BIAS:g} m, σ_w = {PROCESS_STD:g} m/s²)\n",
            "| controller | estimator | "
            + " | ".join(
                f"{snr:g} dB, σ_a = {s:g}"
                for snr in sorted({r["snr_db"] for r in cell}, reverse=True)
                for s in sigmas
            )
            + " |",
        ]
        snrs = sorted({r["snr_db"] for r in cell}, reverse=True)
        out.append("|---|---|" + "---:|" * (len(snrs) * len(sigmas)))
        for method in SIGMA_A_METHODS:
            for estimator in KALMANS:
                cells = []
                for snr in snrs:
                    for sigma in sigmas:
                        match = [
                            r
                            for r in cell
                            if (r["method"], r["estimator"], r["snr_db"], r["kalman_acceleration_std"])
                            == (method, estimator, snr, sigma)
                        ]
                        cells.append(_fmt(match[0]["true_median"]) if match else "")
                if any(cells):
                    out.append(f"| `{method}` | `{estimator}` | " + " | ".join(cells) + " |")
        return out

    def write(self, out_dir) -> list[Path]:
        """``noise.md``, ``noise.csv``, ``noise.json`` in ``out_dir``."""
        return write_table_files(out_dir, "noise", list(self.rows), self.to_markdown())


def _ranked_table(cell, column_of, columns):
    """Controllers × ``columns`` (the values of ``column_of(row)``), each cell ranked within its column."""
    methods = sorted({r["method"] for r in cell})
    ranks = {}
    for column in columns:
        ordered = sorted((r for r in cell if column_of(r) == column), key=lambda r: _key(r["true_median"]))
        for rank, r in enumerate(ordered, 1):
            ranks[(column, r["method"])] = rank
    out = ["| controller | " + " | ".join(columns) + " |", "|---|" + "---:|" * len(columns)]
    for method in methods:
        cells = []
        for column in columns:
            match = [r for r in cell if column_of(r) == column and r["method"] == method]
            if not match:
                cells.append("")
                continue
            r = match[0]
            fell = f" / {100 * r['fall_rate']:.0f} % fell" if r["fall_rate"] > 0 else ""
            cells.append(
                f"{_fmt(r['true_median'])} ({ranks[(column, method)]}) / {100 * r['converged']:.0f} %{fell}"
            )
        out.append(f"| `{method}` | " + " | ".join(cells) + " |")
    return out


def _key(value):
    return math.inf if value is None or not math.isfinite(value) else value


def _fmt(value) -> str:
    return "∞" if value is None or not math.isfinite(value) else f"{value:.2e}"


def _median(values, fell) -> float:
    return float(np.median(np.where(fell, np.inf, values)))


def _cells(parts, snrs, estimators, replan, methods):
    """The study's cells ``(settings, methods)``, each setting once (the parts share some)."""
    cells: dict[tuple, list] = {}

    def add(snr, estimator, period, bias, process, sigma_a, names):
        key = (float(snr), estimator, float(period), bias, process, sigma_a)
        cells.setdefault(key, [])
        cells[key] += [m for m in names if m not in cells[key]]

    kalmans = [e for e in KALMANS if e in estimators]
    for snr in snrs:
        if "levels" in parts:
            for estimator in estimators:
                for period in replan:
                    add(snr, estimator, period, 0.0, 0.0, DEFAULT_SIGMA_A, methods)
        if "bias" in parts:
            for estimator in kalmans:
                for bias, process in ((0.0, 0.0), (BIAS, 0.0), (0.0, PROCESS_STD), (BIAS, PROCESS_STD)):
                    add(snr, estimator, REPLAN[-1], bias, process, DEFAULT_SIGMA_A, methods)
        if "sigma_a" in parts:
            chosen = [m for m in SIGMA_A_METHODS if m in methods]
            for estimator in kalmans:
                for sigma in SIGMA_A:
                    add(snr, estimator, REPLAN[-1], BIAS, PROCESS_STD, sigma, chosen)
    return cells


def check_parts(parts) -> tuple[str, ...]:
    """``parts`` as a tuple, each one of :data:`PARTS`.

    Raises:
        ConfigError: a part that is not one of them (named ``--part``).
    """
    parts = tuple(parts)
    for part in parts:
        if part not in PARTS:
            raise ConfigError("--part", part, f"must be one of {', '.join(PARTS)}")
    return parts


@dataclass(frozen=True)
class NoiseJob:
    """One cell of the study for one controller: its settings, its scenario and the controller.

    Attributes:
        cell: the cell's settings (``snr_db``, ``estimator``, ``replan_period``,
            ``bias``, ``process_std``, ``kalman_acceleration_std``).
        scenario: the scenario of the cell (the base with the cell's ``--set`` s).
        method: the controller.
    """

    cell: dict
    scenario: Scenario
    method: str


def noise_study_jobs(
    snrs=NOISE_LEVELS,
    estimators=ESTIMATORS,
    replan=REPLAN,
    methods=None,
    scenario: str = "case2",
    parts=PARTS,
    overrides=(),
) -> list[NoiseJob]:
    """Every (cell, controller) of the study, in its table's order.

    ``overrides`` (``--set`` assignments) apply to the base scenario first,
    e.g. ``walker.backend=mypkg.sim:MyWalker`` to run the study on your own
    simulator; the process-noise rows are the LIP walker's and are left out
    on any other backend.

    Raises:
        ConfigError: ``parts`` names a part not in :data:`PARTS`, or an override is invalid.
    """
    parts = check_parts(parts)
    methods = sorted(set(POLICIES) - set(LEFT_OUT)) if methods is None else list(methods)
    base = load_scenario(scenario).with_overrides(list(overrides))
    jobs = []
    for (snr, estimator, period, bias, process, sigma_a), names in _cells(
        parts, snrs, estimators, replan, methods
    ).items():
        if process and base.walker.backend != "lip":
            continue  # walker.acceleration_std is the LIP walker's process noise
        sets = [
            f"sensor.snr_db={snr}",
            f'robot.state_estimator="{estimator}"',
            f"walker.replan_period={period}",
            "walker.replan_lead=0.05",
            f"sensor.com_position_bias={bias}",
            f"walker.acceleration_std={process}",
            f"robot.kalman_acceleration_std={sigma_a}",
        ]
        point = base.with_overrides(sets)
        cell = {
            "snr_db": snr,
            "estimator": estimator,
            "replan_period": period,
            "bias": bias,
            "process_std": process,
            "kalman_acceleration_std": sigma_a,
        }
        jobs += [NoiseJob(cell, point, method) for method in names]
    return jobs


def run_jobs_in_process(jobs, seeds: int) -> list[dict]:
    """Each job's per-seed metrics in this process: ``sse_true``, ``sse_measured``,
    ``convergence_time`` and ``fell``, ``(seeds,)`` arrays (one batch of ``seeds`` walkers a job)."""
    out = []
    for job in jobs:
        m = evaluate(simulate([job.scenario] * seeds, job.method, seeds=list(range(seeds))))
        out.append(
            {
                "sse_true": m.sse_true,
                "sse_measured": m.sse_measured,
                "convergence_time": m.convergence_time,
                "fell": m.fell,
            }
        )
    return out


def run_noise_study(
    seeds: int = 100,
    snrs=NOISE_LEVELS,
    estimators=ESTIMATORS,
    replan=REPLAN,
    methods=None,
    scenario: str = "case2",
    parts=PARTS,
    overrides=(),
    run_jobs=None,
) -> NoiseStudy:
    """Run the study (one batch of ``seeds`` walkers per cell and controller).

    Args:
        run_jobs: ``run_jobs(jobs, seeds) -> [metrics per job]`` (see
            :func:`run_jobs_in_process`, the default; the command line runs
            them as benchmark batches on Dask with a progress bar,
            :func:`footplace.benchmark.noise.dask_jobs_runner`).

    Raises:
        ConfigError: ``parts`` names a part not in :data:`PARTS`.
    """
    parts = check_parts(parts)
    jobs = noise_study_jobs(snrs, estimators, replan, methods, scenario, parts, overrides)
    results = (run_jobs or run_jobs_in_process)(jobs, seeds)
    rows = []
    for job, m in zip(jobs, results, strict=True):
        fell = np.asarray(m["fell"], dtype=bool)
        rows.append(
            {
                "scenario": scenario,
                **job.cell,
                "method": job.method,
                "true_median": _median(np.asarray(m["sse_true"], dtype=float), fell),
                "measured_median": _median(np.asarray(m["sse_measured"], dtype=float), fell),
                "converged": float(np.mean(np.isfinite(np.asarray(m["convergence_time"], dtype=float)))),
                "fall_rate": float(np.mean(fell)),
            }
        )
    return NoiseStudy(tuple(rows), seeds, parts)
