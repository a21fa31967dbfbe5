"""Scenarios: frozen, validated descriptions of one simulated experiment.

A scenario is a TOML file with the tables below; every field has a working
default (the paper's values) and is validated when the scenario is built,
so a bad value fails at load time with a :class:`ConfigError` naming it.

.. code-block:: toml

    name = "case2"
    seed = 2
    [walker]   # the true robot
    com_height = 1.2          # true COM height z [m]
    step_time = 0.5           # T [s]
    dt = 0.001                # integration tick [s]
    steps = 60
    target_velocity = 0.5     # ẋ_d [m/s]
    [model]    # what the policy believes
    com_height = 1.2          # model z_c [m]
    [sensor]
    snr_db = 110.0            # white noise, SNR against the gait's RMS [dB]
    lowpass_time_constant = 0.0062   # first-order filter τ [s]
    com_position_bias = 0.0   # constant offset of the COM reading [m]
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from footplace._validate import check_step_exponent, finite, non_negative, positive, positive_int, whole_ratio
from footplace.errors import ConfigError, FootplaceError, ScenarioError, UnknownNameError
from footplace.models import GRAVITY
from footplace.sensing.estimators import ESTIMATORS
from footplace.sim.mujoco.ranges import check_speeds
from footplace.sim.mujoco.robots.humanoid_spec import HumanoidSpec, load_humanoid_spec
from footplace.sim.mujoco.spec import BipedSpec, GaitSpec, PushSpec
from footplace.sim.plugins import BUILTIN_BACKENDS, backend_options, is_builtin

__all__ = [
    "CommandSpec",
    "DisturbanceSpec",
    "ModelSpec",
    "RobotSpec",
    "Scenario",
    "SensorSpec",
    "WalkerSpec",
    "list_scenarios",
    "load_scenario",
    "parse_override",
    "read_toml",
]


def _is_int(value) -> bool:
    """An integer, not a bool, not a float with an integral value (TOML ``20``, not ``20.0``)."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _num(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(name, value, "must be a number")
    return float(value)


def _vector(name, value, axes):
    """A number (sagittal; on two axes: [value, 0]) or a list of ``axes`` numbers → float or tuple."""
    if isinstance(value, (list, tuple)):
        if axes == 1:
            raise ConfigError(
                name, list(value), "must be a number: the scenario is sagittal (walker.axes = 1)"
            )
        if len(value) != axes:
            raise ConfigError(name, list(value), f"needs {axes} numbers [x, y]")
        return tuple(float(finite(name, _num(name, v))) for v in value)
    return float(finite(name, _num(name, value)))


def per_axis(value, axes) -> tuple:
    """A validated scalar-or-vector field as a tuple of ``axes`` floats (a number is sagittal)."""
    if isinstance(value, tuple):
        return value
    return (float(value),) + (0.0,) * (axes - 1)


MIN_SNR_DB = -100.0
"""Lowest accepted ``sensor.snr_db`` [dB]: noise of 10^5 times the signal's RMS."""

BACKENDS = BUILTIN_BACKENDS
"""The built-in simulation backends a scenario can name in ``walker.backend`` (besides plug-ins,
:mod:`footplace.sim.plugins`)."""

VELOCITY_SIGNALS = ("com", "alip")
"""What ``robot.velocity_signal`` may name (:class:`RobotSpec`)."""


@dataclass(frozen=True)
class WalkerSpec:
    """The true walker.

    Attributes:
        backend: the simulator, ``"lip"`` (the exact LIP walker) or ``"mujoco"``.
        axes: 1 (sagittal) or 2 (3D: sagittal x and lateral y, y to the left).
        com_height: true COM height z [m].
        step_time: step duration T [s].
        dt: integration tick [s]; divides ``step_time``.
        steps: steps simulated.
        target_velocity: constant ẋ_d [m/s]: a number, or [vx, vy] in 3D
            (see :class:`CommandSpec` for schedules). vy is the mean lateral
            velocity; the end-of-step lateral target alternates around it
            with the stance foot (:func:`footplace.models.lateral_target_velocity`).
        initial_velocity: ẋ at t = 0 [m/s], a number or [vx, vy].
        initial_com_rel_stance: COM relative to the stance foot at t = 0 [m],
            a number or [x, y].
        reach: horizontal |COM − stance foot| beyond which the walker falls [m].
        step_width: commanded lateral distance between the feet w [m] (3D), ≥ 0.
        yaw_rate: commanded turning rate ω [rad/s] (3D): the step frame turns
            by ω T at every touchdown.
        initial_stance_side: +1 left foot in stance at t = 0, −1 right.
        replan_period: re-plan the placement every this many seconds within a
            step from fresher measurements [s] (0: plan once, at touchdown,
            as the paper does); see :mod:`footplace.sim.episode`.
        replan_lead: stop re-planning this long before touchdown [s].
        placement_record: the placement recorded as the step's p̃ for the
            policy (mujoco): ``"commanded"`` (what the swing leg was sent to,
            after the reach clamp) or ``"realized"`` (new stance foot − true
            COM); see :mod:`footplace.sim.mujoco.backend`. The LIP walker
            lands exactly where commanded: ``"commanded"`` only.
        initial_velocity_jitter: standard deviation of a per-seed Gaussian
            added to ``initial_velocity`` on every axis [m/s] (0: none).
        acceleration_std: process noise of the LIP walker: the standard
            deviation σ_w of a white random acceleration of the COM, drawn
            every tick per axis and held over it [m/s²] (0: none; unmodelled
            forces, the model the ``kalman`` estimators assume). The LIP
            backend only.
    """

    backend: str = "lip"
    axes: int = 1
    com_height: float = 1.2
    step_time: float = 0.5
    dt: float = 0.001
    steps: int = 60
    target_velocity: float | tuple = 0.5
    initial_velocity: float | tuple = 0.2
    initial_com_rel_stance: float | tuple = 0.0
    reach: float = 1.0
    step_width: float = 0.0
    yaw_rate: float = 0.0
    initial_stance_side: int = 1
    replan_period: float = 0.0
    replan_lead: float = 0.0
    placement_record: str = "commanded"
    initial_velocity_jitter: float = 0.0
    acceleration_std: float = 0.0

    def __post_init__(self):
        if self.placement_record not in ("commanded", "realized"):
            raise ConfigError(
                "walker.placement_record", self.placement_record, "must be 'commanded' or 'realized'"
            )
        jitter = _num("walker.initial_velocity_jitter", self.initial_velocity_jitter)
        non_negative("walker.initial_velocity_jitter", jitter)
        field = "walker.acceleration_std"
        noise = non_negative(field, _num(field, self.acceleration_std))
        if noise > 0 and self.backend != "lip":
            raise ConfigError(
                "walker.acceleration_std", self.acceleration_std, "is process noise of the LIP walker only"
            )
        if not isinstance(self.backend, str) or not self.backend:
            raise ConfigError(
                "walker.backend", self.backend, "must be a backend name or package.module:Class"
            )
        if not _is_int(self.axes) or self.axes not in (1, 2):
            raise ConfigError("walker.axes", self.axes, "must be 1 (sagittal) or 2 (3D)")
        for name in ("com_height", "step_time", "dt", "reach"):
            positive(f"walker.{name}", _num(f"walker.{name}", getattr(self, name)))
        for name in ("target_velocity", "initial_velocity", "initial_com_rel_stance"):
            object.__setattr__(self, name, _vector(f"walker.{name}", getattr(self, name), self.axes))
        non_negative("walker.step_width", _num("walker.step_width", self.step_width))
        finite("walker.yaw_rate", _num("walker.yaw_rate", self.yaw_rate))
        if self.axes == 1:
            for name in ("step_width", "yaw_rate"):
                if getattr(self, name) != 0:
                    raise ConfigError(
                        f"walker.{name}", getattr(self, name), "needs a 3D walker (walker.axes = 2)"
                    )
        if not _is_int(self.initial_stance_side) or self.initial_stance_side not in (1, -1):
            raise ConfigError(
                "walker.initial_stance_side", self.initial_stance_side, "must be 1 (left) or -1 (right)"
            )
        if not _is_int(self.steps):
            raise ConfigError("walker.steps", self.steps, "must be an integer >= 1 (20, not 20.0)")
        positive_int("walker.steps", self.steps)
        if whole_ratio(self.step_time, self.dt) is None:
            raise ConfigError("walker.dt", self.dt, f"must divide walker.step_time={self.step_time}")
        for name in ("replan_period", "replan_lead"):
            non_negative(f"walker.{name}", _num(f"walker.{name}", getattr(self, name)))
        if self.replan_period and self.replan_lead >= self.step_time:
            raise ConfigError(
                "walker.replan_lead", self.replan_lead, f"must be < walker.step_time={self.step_time}"
            )


@dataclass(frozen=True)
class ModelSpec:
    """What the policy believes.

    Attributes:
        com_height: believed COM height z_c [m].
        filter_time_constant: the robot's own estimator filter τ as known to a
            lag-aware policy [s]; unset: the true ``sensor.lowpass_time_constant``
            (a robot knows its own filter). Set it to study a wrong belief.
    """

    com_height: float = 1.2
    filter_time_constant: float | None = None

    def __post_init__(self):
        positive("model.com_height", _num("model.com_height", self.com_height))
        if self.filter_time_constant is not None:
            non_negative(
                "model.filter_time_constant", _num("model.filter_time_constant", self.filter_time_constant)
            )


@dataclass(frozen=True)
class RobotSpec:
    """The robot's own state estimator: a property of the robot, the same for every controller.

    Attributes:
        state_estimator: ``"lowpass"`` (the sensor chain's first-order
            filter alone, as in the paper), ``"lag_compensated"`` (the robot
            undoes its filter's lag with its LIP model), ``"kalman"`` (a
            steady-state Kalman filter on the LIP that models the filter) or
            ``"kalman_bias"`` (the same with a COM-reading bias in its state);
            see :mod:`footplace.sensing.estimators`.
        kalman_acceleration_std: σ_a of the Kalman filter's process noise
            [m/s²]: how much unmodelled acceleration it expects (default 0.1:
            measured on Cases 2-4 and the push sweep at 40 dB, 10 seeds, a
            compromise between trusting the model — 0.03 is best with an exact
            model, Case 2 — and following a wrong one — Case 4 wants ≥ 0.1).
        kalman_bias_std: σ_b of the ``"kalman_bias"`` filter's COM-bias
            random walk [m/√s]: how fast the robot expects its COM reading's
            offset to drift (default 1e-4: about 1 cm in 3 hours, a bias
            that is constant over a walk but may drift between walks); see
            :class:`footplace.sensing.estimators.LipKalman`.
        velocity_signal: the velocity the robot measures, ``"com"`` (its COM
            velocity) or ``"alip"`` (its angular momentum about the stance
            contact point divided by M z_c); noise, filter and estimator apply
            to it, and every controller gets it. On the LIP walker (a point
            mass at a constant height, L = M z_c ẋ) the two are the same
            signal; on a MuJoCo robot they differ by the centroidal momentum
            of its swinging legs and body (:mod:`footplace.sim.mujoco.backend`).
    """

    state_estimator: str = "lowpass"
    kalman_acceleration_std: float = 0.1
    kalman_bias_std: float = 1e-4
    velocity_signal: str = "com"

    def __post_init__(self):
        if self.state_estimator not in ESTIMATORS:
            raise UnknownNameError("robot.state_estimator", self.state_estimator, ESTIMATORS)
        if self.velocity_signal not in VELOCITY_SIGNALS:
            raise UnknownNameError("robot.velocity_signal", self.velocity_signal, VELOCITY_SIGNALS)
        for name in ("kalman_acceleration_std", "kalman_bias_std"):
            field = f"robot.{name}"
            positive(field, _num(field, getattr(self, name)))


@dataclass(frozen=True)
class SensorSpec:
    """The sensor chain: noise → low-pass → transport delay → COM bias.

    Attributes:
        snr_db: white-noise SNR [dB] of each channel against that channel's
            RMS over the periodic gait at the target velocity (COM position
            relative to the stance foot; COM velocity); ``inf``: no noise.
        lowpass_time_constant: first-order low-pass τ [s]; 0: none.
        transport_delay: pure delay [s]; 0: none.
        com_position_bias: constant offset added to the COM position reading [m],
            a number (sagittal) or [bx, by] (3D).
        sample_time: sensor period [s]; 0 means every tick.
    """

    snr_db: float = math.inf
    lowpass_time_constant: float = 0.0
    transport_delay: float = 0.0
    com_position_bias: float | tuple = 0.0
    sample_time: float = 0.0

    def __post_init__(self):
        snr = _num("sensor.snr_db", self.snr_db)
        if math.isnan(snr):
            raise ConfigError("sensor.snr_db", self.snr_db, "must be a number (inf for no noise)")
        if snr < MIN_SNR_DB:
            raise ConfigError(
                "sensor.snr_db",
                self.snr_db,
                f"must be >= {MIN_SNR_DB:g} dB (noise 10^5 times the gait's RMS; inf for no noise)",
            )
        for name in ("lowpass_time_constant", "transport_delay", "sample_time"):
            non_negative(f"sensor.{name}", _num(f"sensor.{name}", getattr(self, name)))
        object.__setattr__(
            self, "com_position_bias", _vector("sensor.com_position_bias", self.com_position_bias, 2)
        )  # the walker's axes are checked by the scenario


@dataclass(frozen=True)
class CommandSpec:
    """A target-velocity schedule over time.

    Attributes:
        kind: ``"constant"`` (walker.target_velocity), ``"steps"`` (piecewise
            constant: ``velocities[i]`` from ``times[i]`` on) or ``"ramp"``
            (piecewise linear through the points).
        times: breakpoints [s], increasing, first 0.
        velocities: target at each breakpoint [m/s].
    """

    kind: str = "constant"
    times: tuple = ()
    velocities: tuple = ()

    def __post_init__(self):
        if self.kind not in ("constant", "steps", "ramp"):
            raise ConfigError("command.kind", self.kind, "must be 'constant', 'steps' or 'ramp'")
        for name in ("times", "velocities"):
            if not isinstance(getattr(self, name), (list, tuple)):
                raise ConfigError(f"command.{name}", getattr(self, name), "must be a list")
        times = finite("command.times", list(self.times))
        if times.ndim != 1:
            raise ConfigError("command.times", list(self.times), "must be a list of numbers [s]")
        object.__setattr__(self, "times", tuple(float(t) for t in times))
        velocities = tuple(_vector("command.velocities", v, 2) for v in self.velocities)
        if len({isinstance(v, tuple) for v in velocities}) > 1:
            raise ConfigError(
                "command.velocities", list(self.velocities), "must be all numbers or all [vx, vy]"
            )
        object.__setattr__(self, "velocities", velocities)
        if self.kind != "constant":
            if len(self.times) == 0 or len(self.times) != len(self.velocities):
                raise ConfigError(
                    "command.times", list(self.times), "needs one entry per velocity, at least one"
                )
            if np.any(np.diff(self.times) <= 0) or self.times[0] != 0.0:
                raise ConfigError("command.times", list(self.times), "must start at 0 and increase")

    def targets(self, time_end, constant, axes=1):
        """Target for the end of each step ending at ``time_end`` [s] → ``(len(time_end), axes)`` [m/s].

        ``constant`` is ``walker.target_velocity`` (a number or [vx, vy]); the
        lateral component is the mean lateral velocity vy.
        """
        t = np.asarray(time_end, dtype=float)
        if self.kind == "constant":
            return np.tile(np.array(per_axis(constant, axes), dtype=float), (t.size, 1))
        times = np.asarray(self.times)
        vel = np.array([per_axis(v, axes) for v in self.velocities], dtype=float)  # (k, axes)
        if self.kind == "ramp":
            return np.stack([np.interp(t, times, vel[:, a]) for a in range(axes)], axis=-1)
        return vel[np.searchsorted(times, t, side="right") - 1]


@dataclass(frozen=True)
class DisturbanceSpec:
    """Random disturbances, drawn per walker from its own seed.

    Attributes:
        push_count: pushes per run.
        push_velocity: magnitude of each velocity impulse [m/s]; the sign is random.
        push_window: (start, end) of the interval the push times are drawn in [s].
        push_direction: direction of the pushes in the horizontal plane [deg]
            (0: forward, 90: to the left; the sign of each push is random, so
            0 and 180 are the same). Sagittal scenarios push along x only.
        record_loss_probability: chance that a step's touchdown record is lost.
    """

    push_count: int = 0
    push_velocity: float = 0.3
    push_window: tuple = (5.0, 25.0)
    push_direction: float = 0.0
    record_loss_probability: float = 0.0

    def __post_init__(self):
        if isinstance(self.push_count, bool) or not isinstance(self.push_count, int) or self.push_count < 0:
            raise ConfigError("disturbance.push_count", self.push_count, "must be an integer >= 0")
        non_negative("disturbance.push_velocity", _num("disturbance.push_velocity", self.push_velocity))
        if not isinstance(self.push_window, (list, tuple)):
            raise ConfigError("disturbance.push_window", self.push_window, "must be a list [start, end]")
        window = finite("disturbance.push_window", list(self.push_window)).reshape(-1)
        window = tuple(float(w) for w in window)
        if len(window) != 2 or not window[0] < window[1] or window[0] < 0:
            raise ConfigError(
                "disturbance.push_window", list(self.push_window), "must be [start, end], 0 <= start < end"
            )
        object.__setattr__(self, "push_window", window)
        finite("disturbance.push_direction", _num("disturbance.push_direction", self.push_direction))
        p = _num("disturbance.record_loss_probability", self.record_loss_probability)
        if not 0.0 <= p < 1.0:
            raise ConfigError("disturbance.record_loss_probability", p, "must lie in [0, 1)")


_SECTIONS = {
    "walker": WalkerSpec,
    "model": ModelSpec,
    "robot": RobotSpec,
    "sensor": SensorSpec,
    "command": CommandSpec,
    "disturbance": DisturbanceSpec,
    "biped": BipedSpec,  # mujoco only, like gait, push and humanoid
    "gait": GaitSpec,
    "push": PushSpec,
}
_BACKEND = "backend"
"""A plug-in backend's own section: its ``Options`` fields (:mod:`footplace.sim.plugins`)."""
_HUMANOID = "humanoid"
"""The humanoid section: ``robot = NAME_OR_FILE`` plus any :class:`HumanoidSpec` field to override."""


@dataclass(frozen=True)
class Scenario:
    """One experiment: the true walker, the policy's model, the sensors.

    Attributes:
        name: identifier.
        description: one line for tables.
        seed: base seed of every random stream of the walker.
        policy: per-method keyword options, ``{"online": {"k_fp": 6}}``.
        biped, gait, push: the MuJoCo biped's body (:class:`~footplace.sim.mujoco.BipedSpec`),
            walking controller (:class:`~footplace.sim.mujoco.GaitSpec`) and force
            pushes (:class:`~footplace.sim.mujoco.PushSpec`); only with
            ``walker.backend = "mujoco"`` (then body and gait default to the
            biped's). ``walker.com_height``/``step_time``/``dt`` and
            ``gait.com_height``/``step_time``/``biped.timestep`` are one value
            each: a file (or :meth:`from_dict` mapping) gives either, and its
            ``model.com_height`` defaults to it (a :class:`ModelSpec` built in
            code keeps its own 1.2 m default: pass the height).
        humanoid: a humanoid robot (:class:`~footplace.sim.mujoco.robots.HumanoidSpec`)
            instead of the biped; in a file, ``[humanoid] robot = "g1"`` (a
            shipped spec or a spec file) and any spec field to override. Its
            COM height, step time, step width and timestep fill the walker's
            and the gait's where these are not given; the gait's controller
            runs every physics step.
    """

    name: str = "scenario"
    description: str = ""
    seed: int = 0
    walker: WalkerSpec = field(default_factory=WalkerSpec)
    model: ModelSpec = field(default_factory=ModelSpec)
    robot: RobotSpec = field(default_factory=RobotSpec)
    sensor: SensorSpec = field(default_factory=SensorSpec)
    command: CommandSpec = field(default_factory=CommandSpec)
    disturbance: DisturbanceSpec = field(default_factory=DisturbanceSpec)
    policy: dict = field(default_factory=dict)
    biped: BipedSpec | None = None
    gait: GaitSpec | None = None
    push: PushSpec | None = None
    humanoid: HumanoidSpec | None = None
    backend: dict = field(default_factory=dict)

    def __post_init__(self):
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2**63:
            raise ConfigError("seed", self.seed, "must be an integer in [0, 2**63)")
        for name in ("name", "description"):
            if not isinstance(getattr(self, name), str):
                raise ConfigError(name, getattr(self, name), "must be a string")
        if not isinstance(self.policy, dict) or not all(isinstance(v, dict) for v in self.policy.values()):
            raise ConfigError("policy", self.policy, "must be a table of per-method tables")
        _check_mujoco(self)
        _check_plugin_backend(self)
        axes = self.walker.axes
        if axes == 1 and isinstance(self.sensor.com_position_bias, tuple):
            raise ConfigError(
                "sensor.com_position_bias",
                list(self.sensor.com_position_bias),
                "must be a number: the scenario is sagittal (walker.axes = 1)",
            )
        if axes == 1 and self.disturbance.push_direction % 180 != 0:
            raise ConfigError(
                "disturbance.push_direction",
                self.disturbance.push_direction,
                "needs a 3D walker (walker.axes = 2)",
            )
        for v in self.command.velocities:
            if isinstance(v, tuple) and axes == 1:
                raise ConfigError("command.velocities", list(v), "must be numbers: the scenario is sagittal")
        if self.sensor.sample_time and whole_ratio(self.sensor.sample_time, self.walker.dt) is None:
            raise ConfigError(
                "sensor.sample_time", self.sensor.sample_time, "must be a multiple of walker.dt"
            )
        period = self.sensor.sample_time or self.walker.dt
        if self.sensor.transport_delay and whole_ratio(self.sensor.transport_delay, period) is None:
            raise ConfigError(
                "sensor.transport_delay",
                self.sensor.transport_delay,
                f"must be a multiple of the sensor's sample time {period:g} s "
                "(sensor.sample_time, else walker.dt)",
            )
        for section in ("walker", "model"):  # e^(T/T_c) growth per step within float range
            check_step_exponent(
                f"{section}.com_height",
                getattr(self, section).com_height,
                "walker.step_time",
                self.walker.step_time,
                GRAVITY,
            )

    # -- construction -----------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict, *, source: str = "<dict>") -> Scenario:
        """Build and validate from a parsed TOML mapping; unknown keys raise."""
        if not isinstance(data, dict):
            raise ScenarioError(f"{source}: a scenario must be a table")
        origins = _shared_origins(data)
        try:
            return cls._from_tables(_mujoco_shared_values(data, source), source)
        except ConfigError as exc:  # a value given once is named where the user gave it, also in the reason
            field, reason = origins.get(exc.field, exc.field), exc.reason
            for filled, origin in origins.items():
                reason = reason.replace(f"{filled}=", f"{origin}=")
            if (field, reason) != (exc.field, exc.reason):
                raise ConfigError(field, exc.value, reason) from None
            raise

    @classmethod
    def _from_tables(cls, data: dict, source: str) -> Scenario:
        top = {}
        for key, value in data.items():
            if key in _SECTIONS:
                section = _SECTIONS[key]
                if not isinstance(value, dict):
                    raise ConfigError(key, value, "must be a table")
                known = {f.name for f in fields(section)}
                for sub in value:
                    if sub not in known:
                        raise UnknownNameError("key", f"{key}.{sub}", sorted(f"{key}.{k}" for k in known))
                try:
                    top[key] = section(**value)
                except TypeError as exc:  # pragma: no cover - guarded by the key check
                    raise ScenarioError(f"{source}: [{key}]: {exc}") from None
            elif key in ("name", "description", "seed", "policy", _BACKEND):
                top[key] = value
            elif key == _HUMANOID:
                top[key] = _humanoid_from_table(value, source)
            else:
                raise UnknownNameError(
                    "key",
                    key,
                    sorted([*_SECTIONS, _HUMANOID, _BACKEND, "name", "description", "seed", "policy"]),
                )
        return cls(**top)

    @classmethod
    def from_toml(cls, path) -> Scenario:
        """Load a scenario file; the name defaults to the file's stem."""
        path = Path(path)
        data = read_toml(path)
        data.setdefault("name", path.stem)
        return cls.from_dict(data, source=str(path))

    def to_dict(self) -> dict:
        """A TOML-ready mapping (round-trips through :meth:`from_dict`; unset fields omitted)."""
        data = dataclasses.asdict(self)
        if data[_HUMANOID] is None:
            del data[_HUMANOID]
        else:
            data[_HUMANOID] = {k: v for k, v in data[_HUMANOID].items() if k != "source" or v}
        for section in _SECTIONS:
            if data[section] is None:  # a mujoco-only section of another backend
                del data[section]
                continue
            data[section] = {k: v for k, v in data[section].items() if v is not None}
        return data

    def with_overrides(self, assignments) -> Scenario:
        """A copy with ``"section.field=value"`` assignments applied (``--set``).

        On a MuJoCo scenario a value that another was filled from carries it
        along (:func:`_release_followers`): ``humanoid.com_height`` moves
        ``walker.com_height``, which moves ``gait.com_height`` and
        ``model.com_height``, unless these were set to other values.
        ``humanoid.robot`` walks that robot's own spec (set first, so the
        other ``humanoid.*`` assignments change it).
        """
        data = self.to_dict()
        parsed = [(*parse_override(text), text) for text in assignments]
        parsed.sort(key=lambda kvt: kvt[0] != f"{_HUMANOID}.robot")  # stable: the robot first
        for key, value, text in parsed:
            parts = key.split(".")
            if parts[0] == _BACKEND and len(parts) == 2 and parts[1]:  # a plug-in's option: checked by it
                data.setdefault(_BACKEND, {})[parts[1]] = value
                continue
            if parts[0] == "policy":  # policy.METHOD.OPTION: checked by the policy itself
                method, _, option = key[len("policy.") :].rpartition(".")  # METHOD may be mypkg.mod:Class
                if not method or not option:
                    raise ConfigError("--set", text, "a policy option looks like policy.METHOD.OPTION=VALUE")
                data["policy"].setdefault(method, {})[option] = value
                continue
            target = data
            if len(parts) == 2 and parts[0] in _SECTIONS:  # an absent (mujoco-only) section
                data.setdefault(parts[0], {})
            for part in parts[:-1]:
                if part not in target or not isinstance(target[part], dict):
                    raise UnknownNameError("key", key, _keys_near(key))
                target = target[part]
            if key not in _all_keys(self):
                raise UnknownNameError("key", key, _keys_near(key))
            _release_followers(data, key)
            if key == f"{_HUMANOID}.robot":  # another robot: none of the old robot's spec is kept
                for name in _HUMANOID_FOLLOWERS:
                    if name.startswith(f"{_HUMANOID}."):
                        _release_followers(data, name)
                target.clear()
            target[parts[-1]] = value
        return Scenario.from_dict(data, source="--set")

    def policy_options(self, method: str) -> dict:
        """Keyword options for ``method`` from the ``[policy.METHOD]`` table.

        A plug-in's options may be keyed by its import path or entry-point name
        (as ``--method`` names it) or by the controller's own ``name``
        (``policy.offset_lip.gain`` for ``--method mypkg.mod:OffsetLipPolicy``);
        the key the method is given by wins.
        """
        if method in self.policy:
            return dict(self.policy[method])
        if isinstance(method, str) and (":" in method or method not in BUILTIN_POLICY_NAMES()):
            from footplace.control.registry import resolve_policy

            try:
                name = resolve_policy(method).name
            except FootplaceError:
                return {}
            return dict(self.policy.get(name, {}))
        return {}


_MUJOCO_SHARED = (
    ("walker", "com_height", "gait", "com_height"),
    ("walker", "step_time", "gait", "step_time"),
    ("walker", "dt", "biped", "timestep"),
)
"""Values a mujoco scenario states once: (section, key, section, key) pairs that must agree."""


_HUMANOID_SHARED = (
    ("walker", "com_height", "com_height"),
    ("walker", "step_time", "step_time"),
    ("walker", "dt", "timestep"),
    ("walker", "step_width", "step_width"),
)
"""A humanoid scenario's defaults from its robot spec: (section, key, spec field)."""

_GAIT_SHARED = ("com_height", "step_time")
"""The walker's values a MuJoCo gait holds too (``walker.KEY`` = ``gait.KEY``)."""

_GAIT_FOLLOWERS = {
    "walker.com_height": ("gait.com_height", "model.com_height"),
    "gait.com_height": ("walker.com_height",),
    "walker.step_time": ("gait.step_time",),
    "gait.step_time": ("walker.step_time",),
}
"""Every MuJoCo scenario's filled values: a key → the keys it fills."""

_BIPED_FOLLOWERS = {
    **_GAIT_FOLLOWERS,
    "walker.dt": ("biped.timestep",),
    "biped.timestep": ("walker.dt",),
}
"""The MuJoCo biped's filled values (:func:`_mujoco_shared_values`): a key → the keys it fills."""

_HUMANOID_FOLLOWERS = {
    "humanoid.com_height": ("walker.com_height",),
    "humanoid.step_time": ("walker.step_time",),
    "humanoid.step_width": ("walker.step_width",),
    "humanoid.timestep": ("walker.dt", "gait.control_period"),
    **_GAIT_FOLLOWERS,
}
"""A humanoid scenario's filled values (:func:`_mujoco_shared_values`): a key → the keys it fills."""

HUMANOID_REACH = 0.5
"""A humanoid scenario's default ``gait.reach`` [m] (the biped's 0.45 m is for its own legs)."""


def _humanoid_from_table(table, source: str = "<dict>") -> HumanoidSpec:
    """The ``[humanoid]`` table as a :class:`HumanoidSpec`: ``robot = NAME_OR_FILE`` plus overrides.

    A table without ``robot`` is a whole spec. A relative spec path is taken
    from the scenario file's folder.
    """
    if isinstance(table, HumanoidSpec):
        return table
    if not isinstance(table, dict):
        raise ConfigError("humanoid", table, "must be a table")
    table = dict(table)
    robot = table.pop("robot", None)
    if robot is None:
        return HumanoidSpec.from_dict(table)
    if not isinstance(robot, str) or not robot:
        raise ConfigError(
            "humanoid.robot", robot, "must be a shipped robot name (g1, t1) or a spec file path"
        )
    given = robot
    if robot.endswith(".toml") and not Path(robot).is_absolute() and source not in ("<dict>", "--set"):
        robot = str(Path(source).parent / robot)
    try:
        return load_humanoid_spec(robot, overrides=table)
    except ScenarioError as exc:  # the spec file cannot be read or parsed: the field that named it
        raise ConfigError("humanoid.robot", given, str(exc)) from None


def _release_followers(data: dict, key: str) -> None:
    """Before ``data[key]`` changes (``--set``): drop the values filled from it, so they are filled again.

    A scenario's mapping (:meth:`Scenario.to_dict`) holds the filled values
    as if they had been given; those still equal to ``key``'s value (and the
    values filled from them in turn) are taken for filled and removed, so
    that :func:`_mujoco_shared_values` fills them from the new value and an
    error in one of them names ``key`` (:func:`_shared_origins`). A value set
    to something else stays. Other backends' mappings are not touched.
    """
    walker = data.get("walker")
    if not isinstance(walker, dict) or walker.get("backend") != "mujoco":
        return
    followers = _HUMANOID_FOLLOWERS if _HUMANOID in data else _BIPED_FOLLOWERS
    section, _, name = key.partition(".")
    table = data.get(section)
    if key not in followers or not isinstance(table, dict) or name not in table:
        return
    stack, seen = [(key, table[name])], {key}
    while stack:
        source, value = stack.pop()
        for follower in followers.get(source, ()):
            section, _, name = follower.partition(".")
            table = data.get(section)
            if follower in seen or not isinstance(table, dict) or name not in table:
                continue
            if not isinstance(table[name], bool) and table[name] == value:
                del table[name]
                seen.add(follower)
                stack.append((follower, value))


def _mujoco_shared_values(data: dict, source: str = "<dict>") -> dict:
    """A mujoco scenario's mapping with the values the walker and the robot share filled in.

    ``walker.com_height`` is ``gait.com_height`` (the whole-body COM height
    the stance leg holds), ``walker.step_time`` is ``gait.step_time`` and
    ``walker.dt`` is ``biped.timestep``: whichever of a pair is given fills
    the other, neither gives the biped's default. With a ``[humanoid]``
    section its robot spec gives these defaults instead (and
    ``walker.step_width``), ``walker.dt`` is the spec's ``timestep``, the
    gait's controller runs every physics step (``gait.control_period``) and
    reaches :data:`HUMANOID_REACH`. ``model.com_height`` defaults to the same
    COM height (the robot knows its gait). Other backends' mappings are
    returned unchanged.
    """
    walker = data.get("walker")
    if not isinstance(walker, dict) or walker.get("backend") != "mujoco":
        return data
    data = dict(data)
    tables = {"walker": dict(walker)}
    for name in ("gait", "biped", "model"):
        value = data.get(name, {})
        if not isinstance(value, dict):
            return data  # from_dict names the bad table
        tables[name] = dict(value)
    if _HUMANOID in data:
        if "biped" in data:
            raise ConfigError("biped", "[biped]", "a scenario walks a [humanoid] or the [biped], not both")
        spec = _humanoid_from_table(data[_HUMANOID], source)
        data[_HUMANOID] = spec
        if tables["walker"].get("axes", 1) != 2:
            raise ConfigError(
                "walker.axes", tables["walker"].get("axes", 1), "a humanoid walks in 3D (walker.axes = 2)"
            )
        del tables["biped"]
        for section, key, spec_key in _HUMANOID_SHARED:
            default = getattr(spec, spec_key)
            if key in _GAIT_SHARED:  # the gait's value, else the robot's
                default = tables["gait"].get(key, default)
            tables[section].setdefault(key, default)
        if tables["walker"]["dt"] != spec.timestep:
            raise ConfigError(
                "walker.dt",
                tables["walker"]["dt"],
                f"must equal humanoid.timestep={spec.timestep} (the robot's)",
            )
        gait = tables["gait"]
        for key in _GAIT_SHARED:
            gait.setdefault(key, tables["walker"][key])
        gait.setdefault("control_period", spec.timestep)
        gait.setdefault("reach", HUMANOID_REACH)
    else:
        defaults = {"gait": GaitSpec, "biped": BipedSpec}
        for section, key, other, other_key in _MUJOCO_SHARED:
            value = tables[section].get(
                key, tables[other].get(other_key, getattr(defaults[other], other_key))
            )
            tables[section].setdefault(key, value)
            tables[other].setdefault(other_key, value)
    tables["model"].setdefault("com_height", tables["walker"]["com_height"])
    data.update(tables)
    return data


def _shared_origins(data: dict) -> dict[str, str]:
    """The fields :func:`_mujoco_shared_values` fills from the other one of their pair → that one.

    ``{"walker.step_time": "gait.step_time"}`` when only ``gait.step_time``
    was given: an error in the filled value names the field the user set.
    """
    walker = data.get("walker")
    if not isinstance(walker, dict) or walker.get("backend") != "mujoco":
        return {}
    tables = {name: data.get(name) if isinstance(data.get(name), dict) else {} for name in _SECTIONS}
    origins = {}
    if _HUMANOID in data:  # the walker's value is the gait's, else the robot spec's
        for section, key, spec_key in _HUMANOID_SHARED:
            if key not in tables[section]:
                given = key in _GAIT_SHARED and key in tables["gait"]
                origins[f"{section}.{key}"] = f"gait.{key}" if given else f"{_HUMANOID}.{spec_key}"
        for key in _GAIT_SHARED:
            if key not in tables["gait"]:
                origins[f"gait.{key}"] = origins.get(f"walker.{key}", f"walker.{key}")
        if "control_period" not in tables["gait"]:
            origins["gait.control_period"] = f"{_HUMANOID}.timestep"
        if "com_height" not in tables["model"]:
            origins["model.com_height"] = origins.get("walker.com_height", "walker.com_height")
        return origins
    for section, key, other, other_key in _MUJOCO_SHARED:
        if key not in tables[section] and other_key in tables[other]:
            origins[f"{section}.{key}"] = f"{other}.{other_key}"
        if other_key not in tables[other] and key in tables[section]:
            origins[f"{other}.{other_key}"] = f"{section}.{key}"
    if "com_height" not in tables["model"]:
        origins["model.com_height"] = origins.get("walker.com_height", "walker.com_height")
    return origins


def _check_plugin_backend(scenario: Scenario) -> None:
    """A plug-in backend: it resolves, its ``[backend]`` table fits its options; built-ins take none."""
    name, table = scenario.walker.backend, scenario.backend
    if not isinstance(table, dict):
        raise ConfigError(_BACKEND, table, "must be a table of the plug-in backend's options")
    if is_builtin(name):
        if table:
            raise ConfigError(
                _BACKEND, table, f"[backend] is a plug-in backend's section; {name!r} has its own"
            )
        return
    backend_options(name, table)  # resolves the plug-in and validates its options, or raises
    if scenario.disturbance.push_count:
        raise ConfigError(
            "disturbance.push_count",
            scenario.disturbance.push_count,
            f"velocity impulses are the LIP walker's, not {name!r}'s",
        )


def _check_mujoco(scenario: Scenario) -> None:
    """The mujoco-only sections: present only with ``walker.backend = "mujoco"``, filled and consistent."""
    walker = scenario.walker
    if walker.backend != "mujoco":
        for name in ("biped", "gait", "push", _HUMANOID):
            if getattr(scenario, name) is not None:
                raise ConfigError(
                    name, walker.backend, f"[{name}] needs walker.backend = 'mujoco', not {walker.backend!r}"
                )
        if walker.placement_record != "commanded":
            raise ConfigError(
                "walker.placement_record",
                walker.placement_record,
                "'realized' needs walker.backend = 'mujoco'",
            )
        return
    for name, cls in (
        ("biped", BipedSpec),
        ("gait", GaitSpec),
        ("push", PushSpec),
        (_HUMANOID, HumanoidSpec),
    ):
        value = getattr(scenario, name)
        if value is not None and not isinstance(value, cls):
            raise ConfigError(name, type(value).__name__, f"must be a {cls.__name__}")
    if scenario.humanoid is not None:
        _check_humanoid(scenario)
    elif scenario.biped is None:
        object.__setattr__(scenario, "biped", BipedSpec(timestep=walker.dt))
    if scenario.gait is None:
        gait = GaitSpec(com_height=walker.com_height, step_time=walker.step_time)
        object.__setattr__(scenario, "gait", gait)
    if scenario.humanoid is None:
        for section, key, other, other_key in _MUJOCO_SHARED:
            mine, theirs = (
                getattr(getattr(scenario, section), key),
                getattr(getattr(scenario, other), other_key),
            )
            if mine != theirs:
                raise ConfigError(
                    f"{other}.{other_key}",
                    theirs,
                    f"must equal {section}.{key}={mine} (the biped's own value)",
                )
        scenario.gait.check_fits(scenario.biped)
        if scenario.gait.ankle != "passive":
            raise ConfigError(
                "gait.ankle", scenario.gait.ankle, "the biped's sphere feet have no ankle: 'passive' only"
            )
    if walker.initial_stance_side != 1:
        raise ConfigError(
            "walker.initial_stance_side", walker.initial_stance_side, "the biped starts on its left foot (1)"
        )
    if walker.yaw_rate != 0:
        raise ConfigError("walker.yaw_rate", walker.yaw_rate, "the biped does not turn (mujoco: 0 only)")
    if scenario.disturbance.push_count:
        raise ConfigError(
            "disturbance.push_count",
            scenario.disturbance.push_count,
            "velocity impulses are the LIP walker's; push the biped with a [push] section (force × duration)",
        )
    push = scenario.push
    if push is not None and walker.axes == 1 and push.direction % 180 != 0:
        raise ConfigError("push.direction", push.direction, "needs a 3D walker (walker.axes = 2)")
    check_speeds(walker.initial_velocity, walker.initial_velocity_jitter, push, scenario.biped)  # biped: None


def _check_humanoid(scenario: Scenario) -> None:
    """A humanoid scenario: 3D, its gait agreeing with the walker, the controller fast enough."""
    walker, gait, spec = scenario.walker, scenario.gait, scenario.humanoid
    if scenario.biped is not None:
        raise ConfigError("biped", "[biped]", "a scenario walks a [humanoid] or the [biped], not both")
    if walker.axes != 2:
        raise ConfigError("walker.axes", walker.axes, "a humanoid walks in 3D (walker.axes = 2)")
    if gait is None:
        gait = GaitSpec(
            com_height=walker.com_height,
            step_time=walker.step_time,
            control_period=walker.dt,
            reach=HUMANOID_REACH,
        )
        object.__setattr__(scenario, "gait", gait)
    for key in _GAIT_SHARED:
        if getattr(gait, key) != getattr(walker, key):
            raise ConfigError(
                f"gait.{key}", getattr(gait, key), f"must equal walker.{key}={getattr(walker, key)}"
            )
    if walker.dt != spec.timestep:
        raise ConfigError(
            "walker.dt", walker.dt, f"must equal humanoid.timestep={spec.timestep} (the robot's)"
        )
    if whole_ratio(gait.control_period, walker.dt) is None or gait.control_period > 4 * walker.dt + 1e-12:
        raise ConfigError(
            "gait.control_period",
            gait.control_period,
            f"must be 1 to 4 physics steps of humanoid.timestep={spec.timestep} (the whole-body controller)",
        )


def BUILTIN_POLICY_NAMES() -> tuple[str, ...]:  # noqa: N802 -- read lazily: control imports nothing from here
    """The built-in controllers' names."""
    from footplace.control.registry import POLICIES

    return tuple(POLICIES)


def _keys_near(key: str) -> list[str]:
    """The keys to offer for an unknown ``key``: its section's, or the sections and top-level keys."""
    import difflib

    keys = _all_keys(None)
    sections = [*_SECTIONS, _HUMANOID]
    section = key.split(".", 1)[0]
    close = difflib.get_close_matches(section, sections, n=1)
    if section not in sections and close:
        section = close[0]
    mine = [k for k in keys if k.startswith(f"{section}.")]
    if mine:
        return mine
    return ["name", "description", "seed", *(f"{name}.…" for name in (*_SECTIONS, _HUMANOID, "policy"))]


def _all_keys(scenario: Scenario | None) -> list[str]:
    keys = ["name", "description", "seed"]
    for section in _SECTIONS:
        keys += [f"{section}.{f.name}" for f in fields(_SECTIONS[section])]
    keys += [f"{_BACKEND}.OPTION", f"{_HUMANOID}.robot"] + [
        f"{_HUMANOID}.{name}" for name in HumanoidSpec.field_names() if name != "source"
    ]
    return keys + ["policy.METHOD.OPTION"]


def read_toml(path) -> dict:
    """Parse a TOML scenario file.

    Only a regular UTF-8 file of at most 1 MiB is read
    (:data:`footplace._files.MAX_TEXT_FILE_BYTES`): a directory, FIFO or
    device is refused without blocking.

    Raises:
        ScenarioError: unreadable, not a regular file, too large, not UTF-8,
            malformed TOML, or nested too deeply to parse.
    """
    from footplace._files import read_text_file

    path = Path(path)
    text = read_text_file(path, what="scenario file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"malformed TOML in {str(path)!r}: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"malformed TOML in {str(path)!r}: nested too deeply") from None


def parse_override(text: str) -> tuple[str, Any]:
    """Split ``KEY=VALUE``; VALUE is read as a TOML value, else kept as a string."""
    if "=" not in text:
        raise ConfigError("--set", text, "must look like KEY=VALUE, e.g. walker.com_height=0.9")
    key, raw = (s.strip() for s in text.split("=", 1))
    if not key:
        raise ConfigError("--set", text, "has an empty key")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


_PACKAGE_SCENARIOS = "footplace.experiments.scenarios"


def list_scenarios() -> list[str]:
    """Names of the scenarios shipped in the package (``case1`` ... and sweeps)."""
    root = resources.files(_PACKAGE_SCENARIOS)
    return sorted(_walk(root, ""))


def _walk(node, prefix):
    for entry in node.iterdir():
        if entry.is_dir() and not entry.name.startswith("_"):
            yield from _walk(entry, f"{prefix}{entry.name}/")
        elif entry.name.endswith(".toml"):
            yield prefix + entry.name[: -len(".toml")]


def load_scenario(name_or_path) -> Scenario:
    """A shipped scenario by name (``case2``, ``sweeps/lag_tau5ms``) or a scenario file by path.

    Unambiguous: a shipped name always means the shipped scenario, even
    where a local file or folder has that name; anything else is a path
    (``case2.toml`` or ``./case2`` for a local file). A :class:`Path` is
    always a path.

    Raises:
        UnknownNameError: neither a shipped name nor an existing file.
        ScenarioError: the file cannot be read or parsed.
    """
    text = str(name_or_path)
    path = Path(text)
    shipped = not isinstance(name_or_path, Path) and not text.endswith(".toml") and text in list_scenarios()
    if not shipped:
        if text.endswith(".toml") or path.exists() or isinstance(name_or_path, Path):
            return Scenario.from_toml(path)
        raise UnknownNameError("scenario", text, list_scenarios())
    resource = resources.files(_PACKAGE_SCENARIOS).joinpath(f"{text}.toml")
    with resources.as_file(resource) as file:
        return Scenario.from_toml(file)
