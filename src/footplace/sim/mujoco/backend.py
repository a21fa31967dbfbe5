"""The MuJoCo biped behind the backend protocol of :mod:`footplace.sim.backend`.

``n`` bipeds share one compiled model and run as one persistent
``mujoco.batch.Batch`` (one ``MjData`` per walker, stepped in C threads;
the servo gains are per-simulation model fields, ``Batch.expand``, so each
walker's legs switch between stance and swing gains independently).

The loop, every control period (``gait.control_period``, a whole number K of
1 ms ticks): the controller of :mod:`footplace.sim.mujoco.controller` reads
the state after ``mj_step1`` (positions, velocities and the position/velocity
sensors current) and sets each joint's servo target u, its rate u̇ and a
feed-forward force; MuJoCo's servos (implicit PD, ``implicitfast``) then
track u + u̇ (t − t_0) for K ticks, ``mj_step2`` of the first tick included.
K = 1 calls ``Batch.step(stage=mjSTAGE_VEL)`` per tick (``mj_step2``, then
``mj_step1`` of the next tick, the controller in between); K > 1 hands the
K-tick control sequence to ``Batch.rollout`` (C, no Python per tick). After
the chunk the true COM signal of every tick goes to the sensor chain, tick
by tick. The default K = 5 (a 200 Hz controller over 1 kHz servos) walks
like K = 1 (tested) at 3-5x its speed (``benchmarks/bench_mujoco.py``).

What the backend reports as the LIP quantities (checked in the tests):

* the LIP mass point is the whole-body COM, ``subtree_com`` of the root body,
  with its velocity from ``mj_subtreeVel`` (the ``subtreelinvel`` sensor);
* the LIP pivot (``stance_foot``) is the stance foot's contact point, the
  foot sphere's centre projected on the floor;
* the model height a policy should use is that COM's height, the gait's
  ``com_height``, which the stance leg holds (not the hip's height).

A step lasts exactly ``ticks_per_step`` ticks for every walker, so one
walker's motion does not depend on the others in its batch. Its swing foot
is planned to touch the floor ``touchdown_lead`` before the step's end; the
first contact inside the last ``contact_window`` of the step is the
touchdown (its time, place and speed go into :attr:`MujocoBackend.last_touchdown`);
the landed foot then holds still and support is exchanged at the step's end.
A contact before the window is a scuff and is ignored; no contact inside it
is reported as ``contact_missed`` (support is exchanged all the same).

Placement. ``placement`` (n, d) is the foothold relative to the *measured* COM
at the exchange: every tick the swing foot is steered to
g = x̂(T) + clamp(p), where x̂(T) is the LIP prediction, from the sensor
chain's current output, of the measured COM at the step's end (time
constant sqrt(com_height / g)); so the foot lands with ≈ zero horizontal
speed, and a COM reading error moves the real foothold, as on a robot.
|p| beyond ``gait.reach`` is clamped to it (``last_touchdown.clamped``).

The step's placement, ``placement_record``. :meth:`MujocoBackend.touchdown`
returns the realized placement, as the protocol says; the placement to
*record* as the step's p̃ (the regressor of eq. (20)) is
:attr:`MujocoBackend.placement_recorded`, set at every touchdown:

* ``"commanded"`` (default): the placement the swing leg was sent to, p after
  the reach clamp, in the measured-COM frame: the quantity the policy
  controls. The swing leg's own landing error (foot past its target) then
  shows in the next step's dynamics, where an estimator of the step-to-step
  map learns it (measured, 20 steps at 0.3 and 0.5 m/s, planar and 3D:
  online estimation ends within 6e-5 m/s of v_d).
* ``"realized"``: the new stance foot minus the *true* COM at the exchange,
  what :meth:`~MujocoBackend.touchdown` returns. Recording it takes the swing
  leg's landing bias out of what the estimator sees (measured: online ends
  at 0.954-0.958 v_d; the probe's biped: 0.84).

Both are always in :attr:`MujocoBackend.last_touchdown`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplace._validate import finite, non_negative, positive_int, whole_ratio
from footplace.errors import ConfigError
from footplace.models import time_constant
from footplace.sim.backend import Status, TrueState
from footplace.sim.mujoco._lazy import require_mujoco
from footplace.sim.mujoco.controller import leg_ik, min_jerk, swing_height, torso_attitude
from footplace.sim.mujoco.model import BipedModel, compile_biped
from footplace.sim.mujoco.spec import BipedSpec, GaitSpec

__all__ = ["MujocoBackend", "Push", "TouchdownReport", "PLACEMENT_RECORDS"]

PLACEMENT_RECORDS = ("commanded", "realized")
_LEFT, _RIGHT = 0, 1


@dataclass(frozen=True)
class Push:
    """A horizontal force on the torso, held for ``duration`` from ``time``.

    Applied at the torso's own centre of mass (``xfrc_applied``), in the world
    frame, x forward, y left.

    Attributes:
        time: start, since :meth:`MujocoBackend.reset` [s], scalar or ``(n,)``.
        duration: how long it is held [s], scalar or ``(n,)``.
        force: [N], ``(d,)`` or ``(n, d)``; e.g. ``(150.0,)`` forward (planar),
            ``(0.0, 100.0)`` to the left (3D).
    """

    time: object
    duration: object
    force: object


@dataclass(frozen=True)
class TouchdownReport:
    """What happened at the last support exchange, per walker.

    Attributes:
        requested: placement given to :meth:`MujocoBackend.touchdown`, ``(n, d)`` [m].
        commanded: the same after the reach clamp, ``(n, d)`` [m].
        realized: new stance foot − true COM at the exchange, ``(n, d)`` [m].
        clamped: the request exceeded ``gait.reach``, ``(n,)``.
        contact_time: first contact inside the window, since the step began
            [s], ``(n,)``; NaN if missed.
        contact_missed: no contact inside the window, ``(n,)``.
        foothold_error: foot contact point − swing target at the contact tick,
            ``(n, d)`` [m] (NaN if missed).
        landing_velocity: swing-foot centre velocity at contact, ``(n, 3)`` [m/s].
    """

    requested: NDArray[np.float64]
    commanded: NDArray[np.float64]
    realized: NDArray[np.float64]
    clamped: NDArray[np.bool_]
    contact_time: NDArray[np.float64]
    contact_missed: NDArray[np.bool_]
    foothold_error: NDArray[np.float64]
    landing_velocity: NDArray[np.float64]


# row-wise products, elementwise and summed in a fixed order: a walker's numbers never depend on
# its batch-mates (einsum, matmul and BLAS may sum differently for different batch sizes)
def _dot(a, b):
    """Row-wise dot product of ``(n, k)`` arrays → ``(n,)``."""
    out = a[:, 0] * b[:, 0]
    for i in range(1, a.shape[1]):
        out = out + a[:, i] * b[:, i]
    return out


def _rotate(rot, v):
    """R v per row: ``(n, 3, 3)``, ``(n, 3)`` → ``(n, 3)``."""
    return np.stack([_dot(rot[:, i, :], v) for i in range(3)], axis=1)


def _rotate_back(rot, v):
    """Rᵀ v per row: ``(n, 3, 3)``, ``(n, 3)`` → ``(n, 3)``."""
    return np.stack([_dot(rot[:, :, i], v) for i in range(3)], axis=1)


def _per_walker(field, value, n, width=None):
    arr = finite(field, value)
    shape = (n,) if width is None else (n, width)
    try:
        return np.array(np.broadcast_to(arr, shape), dtype=float)
    except ValueError:
        raise ConfigError(field, arr.tolist(), f"must broadcast to {shape}") from None


class MujocoBackend:
    """``n`` MuJoCo bipeds walking on flat ground, planar (d = 1) or 3D (d = 2).

    Args:
        n: walkers.
        variant: ``"planar"`` (sagittal x only) or ``"3d"`` (x forward, y left).
        biped: body, contact and gain parameters.
        gait: COM height, step time, swing trajectory, window, reach.
        initial_com_rel_stance: COM − stance foot at reset, ``(d,)`` or ``(n, d)`` [m].
        initial_velocity: COM velocity at reset, ``(d,)`` or ``(n, d)`` [m/s].
        pushes: :class:`Push` es applied during the run.
        placement_record: the step's placement :attr:`placement_recorded`
            holds, ``"commanded"`` or ``"realized"`` (module docstring).
        nthread: threads of the batch (0: all CPUs).

    Attributes (besides the protocol's ``n, axes, dt, step_time,
    ticks_per_step, status, stance_side, velocity_end``):
        stance_leg: ``(n,)`` physical stance leg, 0 left, 1 right (the
            planar model alternates legs too, but reports ``stance_side`` +1
            as the protocol asks for d = 1).
        placement_recorded: ``(n, d)`` the last step's placement per
            ``placement_record`` [m].
        last_touchdown: :class:`TouchdownReport` of the last exchange.
        on_control: None, or a callable ``on_control(backend)`` run after
            every controller update and its ticks (e.g. a
            :class:`~footplace.sim.mujoco.render.FrameRecorder`).
    """

    name = "mujoco"

    def __init__(
        self,
        n: int = 1,
        *,
        variant: str = "planar",
        biped: BipedSpec | None = None,
        gait: GaitSpec | None = None,
        initial_com_rel_stance=0.0,
        initial_velocity=0.0,
        pushes=(),
        placement_record: str = "commanded",
        nthread: int = 1,
    ):
        self.n = positive_int("n", n)
        self.biped = BipedSpec() if biped is None else biped
        self.gait = GaitSpec() if gait is None else gait
        if not isinstance(self.gait, GaitSpec):
            raise ConfigError("walker.gait", type(self.gait).__name__, "must be a GaitSpec")
        self.gait.check_fits(self.biped)
        if placement_record not in PLACEMENT_RECORDS:
            raise ConfigError(
                "walker.placement_record", placement_record, "must be 'commanded' or 'realized'"
            )
        self.placement_record = placement_record
        self.layout: BipedModel = compile_biped(self.biped, variant)
        self.variant = self.layout.variant
        self.axes = 2 if self.variant == "3d" else 1
        self.dt = float(self.biped.timestep)
        self.step_time = float(self.gait.step_time)
        ticks = whole_ratio(self.step_time, self.dt)
        if ticks is None:
            raise ConfigError(
                "gait.step_time", self.step_time, f"must be a whole multiple of biped.timestep={self.dt}"
            )
        self.ticks_per_step = ticks
        self.t_c = float(time_constant(self.gait.com_height, self.biped.gravity))
        d = self.axes
        self.initial_com_rel_stance = _per_walker(
            "walker.initial_com_rel_stance", initial_com_rel_stance, n, d
        )
        self.initial_velocity = _per_walker("walker.initial_velocity", initial_velocity, n, d)
        self._pushes = [self._check_push(i, p) for i, p in enumerate(pushes)]
        self.nthread = int(non_negative("walker.nthread", nthread))
        self.status = np.zeros(self.n, np.int8)
        self.stance_side = np.ones(self.n, np.int8)
        self.velocity_end = np.zeros((self.n, self.axes))
        self.placement_recorded = np.zeros((self.n, self.axes))
        self.last_touchdown: TouchdownReport | None = None
        self.on_control = None  # called as on_control(self) after every controller update (rendering)
        self._mujoco = require_mujoco()
        self._build_batch()

    # ------------------------------------------------------------------ setup
    @property
    def key(self) -> tuple:
        """Grouping key: walkers with equal keys can share one backend."""
        return (
            self.name,
            self.variant,
            self.dt,
            self.step_time,
            self.biped,
            self.gait,
            self.placement_record,
        )

    def _check_push(self, i, push):
        if not isinstance(push, Push):
            raise ConfigError(f"walker.pushes[{i}]", push, "must be a Push")
        start = _per_walker(f"walker.pushes[{i}].time", push.time, self.n)
        duration = _per_walker(f"walker.pushes[{i}].duration", push.duration, self.n)
        if np.any(duration < 0) or np.any(start < 0):
            raise ConfigError(f"walker.pushes[{i}]", push, "time and duration must be >= 0")
        force = _per_walker(f"walker.pushes[{i}].force", push.force, self.n, self.axes)
        return start, start + duration, force

    def _build_batch(self):
        mj = self._mujoco
        lay = self.layout
        self._batch = mj.batch.Batch(lay.model, nsim=self.n, nthread=self.nthread, persistent=True)
        b = self._batch
        self._qpos, self._qvel, self._ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self._xfrc = b.bind("xfrc_applied")
        self._sensordata = b.bind("sensordata")
        self._time = b.bind("time")
        self._stance = np.zeros(self.n, np.intp)
        self._frozen = np.zeros(self.n, bool)
        self._frozen_com = np.zeros((self.n, 3))
        self._prev_swing_torque = np.zeros((self.n, len(self.layout.joints)))
        self._actuator_force = b.bind("actuator_force")
        self._gain = b.expand("actuator_gainprm")
        self._bias = b.expand("actuator_biasprm")
        self._torso = lay.model.body("torso").id
        s = self.biped
        nj = len(lay.joints)
        # servo gains per leg joint and role, (role, j, 2) with role 0 stance, 1 swing
        stance = {
            "hip_roll": (s.torso_kp, s.torso_kd),
            "hip_pitch": (s.torso_kp, s.torso_kd),
            "knee": (s.stance_height_kp, s.stance_height_kd),
        }
        swing = {
            "hip_roll": (s.swing_hip_kp, s.swing_hip_kd),
            "hip_pitch": (s.swing_hip_kp, s.swing_hip_kd),
            "knee": (s.swing_knee_kp, s.swing_knee_kd),
        }
        self._role_gains = np.array([[stance[j] for j in lay.joints], [swing[j] for j in lay.joints]])
        self._nj = nj
        self._knee = nj - 1
        self._pitch = nj - 2
        sd = lay.sensor
        self._s_com, self._s_comv = sd["com"], sd["com_vel"]
        # sensordata columns of (kind: hip, foot) x (side) x (position, velocity) x xyz, (2, 2, 2, 3)
        self._legs_cols = np.array(
            [
                [
                    [
                        np.arange(sd[f"{kind}_{what}_{side}"].start, sd[f"{kind}_{what}_{side}"].stop)
                        for what in ("pos", "vel")
                    ]
                    for side in ("left", "right")
                ]
                for kind in ("hip", "foot")
            ]
        )
        self._s_touch = np.array([sd["touch_left"].start, sd["touch_right"].start])
        self._nbody = lay.model.nbody
        self._control_ticks = whole_ratio(self.gait.control_period, self.dt)
        if self._control_ticks is None:
            raise ConfigError(
                "gait.control_period",
                self.gait.control_period,
                f"must be a whole multiple of biped.timestep={self.dt}",
            )
        # leg COM distance from the hip along the leg at knee 0, and the masses the legs carry [m], [kg]
        m_leg = s.leg_mass
        self._leg_com = (
            s.thigh_mass * s.thigh_length / 2
            + s.shank_mass * (s.leg_length - s.shank_length / 2)
            + s.foot_mass * s.leg_length
        ) / m_leg
        self._lower_mass = s.shank_mass + s.foot_mass
        self._supported_mass = s.total_mass - self._lower_mass
        self._arange = np.arange(self.n)

    # ------------------------------------------------------------------ sensing
    def _read(self, sd=None):
        """Derived quantities from sensordata rows ``(n, nsensordata)`` (default: the current ones).

        Returns ``(com (n, 3), com_vel (n, 3), legs (n, 2 kind, 2 side, 2 pos/vel, 3), touch (n, 2))``;
        kind 0 is the hip, 1 the foot centre.
        """
        sd = self._sensordata if sd is None else sd
        return sd[:, self._s_com], sd[:, self._s_comv], sd[:, self._legs_cols], sd[:, self._s_touch]

    def _attitude(self):
        """Torso rotation (n, 3, 3), pitch, roll (n,) [rad] and world angular velocity (n, 3) [rad/s]."""
        q, v = self._qpos, self._qvel
        if self.variant == "3d":
            rot, pitch, roll = torso_attitude(q[:, 3:7])
            omega = _rotate(rot, v[:, 3:6])
        else:
            pitch = q[:, 2].copy()
            c, s = np.cos(pitch), np.sin(pitch)
            rot = np.zeros((self.n, 3, 3))
            rot[:, 0, 0], rot[:, 0, 2], rot[:, 1, 1], rot[:, 2, 0], rot[:, 2, 2] = c, s, 1.0, -s, c
            roll = np.zeros(self.n)
            omega = np.zeros((self.n, 3))
            omega[:, 1] = v[:, 2]
        return rot, pitch, roll, omega

    def _signals(self, sd):
        """True COM signals ``(ticks, 2 d, n)`` from sensordata ``(n, ticks, nsensordata)``.

        Rows: COM position per axis, then COM velocity per axis; a frozen walker
        reads at rest where it stopped.
        """
        d = self.axes
        sig = np.concatenate([sd[:, :, self._s_com][..., :d], sd[:, :, self._s_comv][..., :d]], axis=2)
        sig = np.ascontiguousarray(sig.transpose(1, 2, 0))  # (ticks, 2d, n)
        if self._frozen.any():
            sig[:, d:, self._frozen] = 0.0
            sig[:, :d, self._frozen] = self._frozen_com[self._frozen, :d].T
        return sig

    @staticmethod
    def _contact_point(foot):
        """Contact point of a sphere foot on the floor: its centre's horizontal position (z = 0)."""
        point = np.array(foot)
        point[..., 2] = 0.0
        return point

    # ------------------------------------------------------------------ protocol
    def reset(self, sensor) -> None:
        """Stand every walker on its left foot at its initial state; settle ``sensor``.

        The left foot is the stance foot at the world origin (3D: at y = +hip_width/2),
        the right foot on the floor beside it; the torso upright, the COM at
        ``com_height`` with the initial offset and velocity, both feet at rest.
        """
        self._check_sensor(sensor)
        mj = self._mujoco
        b = self._batch
        b.reset()
        data = mj.MjData(self.layout.model)
        for i in range(self.n):
            qpos, qvel = self._initial_state(data, self.initial_com_rel_stance[i], self.initial_velocity[i])
            self._qpos[i] = qpos
            self._qvel[i] = qvel
        self._ctrl[:] = 0.0
        self._xfrc[:] = 0.0
        self.status[:] = Status.WALKING
        self._frozen[:] = False
        self._stance = np.zeros(self.n, np.intp)  # left
        self._sync_sides()
        self.velocity_end[:] = 0.0
        self.placement_recorded[:] = 0.0
        self._set_role_gains(np.ones(self.n, bool))
        b.forward(stage=mj.mjtStage.mjSTAGE_VEL)
        self._prev_swing_torque[:] = 0.0
        self._begin_step()
        self._ticks_since_reset = 0
        sensor.reset(self._signals(self._sensordata[:, None, :])[0])

    def _sync_sides(self):
        self.stance_leg = self._stance.copy()
        if self.axes == 2:
            self.stance_side[:] = np.where(self._stance == _LEFT, 1, -1)
        else:
            self.stance_side[:] = 1

    def _check_sensor(self, sensor):
        if abs(sensor.dt - self.dt) > 1e-12:
            raise ConfigError("sensor.dt", sensor.dt, f"must equal walker.dt={self.dt}")

    def state(self) -> TrueState:
        """The true state now (copies): COM − stance contact point, COM velocity, stance foot, side."""
        com, comv, legs, _ = self._read()
        d = self.axes
        stance = self._contact_point(legs[self._arange, 1, self._stance, 0])[:, :d]
        com = np.where(self._frozen[:, None], self._frozen_com, com)
        comv = np.where(self._frozen[:, None], 0.0, comv)
        return TrueState(com[:, :d] - stance, comv[:, :d], stance, self.stance_side.copy())

    def stance_foot(self) -> NDArray[np.float64]:
        """Stance foot contact point, world ``(n, d)`` [m]: what the leg kinematics report."""
        legs = self._read()[2]
        return self._contact_point(legs[self._arange, 1, self._stance, 0])[:, : self.axes]

    def freeze(self, walkers) -> None:
        """Stop the dynamics of ``walkers`` (bool ``(n,)``): they are no longer stepped."""
        walkers = np.asarray(walkers, bool)
        newly = walkers & ~self._frozen
        if newly.any():
            self._frozen_com[newly] = self._read()[0][newly]
            self._frozen |= walkers

    def advance(self, ticks: int, placement, sensor, on_tick=None) -> None:
        """Advance ``ticks`` ticks within the current step, ticking ``sensor`` every tick.

        ``placement`` ``(n, d)`` [m] steers the swing foot (module docstring).
        ``on_tick(tick, com_rel_stance, velocity)``, if given, gets the true
        ``(d, n)`` state after every tick (``tick`` counted from reset).
        """
        left = self.ticks_per_step - self._tick
        if isinstance(ticks, bool) or not isinstance(ticks, (int, np.integer)) or not 0 <= ticks <= left:
            raise ConfigError("ticks", ticks, f"must be an integer that fits in the step ({left} left)")
        self._run(int(ticks), self._placement(placement), sensor, on_tick)

    def touchdown(self, placement, sensor, on_tick=None) -> NDArray[np.float64]:
        """Finish the step, exchange support; return the realized placement ``(n, d)`` [m].

        Runs the ticks left to ``ticks_per_step`` (the swing foot lands inside
        the contact window), then the swing foot becomes the stance foot.
        Sets :attr:`velocity_end` (before the exchange),
        :attr:`placement_recorded` (per ``placement_record``) and
        :attr:`last_touchdown`.
        """
        commanded = self._placement(placement)
        self._run(self.ticks_per_step - self._tick, commanded, sensor, on_tick)
        return self._exchange(commanded)

    # ------------------------------------------------------------------ internals
    def _placement(self, placement):
        try:
            p = np.array(np.broadcast_to(np.asarray(placement, dtype=float), (self.n, self.axes)))
        except (TypeError, ValueError):
            raise ConfigError("placement", placement, f"must broadcast to ({self.n}, {self.axes})") from None
        bad = (self.status == Status.WALKING) & ~np.isfinite(p).all(axis=1)
        if bad.any():
            self.status[bad] = Status.NONFINITE_PLACEMENT
            self.freeze(bad)
        p[~np.isfinite(p)] = 0.0
        norm = np.sqrt(_dot(p, p))
        self._requested = p.copy()
        self._clamped = norm > self.gait.reach
        scale = np.where(self._clamped, self.gait.reach / np.maximum(norm, 1e-300), 1.0)
        return p * scale[:, None]

    def _begin_step(self):
        legs = self._read()[2]
        self._liftoff = np.array(legs[self._arange, 1, 1 - self._stance, 0])  # (n, 3)
        self._landed = np.zeros(self.n, bool)
        self._contact_tick = np.full(self.n, -1)
        self._land_target = np.zeros((self.n, 3))
        self._land_point = np.full((self.n, 3), np.nan)
        self._land_velocity = np.full((self.n, 3), np.nan)
        self._target_at_contact = np.full((self.n, 3), np.nan)
        self._tick = 0
        self._index_roles()

    def _index_roles(self):
        """Per-walker columns of the step's stance and swing quantities (fixed within a step).

        One gather from ``sensordata`` (n, 21): COM, COM velocity, stance hip,
        stance foot, swing hip, swing hip velocity, swing foot; one from qpos
        and qvel (n, j): the stance leg's joints; and the permutation taking
        the controller's (n, 4 j) [stance servo, stance motor, swing servo,
        swing motor] to MuJoCo's actuator order.
        """
        lay, st, sw = self.layout, self._stance, 1 - self._stance
        cols = self._legs_cols  # (kind, side, pos/vel, 3)
        com = np.arange(self._s_com.start, self._s_com.stop)
        comv = np.arange(self._s_comv.start, self._s_comv.stop)
        self._gather = np.concatenate(
            [
                np.broadcast_to(com, (self.n, 3)),
                np.broadcast_to(comv, (self.n, 3)),
                cols[0, st, 0],
                cols[1, st, 0],
                cols[0, sw, 0],
                cols[0, sw, 1],
                cols[1, sw, 0],
            ],
            axis=1,
        )
        self._stance_qpos = lay.qpos_leg[st]  # (n, j)
        self._stance_qvel = lay.qvel_leg[st]
        order = np.concatenate(
            [lay.servo[st], lay.motor[st], lay.servo[sw], lay.motor[sw]], axis=1
        )  # (n, nu)
        self._to_actuators = np.argsort(order, axis=1)

    def _run(self, ticks, placement, sensor, on_tick=None):
        """Run ``ticks`` ticks in chunks of at most one control period."""
        while ticks > 0:
            chunk = min(ticks, self._control_ticks)
            self._chunk(chunk, placement, sensor, on_tick)
            ticks -= chunk

    def _chunk(self, ticks, placement, sensor, on_tick=None):
        """One controller update, then ``ticks`` physics ticks with extrapolated servo targets."""
        mj = self._mujoco
        ctrl, rate = self._controls(placement, sensor)
        active = ~self._frozen
        ids = None if active.all() else np.flatnonzero(active)
        pushes = self._push_forces(ticks) if self._pushes else None
        if ticks == 1 and pushes is None:
            # every tick: this is mj_step2 with the new controls, then mj_step1 of the next tick
            self._ctrl[:] = ctrl
            if ids is None or ids.size:
                self._batch.step(ids=ids, stage=mj.mjtStage.mjSTAGE_VEL)
            records = self._sensordata[:, None, :]
        else:
            lag = np.arange(ticks) * self.dt  # (ticks,)
            sequence = ctrl[:, None, :] + rate[:, None, :] * lag[None, :, None]  # (n, ticks, nu)
            spec = int(mj.mjtState.mjSTATE_CTRL)
            if pushes is not None:
                spec |= int(mj.mjtState.mjSTATE_XFRC_APPLIED)
                sequence = np.concatenate([sequence, pushes], axis=2)
            rows = sequence if ids is None else sequence[ids]
            records = np.repeat(self._sensordata[:, None, :], ticks, axis=1)  # frozen walkers hold
            if rows.shape[0]:
                rec = self._batch.rollout(
                    ticks, control=rows, control_spec=spec, record=("sensordata",), ids=ids
                )
                self._batch.forward(ids=ids, stage=mj.mjtStage.mjSTAGE_VEL)
                # rollout records each substep's sensors at its start (ticks 1 .. ticks − 1);
                # the last tick's are the current ones, after forward
                sel = slice(None) if ids is None else ids
                records[sel, : ticks - 1] = rec["sensordata"][:, 1:]
                records[sel, ticks - 1] = self._sensordata[sel]
            self._ctrl[:] = sequence[:, -1, : self.layout.nu]
        self._prev_swing_torque = self._actuator_force_swing()
        true_states = None if on_tick is None else self._true_states(records)
        for j, signal in enumerate(self._signals(records)):
            sensor.tick(signal)
            self._ticks_since_reset += 1
            if on_tick is not None:  # after the sensor's tick, as if the chunk ran tick by tick
                on_tick(self._ticks_since_reset, *true_states[j])
        first = self._tick
        self._tick += ticks
        self._detect_contact(records, first)
        self._detect_falls()
        if self.on_control is not None:
            self.on_control(self)

    def _true_states(self, records):
        """The true ``(com_rel_stance (d, n), velocity (d, n))`` of every tick of a chunk."""
        d, ar = self.axes, self._arange
        frozen = self._frozen[:, None]
        states = []
        for j in range(records.shape[1]):
            com, comv, legs, _ = self._read(records[:, j])
            stance = legs[ar, 1, self._stance, 0, :d]
            com = np.where(frozen, self._frozen_com[:, :d], com[:, :d])
            comv = np.where(frozen, 0.0, comv[:, :d])
            states.append(((com - stance).T, comv.T))
        return states

    def _actuator_force_swing(self):
        force = self._actuator_force
        lay = self.layout
        sw = 1 - self._stance
        rows = self._arange[:, None]
        return force[rows, lay.servo[sw]] + force[rows, lay.motor[sw]]

    def _push_forces(self, ticks):
        """xfrc_applied for the next ``ticks`` ticks, ``(n, ticks, 6 nbody)``."""
        t = self._time.reshape(self.n)[:, None] + np.arange(ticks)[None, :] * self.dt  # (n, ticks)
        total = np.zeros((self.n, ticks, self.axes))
        for start, end, force in self._pushes:
            on = (t >= start[:, None] - 1e-12) & (t < end[:, None] - 1e-12)
            total += on[..., None] * force[:, None, :]
        xfrc = np.zeros((self.n, ticks, self._nbody, 6))
        xfrc[:, :, self._torso, : self.axes] = total
        return xfrc.reshape(self.n, ticks, -1)

    def _swing_target(self, placement, sensor, stance_foot):
        """World swing-foot target and rate, (n, 3) each [m], [m/s] (trajectory of :class:`GaitSpec`).

        The horizontal goal is g = x̂(T) + p, with x̂(T) the measured COM at the
        step's end predicted by eq. (1) about the stance contact point,
        x̂ − p* = (x̃ − p*) cosh τ + x̃̇ T_c sinh τ, τ = (T − t) / T_c.
        """
        g = self.gait
        d = self.axes
        t = self._tick * self.dt  # one clock for the batch: scalar maths
        land = self.step_time - g.touchdown_lead
        tau = max(self.step_time - t, 0.0) / self.t_c
        stance = stance_foot[:, :d]  # the contact point's horizontal position
        out = sensor.output
        goal = stance + (out[:d].T - stance) * math.cosh(tau) + out[d:].T * (self.t_c * math.sinh(tau))
        goal += placement  # (n, d) world
        blend, rate = min_jerk(t / land)
        z, dz = swing_height(t, land, self.biped.foot_radius, g.swing_height, g.landing_speed)
        reach = goal - self._liftoff[:, :d]
        target = self._liftoff.copy()
        target[:, :d] += reach * float(blend)
        target[:, 2] = float(z)
        target_rate = np.zeros((self.n, 3))
        target_rate[:, :d] = reach * float(rate / land)
        target_rate[:, 2] = float(dz)
        landed = self._landed
        if landed.any():
            target[landed] = self._land_target[landed]
            target_rate[landed] = 0.0
        self._target = target
        return target, target_rate

    def _controls(self, placement, sensor):
        """Servo targets and feed-forward forces and their rates, ``(n, nu)`` each (controller module)."""
        s, g = self.biped, self.gait
        n, ar = self.n, self._arange
        nj, k, p = self._nj, self._knee, self._pitch
        kd_st, kd_sw = self._role_gains[0, :, 1], self._role_gains[1, :, 1]
        rows = ar[:, None]
        got = self._sensordata[rows, self._gather]  # (n, 21)
        com_z, com_vz = got[:, 2], got[:, 5]
        hip_st, foot_st, hip_sw, hipv_sw, foot_sw = (
            got[:, 6:9],
            got[:, 9:12],
            got[:, 12:15],
            got[:, 15:18],
            got[:, 18:21],
        )
        q_st = self._qpos[rows, self._stance_qpos]  # (n, j), a copy
        qd_st = self._qvel[rows, self._stance_qvel]
        values = np.empty((n, 4 * nj))  # [stance servo u, stance motor, swing servo u, swing motor]
        rates = np.zeros((n, 4 * nj))
        u_st, f_st, u_sw, f_sw = (values[:, i * nj : (i + 1) * nj] for i in range(4))

        # torso attitude
        if nj == 3:
            rot, pitch, roll = torso_attitude(self._qpos[:, 3:7])
            omega = _rotate(rot, self._qvel[:, 3:6])
        else:
            pitch, omega_y = self._qpos[:, 2], self._qvel[:, 2]

        # stance leg: COM height through the knee, torso attitude through the hip
        leg = foot_st - hip_st  # (n, 3) world
        cos_leg = np.maximum(-leg[:, 2] / np.sqrt(_dot(leg, leg)), 0.3)
        u_st[:] = q_st
        u_st[:, k] += (g.com_height - com_z) / cos_leg
        f_st[:, k] = self._supported_mass * s.gravity / cos_leg + kd_st[k] * (qd_st[:, k] - com_vz / cos_leg)
        u_st[:, p] += pitch
        prev = self._prev_swing_torque
        if nj == 3:
            f_st[:, p] = kd_st[p] * (qd_st[:, p] + omega[:, 1]) - prev[:, p]
            u_st[:, 0] += roll
            f_st[:, 0] = kd_st[0] * (qd_st[:, 0] + omega[:, 0]) - prev[:, 0]
        else:
            f_st[:, p] = kd_st[p] * (qd_st[:, p] + omega_y) - prev[:, p]
        rates[:, :nj] = qd_st  # the stance targets move with the joints

        # swing leg: inverse kinematics of the trajectory, in the torso frame (r_t = Rᵀ r)
        target, target_rate = self._swing_target(placement, sensor, foot_st)
        r, r_dot = target - hip_sw, target_rate - hipv_sw
        if nj == 3:
            r_t, r_dot_t = _rotate_back(rot, r), _rotate_back(rot, r_dot)
        else:  # R = rotation by the pitch about y
            c, sn = np.cos(pitch), np.sin(pitch)
            r_t, r_dot_t = r.copy(), r_dot.copy()
            r_t[:, 0], r_t[:, 2] = c * r[:, 0] - sn * r[:, 2], sn * r[:, 0] + c * r[:, 2]
            r_dot_t[:, 0], r_dot_t[:, 2] = (
                c * r_dot[:, 0] - sn * r_dot[:, 2],
                sn * r_dot[:, 0] + c * r_dot[:, 2],
            )
        roll_d, pitch_d, length_d, roll_rate, pitch_rate, length_rate = leg_ik(r_t, r_dot_t)
        actual = foot_sw - hip_sw
        u_leg = actual / np.sqrt(_dot(actual, actual))[:, None]  # (n, 3) world unit leg
        gravity_moment = s.leg_mass * s.gravity * self._leg_com
        u_sw[:, p] = pitch_d
        u_sw[:, k] = np.minimum(np.maximum(length_d - s.leg_length, s.knee_min), s.knee_max)
        f_sw[:, p] = kd_sw[p] * pitch_rate - gravity_moment * u_leg[:, 0]
        f_sw[:, k] = kd_sw[k] * length_rate + self._lower_mass * s.gravity * u_leg[:, 2]
        rates[:, 2 * nj + p], rates[:, 2 * nj + k] = pitch_rate, length_rate
        if nj == 3:
            u_sw[:, 0] = roll_d
            f_sw[:, 0] = kd_sw[0] * roll_rate + gravity_moment * u_leg[:, 1]
            rates[:, 2 * nj] = roll_rate
        order = self._to_actuators
        return values[rows, order], rates[rows, order]

    def _set_role_gains(self, which):
        """Write stance gains on each stance leg's servos and swing gains on the other's, for ``which``."""
        lay = self.layout
        rows = np.flatnonzero(which)[:, None]
        for role, legs in ((0, self._stance), (1, 1 - self._stance)):
            ids = lay.servo[legs[which]]  # (m, j)
            kp, kd = self._role_gains[role, :, 0], self._role_gains[role, :, 1]
            self._gain[rows, ids, 0] = kp
            self._bias[rows, ids, 0] = 0.0
            self._bias[rows, ids, 1] = -kp
            self._bias[rows, ids, 2] = -kd

    def _detect_contact(self, records, first):
        """Latch the first swing-foot contact inside the window.

        ``records`` (n, ticks, nsensordata) are the chunk's ticks after tick ``first``.
        """
        ticks = records.shape[1]
        window_start = self.ticks_per_step - round(self.gait.contact_window / self.dt)
        if first + ticks <= window_start:
            return
        sw = 1 - self._stance
        ar = self._arange
        touch = records[:, :, self._s_touch][ar, :, sw]  # (n, ticks)
        tick = first + 1 + np.arange(ticks)
        hit = (touch > self.gait.contact_force) & (tick >= window_start)[None, :]
        new = hit.any(axis=1) & ~self._landed & ~self._frozen
        if not new.any():
            return
        j = hit.argmax(axis=1)
        legs = records[ar, j][:, self._legs_cols]  # (n, 2, 2, 2, 3) at each walker's contact tick
        foot, footv = legs[ar, 1, sw, 0], legs[ar, 1, sw, 1]
        self._landed |= new
        self._contact_tick[new] = tick[j[new]]
        self._land_point[new] = self._contact_point(foot[new])
        self._land_velocity[new] = footv[new]
        self._target_at_contact[new] = self._target[new]
        self._land_target[new] = foot[new]
        self._land_target[new, 2] -= 0.002  # hold the foot where it touched, pressing lightly

    def _detect_falls(self):
        g = self.gait
        com = self._read()[0]
        if self.variant == "3d":  # cos(tilt) = R₂₂ = 1 − 2(x² + y²) of the torso quaternion
            quat = self._qpos[:, 4:6]
            upright = 1.0 - 2.0 * _dot(quat, quat) >= np.cos(g.fall_tilt)
        else:
            upright = np.abs(self._qpos[:, 2]) <= g.fall_tilt
        fell = ((com[:, 2] < g.fall_height * g.com_height) | ~upright | ~np.isfinite(com).all(axis=1)) & (
            self.status == Status.WALKING
        )
        if fell.any():
            self.status[fell] = Status.FALLEN
            self.freeze(fell)

    def _exchange(self, commanded):
        com, comv, legs, _ = self._read()
        d, ar = self.axes, self._arange
        sw = 1 - self._stance
        self.velocity_end = np.where(self._frozen[:, None], 0.0, comv[:, :d])
        new_stance = self._contact_point(legs[ar, 1, sw, 0])[:, :d]
        walking = self.status == Status.WALKING
        realized = new_stance - com[:, :d]
        error = np.where(
            self._landed[:, None], self._land_point[:, :d] - self._target_at_contact[:, :d], np.nan
        )
        self.last_touchdown = TouchdownReport(
            requested=self._requested.copy(),
            commanded=commanded.copy(),
            realized=realized,
            clamped=self._clamped.copy(),
            contact_time=np.where(self._landed, self._contact_tick * self.dt, np.nan),
            contact_missed=walking & ~self._landed,
            foothold_error=error,
            landing_velocity=self._land_velocity.copy(),
        )
        self._stance = np.where(walking, sw, self._stance)
        self._sync_sides()
        self._set_role_gains(walking)
        self._begin_step()
        self.placement_recorded = (
            commanded.copy() if self.placement_record == "commanded" else realized.copy()
        )
        return realized

    def _initial_state(self, data, com_rel_stance, velocity):
        """qpos, qvel standing on the left foot with the COM at the given offset and velocity."""
        mj = self._mujoco
        s, g, lay = self.biped, self.gait, self.layout
        model = lay.model
        d = self.axes
        half = s.hip_width / 2
        stance_y = half if d == 2 else 0.0
        feet = np.array([[0.0, stance_y, s.foot_radius], [0.0, -half if d == 2 else 0.0, s.foot_radius]])
        if d == 1:
            feet[:, 1] = 0.0
        target = np.zeros(3)
        target[:d] = com_rel_stance
        target[0] += feet[0, 0]
        target[1] += feet[0, 1] if d == 2 else 0.0
        target[2] = g.com_height
        root = np.array([target[0], target[1], g.com_height - 0.1])
        hips_y = np.array([half, -half])
        qpos = np.zeros(model.nq)
        for _ in range(8):
            qpos[:] = 0.0
            if d == 2:
                qpos[0:3] = root
                qpos[3] = 1.0
            else:
                qpos[0], qpos[1] = root[0], root[2] - (s.leg_length + s.foot_radius)
            for leg in (0, 1):
                hip = root + np.array([0.0, hips_y[leg], 0.0])
                r = feet[leg] - hip
                if d == 1:
                    r[1] = 0.0
                roll, pitch, length, *_ = leg_ik(r[None], np.zeros((1, 3)))
                joints = {"hip_roll": roll[0], "hip_pitch": pitch[0], "knee": length[0] - s.leg_length}
                for j, name in enumerate(lay.joints):
                    qpos[lay.qpos_leg[leg, j]] = joints[name]
            data.qpos[:] = qpos
            data.qvel[:] = 0.0
            mj.mj_kinematics(model, data)
            mj.mj_comPos(model, data)
            com = data.subtree_com[self._torso]
            err = target - com
            if d == 1:
                err[1] = 0.0
            root = root + err
        qvel = np.zeros(model.nv)
        lin = np.zeros(3)
        lin[:d] = velocity
        want = lin.copy()
        for _ in range(4):
            qvel[:] = 0.0
            if d == 2:
                qvel[0:3] = lin
            else:
                qvel[0], qvel[1] = lin[0], lin[2]
            for leg in (0, 1):
                hip = root + np.array([0.0, hips_y[leg], 0.0])
                r = feet[leg] - hip
                if d == 1:
                    r[1] = 0.0
                _, _, _, roll_rate, pitch_rate, length_rate = leg_ik(r[None], -lin[None])
                rates = {"hip_roll": roll_rate[0], "hip_pitch": pitch_rate[0], "knee": length_rate[0]}
                for j, name in enumerate(lay.joints):
                    qvel[lay.qvel_leg[leg, j]] = rates[name]
            data.qvel[:] = qvel
            mj.mj_forward(model, data)
            mj.mj_subtreeVel(model, data)
            lin = lin + (want - data.subtree_linvel[self._torso])
            if d == 1:
                lin[1] = 0.0
        return qpos, qvel
