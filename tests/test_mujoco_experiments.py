"""The MuJoCo biped as a first-class backend: scenarios, runner, every controller, rendering, benchmark.

Contracts: the ``[biped]``/``[gait]``/``[push]`` sections exist only with
``walker.backend = "mujoco"`` and agree with ``[walker]``; per-seed
variation comes from the walker's own seed; the placement the policy is
told is the one ``walker.placement_record`` names. Closed loop (few steps):
every shipped controller walks the planar and the 3D biped unchanged; a
benchmark of MuJoCo scenarios gives the same table in-process and on two
workers and resumes. Full walks are ``slow``.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from footplace.control import POLICIES, LipPolicy
from footplace.errors import ConfigError
from footplace.experiments import evaluate, list_scenarios, load_scenario, simulate
from footplace.experiments.scenario import Scenario

mujoco = pytest.importorskip("mujoco")

from footplace.experiments.runner import build_batch, run_batch  # noqa: E402
from footplace.sim import run_episode  # noqa: E402
from footplace.sim.mujoco import MujocoBackend  # noqa: E402

SHIPPED = [name for name in list_scenarios() if name.startswith("mujoco/")]


def mujoco_scenario(axes=2, steps=3, **sections):
    """A short MuJoCo walk at 0.3 m/s (3D: swaying between feet 0.2 m apart)."""
    walker = {"backend": "mujoco", "axes": axes, "steps": steps}
    if axes == 2:
        walker.update(
            target_velocity=[0.3, 0.0],
            initial_velocity=[0.3, 0.174],
            initial_com_rel_stance=[0.0, -0.1],
            step_width=0.2,
        )
    else:
        walker.update(target_velocity=0.3, initial_velocity=0.3)
    walker.update(sections.pop("walker", {}))
    return Scenario.from_dict({"walker": walker, **sections})


# -- scenario schema ----------------------------------------------------------
def test_shipped_mujoco_scenarios_load_with_per_seed_variation():
    assert len(SHIPPED) >= 16
    for name in SHIPPED:
        s = load_scenario(name)
        assert s.walker.backend == "mujoco" and s.biped is not None and s.gait is not None, name
        assert s.walker.steps <= 40, name  # benchmarked: moderate
        assert s.walker.initial_velocity_jitter > 0 and np.isfinite(s.sensor.snr_db), name
        if s.push is not None:
            assert s.push.window[1] > s.push.window[0], name
        assert Scenario.from_dict(s.to_dict()) == s, name


def test_the_walker_and_the_biped_state_shared_values_once():
    s = Scenario.from_dict({"walker": {"backend": "mujoco"}, "gait": {"com_height": 0.95}})
    assert s.walker.com_height == s.gait.com_height == s.model.com_height == 0.95
    assert s.walker.step_time == s.gait.step_time and s.walker.dt == s.biped.timestep
    s = Scenario.from_dict({"walker": {"backend": "mujoco"}, "model": {"com_height": 1.1}})
    assert (s.gait.com_height, s.model.com_height) == (1.0, 1.1)
    with pytest.raises(ConfigError) as err:
        Scenario.from_dict({"walker": {"backend": "mujoco", "step_time": 0.4}, "gait": {"step_time": 0.5}})
    assert err.value.field == "gait.step_time"


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"biped": {"torso_mass": 20.0}}, "biped"),
        ({"gait": {"swing_height": 0.05}}, "gait"),
        ({"push": {"force": 100.0}}, "push"),
        ({"walker": {"placement_record": "realized"}}, "walker.placement_record"),
        ({"walker": {"backend": "mujoco", "placement_record": "measured"}}, "walker.placement_record"),
        ({"walker": {"backend": "mujoco"}, "biped": {"torso_mass": -1.0}}, "biped.torso_mass"),
        ({"walker": {"backend": "mujoco"}, "biped": {"leg_length": 0.0}}, "biped.leg_length"),
        ({"walker": {"backend": "mujoco"}, "push": {"direction": 90.0}}, "push.direction"),
        ({"walker": {"backend": "mujoco"}, "disturbance": {"push_count": 1}}, "disturbance.push_count"),
        ({"walker": {"backend": "mujoco", "axes": 2, "yaw_rate": 0.2}}, "walker.yaw_rate"),
        (
            {"walker": {"backend": "mujoco", "initial_velocity_jitter": -0.1}},
            "walker.initial_velocity_jitter",
        ),
    ],
)
def test_bad_sections_name_their_field(data, field):
    with pytest.raises(ConfigError) as err:
        Scenario.from_dict(data)
    assert err.value.field == field


def test_overrides_reach_the_biped_and_refuse_it_on_the_lip_walker():
    s = mujoco_scenario()
    assert s.with_overrides(["biped.torso_mass=25"]).biped.torso_mass == 25
    with pytest.raises(ConfigError) as err:
        load_scenario("case1").with_overrides(["biped.torso_mass=25"])
    assert err.value.field == "biped"


# -- runner ------------------------------------------------------------------
def test_the_robot_knows_the_gaits_com_height_and_there_is_no_lip_oracle():
    s = mujoco_scenario(axes=1, steps=20)
    batch = build_batch([s], "lip")
    assert isinstance(batch.backend, MujocoBackend) and batch.backend.variant == "planar"
    np.testing.assert_array_equal(batch.robot.com_height, [s.gait.com_height])
    high = load_scenario("mujoco/3d_height_p10_v03")
    np.testing.assert_allclose(build_batch([high], "lip").robot.com_height, [1.1])
    log = run_batch(batch)
    assert log.placement_ideal is None
    assert np.isnan(evaluate(log).placement_error).all()


@pytest.mark.parametrize("axes", [1, 2])
def test_every_shipped_controller_walks_the_biped_unchanged(axes):
    s = mujoco_scenario(axes=axes, steps=3, walker={"initial_velocity_jitter": 0.02}, sensor={"snr_db": 60.0})
    for method in sorted(POLICIES):
        log = simulate([s, s], method, seeds=[0, 1])
        assert log.axes == axes, method
        assert not log.fallen.any(), method
        assert np.isfinite(log.velocity_final).all() and np.isfinite(log.placement).all(), method
        # the first step starts over the foot and speeds up; from the second on, about the command
        assert np.all(np.abs(log.velocity_final[1:, :, 0] - 0.3) < 0.1), (method, log.velocity_final[:, :, 0])


def test_per_seed_variation_comes_from_the_walkers_own_seed():
    s = load_scenario("mujoco/3d_push_lat100").with_overrides(["walker.steps=3"])
    pair = build_batch([s, s], "lip", seeds=[3, 4])
    starts = pair.backend.initial_velocity
    assert not np.allclose(starts[0], starts[1])  # initial state jitter
    times = pair.push_times[:, 0]
    assert times[0] != times[1] and np.all((times >= 4.0) & (times <= 4.4))  # push timing
    alone = build_batch([s], "lip", seeds=[4])
    np.testing.assert_array_equal(alone.backend.initial_velocity[0], starts[1])
    np.testing.assert_array_equal(alone.push_times[0], pair.push_times[1])
    # the sensor noise is per seed too: the same walker alone and in a batch gives the same run
    short = mujoco_scenario(steps=3, walker={"initial_velocity_jitter": 0.02}, sensor={"snr_db": 60.0})
    log_pair = simulate([short, short], "online", seeds=[3, 4])
    log_alone = simulate([short], "online", seeds=[4])
    np.testing.assert_array_equal(
        log_pair.measured_velocity_final[:, 1], log_alone.measured_velocity_final[:, 0]
    )
    assert not np.array_equal(log_pair.measured_velocity_final[:, 0], log_pair.measured_velocity_final[:, 1])


class _Spy(LipPolicy):
    """The LIP policy, keeping the placement of every record it is told."""

    name = "spy"

    def setup(self):
        self.told = []

    def observe(self, record, valid=None):
        self.told.append(np.array(record.placement))
        super().observe(record, valid)


@pytest.mark.parametrize("record", ["commanded", "realized"])
def test_the_policy_is_told_the_placement_the_scenario_records(record):
    s = mujoco_scenario(axes=2, steps=4, walker={"placement_record": record})
    batch = build_batch([s], "lip")
    spy = _Spy(batch.robot, n=1, axes=2)
    log = run_episode(batch.backend, spy, batch.sensor, batch.steps, batch.targets)
    told = np.array(spy.told[1:])  # the records of steps 1..: their placement began them
    expected = log.placement if record == "commanded" else log.placement_realized
    np.testing.assert_allclose(told, expected[: len(told)], rtol=0, atol=1e-12)
    other = log.placement_realized if record == "commanded" else log.placement
    assert np.abs(told - other[: len(told)]).max() > 1e-4  # the two really differ (swing landing error)


# -- rendering ---------------------------------------------------------------
def _gl_available():
    code = (
        "import os; os.environ.setdefault('MUJOCO_GL', 'egl')\n"
        "from footplace.sim.mujoco.render import _gl_context_class\n"
        "c = _gl_context_class()(8, 8); c.free()"
    )
    return subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=60).returncode == 0


def test_render_writes_a_video_and_a_filmstrip(tmp_path):
    if not _gl_available():
        pytest.skip("no offscreen OpenGL here")
    imageio = pytest.importorskip("imageio.v2")
    pytest.importorskip("imageio_ffmpeg")
    from footplace.sim.mujoco.render import FrameRecorder, check_render_target, write_render

    video, strip = check_render_target(str(tmp_path / "walk.mp4"))
    batch = build_batch([mujoco_scenario(steps=2)], "lip")
    recorder = FrameRecorder.attach(batch.backend, fps=10)
    run_batch(batch)
    # 0.8 s at 10 frames per second: the first controller update, then every 0.1 s
    np.testing.assert_allclose(recorder.times, [0.005, *np.arange(1, 9) / 10], atol=1e-9)
    assert write_render(batch.backend, recorder, video, strip, width=160, height=120, key_frames=4) == [
        video,
        strip,
    ]
    assert video.stat().st_size > 1000
    picture = imageio.imread(strip)
    assert picture.shape == (120, 4 * 160 + 3 * 4, 3)
    assert picture.std() > 5  # not a blank image
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.mp4", "walk_filmstrip.png"]


@pytest.mark.parametrize(
    ("target", "env", "message"),
    [
        ("missing/walk.mp4", {}, "does not exist"),
        ("walk.gif", {}, "must end in .mp4"),
        ("walk.mp4", {"MUJOCO_GL": "no-such-backend"}, "no OpenGL backend"),
    ],
)
def test_render_bad_target_or_no_gl_exits_2_with_one_line_before_any_work(tmp_path, target, env, message):
    import os

    cmd = [
        sys.executable,
        "-m",
        "footplace.cli",
        "simulate",
        "--scenario",
        "mujoco/3d_nominal_v03",
        "--method",
        "online",
        "--render",
        str(tmp_path / target),
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env={**os.environ, **env})
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "--render" in lines[0], out.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("backend", ["glfw", "osmesa"])
def test_render_with_glfw_or_osmesa_is_checked_before_the_run(tmp_path, backend):
    """Issue 17: glfw without a display ran to the end, then raised mujoco.FatalError; osmesa
    without its library gave the right line, then a GLContext.__del__ traceback."""
    import os

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = backend
    cmd = [sys.executable, "-m", "footplace.cli", "simulate", "--scenario", "mujoco/planar_nominal_v03"]
    cmd += ["--method", "lip", "--set", "walker.steps=20", "--render", str(tmp_path / "walk.mp4")]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
    assert "Traceback" not in out.stderr and "Exception ignored" not in out.stderr, out.stderr
    if out.returncode == 0:  # this machine renders offscreen with it
        assert (tmp_path / "walk.mp4").stat().st_size > 1000
        return
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "--render" in lines[0] and "no OpenGL backend" in lines[0], out.stderr
    assert list(tmp_path.iterdir()) == []
    if backend == "glfw":
        assert "DISPLAY" in lines[0] or "glfw" in lines[0].lower()


def test_render_needs_a_mujoco_scenario(tmp_path):
    from footplace.cli import main

    if not _gl_available():
        pytest.skip("no offscreen OpenGL here")
    assert (
        main(["simulate", "--scenario", "case1", "--method", "lip", "--render", str(tmp_path / "w.mp4")]) == 2
    )
    assert list(tmp_path.iterdir()) == []


# -- benchmark ---------------------------------------------------------------
def test_benchmark_groups_by_biped_and_gait():
    from footplace.benchmark.points import ScenarioPoint
    from footplace.benchmark.tasks import plan_tasks

    a = mujoco_scenario(steps=20)
    b = Scenario.from_dict(
        {**a.to_dict(), "name": "soft", "biped": {**a.to_dict()["biped"], "swing_hip_kp": 750.0}}
    )
    c = Scenario.from_dict(
        {**a.to_dict(), "name": "slip", "biped": {**a.to_dict()["biped"], "friction": 0.6}}
    )
    tasks = plan_tasks([ScenarioPoint(a), ScenarioPoint(b), ScenarioPoint(c)], ["lip"], [0, 1])
    assert len(tasks) == 3 and all(len(t.points) == 1 for t in tasks)


def test_benchmark_of_mujoco_scenarios_is_identical_on_two_workers_and_resumes(tmp_path):
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    pytest.importorskip("dask.distributed")
    import json

    from footplace.cli import main

    args = [
        "benchmark",
        "--scenarios",
        "mujoco/planar_push_fwd150,mujoco/3d_nominal_v03",
        "--methods",
        "lip,online",
        "--seeds",
        "2",
        "--set",
        "walker.steps=20",
        "--no-progress",
    ]
    assert main([*args, "--workers", "0", "--out", str(tmp_path / "local")]) == 0
    assert main([*args, "--workers", "2", "--out", str(tmp_path / "cluster")]) == 0
    local = pd.read_parquet(tmp_path / "local" / "results.parquet")
    cluster = pd.read_parquet(tmp_path / "cluster" / "results.parquet")
    assert len(local) == 2 * 2 * 2 and (local["status"] == "ok").all()
    pd.testing.assert_frame_equal(local, cluster, check_exact=True)
    assert main([*args, "--workers", "0", "--out", str(tmp_path / "local")]) == 0
    manifest = json.loads((tmp_path / "local" / "run.json").read_text())
    assert manifest["tasks"] > 0 and (manifest["computed"], manifest["resumed"]) == (0, manifest["tasks"])
    pd.testing.assert_frame_equal(
        local, pd.read_parquet(tmp_path / "local" / "results.parquet"), check_exact=True
    )


def test_alip_is_lip_on_the_biped_too():
    # with the point-mass momentum a policy can measure, ALIP's law is LIP's (control/alip.py)
    s = mujoco_scenario(steps=3)
    alip, lip = simulate(s, "alip"), simulate(s, "lip")
    np.testing.assert_allclose(alip.placement, lip.placement, rtol=0, atol=1e-9)


# -- full walks (slow) ---------------------------------------------------------
SEEDS = np.arange(4)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", ["mujoco/3d_nominal_v03", "mujoco/3d_nominal_v05", "mujoco/3d_height_p10_v05"]
)
def test_full_3d_walks_do_not_fall_and_online_beats_the_fixed_model(name):
    s = load_scenario(name)
    metrics = {}
    for method in ("lip", "capture_point", "alip", "online", "online_rls", "online_robust"):
        metrics[method] = evaluate(simulate([s] * len(SEEDS), method, seeds=SEEDS))
        assert not metrics[method].fell.any(), method
    for axis in ("sse_true_x", "sse_true_y"):
        lip = np.median(getattr(metrics["lip"], axis))
        for method in ("online", "online_rls"):
            assert np.median(getattr(metrics[method], axis)) < lip, (method, axis)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["3d_push_fwd150", "3d_push_back150", "3d_push_lat100"])
def test_the_best_online_variant_recovers_from_a_push_within_8_steps(name):
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parents[1] / "benchmarks"))
    from bench_mujoco import recovery_steps

    batch = build_batch([load_scenario(f"mujoco/{name}")] * len(SEEDS), "online_robust", seeds=SEEDS)
    log = run_batch(batch)
    steps = recovery_steps(log, batch.push_times)
    assert np.isfinite(steps).all() and steps.max() <= 8, steps


@pytest.mark.slow
@pytest.mark.parametrize("name", ["3d_push_fwd300", "3d_push_lat200"])
def test_online_variants_do_not_fall_after_the_big_pushes(name):
    s = load_scenario(f"mujoco/{name}")
    for method in ("lip", "online", "online_rls", "online_robust", "online_lag"):
        assert not simulate([s] * len(SEEDS), method, seeds=SEEDS).fallen.any(), method
