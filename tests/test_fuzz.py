"""Fuzz the two ways a user configures a run: scenario TOML text and ``--set`` values.

Issue 9, "What it must show": whatever is written, the only outcomes are a
valid run or a one-line :class:`FootplaceError` (exit 2 at the command line,
one line on stderr), in bounded time, and no warning leaks. The examples are
derandomized (the suite's hypothesis profile, ``tests/conftest.py``); runs
are kept short by small step counts and a tick limit, and each example has a
deadline.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import tempfile
import warnings

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from footplace._validate import ResourceLimits
from footplace.cli import main
from footplace.errors import FootplaceError
from footplace.experiments import Scenario
from footplace.experiments.runner import build_batch, run_batch

LIMITS = ResourceLimits(ticks=5_000, memory_bytes=64 * 2**20, pushes=1_000)
"""Small enough that every accepted example runs in well under a second."""

METHODS = ["lip", "online", "raibert", "hlip", "lip_integral", "online_robust"]

FIELDS = {
    "walker": [
        "axes",
        "com_height",
        "step_time",
        "dt",
        "steps",
        "target_velocity",
        "initial_velocity",
        "initial_com_rel_stance",
        "reach",
        "step_width",
        "yaw_rate",
        "initial_stance_side",
        "replan_period",
        "replan_lead",
    ],
    "model": ["com_height", "filter_time_constant"],
    "sensor": ["snr_db", "lowpass_time_constant", "transport_delay", "com_position_bias", "sample_time"],
    "disturbance": [
        "push_count",
        "push_velocity",
        "push_window",
        "push_direction",
        "record_loss_probability",
    ],
    "command": ["kind", "times", "velocities"],
}
POLICY_FIELDS = {
    "online": ["k_vel", "k_fp", "gain_vel", "gain_fp", "reg_vel", "reg_fp", "side_offset", "nosuch"],
    "raibert": ["gain"],
    "hlip": ["double_support_time", "gain"],
    "lip_integral": ["integral_gain", "integral_limit"],
    "online_robust": ["gate_sigmas", "gate_floor", "max_rejections", "scale_window", "window"],
    "nosuch": ["k"],
}

# plausible values first (hypothesis favours the first branch), then edges and nonsense
plausible = st.sampled_from([0.0, 0.5, 1, 2, 0.001, 0.01, 0.1, 0.2, 1.2, 3, 6, 20.0, 40.0, -0.1])
numbers = st.one_of(
    plausible,
    st.sampled_from([1e-12, 1e-300, 1e300, 1e12, 10**9, 2**63, 10**30, math.inf, -math.inf, math.nan]),
    st.floats(-10.0, 10.0),
    st.integers(-10, 100),
)
scalars = st.one_of(numbers, st.booleans(), st.sampled_from(["0.5", "", "steps", "ramp", "constant", "lip"]))
values = st.one_of(plausible, scalars, st.lists(numbers, max_size=3), st.lists(scalars, max_size=2))


PLAUSIBLE = {
    "walker.com_height": [0.9, 1.2, 1.5],
    "walker.step_time": [0.3, 0.5, 0.6],
    "walker.dt": [0.005, 0.01],
    "walker.steps": [1, 2, 4],
    "walker.target_velocity": [0.0, 0.5, -0.3, 1.0],
    "walker.initial_velocity": [0.0, 0.2, 0.5],
    "walker.initial_com_rel_stance": [0.0, -0.1],
    "walker.reach": [0.5, 1.0, 2.0],
    "walker.replan_period": [0.0, 0.1],
    "walker.replan_lead": [0.0, 0.05],
    "model.com_height": [1.0, 1.2, 1.32],
    "model.filter_time_constant": [0.0, 0.005],
    "sensor.snr_db": [20.0, 40.0, 110.0, math.inf],
    "sensor.lowpass_time_constant": [0.0, 0.0062, 0.03],
    "sensor.transport_delay": [0.0, 0.01, 0.02],
    "sensor.com_position_bias": [0.0, 0.02, -0.03],
    "sensor.sample_time": [0.0, 0.01],
    "disturbance.push_count": [0, 1, 3],
    "disturbance.push_velocity": [0.1, 0.3],
    "disturbance.push_window": [[0.0, 1.0], [0.5, 2.0]],
    "disturbance.record_loss_probability": [0.0, 0.05, 0.5],
}
"""Values in the working range, drawn first so that a fair share of the examples runs."""


def value_for(key):
    """Three times in four a plausible value where one is listed, else anything."""
    if key not in PLAUSIBLE:
        return values
    return st.sampled_from([True, True, True, False]).flatmap(
        lambda plausible: st.sampled_from(PLAUSIBLE[key]) if plausible else values
    )


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    return "[" + ", ".join(toml_value(v) for v in value) + "]"


@st.composite
def scenario_texts(draw):
    lines = []
    if draw(st.booleans()):
        lines.append(f"seed = {toml_value(draw(st.one_of(st.integers(-5, 2**63 + 5), scalars)))}")
    if draw(st.booleans()):
        lines.append(f"name = {toml_value(draw(scalars))}")
    # keep most runs short: a small step count and a coarse tick unless drawn otherwise
    walker = {"steps": draw(st.sampled_from([1, 2, 3, 4])), "dt": draw(st.sampled_from([0.005, 0.01]))}
    for section, keys in FIELDS.items():
        table = dict(walker) if section == "walker" else {}
        for key in draw(st.lists(st.sampled_from(keys), max_size=3, unique=True)):
            table[key] = draw(value_for(f"{section}.{key}"))
        if draw(st.integers(0, 19)) == 7:
            table["unknown_key"] = 1
        if table:
            lines.append(f"[{section}]")
            lines += [f"{k} = {toml_value(v)}" for k, v in table.items()]
    for method in draw(st.lists(st.sampled_from(METHODS + ["nosuch"]), max_size=2, unique=True)):
        if method not in POLICY_FIELDS:
            continue
        lines.append(f"[policy.{method}]")
        for key in draw(
            st.lists(st.sampled_from(POLICY_FIELDS[method]), min_size=1, max_size=2, unique=True)
        ):
            lines.append(f"{key} = {toml_value(draw(values))}")
    text = "\n".join(lines) + "\n"
    if draw(st.integers(0, 9)) == 7:  # now and then, a mangled file
        cut = draw(st.integers(0, len(text)))
        text = text[:cut] + draw(st.sampled_from(["[", "= =", "\x00", '"', "[[walker]]", "é"])) + text[cut:]
    return text


def check_log(log) -> None:
    steps = log.velocity_final.shape[0]
    assert log.placement_clamped is None or log.placement_clamped.shape == log.status.shape
    assert log.status.shape[0] == steps
    for name in ("velocity_final", "placement", "alpha", "beta", "placement_realized"):
        assert np.isfinite(getattr(log, name)).all(), name


def one_line(text: str) -> None:
    assert text and "\n" not in text.strip() and "Traceback" not in text, text
    assert len(text) < 2000, text


@settings(max_examples=120, deadline=10_000, suppress_health_check=[HealthCheck.too_slow])
@given(text=scenario_texts(), method=st.sampled_from(METHODS))
def test_scenario_files_give_a_run_or_one_line_error(text, method):
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "fuzz.toml")
        with open(path, "w", encoding="utf-8") as file:
            file.write(text)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                scenario = Scenario.from_toml(path)
                log = run_batch(build_batch([scenario], method, limits=LIMITS))
            except FootplaceError as exc:
                one_line(str(exc))
                event(f"rejected: {type(exc).__name__}")
                return
    event("ran")
    check_log(log)


assignment_keys = st.one_of(
    st.sampled_from([f"{s}.{k}" for s, keys in FIELDS.items() for k in keys]),
    st.sampled_from([f"policy.{m}.{k}" for m, keys in POLICY_FIELDS.items() for k in keys]),
    st.sampled_from(
        ["seed", "name", "description", "walker", "policy.online", "nosuch.key", "", "walker.", "=.="]
    ),
)
assignment_values = st.one_of(
    values.map(toml_value),
    st.sampled_from(["", "abc", "[1, 2", "{a = 1}", "1e9", "-inf", "0x10", "99999999999999999999"]),
)
# the tick and step count are fixed last (later --set wins), so every accepted run is short
SHORT = ["--set", "walker.steps=20", "--set", "walker.dt=0.01"]  # simulate needs >= 20 steps


@settings(max_examples=120, deadline=10_000, suppress_health_check=[HealthCheck.too_slow])
@given(
    assignments=st.lists(st.tuples(assignment_keys, assignment_values), min_size=1, max_size=3),
    method=st.sampled_from(METHODS),
    scenario=st.sampled_from(["case1", "case3", "3d/case2", "sweeps/push_3x0p3"]),
)
def test_set_values_give_exit_0_or_2_with_one_line(assignments, method, scenario):
    argv = ["simulate", "--scenario", scenario, "--method", method]
    for key, value in assignments:
        argv += ["--set", f"{key}={value}"]
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        warnings.simplefilter("error")
        status = main(argv + SHORT)
    assert status in (0, 2), (argv, status, err.getvalue())
    event(f"exit {status}")
    if status == 2:
        one_line(err.getvalue())
        assert err.getvalue().startswith("footplace: error: ")
    else:
        assert err.getvalue() == "", err.getvalue()
