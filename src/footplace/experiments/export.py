"""A run's steps as a CSV file, so that anyone can recompute every metric.

Every metric of ``footplace simulate --json`` is a function of these columns
alone (tested by recomputing each of them from the file with its own code,
``tests/test_steps_csv.py``); the definitions are those of
:mod:`footplace.experiments.metrics`, with its constants: the last 10 steps
for the steady state and the step width, the ±1 cm/s band.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from footplace.sim import StepLog

__all__ = ["STEP_COLUMNS", "steps_table", "write_steps_csv"]

_PER_AXIS = (
    ("com_rel_stance_true", "com_rel_stance"),
    ("com_rel_stance_measured", "measured_com_rel_stance"),
    ("velocity_initial_true", "velocity_initial"),
    ("velocity_initial_measured", "measured_velocity_initial"),
    ("velocity_final_true", "velocity_final"),
    ("velocity_final_measured", "measured_velocity_final"),
    ("target_velocity", "target_velocity"),
    ("placement", "placement"),
    ("placement_realized", "placement_realized"),
    ("placement_ideal", "placement_ideal"),
    ("stance_foot", "stance_foot"),
)
_COEFFICIENTS = tuple(f"{name}_{j}" for name in ("alpha", "beta") for j in (1, 2, 3))
STEP_COLUMNS = (
    "step",
    "time_end",
    "axis",
    *(name for name, _ in _PER_AXIS),
    *_COEFFICIENTS,
    "stance_side",
    "heading",
    "step_width",
    "push_times",
    "status",
    "record_lost",
)
"""Columns of :func:`steps_table`: one row per step and axis.

Per axis: true and measured COM relative to the stance foot at the step's
start [m] and velocities at its start and end [m/s], the target of its end
[m/s], the placement planned during it (for step n+1, relative to the
measured COM) [m], the one realized (new stance foot − true COM) [m], the
oracle's ideal placement [m] (empty without an oracle), the stance foot
(world) [m], and the policy's α1..α3, β1..β3 while planning (its mirrored
frame). Per step, repeated on both axes: the stance side (+1 left, −1 right),
the step frame's heading ψ [rad], the commanded step width [m], the times
[s] of the pushes that began during the step (space-separated, empty if
none), the :class:`~footplace.sim.Status` after it and whether its record
was lost. Floats are written exactly (shortest round-trip form)."""


def steps_table(log: StepLog, walker: int = 0, *, step_width: float = 0.0) -> list[dict]:
    """Walker ``walker``'s steps as rows of :data:`STEP_COLUMNS` (axis ``x`` and, in 3D, ``y``).

    Row n is step n (see :data:`STEP_COLUMNS`).

    Args:
        log: the run.
        walker: which walker.
        step_width: the commanded step width w [m] (3D; the log does not carry it).
    """
    rows = []
    axes = "xy"[: log.axes]
    step_time = float(log.time_end[0])
    pushes = [] if log.push_times is None else [float(t) for t in log.push_times[walker] if np.isfinite(t)]
    pushes_in = {}
    for t in pushes:
        pushes_in.setdefault(min(int(t // step_time), len(log.time_end) - 1), []).append(t)
    for step in range(log.velocity_final.shape[0]):
        for a, axis in enumerate(axes):
            row = {"step": step, "time_end": float(log.time_end[step]), "axis": axis}
            for name, field in _PER_AXIS:
                values = getattr(log, field)
                row[name] = "" if values is None else float(np.asarray(values)[step, walker, a])
            for name, values in (("alpha", log.alpha), ("beta", log.beta)):
                for j in range(3):
                    row[f"{name}_{j + 1}"] = float(values[step, walker, a, j])
            row["stance_side"] = int(log.stance_side[step, walker])
            row["heading"] = float(log.heading[step])
            row["step_width"] = float(step_width)
            row["push_times"] = " ".join(repr(t) for t in pushes_in.get(step, []))
            row["status"] = int(log.status[step, walker])
            row["record_lost"] = bool(log.record_lost[step, walker])
            rows.append(row)
    return rows


def write_steps_csv(log: StepLog, path, walker: int = 0, *, step_width: float = 0.0) -> Path:
    """Write :func:`steps_table` to ``path`` (a temporary file renamed into place: whole or absent)."""
    path = Path(path)
    tmp = path.with_name(f".steps-{os.getpid()}.csv.tmp")  # short: ``path`` may be as long as a name can be
    try:
        with open(tmp, "w", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=list(STEP_COLUMNS))
            writer.writeheader()
            writer.writerows(steps_table(log, walker, step_width=step_width))
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
