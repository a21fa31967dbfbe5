"""Configuration values that raised a traceback, warned, or named the wrong field (issue 17).

Each case is a value a user can type: at the command line it must be one
line on stderr naming the field the user set, exit 2, before any work (or a
run that exits 0 with nothing on stderr); in the API a typed
:class:`~footplace.errors.FootplaceError`. The MuJoCo inputs that made MuJoCo
reset an unstable simulation (and report it as a normal walk) are refused by
their ranges (:mod:`footplace.sim.mujoco.ranges`).
"""

from __future__ import annotations

import json
import time
import warnings

import numpy as np
import pytest

from footplace.control import LipPolicy
from footplace.errors import ConfigError
from footplace.experiments import load_scenario
from footplace.sensing import SensorChain
from footplace.sim import LipWalker, run_episode
from footplace.sim.mujoco import BipedSpec, GaitSpec, PushSpec
from footplace.sim.mujoco.ranges import MAX_SPEED

PLANAR = "mujoco/planar_nominal_v03"
SPATIAL = "mujoco/3d_nominal_v03"


@pytest.fixture(autouse=True)
def _runtime_warnings_are_errors():
    """A RuntimeWarning (overflow, invalid value) would reach stderr at the command line."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        yield


def simulate(cli, scenario, *assignments, method="lip", extra=()):
    """``footplace simulate`` of 20 steps in this process → (status, stdout, stderr)."""
    argv = ["simulate", "--scenario", scenario, "--method", method, "--set", "walker.steps=20"]
    for assignment in assignments:
        argv += ["--set", assignment]
    return cli(*argv, *extra)


# -- tracebacks that are one line now ------------------------------------------------
@pytest.mark.parametrize(
    ("scenario", "assignments", "field"),
    [
        ("case2", ["walker.steps=20.0"], "walker.steps=20.0"),
        ("case2", ["walker.axes=2.0"], "walker.axes=2.0"),
        ("case2", ["walker.initial_stance_side=1.0"], "walker.initial_stance_side=1.0"),
        (PLANAR, ["biped.torso_mass=[1,2]"], "biped.torso_mass=[1, 2]"),
        (PLANAR, ["gait.reach=[0.45]"], "gait.reach=[0.45]"),
        (PLANAR, ["gait.swing_height=[0.06,0.06]"], "gait.swing_height="),
        (PLANAR, ["biped.friction=[1.0,0.5]"], "biped.friction="),
        (PLANAR, ["biped.knee_min=[-0.3]"], "biped.knee_min=[-0.3]"),
        (PLANAR, ["push.window=[[1,2],[3,4]]"], "push.window="),
        (PLANAR, ["biped.gravity=1e9"], "biped.gravity="),
        (
            "case2",
            ['command.kind="steps"', "command.times=[[0,1]]", "command.velocities=[0.5]"],
            "command.times=",
        ),
        ("3d/case2", ["walker.step_width=1e300"], "walker.step_width=1e+300"),
    ],
)
def test_a_value_that_raised_is_one_line_naming_the_field(scenario, assignments, field, cli, one_error_line):
    start = time.perf_counter()
    status, out, err = simulate(cli, scenario, *assignments)
    one_error_line(status, err, field)
    assert "sensor.noise_std" not in err and "Warning" not in err
    assert out == "" and time.perf_counter() - start < 5  # before any work


@pytest.mark.parametrize(
    ("section", "line", "field"),
    [
        ("gait", 'step_time = "0.4"', "gait.step_time='0.4'"),
        ("gait", "com_height = true", "gait.com_height=True"),
        ("gait", "com_height = -1", "gait.com_height=-1"),
        ("biped", "timestep = [0.001]", "biped.timestep=[0.001]"),
        ("walker", 'step_time = "0.4"', "walker.step_time='0.4'"),
    ],
)
def test_a_value_shared_by_walker_and_biped_is_named_where_it_was_set(
    section, line, field, tmp_path, cli, one_error_line
):
    path = tmp_path / "biped.toml"
    walker = '[walker]\nbackend = "mujoco"\nsteps = 20\n'
    path.write_text(walker + (f"{line}\n" if section == "walker" else f"[{section}]\n{line}\n"))
    status, _, err = cli("simulate", "--scenario", str(path), "--method", "lip")
    one_error_line(status, err, field)


# -- MuJoCo inputs that made it reset the simulation: bounded before any work ----------------
@pytest.mark.parametrize(
    ("scenario", "assignment", "field"),
    [
        (PLANAR, "walker.initial_velocity=1e300", "walker.initial_velocity="),
        (PLANAR, "walker.initial_velocity_jitter=1e300", "walker.initial_velocity_jitter="),
        (PLANAR, "push.force=1e300", "push.force="),
        (PLANAR, "push.force=1e9", "push.force="),
        (PLANAR, "push.duration=1e300", "push.force="),
        (PLANAR, "biped.stance_height_kp=1e300", "biped.stance_height_kp="),
        (PLANAR, "biped.swing_hip_kp=1.5e6", "biped.swing_hip_kp="),
        (PLANAR, "biped.stance_height_kd=8e8", "biped.stance_height_kd="),
        (PLANAR, "biped.torso_depth=1e300", "biped.torso_depth="),
        (PLANAR, "biped.torso_height=400", "biped.torso_height="),
        (PLANAR, "biped.torso_com_above_hip=2e299", "biped.torso_com_above_hip="),
        (PLANAR, "gait.reach=4.5e299", "gait.reach="),
        (PLANAR, "gait.landing_speed=1e299", "gait.landing_speed="),
        (PLANAR, "push.count=100000000", "push.count="),
        (PLANAR, "push.count=10000", "push.count="),  # below the pushes limit, above the time limit
        (SPATIAL, "biped.torsional_friction=1e300", "biped.torsional_friction="),
        (SPATIAL, "biped.gravity=9810", "biped.gravity="),
    ],
)
def test_an_input_that_made_mujoco_unstable_is_refused_before_any_work(
    scenario, assignment, field, cli, one_error_line
):
    start = time.perf_counter()
    status, out, err = simulate(cli, scenario, assignment)
    one_error_line(status, err, field)
    assert "WARNING" not in err and out == ""
    assert time.perf_counter() - start < 5


@pytest.mark.parametrize(
    "assignments",
    [
        [f"walker.initial_velocity={MAX_SPEED:g}"],
        ["push.force=3500", "push.window=[1.0,1.4]"],  # 10 m/s on the 35 kg biped
        ["biped.stance_height_kp=1e7", "biped.stance_height_kd=3.5e5", "biped.gravity=100"],
    ],
)
def test_the_edge_of_the_mujoco_ranges_runs_without_a_warning(assignments, cli):
    status, out, err = simulate(cli, PLANAR, *assignments, extra=["--json"])
    assert status == 0 and err == "", err
    result = json.loads(out)
    assert result["falls"] == 1 or np.isfinite(result["sse_true"])


def test_the_shipped_biped_and_scenarios_lie_inside_the_ranges():
    BipedSpec(), GaitSpec(), PushSpec()  # noqa: B018 -- construction is the check
    for name in ("planar_nominal_v03", "3d_nominal_v03", "3d_push_fwd300", "3d_push_lat200"):
        load_scenario(f"mujoco/{name}")


# -- no warning on stderr at exit 0 --------------------------------------------------
@pytest.mark.parametrize(
    ("scenario", "assignment"),
    [
        ("case2", "walker.initial_velocity=1e300"),
        ("case2", "walker.initial_com_rel_stance=1e300"),
        ("3d/case2", "walker.initial_velocity=[1e300,1e300]"),
        ("3d/case2", "sensor.com_position_bias=[1e300,0]"),
    ],
)
@pytest.mark.parametrize("method", ["lip", "online"])
def test_an_absurd_but_finite_start_falls_without_a_warning(scenario, assignment, method, cli):
    status, out, err = simulate(cli, scenario, assignment, method=method, extra=["--json"])
    assert status == 0 and err == "", err
    assert json.loads(out)["falls"] == 1


# -- the benchmark: the same values, one line and exit 2 before any work ----------------
@pytest.mark.parametrize(
    ("scenarios", "assignment", "field"),
    [
        ("case1", "walker.steps=20.0", "walker.steps=20.0"),
        (PLANAR, "biped.gravity=1e9", "biped.gravity="),
        (PLANAR, "push.count=1000000", "push.count="),
    ],
)
def test_the_benchmark_refuses_them_in_one_line(scenarios, assignment, field, tmp_path, cli, one_error_line):
    pytest.importorskip("pandas")
    out = tmp_path / "out"
    start = time.perf_counter()
    status, _, err = cli(
        *["benchmark", "--scenarios", scenarios, "--methods", "lip", "--seeds", "1", "--workers", "0"],
        *["--set", assignment, "--no-progress", "--out", str(out)],
    )
    one_error_line(status, err, field)
    assert "TypeError" not in err and not out.exists()
    assert time.perf_counter() - start < 10


# -- the API ---------------------------------------------------------------------------
def episode(**changes):
    arguments = {
        "backend": LipWalker(),
        "policy": LipPolicy(),
        "sensor": SensorChain([], 0.001),
        "steps": 10,
        "target_velocity": 0.5,
    }
    arguments.update(changes)
    return run_episode(**arguments)


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"steps": 10**400}, "walker.steps="),
        ({"policy": None}, "policy="),
        ({"backend": None}, "backend="),
        ({"sensor": None}, "sensor="),
        ({"limits": "x"}, "limits="),
    ],
)
def test_run_episode_refuses_what_is_not_its_argument(changes, field):
    with pytest.raises(ConfigError) as info:
        episode(**changes)
    assert field in str(info.value) and "\n" not in str(info.value) and len(str(info.value)) < 300


def test_a_walker_with_more_heights_than_walkers_is_a_config_error():
    with pytest.raises(ConfigError, match="walker.com_height"):
        LipWalker(com_height=[1.0, 2.0])
