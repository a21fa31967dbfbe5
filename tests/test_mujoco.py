"""The MuJoCo biped: its model, its low-level walking controller, its backend.

Physics facts, not "it runs": the stance leg holds the COM height, the stance
hip the torso, the swing foot lands where it was sent inside the contact
window, the LIP about the contact point with the whole-body COM height
predicts the step, a clamp is reported, the sensor chain moves the foothold.
Closed loops use the LIP placement law of :mod:`footplace.models` only.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from footplace.errors import ConfigError
from footplace.models import end_velocity, relative_placement_for_velocity, time_constant
from footplace.sensing import Bias, SensorChain
from footplace.sim.mujoco import BipedSpec, GaitSpec, biped_mjcf
from footplace.sim.mujoco._lazy import require_mujoco

mujoco = pytest.importorskip("mujoco")

from footplace.sim.backend import Backend, Status  # noqa: E402
from footplace.sim.mujoco import MujocoBackend, Push, compile_biped  # noqa: E402

GAIT = GaitSpec()
ORACLE_HEIGHT = GaitSpec(height_signal="oracle")  # the stance knee holds the true COM height
T_C = float(time_constant(GAIT.com_height))
STIFF_SWING = dict(swing_hip_kp=6000.0, swing_hip_kd=120.0, swing_knee_kp=30000.0, swing_knee_kd=400.0)
LATERAL_HALF_WIDTH = 0.1  # COM starts this far inside the stance foot (3D) [m]


def lateral_speed(step_time=GAIT.step_time, t_c=T_C, half_width=LATERAL_HALF_WIDTH):
    """End-of-step lateral speed of the symmetric LIP gait swaying ±half_width about the feet [m/s].

    y_f = y_0 cosh τ + ẏ_0 T_c sinh τ = y_0 with y_0 = −a, ẏ_0 = b ⇒ b = a (cosh τ − 1) / (T_c sinh τ).
    """
    tau = step_time / t_c
    return half_width * (np.cosh(tau) - 1.0) / (t_c * np.sinh(tau))


def make(variant="planar", n=1, speed=0.3, **kwargs):
    """A backend standing at the start of the periodic LIP gait at ``speed`` [m/s]."""
    if variant == "3d":
        kwargs.setdefault("initial_com_rel_stance", (0.0, -LATERAL_HALF_WIDTH))
        kwargs.setdefault("initial_velocity", (speed, lateral_speed()))
    else:
        kwargs.setdefault("initial_velocity", speed)
    return MujocoBackend(n, variant=variant, **kwargs)


def lip_placement(backend, sensor, speed):
    """Eq. (9) from the measured state, ẋ_f predicted by the LIP (eq. 2) with the COM height."""
    d = backend.axes
    out = sensor.output
    com_rel_stance = out[:d].T - backend.stance_foot()
    v_end = end_velocity(com_rel_stance, out[d:].T, backend.step_time, backend.t_c)
    target = np.zeros((backend.n, d))
    target[:, 0] = speed
    if d == 2:  # sway towards the next stance foot
        target[:, 1] = backend.state().stance_side * lateral_speed()
    return relative_placement_for_velocity(v_end, target, backend.step_time, backend.t_c)


def walk(backend, sensor, steps, speed, chunk=5):
    """Walk ``steps`` steps; returns per-tick COM height and torso tilt, and per-step reports."""
    heights, tilts, reports, end_velocities = [], [], [], []
    backend.reset(sensor)
    for _ in range(steps):
        placement = lip_placement(backend, sensor, speed)
        for _ in range(backend.ticks_per_step // chunk - 1):
            backend.advance(chunk, placement, sensor)
            heights.append(backend._read()[0][:, 2].copy())
            _, pitch, roll, _ = backend.robot.attitude()
            tilts.append(np.maximum(np.abs(pitch), np.abs(roll)))
        backend.touchdown(placement, sensor)
        reports.append(backend.last_touchdown)
        end_velocities.append(backend.velocity_end.copy())
    return np.array(heights), np.array(tilts), reports, np.array(end_velocities)


# ---------------------------------------------------------------- contracts


def test_package_imports_without_mujoco():
    """Importing the package and writing the MJCF need no mujoco; compiling names the extra."""
    code = (
        "import sys; sys.modules['mujoco'] = None\n"
        "import footplace.sim.mujoco as m\n"
        "m.biped_mjcf(m.BipedSpec(), '3d')\n"
        "try:\n"
        "    m.compile_biped()\n"
        "except Exception as e:\n"
        "    print(type(e).__name__, e.field)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "ConfigError walker.backend", out.stderr


def test_missing_mujoco_is_a_config_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(ConfigError) as err:
        require_mujoco()
    assert err.value.field == "walker.backend"
    assert "footplace[mujoco]" in str(err.value)


@pytest.mark.parametrize(
    ("record", "field", "value"),
    [
        ("biped", "torso_mass", -1.0),
        ("biped", "thigh_mass", 0.0),
        ("biped", "leg_length", 0.0),
        ("biped", "foot_radius", float("nan")),
        ("biped", "friction", -0.5),
        ("biped", "timestep", 0.0),
        ("biped", "knee_min", 0.1),
        ("biped", "shank_length", 0.9),
        ("biped", "hip_width", 0.5),
        ("gait", "step_time", -0.4),
        ("gait", "com_height", 0.0),
        ("gait", "contact_window", 0.005),
    ],
)
def test_bad_parameter_names_its_field(record, field, value):
    cls = BipedSpec if record == "biped" else GaitSpec
    with pytest.raises(ConfigError) as err:
        cls(**{field: value})
    assert err.value.field == f"{record}.{field}"


def test_gait_out_of_the_legs_reach_is_rejected_before_mujoco():
    with pytest.raises(ConfigError) as err:
        MujocoBackend(1, gait=GaitSpec(com_height=1.4))
    assert err.value.field in ("gait.reach", "gait.com_height")
    with pytest.raises(ConfigError) as err:
        MujocoBackend(1, gait=GaitSpec(control_period=0.0025))
    assert err.value.field == "gait.control_period"
    with pytest.raises(ConfigError) as err:
        MujocoBackend(1, placement_record="measured")
    assert err.value.field == "walker.placement_record"


def test_model_has_the_specified_masses_joints_and_options():
    spec = BipedSpec()
    for variant, root in (("planar", ("slide", "slide", "hinge")), ("3d", ("free",))):
        layout = compile_biped(spec, variant)
        model = layout.model
        assert model.opt.timestep == spec.timestep
        assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        torso = model.body("torso").id
        assert model.body_subtreemass[torso] == pytest.approx(spec.total_mass)
        assert 2.0 <= spec.leg_mass <= 3.0 and model.body_mass[torso] == pytest.approx(spec.torso_mass)
        kinds = {0: "free", 2: "slide", 3: "hinge"}
        types = [kinds[int(t)] for t in model.jnt_type]
        assert tuple(types[: len(root)]) == root
        assert model.joint("knee_left").type == mujoco.mjtJoint.mjJNT_SLIDE
        assert ("hip_roll" in layout.joints) == (variant == "3d")
        foot = model.geom("foot_left")
        assert foot.type == mujoco.mjtGeom.mjGEOM_SPHERE and foot.size[0] == spec.foot_radius
        assert foot.friction[0] == spec.friction
    assert 'integrator="implicitfast"' in biped_mjcf(spec, "3d")


def test_backend_satisfies_the_protocol():
    backend = make()
    assert isinstance(backend, Backend)
    assert backend.axes == 1 and make("3d").axes == 2
    assert backend.ticks_per_step == round(GAIT.step_time / BipedSpec().timestep)


# ---------------------------------------------------------------- physics facts


def test_planar_walk_holds_height_and_torso_and_lands_in_the_window():
    backend = make(n=2, speed=0.3, initial_velocity=np.array([[0.3], [0.25]]), gait=ORACLE_HEIGHT)
    heights, tilts, reports, v_end = walk(backend, SensorChain([], backend.dt), steps=5, speed=0.3)
    assert (backend.status == Status.WALKING).all()
    settled = heights[len(heights) // 5 :]
    assert np.abs(settled - GAIT.com_height).max() < 2e-3  # stance leg holds the COM height [m]
    assert tilts.max() < 0.01  # stance hip holds the torso upright [rad]
    window = (backend.step_time - GAIT.contact_window, backend.step_time)
    for report in reports:
        assert not report.contact_missed.any()
        assert ((report.contact_time >= window[0]) & (report.contact_time <= window[1])).all()
        assert np.abs(report.foothold_error).max() < 8e-3
    assert np.abs(v_end[-1, :, 0] - 0.3).max() < 0.02


def test_stiff_swing_gains_land_the_foot_within_5_mm_with_little_speed():
    backend = make(n=1, speed=0.5, biped=BipedSpec(**STIFF_SWING))
    _, _, reports, _ = walk(backend, SensorChain([], backend.dt), steps=4, speed=0.5)
    errors = np.array([np.abs(r.foothold_error).max() for r in reports])
    assert errors.max() < 5e-3, errors
    speeds = np.array([np.linalg.norm(r.landing_velocity, axis=1).max() for r in reports])
    assert speeds.max() < 0.2, speeds  # vs ≈ 2 × 0.5 m/s of a swing foot mid-step


def test_lip_about_the_contact_point_with_the_com_height_predicts_the_step():
    """The design facts: LIP pivot = stance contact point, mass = whole-body COM, height = its height."""
    backend = make("3d", speed=0.3)
    sensor = SensorChain([], backend.dt)
    backend.reset(sensor)
    errors_com, errors_hip = [], []
    for step in range(4):
        start = backend.state()
        hip_height = backend.robot.legs()[0, 0, 0, 0, 2]
        placement = lip_placement(backend, sensor, 0.3)
        backend.advance(backend.ticks_per_step - 1, placement, sensor)
        measured = backend.state().velocity
        remaining = backend.step_time - backend.dt
        with_com = end_velocity(start.com_rel_stance, start.velocity, remaining, backend.t_c)
        with_hip = end_velocity(start.com_rel_stance, start.velocity, remaining, time_constant(hip_height))
        if step >= 2:
            errors_com.append(np.abs(with_com - measured).max())
            errors_hip.append(np.abs(with_hip - measured).max())
        backend.touchdown(placement, sensor)
    assert max(errors_com) < 0.015  # m/s, in ≈ 0.3
    assert max(errors_com) < 0.5 * max(errors_hip)


def test_reported_com_is_mujocos_whole_body_com():
    backend = make("3d", speed=0.3)
    sensor = SensorChain([], backend.dt)
    backend.reset(sensor)
    backend.advance(123, lip_placement(backend, sensor, 0.3), sensor)
    data = backend._batch.get_data(0)
    model = backend.layout.model
    mujoco.mj_forward(model, data)
    mujoco.mj_subtreeVel(model, data)
    torso = model.body("torso").id
    masses = model.body_mass[1:, None]
    com = (masses * data.xipos[1:]).sum(axis=0) / masses.sum()
    np.testing.assert_allclose(sensor.output[:2, 0], com[:2], atol=1e-9)
    np.testing.assert_allclose(sensor.output[2:, 0], data.subtree_linvel[torso, :2], atol=1e-9)
    state = backend.state()
    foot = data.site_xpos[model.site("foot_left").id]
    np.testing.assert_allclose(state.stance_foot[0], foot[:2], atol=1e-12)
    assert state.stance_side[0] == 1


def test_3d_walk_holds_height_and_torso_and_sways():
    backend = make("3d", n=1, speed=0.3, gait=ORACLE_HEIGHT)
    heights, tilts, reports, v_end = walk(backend, SensorChain([], backend.dt), steps=5, speed=0.3)
    assert (backend.status == Status.WALKING).all()
    assert np.abs(heights[len(heights) // 5 :] - GAIT.com_height).max() < 2e-3
    assert tilts.max() < 0.03
    assert all(not r.contact_missed.any() for r in reports)
    lateral = v_end[:, 0, 1]
    assert (np.sign(lateral[1:]) == -np.sign(lateral[:-1])).all()  # sways side to side
    assert np.abs(np.abs(lateral[-2:]) - lateral_speed()).max() < 0.02
    assert np.abs(v_end[-1, 0, 0] - 0.3) < 0.02


@pytest.mark.parametrize("variant", ["planar", "3d"])
def test_the_stance_knee_holds_the_height_its_signal_gives(variant):
    """By default the kinematic estimate above the contact point; the oracle holds the true height.

    MuJoCo's soft contact lets the sphere foot sink a few millimetres, so
    the two differ by that much: the true COM sits that far below z_c when
    the robot holds its own estimate (measured 3.4-3.9 mm).
    """
    held = {}
    for signal in ("kinematic", "oracle"):
        backend = make(variant, n=1, speed=0.3, gait=GaitSpec(height_signal=signal))
        sensor = SensorChain([], backend.dt)
        backend.reset(sensor)
        true, kinematic = [], []
        for step in range(6):
            placement = lip_placement(backend, sensor, 0.3)
            for tick in range(backend.ticks_per_step // 5 - 1):
                backend.advance(5, placement, sensor)
                if step >= 2 and tick >= backend.ticks_per_step // 25:  # past the first fifth of the step
                    com_z = backend._read()[0][0, 2]
                    foot_z = backend.robot.legs()[0, 1, backend.stance_leg[0], 0, 2]
                    true.append(com_z)
                    kinematic.append(com_z - (foot_z - backend.robot.foot_height))
            backend.touchdown(placement, sensor)
        assert (backend.status == Status.WALKING).all()
        held[signal] = np.mean(true) - GAIT.com_height, np.mean(kinematic) - GAIT.com_height
    true_error, kinematic_error = held["kinematic"]
    assert abs(kinematic_error) < 1e-3 and -6e-3 < true_error < -2e-3
    true_error, kinematic_error = held["oracle"]
    assert abs(true_error) < 1e-3 and 2e-3 < kinematic_error < 6e-3


def test_unreachable_placement_is_clamped_and_reported():
    backend = make("3d", n=3, speed=0.3)
    sensor = SensorChain([], backend.dt)
    backend.reset(sensor)
    placement = lip_placement(backend, sensor, 0.3)
    placement[1] = (2.0, -0.1)  # far beyond reach
    placement[2] = (0.0, -0.6)
    realized = backend.touchdown(placement, sensor)
    recorded = backend.placement_recorded  # commanded, after the clamp
    report = backend.last_touchdown
    np.testing.assert_array_equal(report.clamped, [False, True, True])
    assert (backend.status == Status.WALKING)[0]
    assert np.linalg.norm(realized[1:], axis=1) == pytest.approx(GAIT.reach, abs=0.01)  # the foot got there
    assert np.linalg.norm(recorded[1:], axis=1) == pytest.approx(GAIT.reach)
    np.testing.assert_allclose(recorded[0], placement[0])
    np.testing.assert_allclose(report.requested, placement)
    np.testing.assert_allclose(
        recorded[1] / np.linalg.norm(recorded[1]), placement[1] / np.linalg.norm(placement[1])
    )


@pytest.mark.parametrize("record", ["commanded", "realized"])
def test_placement_record_option(record):
    backend = make(n=1, speed=0.3, placement_record=record)
    sensor = SensorChain([], backend.dt)
    backend.reset(sensor)
    placement = lip_placement(backend, sensor, 0.3)
    realized = backend.touchdown(placement, sensor)
    report = backend.last_touchdown
    np.testing.assert_allclose(report.commanded, placement)
    np.testing.assert_array_equal(report.realized, realized)
    np.testing.assert_allclose(realized, -backend.state().com_rel_stance, atol=1e-12)  # foot − true COM
    expected = report.commanded if record == "commanded" else report.realized
    np.testing.assert_array_equal(backend.placement_recorded, expected)
    assert 0 < np.abs(report.realized - report.commanded).max() < 0.01  # the swing leg's own error


def test_on_tick_reports_the_true_state_and_velocity_end_precedes_the_exchange():
    backend = make("3d", n=2, speed=0.3)
    sensor = SensorChain([], backend.dt)
    backend.reset(sensor)
    seen = []
    placement = lip_placement(backend, sensor, 0.3)
    backend.advance(7, placement, sensor, lambda tick, x, v: seen.append((tick, x.copy(), v.copy())))
    assert [t for t, _, _ in seen] == list(range(1, 8))
    state = backend.state()
    np.testing.assert_allclose(seen[-1][1], state.com_rel_stance.T, atol=1e-12)
    np.testing.assert_allclose(seen[-1][2], state.velocity.T, atol=1e-12)
    with pytest.raises(ConfigError):
        backend.advance(backend.ticks_per_step, placement, sensor)  # more than the step has left
    backend.touchdown(placement, sensor)
    assert backend.velocity_end.shape == (2, 2)
    np.testing.assert_allclose(backend.velocity_end, backend.state().velocity, atol=0.02)
    np.testing.assert_array_equal(backend.stance_side, [-1, -1])  # the right foot took over
    np.testing.assert_array_equal(backend.stance_leg, [1, 1])


def test_sensor_chain_ticks_every_tick_and_a_bias_moves_the_foothold():
    class Counting(SensorChain):
        ticks = 0

        def tick(self, signal):
            Counting.ticks += 1
            assert signal.shape == (2, 2)
            return super().tick(signal)

    bias = np.zeros((2, 2))
    bias[0, 1] = 0.02  # walker 1 reads its COM 2 cm ahead of where it is
    backend = make(n=2, speed=0.3)
    sensor = Counting([Bias(bias)], backend.dt)
    backend.reset(sensor)
    placement = np.full((2, 1), 0.1)
    backend.advance(37, placement, sensor)
    backend.touchdown(placement, sensor)
    assert Counting.ticks == backend.ticks_per_step
    realized = backend.last_touchdown.realized[:, 0]
    assert realized[1] - realized[0] == pytest.approx(0.02, abs=3e-3)


def test_push_changes_the_com_velocity_by_its_impulse():
    force, duration, mass = 150.0, 0.1, BipedSpec().total_mass
    pushes = [Push(time=np.array([1.0, 0.1]), duration=duration, force=np.array([[0.0], [force]]))]
    backend = make(n=2, speed=0.3, pushes=pushes)
    sensor = SensorChain([], backend.dt)
    backend.reset(sensor)
    before = backend.state().velocity[:, 0]
    backend.advance(100, np.full((2, 1), 0.06), sensor)  # t = 0.1 s, push starts on walker 1
    start = backend.state().velocity[:, 0]
    backend.advance(100, np.full((2, 1), 0.06), sensor)
    gained = backend.state().velocity[:, 0] - start
    assert before[0] == before[1]
    # the LIP accelerates both alike; the push adds F Δt / M on top
    assert gained[1] - gained[0] == pytest.approx(force * duration / mass, rel=0.15)
    with pytest.raises(ConfigError):
        make(n=1, pushes=[Push(0.1, 0.1, (0.0, 100.0))])  # lateral force on the planar model


def test_freeze_and_falls():
    backend = make(n=2, speed=0.3)
    sensor = SensorChain([], backend.dt)
    backend.reset(sensor)
    backend.freeze(np.array([True, False]))
    frozen = backend.state()
    backend.advance(50, np.full((2, 1), 0.06), sensor)
    after = backend.state()
    np.testing.assert_array_equal(after.com_rel_stance[0], frozen.com_rel_stance[0])
    assert after.velocity[0, 0] == 0.0 and after.com_rel_stance[1, 0] != frozen.com_rel_stance[1, 0]
    # a foothold far behind a fast walker: it falls (in 3 steps holding the true height, 5 its
    # kinematic estimate: it vaults on at 4.5 m/s before it tilts over), is marked, and stays finite
    backend = make(n=1, speed=0.6)
    backend.reset(sensor := SensorChain([], backend.dt))
    for _ in range(6):
        backend.touchdown(np.full((1, 1), -0.3), sensor)
    assert backend.status[0] == Status.FALLEN
    assert np.isfinite(backend.state().com_rel_stance).all()


def test_every_tick_control_walks_like_the_chunked_controller():
    """control_period = timestep runs the controller between mj_step1 and mj_step2 every tick."""
    results = []
    for period in (0.001, 0.005):
        backend = make(n=1, speed=0.3, gait=GaitSpec(control_period=period, height_signal="oracle"))
        heights, tilts, _, v_end = walk(backend, SensorChain([], backend.dt), steps=3, speed=0.3)
        assert np.abs(heights[len(heights) // 3 :] - GAIT.com_height).max() < 2e-3
        results.append(v_end[-1, 0, 0])
    assert results[0] == pytest.approx(results[1], abs=0.01)


# ---------------------------------------------------------------- long walks


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["planar", "3d"])
@pytest.mark.parametrize("speed", [0.3, 0.5])
def test_lip_walks_twenty_steps_near_the_target(variant, speed):
    backend = make(variant, n=2, speed=speed)
    _, tilts, reports, v_end = walk(backend, SensorChain([], backend.dt), steps=20, speed=speed)
    assert (backend.status == Status.WALKING).all()
    assert np.abs(v_end[-5:, :, 0] - speed).max() < 0.05 * speed + 0.01
    assert all(not r.contact_missed.any() for r in reports)


@pytest.mark.slow
def test_lip_recovers_from_forward_and_lateral_pushes():
    """300 N forward and 200 N lateral for 0.1 s, during step 4: no fall, back near v_d."""
    force = np.array([[300.0, 0.0], [0.0, 200.0]])  # walker 0 forward, walker 1 to the left [N]
    start = 4 * GAIT.step_time + 0.1
    backend = make("3d", n=2, speed=0.5, pushes=[Push(time=start, duration=0.1, force=force)])
    _, _, _, v_end = walk(backend, SensorChain([], backend.dt), steps=16, speed=0.5)
    assert (backend.status == Status.WALKING).all()
    assert np.abs(v_end[4, 0, 0] - 0.5) > 0.5  # the push did something
    assert np.abs(v_end[-3:, :, 0] - 0.5).max() < 0.03


# ---------------------------------------------------------------- foothold modes, instability


@pytest.mark.parametrize("foothold", ["predicted_com", "world"])
def test_the_foothold_is_re_aimed_every_update_or_fixed_where_it_was_planned(foothold):
    backend = make("3d", gait=GaitSpec(foothold=foothold))
    sensor = SensorChain([], backend.dt)
    backend.reset(sensor)
    placement = lip_placement(backend, sensor, 0.3)
    goals = []
    for _ in range(backend.ticks_per_step // 5 - 2):
        backend.advance(5, placement, sensor)
        goals.append(backend._goal.copy())
    goals = np.array(goals)
    spread = np.abs(goals - goals[0]).max()
    if foothold == "world":
        assert spread == 0.0  # planned once, held
        placement = placement + 0.01
        backend.advance(5, placement, sensor)  # a re-plan moves it
        assert np.abs(backend._goal - goals[0]).max() > 0.009
    else:
        assert spread > 1e-3  # the prediction moves as the step goes on
    last = backend._goal.copy()
    backend.touchdown(placement, sensor)
    report = backend.last_touchdown
    if foothold == "world":
        np.testing.assert_array_equal(report.foothold, last)  # held to the end
        # recorded: the goal relative to the COM measured at the exchange (not the commanded p)
        np.testing.assert_allclose(backend.placement_recorded, last - sensor.output[:2].T, rtol=0, atol=1e-15)
    else:
        np.testing.assert_array_equal(backend.placement_recorded, report.commanded)


def test_a_simulation_mujoco_resets_is_marked_unstable_and_frozen(tmp_path, monkeypatch, capfd):
    from footplace.sim.mujoco._lazy import WARNINGS

    monkeypatch.chdir(tmp_path)
    WARNINGS.clear()
    backend = make("planar", n=2)
    sensor = SensorChain([], backend.dt)
    backend.reset(sensor)
    backend._qvel[1, :] = 1e300  # walker 1 blows up; walker 0 walks on
    backend.advance(5, np.zeros((2, 1)), sensor)
    assert backend.status.tolist() == [Status.WALKING, Status.UNSTABLE]
    assert backend._frozen.tolist() == [False, True]
    # MuJoCo's warning is collected: no MUJOCO_LOG.TXT, nothing printed
    assert any("unstable" in w for w in WARNINGS)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    out, err = capfd.readouterr()
    assert "WARNING" not in out + err
