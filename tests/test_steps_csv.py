"""Every metric of ``simulate --json`` recomputed from ``--steps-csv`` alone (issue 14).

The recomputation below is written from the metric definitions (docs, the
``Metrics`` docstring) with its own code: it imports nothing from
``footplace.experiments.metrics``, reads only the CSV, and uses only the
definitions' constants (the last 10 steps, the ±1 cm/s band, at least 10
steps held for convergence).
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from footplace.cli import main

STEADY = 10  # steps of the steady-state and step-width windows; also the convergence tail
BAND = 0.01  # [m/s]


def read_steps(path):
    """The CSV as per-step arrays: ``(steps, d)`` per-axis columns, ``(steps,)`` per-step ones."""
    with open(path, newline="") as file:
        rows = list(csv.DictReader(file))
    axes = list(dict.fromkeys(r["axis"] for r in rows))
    steps = len(rows) // len(axes)

    def per_axis(name):
        return np.array(
            [
                [float(r[name]) if r[name] != "" else math.nan for r in rows[i :: len(axes)]]
                for i in range(len(axes))
            ]
        ).T  # (steps, d)

    first = rows[:: len(axes)]  # one row per step
    names = [n for n in rows[0] if n not in ("step", "axis")]
    per_step_names = (
        "time_end",
        "stance_side",
        "heading",
        "step_width",
        "status",
        "push_times",
        "record_lost",
    )
    out = {name: per_axis(name) for name in names if name not in per_step_names}
    out["time_end"] = np.array([float(r["time_end"]) for r in first])
    out["stance_side"] = np.array([int(r["stance_side"]) for r in first])
    out["heading"] = np.array([float(r["heading"]) for r in first])
    out["step_width"] = float(first[0]["step_width"])
    out["status"] = np.array([int(r["status"]) for r in first])
    out["push_times"] = [float(t) for r in first for t in r["push_times"].split()]
    assert len(out["time_end"]) == steps
    return out


def settled_from(norm, start, stop, min_tail=1):
    """First i in [start, stop) with norm[i..stop) inside the band, held ≥ min_tail steps; None if none."""
    for i in range(start, stop):
        if stop - i >= min_tail and all(abs(e) <= BAND for e in norm[i:stop]):
            return i
    return None


def recompute(s):
    """The ``simulate --json`` metrics from the CSV columns ``s``."""
    err_true = s["velocity_final_true"] - s["target_velocity"]  # (steps, d)
    err_meas = s["velocity_final_measured"] - s["target_velocity"]
    norm_true = np.sqrt((err_true**2).sum(axis=1))
    norm_meas = np.sqrt((err_meas**2).sum(axis=1))
    steps, d = err_true.shape
    time_end, step_time = s["time_end"], s["time_end"][0]
    down = [i for i in range(steps) if s["status"][i] != 0]
    fell = s["status"][-1] != 0
    out = {
        "falls": int(fell),
        "fall_step": down[0] + 1 if fell else None,
        "fall_time": float(time_end[down[0]]) if fell else None,
        "steps": steps,
        "alpha": list(s["alpha_1"][-1, :1]) + list(s["alpha_2"][-1, :1]) + list(s["alpha_3"][-1, :1]),
        "beta": list(s["beta_1"][-1, :1]) + list(s["beta_2"][-1, :1]) + list(s["beta_3"][-1, :1]),
    }
    tail = slice(steps - STEADY, steps)

    def unless_fell(value):
        return None if fell or value is None or not math.isfinite(value) else float(value)

    out["sse_true"] = unless_fell(norm_true[tail].mean())
    out["sse_measured"] = unless_fell(norm_meas[tail].mean())
    converged = settled_from(norm_true, 0, steps, min_tail=STEADY)
    out["convergence_time"] = unless_fell(None if converged is None else time_end[converged])
    gap = s["placement_realized"] - s["placement_ideal"]
    out["placement_error"] = unless_fell(np.sqrt((gap[tail] ** 2).sum(axis=1)).mean())
    if d == 2:
        for a, axis in enumerate("xy"):
            out[f"sse_true_{axis}"] = unless_fell(np.abs(err_true[tail, a]).mean())
            out[f"sse_measured_{axis}"] = unless_fell(np.abs(err_meas[tail, a]).mean())
            for name in ("alpha", "beta"):  # the coefficients per axis, named
                out[f"{name}_{axis}"] = [float(s[f"{name}_{j}"][-1, a]) for j in (1, 2, 3)]
        # w_n = s_n (−Δy_n + v̄_y T): Δy_n the next foothold's lateral offset in step n's frame
        widths = []
        for n in range(steps - 1):
            dx, dy = s["stance_foot"][n + 1] - s["stance_foot"][n]
            psi = s["heading"][n]
            lateral = -math.sin(psi) * dx + math.cos(psi) * dy
            mean_vy = (s["target_velocity"][n, 1] + s["target_velocity"][n + 1, 1]) / 2
            widths.append(s["stance_side"][n] * (-lateral + mean_vy * step_time))
        out["step_width_error"] = unless_fell(np.mean(np.abs(np.array(widths[-STEADY:]) - s["step_width"])))
    # events: the start of the last step of each run of sagittal command changes, and the pushes
    target = s["target_velocity"][:, 0]
    changed = [i > 0 and target[i] != target[i - 1] for i in range(steps)]
    events = [
        (i, i * step_time, "command")
        for i in range(steps)
        if changed[i] and not (i + 1 < steps and changed[i + 1])
    ]
    events += [(min(int(t // step_time), steps - 1), t, "push") for t in s["push_times"]]
    events.sort(key=lambda e: (e[1], e[0]))
    recoveries = []
    for j, (step, t, kind) in enumerate(events):
        nxt = events[j + 1] if j + 1 < len(events) else None
        stop = nxt[0] if nxt else steps
        if down and down[0] < stop:
            outcome, duration = "fell", max(time_end[down[0]] - t, 0.0)
        elif stop <= step:
            outcome, duration = "interrupted", nxt[1] - t
        else:
            i = settled_from(norm_true, step, stop)
            if i is not None:
                outcome, duration = "recovered", time_end[i] - t
            elif nxt:
                outcome, duration = "interrupted", nxt[1] - t
            else:
                outcome, duration = "failed", time_end[-1] - t
        recoveries.append({"kind": kind, "time": t, "step": step, "outcome": outcome, "duration": duration})
    out["recoveries"] = recoveries
    done = [r["duration"] for r in recoveries if r["outcome"] == "recovered"]
    failed = any(r["outcome"] == "failed" for r in recoveries)
    out["recovery_time"] = unless_fell(None if failed else max(done, default=0.0))
    return out


def simulate_json_and_csv(tmp_path, capsys, scenario, method, *sets):
    path = tmp_path / "steps.csv"
    args = ["simulate", "--scenario", scenario, "--method", method, "--json", "--steps-csv", str(path)]
    for assignment in sets:
        args += ["--set", assignment]
    assert main(args) == 0
    return json.loads(capsys.readouterr().out), read_steps(path)


NOT_METRICS = {"scenario", "method", "fall_reason", "alpha0", "beta0"}  # names, text and the nominal model


@pytest.mark.parametrize(
    "scenario, method, sets",
    [
        ("case4", "online", ()),
        ("3d/case2", "capture_point", ()),
        ("3d/lateral_push", "online_robust", ()),
        ("3d/turn", "lip_integral", ()),
        ("sweeps/command_steps", "lip_integral", ()),
        ("sweeps/push_3x0p3", "online", ("seed=3",)),
        ("sweeps/scale_z0p5_T0p6", "lip", ()),  # falls
        ("3d/diagonal_push", "online", ()),  # in the band from 27 s only: too late to count as converged
    ],
)
def test_every_json_metric_is_recomputed_from_the_steps_csv(tmp_path, capsys, scenario, method, sets):
    result, steps = simulate_json_and_csv(tmp_path, capsys, scenario, method, *sets)
    again = recompute(steps)
    assert set(result) - NOT_METRICS == set(again), set(result) ^ set(again)
    for key, value in again.items():
        if key == "recoveries":
            assert len(result[key]) == len(value)
            for ours, theirs in zip(result[key], value, strict=True):
                assert (ours["kind"], ours["step"], ours["outcome"]) == (
                    theirs["kind"],
                    theirs["step"],
                    theirs["outcome"],
                )
                assert ours["time"] == theirs["time"]  # written exactly
                assert ours["duration"] == pytest.approx(theirs["duration"], rel=1e-12, abs=1e-15)
        elif value is None:
            assert result[key] is None, key
        else:
            assert result[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key


def test_the_cases_cover_a_fall_pushes_command_changes_turning_and_no_oracle_gaps(tmp_path, capsys):
    """The parametrised cases above are not vacuous: each exercises what it is there for."""
    fallen, _ = simulate_json_and_csv(tmp_path, capsys, "sweeps/scale_z0p5_T0p6", "lip")
    assert fallen["falls"] == 1 and fallen["sse_true"] is None
    pushed, steps = simulate_json_and_csv(tmp_path, capsys, "sweeps/push_3x0p3", "online", "seed=3")
    assert len(steps["push_times"]) == 3 and {r["outcome"] for r in pushed["recoveries"]} >= {"recovered"}
    commanded, _ = simulate_json_and_csv(tmp_path, capsys, "sweeps/command_steps", "lip_integral")
    assert [r["kind"] for r in commanded["recoveries"]] == ["command", "command"]
    turned, steps = simulate_json_and_csv(tmp_path, capsys, "3d/turn", "lip_integral")
    assert np.ptp(steps["heading"]) > 1.0 and turned["step_width_error"] is not None
