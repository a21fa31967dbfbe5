"""Parameters of the MuJoCo biped and of its walking controller, validated before MuJoCo sees them.

Two frozen records: :class:`BipedSpec` (the body, its contacts, its servo
gains and the physics options: everything the MJCF is written from) and
:class:`GaitSpec` (what the low-level walking controller holds: COM height,
step time, swing-foot trajectory, touchdown window, reach). Every field is in
SI units; an invalid value raises :class:`~footplace.errors.ConfigError`
naming the field (``biped.<name>`` or ``gait.<name>``) at construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from footplace._validate import finite, finite_number, non_negative_number, positive_number
from footplace.errors import ConfigError, UnknownNameError
from footplace.sim.mujoco import ranges

__all__ = ["ANKLE_MODES", "HEIGHT_SIGNALS", "BipedSpec", "GaitSpec", "PushSpec"]

ANKLE_MODES = ("passive", "stiff")
"""A humanoid's stance ankle (``gait.ankle``): :class:`GaitSpec`."""

HEIGHT_SIGNALS = ("kinematic", "oracle")
"""The COM height the stance leg regulates to ``gait.com_height`` (``gait.height_signal``):

* ``"kinematic"``: the robot's own estimate, the COM's height above the
  stance contact point (the sole, or the sphere foot's lowest point) and its
  rate from the legs' kinematics (joint angles and base attitude: what leg
  odometry gives; the encoders are exact here, the sensor chain's noise acts
  on the horizontal signals), the LIP's z_c about its pivot;
* ``"oracle"``: the simulator's true COM height above the floor and its
  vertical velocity, which no robot measures. Before the robot-side default
  every MuJoCo table used it; docs/mujoco.md gives the difference.
"""


def _check_positive(prefix: str, record: object, names: tuple[str, ...]) -> None:
    for name in names:
        positive_number(f"{prefix}.{name}", getattr(record, name))  # one number: a list is refused


@dataclass(frozen=True)
class BipedSpec:
    """The biped: a box torso on two telescoping legs with sphere feet.

    Geometry (torso frame, x forward, y left, z up; the hip line is the
    torso's origin). Each leg hangs from a hip at (0, ±hip_width/2, 0): a hip
    roll hinge (3D model only, axis x), a hip pitch hinge (axis y), a thigh
    capsule, then a prismatic knee along the leg (positive = extension) that
    carries the shank capsule and the foot sphere. At knee position 0 the foot
    centre is ``leg_length`` below the hip. Leg mass = thigh + shank + foot.

    Gains are those of MuJoCo's own servos (position gain ``kp``, velocity gain
    ``kd``, integrated implicitly by ``implicitfast``); each leg switches between
    its stance and its swing gains at every support exchange.

    Attributes:
        torso_mass: torso mass [kg].
        torso_depth, torso_width, torso_height: torso box size (x, y, z) [m].
        torso_com_above_hip: torso box centre above the hip line [m].
        hip_width: distance between the two hip joints [m].
        thigh_mass, shank_mass, foot_mass: link masses [kg].
        leg_length: hip to foot centre at knee position 0 [m].
        thigh_length: length of the thigh capsule below the hip [m].
        shank_length: length of the shank capsule above the foot [m].
        knee_min, knee_max: knee travel, contraction (< 0) and extension (> 0) [m].
        foot_radius: sphere foot radius [m].
        friction: sliding friction coefficient foot-ground [–].
        torsional_friction: torsional friction of the foot contact (3D only,
            condim 4; holds the yaw the hips cannot) [m].
        stance_height_kp, stance_height_kd: stance leg COM-height servo [N/m], [N·s/m].
        torso_kp, torso_kd: stance hip torso-attitude servo [N·m/rad], [N·m·s/rad].
        swing_hip_kp, swing_hip_kd: swing hip joint servo [N·m/rad], [N·m·s/rad].
        swing_knee_kp, swing_knee_kd: swing knee joint servo [N/m], [N·s/m].
        timestep: physics step [s].
        gravity: gravitational acceleration [m/s²].
    """

    torso_mass: float = 30.0
    torso_depth: float = 0.2
    torso_width: float = 0.3
    torso_height: float = 0.4
    torso_com_above_hip: float = 0.2
    hip_width: float = 0.2
    thigh_mass: float = 1.4
    shank_mass: float = 0.9
    foot_mass: float = 0.2
    leg_length: float = 0.9
    thigh_length: float = 0.45
    shank_length: float = 0.4
    knee_min: float = -0.3
    knee_max: float = 0.15
    foot_radius: float = 0.025
    friction: float = 1.0
    torsional_friction: float = 0.05
    stance_height_kp: float = 10000.0
    stance_height_kd: float = 800.0
    torso_kp: float = 1500.0
    torso_kd: float = 150.0
    swing_hip_kp: float = 1500.0
    swing_hip_kd: float = 40.0
    swing_knee_kp: float = 8000.0
    swing_knee_kd: float = 150.0
    timestep: float = 0.001
    gravity: float = 9.81

    def __post_init__(self) -> None:
        _check_positive(
            "biped",
            self,
            tuple(
                f.name for f in fields(self) if f.name not in ("knee_min", "knee_max", "torsional_friction")
            ),
        )
        finite_number("biped.knee_min", self.knee_min)
        finite_number("biped.knee_max", self.knee_max)
        non_negative_number("biped.torsional_friction", self.torsional_friction)
        if not self.knee_min < 0.0:
            raise ConfigError("biped.knee_min", self.knee_min, "must be < 0 (the knee contracts to swing)")
        if not self.knee_max > 0.0:
            raise ConfigError("biped.knee_max", self.knee_max, "must be > 0 (the knee extends to push)")
        shortest = self.leg_length + self.knee_min
        if not shortest > self.thigh_length + self.foot_radius:
            raise ConfigError(
                "biped.knee_min",
                self.knee_min,
                f"leaves the leg {shortest:.3g} m, not longer than thigh_length + foot_radius"
                f" = {self.thigh_length + self.foot_radius:.3g} m",
            )
        if not self.shank_length + self.foot_radius < shortest:
            raise ConfigError(
                "biped.shank_length",
                self.shank_length,
                f"must be < leg_length + knee_min − foot_radius = {shortest - self.foot_radius:.3g} m",
            )
        if not self.hip_width < self.torso_width:
            raise ConfigError("biped.hip_width", self.hip_width, f"must be < torso_width={self.torso_width}")
        ranges.check_biped(self)  # where MuJoCo simulates it (sizes, masses, servos per timestep)

    @property
    def leg_mass(self) -> float:
        """Mass of one leg, thigh + shank + foot [kg]."""
        return self.thigh_mass + self.shank_mass + self.foot_mass

    @property
    def total_mass(self) -> float:
        """Torso plus two legs [kg]."""
        return self.torso_mass + 2.0 * self.leg_mass


@dataclass(frozen=True)
class GaitSpec:
    """What the low-level walking controller holds and how the swing foot moves.

    Swing foot, world frame, phase σ = t / T_land with T_land = step_time −
    touchdown_lead (t since the step began):

    * horizontal: f(t) = f_0 + (g(t) − f_0) b(σ), b(σ) = 10σ³ − 15σ⁴ + 6σ⁵
      (min-jerk, zero velocity at both ends), towards the foothold g(t);
    * vertical: z(t) = r + h · 64σ³(1 − σ)³ + v_land T_land σ²(1 − σ) for σ ≤ 1
      (ż(0) = 0, z(1) = r, ż(1) = −v_land), then z = r − v_land (t − T_land)
      until contact, no lower than r − 2 cm.

    Touchdown is the first foot contact (touch force > contact_force) within
    [step_time − contact_window, step_time]; support is exchanged at
    step_time. Contact before the window is a scuff and is ignored.

    Attributes:
        com_height: whole-body COM height the stance leg holds [m].
        step_time: nominal step duration T [s].
        swing_height: foot clearance h at mid-swing [m].
        landing_speed: descent speed v_land at the nominal contact [m/s].
        touchdown_lead: nominal contact this long before the exchange [s].
        contact_window: contact counts as touchdown only this long before the exchange [s].
        contact_force: contact threshold of the foot's touch sensor [N].
        reach: largest horizontal |placement| the leg is sent to; larger
            commands are clamped to it (and reported) [m].
        fall_height: COM below this fraction of com_height is a fall [–].
        fall_tilt: torso tilt beyond this is a fall [rad].
        control_period: the controller's period [s], a whole multiple of the
            physics step; between updates MuJoCo's servos track targets
            extrapolated at their rates, u(t) = u_0 + u̇_0 (t − t_0).
            ``control_period`` = timestep runs it every tick, between
            ``mj_step1`` and ``mj_step2``.
        foothold: how the swing foot tracks its foothold,
            ``"predicted_com"`` (re-aimed at every update from the newest
            measurement) or ``"world"`` (fixed in the world when planned, and
            at each re-plan); :data:`footplace.sim.mujoco.gait.FOOTHOLDS`.
        ankle: a humanoid's stance ankle, ``"passive"`` (no stiffness, a little
            damping: the sole is the LIP's pivot) or ``"stiff"`` (held flat by
            its servo, as in double support); the biped's point feet are
            passive by construction and accept ``"passive"`` only.
        height_signal: the COM height the stance leg holds at ``com_height``,
            ``"kinematic"`` (the robot's estimate: above the stance contact,
            from the legs' kinematics) or ``"oracle"`` (the true height above
            the floor); :data:`HEIGHT_SIGNALS`.
    """

    com_height: float = 1.0
    step_time: float = 0.4
    swing_height: float = 0.06
    landing_speed: float = 0.1
    touchdown_lead: float = 0.01
    contact_window: float = 0.04
    contact_force: float = 1.0
    reach: float = 0.45
    fall_height: float = 0.7
    fall_tilt: float = 0.7
    control_period: float = 0.005
    foothold: str = "predicted_com"
    ankle: str = "passive"
    height_signal: str = "kinematic"

    def __post_init__(self) -> None:
        from footplace.sim.mujoco.gait import FOOTHOLDS

        if not isinstance(self.foothold, str) or self.foothold not in FOOTHOLDS:
            raise UnknownNameError("gait.foothold", self.foothold, FOOTHOLDS)
        if not isinstance(self.ankle, str) or self.ankle not in ANKLE_MODES:
            raise UnknownNameError("gait.ankle", self.ankle, ANKLE_MODES)
        if not isinstance(self.height_signal, str) or self.height_signal not in HEIGHT_SIGNALS:
            raise UnknownNameError("gait.height_signal", self.height_signal, HEIGHT_SIGNALS)
        words = ("landing_speed", "foothold", "ankle", "height_signal")
        numbers = tuple(f.name for f in fields(self) if f.name not in words)
        _check_positive("gait", self, numbers)
        non_negative_number("gait.landing_speed", self.landing_speed)
        if not self.touchdown_lead < self.contact_window:
            raise ConfigError(
                "gait.contact_window",
                self.contact_window,
                f"must exceed gait.touchdown_lead={self.touchdown_lead} (the nominal contact lies inside it)",
            )
        if not self.contact_window < 0.5 * self.step_time:
            raise ConfigError("gait.contact_window", self.contact_window, "must be < step_time / 2")
        if not self.fall_height < 1.0:
            raise ConfigError("gait.fall_height", self.fall_height, "must be < 1 (a fraction of com_height)")
        ranges.check_gait(self)

    def check_fits(self, biped: BipedSpec) -> None:
        """Raise unless this gait is reachable by ``biped``'s legs.

        The hip stands at h_hip ≈ z_c − (m_torso c_torso − 2 m_leg L/2) / M above
        the ground (c_torso the torso COM above the hip, legs' COM at half their
        length L). Hip-to-foot-centre distance must stay in the knee's travel:
        sqrt(reach² + (h_hip − r)²) ≤ L + knee_max at the farthest foothold, and
        h_hip − r − swing_height ≥ L + knee_min at mid-swing.
        """
        above = (
            biped.torso_mass * biped.torso_com_above_hip - biped.leg_mass * biped.leg_length
        ) / biped.total_mass
        hip_height = self.com_height - above
        drop = hip_height - biped.foot_radius
        longest = biped.leg_length + biped.knee_max
        if (self.reach**2 + drop**2) ** 0.5 > longest:
            raise ConfigError(
                "gait.reach",
                self.reach,
                f"with com_height={self.com_height} the leg (≤ {longest:.3g} m hip to foot) cannot reach it",
            )
        if drop > longest:
            raise ConfigError(
                "gait.com_height", self.com_height, "too high: the stance leg cannot reach the ground"
            )
        if drop - self.swing_height < biped.leg_length + biped.knee_min:
            raise ConfigError(
                "gait.com_height",
                self.com_height,
                "too low: the contracted leg cannot clear the ground by gait.swing_height",
            )


@dataclass(frozen=True)
class PushSpec:
    """Pushes of a MuJoCo scenario: a horizontal force on the torso held for ``duration``.

    Each walker gets ``count`` pushes whose start times are drawn uniformly in
    ``window`` from the walker's own seed (sorted); force, duration and
    direction are the same for every walker. The impulse F · duration changes
    the whole-body COM velocity by F · duration / M (M the biped's mass).

    Attributes:
        count: pushes per run (0: none).
        force: force along ``direction`` [N]; negative pushes the other way
            (−150 at direction 0 is a backward push).
        duration: how long each push is held [s].
        direction: horizontal direction [deg], 0 forward (x), 90 to the left (y).
        window: (start, end) of the interval the push start times are drawn in [s].
    """

    count: int = 1
    force: float = 150.0
    duration: float = 0.1
    direction: float = 0.0
    window: tuple = (2.0, 2.4)

    def __post_init__(self) -> None:
        if isinstance(self.count, bool) or not isinstance(self.count, int) or self.count < 0:
            raise ConfigError("push.count", self.count, "must be an integer >= 0")
        for name in ("force", "direction"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"push.{name}", value, "must be a number")
            finite(f"push.{name}", value)
        if isinstance(self.duration, bool) or not isinstance(self.duration, (int, float)):
            raise ConfigError("push.duration", self.duration, "must be a number")
        positive_number("push.duration", self.duration)
        window = self.window
        if not isinstance(window, (list, tuple)) or len(window) != 2:
            raise ConfigError("push.window", window, "must be [start, end] [s]")
        window = finite("push.window", list(window))
        if window.shape != (2,):
            raise ConfigError("push.window", list(self.window), "must be [start, end] [s], two numbers")
        window = tuple(float(w) for w in window)
        if not 0.0 <= window[0] <= window[1]:
            raise ConfigError("push.window", list(window), "must be [start, end] with 0 <= start <= end")
        object.__setattr__(self, "window", window)
        object.__setattr__(self, "force", float(self.force))
        object.__setattr__(self, "duration", float(self.duration))
        object.__setattr__(self, "direction", float(self.direction))

    def force_vector(self, axes: int) -> tuple:
        """The force on ``axes`` horizontal axes [N]: (F,) planar (direction 0 or 180), (Fx, Fy) 3D."""
        angle = math.radians(self.direction)
        if axes == 1:
            return (self.force * round(math.cos(angle)),)
        return (self.force * math.cos(angle), self.force * math.sin(angle))
