"""A run's steps as a CSV file, so that anyone can recompute every metric."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from footplace.sim import StepLog

__all__ = ["STEP_COLUMNS", "steps_table", "write_steps_csv"]

_PER_AXIS = (
    ("velocity_initial_true", "velocity_initial"),
    ("velocity_initial_measured", "measured_velocity_initial"),
    ("velocity_final_true", "velocity_final"),
    ("velocity_final_measured", "measured_velocity_final"),
    ("target_velocity", "target_velocity"),
    ("placement", "placement"),
    ("placement_realized", "placement_realized"),
)
STEP_COLUMNS = ("step", "time_end", "axis", *(name for name, _ in _PER_AXIS), "status", "record_lost")
"""Columns of :func:`steps_table`: one row per step and axis (velocities [m/s], placements [m], time [s])."""


def steps_table(log: StepLog, walker: int = 0) -> list[dict]:
    """Walker ``walker``'s steps as rows of :data:`STEP_COLUMNS` (axis ``x`` and, in 3D, ``y``).

    Row n is step n: its start and end velocity (true and measured), the
    target of its end, the placement planned during it (for step n+1,
    relative to the measured COM) and the one realized, and the status after it.
    """
    rows = []
    axes = "xy"[: log.axes]
    for step in range(log.velocity_final.shape[0]):
        for a, axis in enumerate(axes):
            row = {"step": step, "time_end": float(log.time_end[step]), "axis": axis}
            for name, field in _PER_AXIS:
                row[name] = float(np.asarray(getattr(log, field))[step, walker, a])
            row["status"] = int(log.status[step, walker])
            row["record_lost"] = bool(log.record_lost[step, walker])
            rows.append(row)
    return rows


def write_steps_csv(log: StepLog, path, walker: int = 0) -> Path:
    """Write :func:`steps_table` to ``path`` (a temporary file renamed into place: whole or absent)."""
    path = Path(path)
    tmp = path.with_name(f".steps-{os.getpid()}.csv.tmp")  # short: ``path`` may be as long as a name can be
    try:
        with open(tmp, "w", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=list(STEP_COLUMNS))
            writer.writeheader()
            writer.writerows(steps_table(log, walker))
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
