"""The benchmark's unit of work: one controller on one batch of walkers.

A :class:`Task` is a controller and a list of (scenario point, seeds); it
runs as ONE vectorised batch of the walker (:func:`run_task`), one walker
per (point, seed). Walkers of a batch must share the step time, tick, step
count, reach, sensor sample time and policy options, so :func:`plan_tasks`
groups the points by those and packs each group into batches of about
``batch_size`` walkers: the walker's per-tick cost is nearly flat in the
batch size up to a few hundred walkers, so large heterogeneous batches cost
far less than one small batch per scenario. A walker's result depends only
on its own scenario and seed, never on its batch-mates, so the grouping
changes no number.

Each task carries a key: a SHA-256 of its full specification (controller,
every scenario field, seeds) and of the footplace simulation code
(:func:`code_fingerprint`). The key names the task's part file, so a resumed
sweep reuses a part only when it was computed from the same inputs by the
same code.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

import footplace
from footplace.benchmark.points import ScenarioPoint
from footplace.control.registry import plugin_fingerprint
from footplace.experiments.metrics import Metrics, evaluate
from footplace.experiments.runner import batch_key, build_batch, run_batch
from footplace.sim import Status
from footplace.sim.plugins import backend_fingerprint

__all__ = [
    "BOOLEAN_METRICS",
    "COLUMNS",
    "DEFAULT_BATCH_SIZE",
    "METRICS",
    "STATUS",
    "STRING_COLUMNS",
    "Task",
    "TaskResult",
    "code_fingerprint",
    "error_rows",
    "normalize",
    "plan_tasks",
    "run_task",
    "task_backends",
    "task_code",
]

FORMAT = 1
"""Version of the part-file layout; part of every task key."""

DEFAULT_BATCH_SIZE = 1000
"""Walkers per batch the planner aims at."""

STATUS = {
    Status.WALKING: "ok",
    Status.FALLEN: "fallen",
    Status.NONFINITE_PLACEMENT: "nonfinite",
    Status.UNSTABLE: "unstable",
}
"""Walker status code → the ``status`` column; a batch that raised gives ``"error"``."""

METRICS = tuple(f.name for f in dataclasses.fields(Metrics))
"""The per-seed metric columns, in :class:`~footplace.experiments.Metrics` order."""

BOOLEAN_METRICS = ("fell",)
"""Metric columns of nullable-boolean type (unknown after an error); the others are floats."""

STRING_COLUMNS = ("scenario", "sweep", "controller", "status", "error")
COLUMNS = (
    "scenario",  # the scenario point's name
    "sweep",  # its sweep, "" outside sweeps
    "sweep_value",  # the swept factor [SI], NaN if none
    "controller",  # the policy name
    "seed",  # walker seed (0 .. S-1)
    "status",  # ok | fallen | nonfinite | unstable | error
    "error",  # the exception of a failed batch, "" otherwise
    "com_height",  # true COM height z [m]
    "step_time",  # step time T [s]
    *METRICS,
)
"""The tidy table's columns: one row per scenario × controller × seed."""

# the simulation layers a result depends on (not benchmark/, plots/, cli.py)
_FINGERPRINTED = ("models", "estimation", "control", "sensing", "sim", "experiments")


@lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """SHA-256 of the footplace simulation sources, the version and numpy's version.

    Hashes every ``.py`` file and shipped ``.toml`` of the layers
    models … experiments: a result computed by other code never counts as
    already done, and a worker running other code is caught before a sweep.
    """
    root = Path(footplace.__file__).parent
    digest = hashlib.sha256(f"{footplace.__version__} numpy {np.__version__}".encode())
    files = [root / "_validate.py", root / "errors.py"]
    for package in _FINGERPRINTED:
        files += sorted((root / package).rglob("*.py")) + sorted((root / package).rglob("*.toml"))
    for file in files:
        if file.is_file():
            digest.update(file.relative_to(root).as_posix().encode() + b"\0" + file.read_bytes() + b"\0")
    return digest.hexdigest()


@dataclass(frozen=True)
class Task:
    """One controller on one batch of walkers.

    Attributes:
        method: registered policy name.
        points: the scenario points of the batch.
        seeds: per point, the seeds of its walkers.
        key: SHA-256 hex digest of the specification and the code.
    """

    method: str
    points: tuple[ScenarioPoint, ...]
    seeds: tuple[tuple[int, ...], ...]
    key: str

    @property
    def walkers(self) -> int:
        """Batch size."""
        return sum(len(s) for s in self.seeds)

    def describe(self) -> str:
        """The batch in words: ``lip batch lip-1a2b… (case1 seeds 0-2, case2 seeds 0-2)``."""
        spans = []
        for point, seeds in zip(self.points, self.seeds, strict=True):
            span = f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else f"{seeds[0]}"
            spans.append(f"{point.name} seeds {span}")
        shown = ", ".join(spans[:3]) + (f", … {len(spans) - 3} more" if len(spans) > 3 else "")
        return f"{self.method} batch {self.part_name.removesuffix('.parquet')} ({shown})"

    @property
    def part_name(self) -> str:
        """File name of the task's results under ``OUT/parts/``."""
        return f"{re.sub(r'[^A-Za-z0-9_.-]', '_', self.method)}-{self.key[:20]}.parquet"


@dataclass(frozen=True)
class TaskResult:
    """What a worker sends back.

    Attributes:
        key: the task's key.
        fingerprint: :func:`task_code` on the worker (footplace's code and the plug-in's).
        rows: column → list, one entry per walker (see :data:`COLUMNS`).
        error: ``""``, or the exception that failed the batch (then every
            row has status ``error``; such a result is never stored as a
            part, so a rerun retries it).
    """

    key: str
    fingerprint: str
    rows: dict
    error: str = ""

    @property
    def failed(self) -> bool:
        """The batch raised: its rows are error rows, not results."""
        return bool(self.error)


def task_code(method: str, backends=()) -> str:
    """The code a task runs: footplace's simulation code, the controller plug-in's and plug-in backends'.

    Args:
        method: the controller.
        backends: the ``walker.backend`` names of the task's scenarios (built-ins add nothing).
    """
    parts = [code_fingerprint(), plugin_fingerprint(method)]
    parts += [backend_fingerprint(name) for name in sorted(set(backends))]
    return "+".join(p for p in parts if p)


def task_backends(points) -> tuple[str, ...]:
    """The ``walker.backend`` names of ``points`` (scenario points), sorted."""
    return tuple(sorted({p.scenario.walker.backend for p in points}))


def _task_key(method: str, units, code: str) -> str:
    spec = {
        "format": FORMAT,
        "code": code,
        "method": method,
        "walkers": [
            [point.scenario.to_dict(), point.sweep, point.sweep_value, list(seeds)] for point, seeds in units
        ],
    }
    text = json.dumps(spec, sort_keys=True, allow_nan=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _batch_signature(point: ScenarioPoint, method: str):
    """Points with equal signatures can share a batch (:func:`footplace.experiments.runner.batch_key`)."""
    return batch_key(point.scenario, method)


def plan_tasks(
    points, methods, seeds, *, batch_size: int = DEFAULT_BATCH_SIZE, max_batch_steps: int | None = None
) -> list[Task]:
    """Split ``points × methods × seeds`` into batch tasks.

    Per method, points that can share a batch are grouped; each group's
    (point, seed-chunk) units are cut into ``ceil(walkers / batch_size)``
    contiguous tasks of nearly equal size (a unit is never split, so a task
    can exceed ``batch_size`` by up to half a unit).

    Args:
        points: :class:`ScenarioPoint` s.
        methods: policy names.
        seeds: the walker seeds run on every point.
        batch_size: walkers per task aimed at.
        max_batch_steps: at most this many walker-steps (walkers × walker.steps)
            per task, which bounds a batch's memory: a group of long runs is
            cut into smaller batches (the numbers do not change). None: no bound.
    """
    seeds = tuple(int(s) for s in seeds)
    tasks = []
    for method in methods:
        groups: dict[tuple, list] = {}
        for point in points:
            groups.setdefault(_batch_signature(point, method), []).append(point)
        for signature, group in groups.items():
            size = batch_size
            if max_batch_steps is not None:
                size = max(1, min(size, max_batch_steps // max(int(signature[2]), 1)))
            chunks = [seeds[i : i + size] for i in range(0, len(seeds), size)]
            units = [(point, c) for point in group for c in chunks]
            total = sum(len(c) for _, c in units)
            count = math.ceil(total / size)
            target = total / count
            parts: list[list] = [[] for _ in range(count)]
            done = 0
            for unit in units:
                index = min(int((done + len(unit[1]) / 2) // target), count - 1)
                parts[index].append(unit)
                done += len(unit[1])
            for part in parts:
                if part:
                    tasks.append(
                        Task(
                            method,
                            tuple(p for p, _ in part),
                            tuple(c for _, c in part),
                            _task_key(method, part, task_code(method, task_backends(p for p, _ in part))),
                        )
                    )
    return tasks


def _context_rows(task: Task) -> dict:
    rows = {name: [] for name in COLUMNS[:9]}
    for point, seeds in zip(task.points, task.seeds, strict=True):
        for seed in seeds:
            rows["scenario"].append(point.name)
            rows["sweep"].append(point.sweep)
            rows["sweep_value"].append(point.sweep_value)
            rows["controller"].append(task.method)
            rows["seed"].append(seed)
            rows["com_height"].append(point.scenario.walker.com_height)
            rows["step_time"].append(point.scenario.walker.step_time)
    return rows


def error_rows(task: Task, message: str) -> dict:
    """Rows reporting that ``task``'s batch failed with ``message``."""
    rows = _context_rows(task)
    n = task.walkers
    rows["status"] = ["error"] * n
    rows["error"] = [" ".join(message.split())] * n
    for name in METRICS:
        rows[name] = [None if name in BOOLEAN_METRICS else math.nan] * n
    return rows


def run_task(task: Task) -> TaskResult:
    """Simulate ``task`` as one batch and evaluate every walker.

    Never raises for a controller's fault: a walker frozen for a non-finite
    placement gets status ``nonfinite`` (the one per-seed status a run
    reports without failing); an exception from the batch (a controller
    bug, a MemoryError) gives a *failed* result: every walker of it status
    ``error`` and the exception's message, and :attr:`TaskResult.error` set.
    """
    scenarios = [point.scenario for point, seeds in zip(task.points, task.seeds, strict=True) for _ in seeds]
    seeds = np.array([s for chunk in task.seeds for s in chunk], dtype=np.int64)
    try:
        with np.errstate(all="ignore"):
            batch = build_batch(scenarios, task.method, seeds=seeds)
            log = run_batch(batch)
            metrics = evaluate(log, events=batch.push_times)
    except Exception as exc:  # a controller bug must not end the sweep, but fails the run
        message = " ".join(f"{type(exc).__name__}: {exc}".split())
        return TaskResult(
            task.key,
            task_code(task.method, task_backends(task.points)),
            error_rows(task, message),
            error=message,
        )
    rows = _context_rows(task)
    rows["status"] = [STATUS.get(int(code), f"status {int(code)}") for code in log.status[-1]]
    rows["error"] = [""] * task.walkers
    for name in METRICS:
        values = getattr(metrics, name)
        rows[name] = [bool(v) for v in values] if name in BOOLEAN_METRICS else values.astype(float).tolist()
    return TaskResult(task.key, task_code(task.method, task_backends(task.points)), rows)


def normalize(frame):
    """``frame`` with the tidy table's column order and dtypes."""
    frame = frame.loc[:, list(COLUMNS)].copy()
    for name in STRING_COLUMNS:
        frame[name] = frame[name].astype(str)
    frame["seed"] = frame["seed"].astype("int64")
    for name in ("sweep_value", "com_height", "step_time", *METRICS):
        frame[name] = frame[name].astype("boolean" if name in BOOLEAN_METRICS else "float64")
    return frame.reset_index(drop=True)
