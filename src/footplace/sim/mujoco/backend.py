"""A batch of MuJoCo robots behind the backend protocol of :mod:`footplace.sim.backend`.

``n`` copies of one robot (a :class:`~footplace.sim.mujoco.robots.Robot`: the
code-generated biped or a spec-driven humanoid) run as one persistent
``mujoco.batch.Batch``: one ``MjData`` per robot, stepped in C threads, the
servo gains per-simulation model fields (``Batch.expand``) so that each
robot's legs switch between stance and swing gains on their own.

One tick, as it happens (every ``gait.control_period``, a whole number K of
physics ticks; K = 1 is every tick):

1. **sense**: the state after ``mj_step1`` is current (positions, velocities,
   the position- and velocity-stage sensors);
2. **foothold**: the swing foot's goal g = x̂(T) + p, with x̂(T) the LIP
   prediction of the *measured* COM at the step's end from the sensor
   chain's current output (:func:`~footplace.sim.mujoco.gait.predicted_com`),
   re-aimed now (``gait.foothold = "predicted_com"``) or kept from when the
   placement was planned (``"world"``);
3. **track**: the swing trajectory's point and rate at this time
   (:mod:`~footplace.sim.mujoco.gait`), then the robot's controller turns
   "hold the stance, put the swing foot there" into actuator commands
   (:meth:`Robot.controls <footplace.sim.mujoco.robots.Robot.controls>`);
4. **step physics**: K ticks, ``Batch.step`` for K = 1, else
   ``Batch.rollout`` of the K-tick control sequence ``u + u̇ (t − t_0)``
   (pushes ride along as ``xfrc_applied``), no Python per tick;
5. **measure**: every tick's true signal goes through the sensor chain,
   tick by tick (:meth:`_signals`); the touch sensors latch the touchdown;
   falls and MuJoCo's own instability resets are marked and frozen.

At the step's end (:meth:`touchdown`) support is exchanged.

What the backend reports as the LIP quantities:

* the LIP mass point is the whole-body COM, ``subtree_com`` of the root body;
* the LIP pivot (``stance_foot``) is the stance foot's contact point: the
  floor projection of the foot's tracked point (a sphere foot's centre, a
  sole point under a humanoid's ankle);
* the velocity the robot measures (``velocity_signal``): ``"com"``, the COM
  velocity (``mj_subtreeVel``), or ``"alip"``, the angular momentum about
  the contact point divided by M z_c, L_p / (M z_c) with
  L_p = L_G + M (c − p) × ċ (L_G the momentum about the COM, MuJoCo's
  ``subtreeangmom``; z_c = ``gait.com_height``). L_p obeys L̇_p = M g (c − p)
  while the centre of pressure stays at the pivot, whatever the legs and
  arms swing (Gong and Grizzle's ALIP); the COM velocity does not. The
  true ``velocity_end`` and :meth:`state` report the same signal, so that
  measured − true is the sensor chain's error alone;
* the model height a policy should use is that COM's height, the gait's
  ``com_height``, which the stance leg holds.

A step lasts exactly ``ticks_per_step`` ticks for every robot, so one
robot's motion does not depend on the others in its batch. Its swing foot
is planned to touch the floor ``touchdown_lead`` before the step's end; the
first contact inside the last ``contact_window`` of the step is the
touchdown (its time, place and speed go into :attr:`MujocoBackend.last_touchdown`);
the landed foot then holds still and support is exchanged at the step's end.
A contact before the window is a scuff and is ignored; no contact inside it
is reported as ``contact_missed`` (support is exchanged all the same).
|p| beyond ``gait.reach`` is clamped to it (``last_touchdown.clamped``).

The step's placement, ``placement_record``. :meth:`MujocoBackend.touchdown`
returns the realized placement, as the protocol says; the placement to
*record* as the step's p̃ (the regressor of eq. (20)) is
:attr:`MujocoBackend.placement_recorded`, set at every touchdown:

* ``"commanded"`` (default): where the swing leg was sent, relative to the
  measured COM at the exchange: the goal the trajectory ended at minus the
  measured COM then. With ``foothold = "predicted_com"`` that is p after the
  reach clamp (the goal is re-aimed until the last update); with
  ``"world"`` it also holds the LIP's prediction error of the step. The
  swing leg's own landing error then shows in the next step's dynamics,
  where an estimator of the step-to-step map learns it.
* ``"realized"``: the new stance foot minus the *true* COM at the exchange,
  what :meth:`~MujocoBackend.touchdown` returns: an oracle (a robot knows
  its foothold, not its true COM).

Both are always in :attr:`MujocoBackend.last_touchdown`.

Instability. MuJoCo resets a simulation whose state blows up (a warning
"Nan, Inf or huge value"); the backend reads the batch's warning counters
after every chunk and marks such a robot :attr:`Status.UNSTABLE`, frozen,
never a walk.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplace._validate import finite, non_negative, positive_int, whole_ratio
from footplace.errors import ConfigError
from footplace.models import time_constant
from footplace.sim.backend import Status, TrueState
from footplace.sim.mujoco._lazy import quiet_warnings, require_mujoco
from footplace.sim.mujoco._vec import cross
from footplace.sim.mujoco.gait import min_jerk, predicted_com, swing_height
from footplace.sim.mujoco.robots.base import BatchViews, Robot
from footplace.sim.mujoco.spec import BipedSpec, GaitSpec

__all__ = ["MujocoBackend", "Push", "TouchdownReport", "PLACEMENT_RECORDS", "VELOCITY_SIGNALS"]

PLACEMENT_RECORDS = ("commanded", "realized")
VELOCITY_SIGNALS = ("com", "alip")
"""What the robot measures as its velocity (``robot.velocity_signal``): the module docstring."""

_LEFT, _RIGHT = 0, 1
_WALKING = int(Status.WALKING)
"""Status.WALKING as a plain int: numpy compares an array with an IntEnum member microseconds slower."""
_YX = np.array([1, 0])  # components (y, x)


@dataclass(frozen=True)
class Push:
    """A horizontal force on the robot's base, held for ``duration`` from ``time``.

    Applied at the base body's own centre of mass (``xfrc_applied``; the
    biped's torso, a humanoid's floating base), in the world frame, x
    forward, y left.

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
    """What happened at the last support exchange, per robot.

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
        landing_velocity: swing foot's tracked point's velocity at contact, ``(n, 3)`` [m/s].
        foothold: the goal the swing foot was sent to at the last update, world ``(n, d)`` [m].
    """

    requested: NDArray[np.float64]
    commanded: NDArray[np.float64]
    realized: NDArray[np.float64]
    clamped: NDArray[np.bool_]
    contact_time: NDArray[np.float64]
    contact_missed: NDArray[np.bool_]
    foothold_error: NDArray[np.float64]
    landing_velocity: NDArray[np.float64]
    foothold: NDArray[np.float64] | None = None


def _per_walker(field, value, n, width=None):
    arr = finite(field, value)
    shape = (n,) if width is None else (n, width)
    try:
        return np.array(np.broadcast_to(arr, shape), dtype=float)
    except ValueError:
        raise ConfigError(field, arr.tolist(), f"must broadcast to {shape}") from None


_INSTABILITY_WARNINGS = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC")


class MujocoBackend:
    """``n`` MuJoCo robots walking on flat ground, planar (d = 1) or 3D (d = 2).

    Args:
        n: robots.
        robot: the :class:`~footplace.sim.mujoco.robots.Robot` (default: the
            biped of ``biped`` and ``variant``).
        variant: the biped's ``"planar"`` (sagittal x only) or ``"3d"`` (x
            forward, y left); ignored with ``robot``.
        biped: the biped's body, contact and gain parameters; ignored with ``robot``.
        gait: COM height, step time, swing trajectory, window, reach, foothold mode.
        initial_com_rel_stance: COM − stance foot at reset, ``(d,)`` or ``(n, d)`` [m].
        initial_velocity: COM velocity at reset, ``(d,)`` or ``(n, d)`` [m/s].
        pushes: :class:`Push` es applied during the run.
        placement_record: the step's placement :attr:`placement_recorded`
            holds, ``"commanded"`` or ``"realized"`` (module docstring).
        velocity_signal: ``"com"`` or ``"alip"`` (module docstring).
        nthread: threads of the batch (0: all CPUs).

    Attributes (besides the protocol's ``n, axes, dt, step_time,
    ticks_per_step, status, stance_side, velocity_end``):
        robot: the robot.
        stance_leg: ``(n,)`` physical stance leg, 0 left, 1 right (a planar
            robot alternates legs too, but reports ``stance_side`` +1 as the
            protocol asks for d = 1).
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
        robot: Robot | None = None,
        variant: str = "planar",
        biped: BipedSpec | None = None,
        gait: GaitSpec | None = None,
        initial_com_rel_stance=0.0,
        initial_velocity=0.0,
        pushes=(),
        placement_record: str = "commanded",
        velocity_signal: str = "com",
        nthread: int = 1,
    ):
        self.n = positive_int("n", n)
        self.gait = GaitSpec() if gait is None else gait
        if not isinstance(self.gait, GaitSpec):
            raise ConfigError("walker.gait", type(self.gait).__name__, "must be a GaitSpec")
        if placement_record not in PLACEMENT_RECORDS:
            raise ConfigError(
                "walker.placement_record", placement_record, "must be 'commanded' or 'realized'"
            )
        if velocity_signal not in VELOCITY_SIGNALS:
            raise ConfigError("robot.velocity_signal", velocity_signal, "must be 'com' or 'alip'")
        self.placement_record = placement_record
        self.velocity_signal = velocity_signal
        if robot is None:
            from footplace.sim.mujoco.robots.biped import BipedRobot

            robot = BipedRobot(biped, variant)
        elif not isinstance(robot, Robot):
            raise ConfigError("robot", type(robot).__name__, "must be a footplace.sim.mujoco.robots.Robot")
        robot.check_gait(self.gait)
        self.robot = robot
        self.starts_standing = robot.starts_standing
        """The first step begins from the robot's double-support start (its record is not a gait step)."""
        self.axes = robot.axes
        self.dt = float(robot.dt)
        self.step_time = float(self.gait.step_time)
        ticks = whole_ratio(self.step_time, self.dt)
        if ticks is None:
            raise ConfigError(
                "gait.step_time",
                self.step_time,
                f"must be a whole multiple of the model's timestep {self.dt}",
            )
        self.ticks_per_step = ticks
        self._control_ticks = whole_ratio(self.gait.control_period, self.dt)
        if self._control_ticks is None:
            raise ConfigError(
                "gait.control_period",
                self.gait.control_period,
                f"must be a whole multiple of the model's timestep {self.dt}",
            )
        self.t_c = float(time_constant(self.gait.com_height, robot.gravity))
        scale = 1.0 / (robot.mass * self.gait.com_height)  # 1 / (M z_c) [1/(kg·m)]
        self._alip_scale = np.array([scale, -scale])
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
            self.robot.key,
            self.dt,
            self.step_time,
            self.gait,
            self.placement_record,
            self.velocity_signal,
        )

    @property
    def variant(self) -> str:
        """``"planar"`` (d = 1) or ``"3d"`` (d = 2)."""
        return "3d" if self.axes == 2 else "planar"

    @property
    def layout(self):
        """The biped's compiled model and index layout (the biped only)."""
        return self.robot.layout

    @property
    def model(self):
        """The robot's compiled ``mujoco.MjModel``."""
        return self.robot.model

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
        robot = self.robot
        model = robot.model
        self._batch = mj.batch.Batch(model, nsim=self.n, nthread=self.nthread, persistent=True)
        b = self._batch
        self.views = BatchViews(
            batch=b,
            qpos=b.bind("qpos"),
            qvel=b.bind("qvel"),
            ctrl=b.bind("ctrl"),
            xfrc_applied=b.bind("xfrc_applied"),
            sensordata=b.bind("sensordata"),
            time=b.bind("time"),
            actuator_force=b.bind("actuator_force"),
        )
        self._qpos, self._qvel, self._ctrl = self.views.qpos, self.views.qvel, self.views.ctrl
        self._xfrc, self._sensordata, self._time = (
            self.views.xfrc_applied,
            self.views.sensordata,
            self.views.time,
        )
        self._stance = np.zeros(self.n, np.intp)
        self._frozen = np.zeros(self.n, bool)
        self._all_active = True  # no robot frozen: self._frozen all False
        self._frozen_com = np.zeros((self.n, 3))
        sd = robot.sensor
        self._s_com, self._s_comv, self._s_angmom = sd["com"], sd["com_vel"], sd["angmom"]
        # sensordata columns of the feet's tracked points: (side, position/velocity, xyz), (2, 2, 3)
        self._feet_cols = np.array(
            [
                [
                    np.arange(sd[f"foot_{what}_{side}"].start, sd[f"foot_{what}_{side}"].stop)
                    for what in ("pos", "vel")
                ]
                for side in ("left", "right")
            ]
        )
        self._s_touch = np.array([sd["touch_left"].start, sd["touch_right"].start])
        self._nbody = model.nbody
        self._push_body = robot.base_body
        self._arange = np.arange(self.n)
        codes = sorted(int(getattr(mj.mjtWarning, w)) for w in _INSTABILITY_WARNINGS)
        consecutive = codes == list(range(codes[0], codes[-1] + 1))
        self._unstable = slice(codes[0], codes[-1] + 1) if consecutive else codes
        self._warnings = b.warning
        robot.attach(self.views, self.gait)

    # ------------------------------------------------------------------ sensing
    def _read(self, sd=None):
        """Derived quantities from sensordata rows ``(n, nsensordata)`` (default: the current ones).

        Returns ``(com (n, 3), com_vel (n, 3), feet (n, 2 side, 2 pos/vel, 3), touch (n, 2))``.
        """
        sd = self._sensordata if sd is None else sd
        return sd[:, self._s_com], sd[:, self._s_comv], sd[:, self._feet_cols], sd[:, self._s_touch]

    def _velocity(self, sd, com, comv, stance_point):
        """The velocity signal ``(..., d)`` [m/s]: COM velocity, or L_p / (M z_c) (module docstring).

        ``sd`` ``(..., nsensordata)``; ``com``, ``comv`` ``(..., 3)``; ``stance_point``
        ``(..., 3)`` the contact point (floor).
        """
        d = self.axes
        if self.velocity_signal == "com":
            return comv[..., :d]
        # L_p = L_G + M r × ċ [kg·m²/s], r = c − p (its z component is not used)
        momentum = sd[..., self._s_angmom] + self.robot.mass * cross(com - stance_point, comv)
        if d == 1:
            return momentum[..., 1:2] * self._alip_scale[0]
        return momentum.take(_YX, -1) * self._alip_scale  # (L_y, −L_x) / (M z_c)

    def _signals(self, sd):
        """True signals ``(ticks, 2 d, n)`` from sensordata ``(n, ticks, nsensordata)``.

        Rows: COM position per axis, then the velocity signal per axis; a
        frozen robot reads at rest where it stopped.
        """
        d = self.axes
        com, comv = sd[:, :, self._s_com], sd[:, :, self._s_comv]
        if self.velocity_signal == "com":
            vel = comv[..., :d]
        else:
            vel = self._velocity(sd, com, comv, self._pivot(sd))
        sig = np.concatenate([com[..., :d], vel], axis=2)
        sig = np.ascontiguousarray(sig.transpose(1, 2, 0))  # (ticks, 2d, n)
        if not self._all_active:
            sig[:, d:, self._frozen] = 0.0
            sig[:, :d, self._frozen] = self._frozen_com[self._frozen, :d].T
        return sig

    def _pivot(self, sd):
        """The point the momentum is taken about, ``(n, ticks, 3)``, from ``(n, ticks, nsd)`` sensordata.

        The stance foot's contact point; once the swing foot has touched down,
        its contact point (the next step's pivot: L about it is what carries
        over the exchange).
        """
        ticks = np.arange(sd.shape[1])[None, :, None]
        point = sd[self._arange[:, None, None], ticks, self._pivot_cols[:, None, :]]  # a copy
        point[..., 2] = 0.0
        return point

    def _aim_pivot(self):
        """Point :meth:`_pivot` at its foot: the stance foot, or the swing foot once it has landed.

        Sets the sensordata columns ``(n, 3)`` of that foot's tracked point; called
        when either changes (a step begins, a touchdown is latched).
        """
        leg = np.where(self._landed, 1 - self._stance, self._stance)
        self._pivot_cols = self._feet_cols[leg, 0]

    @staticmethod
    def _contact_point(foot):
        """Contact point of a foot on the floor: its tracked point's horizontal position (z = 0)."""
        point = np.array(foot)
        point[..., 2] = 0.0
        return point

    # ------------------------------------------------------------------ protocol
    def reset(self, sensor) -> None:
        """Stand every robot on its left foot at its initial state; settle ``sensor``.

        The left foot is the stance foot; the COM at ``com_height`` with the
        initial offset and velocity (how the robot gets there is its own:
        the biped is put there, a humanoid walks there from double support).
        The clock starts at 0 then.
        """
        self._check_sensor(sensor)
        mj = self._mujoco
        b = self._batch
        b.reset()
        self._xfrc[:] = 0.0
        self._frozen[:] = False
        self._all_active = True
        self._stance = np.zeros(self.n, np.intp)  # left
        with quiet_warnings():
            self.robot.reset(self.initial_com_rel_stance, self.initial_velocity)
        self._ctrl[:] = 0.0
        self._xfrc[:] = 0.0
        self._time[:] = 0.0
        self.status[:] = Status.WALKING
        self._sync_sides()
        self.velocity_end[:] = 0.0
        self.placement_recorded[:] = 0.0
        self.robot.set_roles(self._stance, np.ones(self.n, bool))
        b.forward(stage=mj.mjtStage.mjSTAGE_VEL)
        self._warnings_seen = self._warnings[:, self._unstable, 1].sum(axis=1)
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
        """The true state now (copies): COM − stance contact point, velocity signal, stance foot, side."""
        com, comv, feet, _ = self._read()
        d = self.axes
        point = self._contact_point(feet[self._arange, self._stance, 0])
        vel = self._velocity(self._sensordata, com, comv, self._pivot(self._sensordata[:, None])[:, 0])
        com = np.where(self._frozen[:, None], self._frozen_com, com)
        vel = np.where(self._frozen[:, None], 0.0, vel)
        return TrueState(com[:, :d] - point[:, :d], vel, point[:, :d], self.stance_side.copy())

    def stance_foot(self) -> NDArray[np.float64]:
        """Stance foot contact point, world ``(n, d)`` [m]: what the leg kinematics report."""
        feet = self._read()[2]
        return self._contact_point(feet[self._arange, self._stance, 0])[:, : self.axes]

    def freeze(self, walkers) -> None:
        """Stop the dynamics of ``walkers`` (bool ``(n,)``): they are no longer stepped."""
        walkers = np.asarray(walkers, bool)
        newly = walkers & ~self._frozen
        if newly.any():
            self._frozen_com[newly] = self._read()[0][newly]
            self._frozen |= walkers
            self._all_active = False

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
        return self._exchange(commanded, sensor)

    # ------------------------------------------------------------------ internals
    def _placement(self, placement):
        try:
            p = np.array(np.broadcast_to(np.asarray(placement, dtype=float), (self.n, self.axes)))
        except (TypeError, ValueError):
            raise ConfigError("placement", placement, f"must broadcast to ({self.n}, {self.axes})") from None
        bad = (self.status == _WALKING) & ~np.isfinite(p).all(axis=1)
        if bad.any():
            self.status[bad] = Status.NONFINITE_PLACEMENT
            self.freeze(bad)
        p[~np.isfinite(p)] = 0.0
        norm = np.sqrt(p[:, 0] * p[:, 0] + (p[:, 1] * p[:, 1] if self.axes == 2 else 0.0))
        self._requested = p.copy()
        self._clamped = norm > self.gait.reach
        scale = np.where(self._clamped, self.gait.reach / np.maximum(norm, 1e-300), 1.0)
        return p * scale[:, None]

    def _begin_step(self):
        feet = self._read()[2]
        self._liftoff = np.array(feet[self._arange, 1 - self._stance, 0])  # (n, 3)
        self._landed = np.zeros(self.n, bool)
        self._contact_tick = np.full(self.n, -1)
        self._land_target = np.zeros((self.n, 3))
        self._land_point = np.full((self.n, 3), np.nan)
        self._land_velocity = np.full((self.n, 3), np.nan)
        self._target_at_contact = np.full((self.n, 3), np.nan)
        self._goal = None  # the foothold of "world" tracking, planned at the step's first update
        self._goal_for = None
        self._stance_cols = self._feet_cols[self._stance, 0, : self.axes]  # (n, d) the stance foot's x(, y)
        self._stance_flat = self._arange[:, None] * self._sensordata.shape[1] + self._stance_cols  # flat
        self._aim_pivot()
        self._tick = 0
        self.robot.begin_step(self._stance)

    def _run(self, ticks, placement, sensor, on_tick=None):
        """Run ``ticks`` ticks in chunks of at most one control period (MuJoCo's warnings collected)."""
        with quiet_warnings():
            while ticks > 0:
                chunk = min(ticks, self._control_ticks)
                self._chunk(chunk, placement, sensor, on_tick)
                ticks -= chunk

    def _chunk(self, ticks, placement, sensor, on_tick=None):
        """One controller update, then ``ticks`` physics ticks with extrapolated servo targets."""
        mj = self._mujoco
        target, target_rate = self._swing_target(placement, sensor)
        ctrl, rate = self.robot.controls(self._stance, target, target_rate)
        ids = None if self._all_active else np.flatnonzero(~self._frozen)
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
            records = np.repeat(self._sensordata[:, None, :], ticks, axis=1)  # frozen robots hold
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
            self._ctrl[:] = sequence[:, -1, : self.model.nu]
        self.robot.after_chunk()
        self._detect_instability()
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
        pivots = self._pivot(records)
        for j in range(records.shape[1]):
            com, comv, feet, _ = self._read(records[:, j])
            point = self._contact_point(feet[ar, self._stance, 0])
            vel = self._velocity(records[:, j], com, comv, pivots[:, j])
            com = np.where(frozen, self._frozen_com[:, :d], com[:, :d])
            vel = np.where(frozen, 0.0, vel)
            states.append(((com - point[:, :d]).T, vel.T))
        return states

    def _push_forces(self, ticks):
        """xfrc_applied for the next ``ticks`` ticks, ``(n, ticks, 6 nbody)``."""
        t = self._time.reshape(self.n)[:, None] + np.arange(ticks)[None, :] * self.dt  # (n, ticks)
        total = np.zeros((self.n, ticks, self.axes))
        for start, end, force in self._pushes:
            on = (t >= start[:, None] - 1e-12) & (t < end[:, None] - 1e-12)
            total += on[..., None] * force[:, None, :]
        xfrc = np.zeros((self.n, ticks, self._nbody, 6))
        xfrc[:, :, self._push_body, : self.axes] = total
        return xfrc.reshape(self.n, ticks, -1)

    def _swing_target(self, placement, sensor):
        """World target and rate of the swing foot's tracked point, ``(n, 3)`` each [m], [m/s].

        The trajectory of :mod:`~footplace.sim.mujoco.gait` towards the
        foothold g = x̂(T) + p (re-aimed now, or kept: ``gait.foothold``).
        """
        g = self.gait
        d = self.axes
        t = self._tick * self.dt  # one clock for the batch: scalar maths
        land = self.step_time - g.touchdown_lead
        if g.foothold == "world" and self._goal is not None and np.array_equal(placement, self._goal_for):
            goal = self._goal
        else:
            out = sensor.output
            stance = self._sensordata.take(self._stance_flat)  # the contact point, (n, d)
            goal = predicted_com(out[:d].T, out[d:].T, stance, self.step_time - t, self.t_c)
            goal += placement  # (n, d) world
            self._goal, self._goal_for = goal, placement.copy()
        blend, rate = min_jerk(t / land)
        z, dz = swing_height(t, land, self.robot.foot_height, g.swing_height, g.landing_speed)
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

    def _detect_contact(self, records, first):
        """Latch the first swing-foot contact inside the window.

        ``records`` (n, ticks, nsensordata) are the chunk's ticks after tick ``first``.
        """
        ticks = records.shape[1]
        window_start = self.ticks_per_step - round(self.gait.contact_window / self.dt)
        if first + ticks <= window_start or self._landed.all():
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
        feet = records[ar, j][:, self._feet_cols]  # (n, 2, 2, 3) at each robot's contact tick
        foot, footv = feet[ar, sw, 0], feet[ar, sw, 1]
        self._landed |= new
        self._contact_tick[new] = tick[j[new]]
        self._land_point[new] = self._contact_point(foot[new])
        self._land_velocity[new] = footv[new]
        self._target_at_contact[new] = self._target[new]
        self._land_target[new] = foot[new]
        self._land_target[new, 2] -= 0.002  # hold the foot where it touched, pressing lightly
        self._aim_pivot()

    def _detect_instability(self):
        """Mark robots whose simulation MuJoCo reset (a "Nan, Inf or huge value" warning) unstable."""
        seen = self._warnings[:, self._unstable, 1].sum(axis=1)  # a slice: the three are consecutive
        grew = seen > self._warnings_seen
        self._warnings_seen = seen
        if not grew.any():
            return
        blew = grew & (self.status == _WALKING)
        if blew.any():
            self.status[blew] = Status.UNSTABLE
            self.freeze(blew)

    def _detect_falls(self):
        g = self.gait
        com = self._sensordata[:, self._s_com]
        standing = (
            (com[:, 2] >= g.fall_height * g.com_height)  # NaN counts as low
            & self.robot.upright(g.fall_tilt)
            & np.isfinite(com[:, 0])
            & np.isfinite(com[:, 1])
        )
        if standing.all():
            return
        fell = ~standing & (self.status == _WALKING)
        if fell.any():
            self.status[fell] = Status.FALLEN
            self.freeze(fell)

    def _exchange(self, commanded, sensor):
        com, comv, feet, _ = self._read()
        d, ar = self.axes, self._arange
        sw = 1 - self._stance
        pivot = self._pivot(self._sensordata[:, None])[:, 0]
        self.velocity_end = np.where(
            self._frozen[:, None], 0.0, self._velocity(self._sensordata, com, comv, pivot)
        )
        new_stance = self._contact_point(feet[ar, sw, 0])[:, :d]
        walking = self.status == _WALKING
        realized = new_stance - com[:, :d]
        error = np.where(
            self._landed[:, None], self._land_point[:, :d] - self._target_at_contact[:, :d], np.nan
        )
        foothold = self._goal.copy() if self._goal is not None else new_stance
        if self.gait.foothold == "world":  # the goal relative to the COM the robot measures now
            sent = foothold - sensor.output[:d].T
        else:
            sent = commanded
        self.last_touchdown = TouchdownReport(
            requested=self._requested.copy(),
            commanded=commanded.copy(),
            realized=realized,
            clamped=self._clamped.copy(),
            contact_time=np.where(self._landed, self._contact_tick * self.dt, np.nan),
            contact_missed=walking & ~self._landed,
            foothold_error=error,
            landing_velocity=self._land_velocity.copy(),
            foothold=foothold,
        )
        self._stance = np.where(walking, sw, self._stance)
        self._sync_sides()
        self.robot.set_roles(self._stance, walking)
        self._begin_step()
        self.placement_recorded = sent.copy() if self.placement_record == "commanded" else realized.copy()
        return realized
