"""Fuzz the MuJoCo biped's sections ``[biped]``, ``[gait]``, ``[push]`` (issue 17).

Whatever is set there, ``footplace simulate --json`` on the biped has two
outcomes only, in bounded time and memory:

* exit 0, nothing on stderr (no MuJoCo "unstable simulation" warning, no
  Python warning), no MuJoCo warning collected by footplace either (it
  collects them while it steps, :data:`footplace.sim.mujoco._lazy.WARNINGS`)
  and an honest, finite result: JSON without NaN, either a fall with its
  step (not MuJoCo's reset of an unstable simulation), or finite
  steady-state errors;
* exit 2 and one line on stderr, ``footplace: error: FIELD=VALUE: reason``
  (or ``unknown FIELD 'NAME'; known: ...``).

An example still running at twice its time limit fails (:func:`time_limit`).

Values are drawn around each field's default (×10^k), at the edges (0,
negatives, 1e300, inf, nan) and as nonsense (strings, bools, lists). The fast
suite runs a handful of 20-step examples; ``-m slow`` runs many more. The
examples are derandomized (``tests/conftest.py``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import resource
import signal
import time

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.control import currently_in_test_context

pytest.importorskip("mujoco")

from footplace.cli import main  # noqa: E402
from footplace.sim.mujoco import BipedSpec, GaitSpec, PushSpec  # noqa: E402
from footplace.sim.mujoco._lazy import WARNINGS  # noqa: E402

SECTIONS = {"biped": BipedSpec(), "gait": GaitSpec(), "push": PushSpec(window=(1.0, 1.4))}
FIELDS = sorted(f"{section}.{f.name}" for section, spec in SECTIONS.items() for f in dataclasses.fields(spec))
SCENARIOS = ["mujoco/planar_nominal_v03", "mujoco/3d_nominal_v03", "mujoco/3d_push_lat100"]
SECONDS_PER_EXAMPLE = 20.0
"""A 20-step biped walk takes about 1 s here; an example that runs longer is a hang."""
MEMORY_PER_EXAMPLE = 512 * 2**20
"""The largest growth of the process's peak memory one example may cause [B]."""


def default(field: str):
    section, name = field.split(".")
    return getattr(SECTIONS[section], name)


def toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return (
            "nan"
            if math.isnan(value)
            else ("inf" if value > 0 else "-inf")
            if math.isinf(value)
            else repr(value)
        )
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml(v) for v in value) + "]"
    if isinstance(value, dict):  # an inline table
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml(v)}" for k, v in value.items()) + "}"
    if isinstance(value, str):
        return json.dumps(value)
    return str(value)


@st.composite
def assignment(draw):
    field = draw(st.sampled_from(FIELDS))
    base = default(field)
    kind = draw(st.sampled_from(["scaled", "scaled", "scaled", "edge", "nonsense"]))
    if kind == "scaled" and isinstance(base, (int, float)) and not isinstance(base, bool):
        factor = draw(st.sampled_from([0.1, 0.5, 2.0, 10.0, 100.0, 1e3, 1e6, -1.0]))
        value = (base or 1.0) * factor
        value = int(value) if isinstance(base, int) else value
    elif kind == "scaled" and isinstance(base, (list, tuple)):  # a tuple (push.window): move it
        shift = draw(st.sampled_from([0.0, 0.5, 3.0, -1.0]))
        value = [w + shift for w in base]
    elif kind == "scaled":  # a name (gait.foothold, gait.ankle): itself or a misspelling
        value = draw(st.sampled_from([base, base.upper(), f"{base}x", ""]))
    elif kind == "edge":
        value = draw(
            st.sampled_from([0, 0.0, -1e-9, 1e-300, 1e300, -1e300, math.inf, -math.inf, math.nan, 10**30])
        )
    else:
        value = draw(st.sampled_from(["1.0", True, [1.0, 2.0], [[1, 2], [3, 4]], [], "x", 2**64]))
    return field, toml(value)


def peak_rss() -> int:
    """The process's peak resident memory so far [B] (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


class Hang(BaseException):
    """An example still running at its time limit (a BaseException: no ``except Exception`` hides it)."""


@contextlib.contextmanager
def time_limit(seconds: float, what=""):
    """Raise :class:`Hang` in the block once it has run ``seconds`` [s] (a hang fails, never stalls)."""

    def hang(signum, frame):
        raise Hang(f"still running after {seconds:g} s: {what}")

    previous = signal.signal(signal.SIGALRM, hang)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def named_field(err: str) -> str:
    """The field a ``footplace: error:`` line names: ``FIELD=VALUE: ...`` or ``unknown FIELD 'NAME'; ...``."""
    text = err.removeprefix("footplace: error: ")
    if text.startswith("unknown ") and " " in text[len("unknown ") :]:
        return text[len("unknown ") :].split(" ", 1)[0]
    return text.split("=", 1)[0] if "=" in text else ""


def check(capfd, scenario, assignments, *, steps=20, seconds=SECONDS_PER_EXAMPLE):
    """Run ``footplace simulate --json`` with the ``(field, toml_value)`` assignments; assert the promise.

    Returns:
        ``(status, stderr)``: 0 and ``""``, or 2 and the one error line.
    """
    argv = ["simulate", "--scenario", scenario, "--method", "lip", "--json", "--set", f"walker.steps={steps}"]
    for field, value in assignments:
        argv += ["--set", f"{field}={value}"]
    capfd.readouterr()
    WARNINGS.clear()
    start, memory = time.perf_counter(), peak_rss()
    with time_limit(2 * seconds, argv):
        status = main(argv)
    elapsed, grown = time.perf_counter() - start, peak_rss() - memory
    out, err = capfd.readouterr()
    assert elapsed < seconds, (argv, elapsed)
    assert grown < MEMORY_PER_EXAMPLE, (argv, grown)
    assert status in (0, 2), (argv, status, err)
    if currently_in_test_context():  # also called from plain examples (tests/test_fuzz_humanoid.py)
        event(f"exit {status}")
    if status == 2:
        assert err.count("\n") == 1 and err.startswith("footplace: error: "), (argv, err)
        assert named_field(err) and "Traceback" not in err, err
        return status, err
    assert err == "", (argv, err)  # no MuJoCo warning (a silent reset), no Python warning
    assert not WARNINGS, (argv, list(WARNINGS))  # nor one footplace collected (also in a humanoid's start)
    result = json.loads(out, parse_constant=lambda name: pytest.fail(f"{name} in {argv}"))
    if result["falls"]:
        assert isinstance(result["fall_step"], int) and result["fall_reason"], result
        assert "unstable" not in result["fall_reason"], (argv, result["fall_reason"])  # MuJoCo reset it
    else:
        assert math.isfinite(result["sse_true"]) and math.isfinite(result["sse_measured"]), result
    return status, err


COMMON = {"suppress_health_check": [HealthCheck.function_scoped_fixture, HealthCheck.too_slow]}


@settings(max_examples=8, deadline=None, **COMMON)
@given(scenario=st.sampled_from(SCENARIOS), assignments=st.lists(assignment(), min_size=1, max_size=3))
def test_biped_gait_push_values_give_exit_0_or_2_with_one_line(
    scenario, assignments, capfd, tmp_path_factory
):
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(tmp_path_factory.mktemp("fuzz"))  # MuJoCo logs its warnings to ./MUJOCO_LOG.TXT
        check(capfd, scenario, assignments)


@pytest.mark.slow
@settings(max_examples=300, deadline=None, **COMMON)
@given(scenario=st.sampled_from(SCENARIOS), assignments=st.lists(assignment(), min_size=1, max_size=4))
def test_biped_gait_push_values_long(scenario, assignments, capfd, tmp_path_factory):
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(tmp_path_factory.mktemp("fuzz"))
        check(capfd, scenario, assignments)
