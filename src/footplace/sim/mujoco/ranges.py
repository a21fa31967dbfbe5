"""The ranges a MuJoCo biped's parameters must lie in, checked before MuJoCo sees them.

Outside them MuJoCo does not simulate the biped: it overflows, or finds the
state unstable and resets it (``WARNING: Nan, Inf or huge value … The
simulation is unstable``), and the walk that follows is not the one asked
for. Each range is refused at construction with a
:class:`~footplace.errors.ConfigError` naming the field:

* sizes [m] at most :data:`MAX_LENGTH`, masses [kg] in :data:`MASS_RANGE`,
  friction at most :data:`MAX_FRICTION` (torsional: :data:`MAX_TORSIONAL_FRICTION` m),
  gravity in :data:`GRAVITY_RANGE`, the physics step in
  :data:`TIMESTEP_RANGE`;
* each servo resolvable by the physics step. MuJoCo's ``implicitfast``
  integrates a servo's damping implicitly but its stiffness explicitly, so
  with m the mass (or moment of inertia) the servo moves, dt the step:
  k_p dt² / m ≤ :data:`MAX_STIFFNESS_RATIO` and k_d dt / m ≤
  :data:`MAX_DAMPING_RATIO` (measured on the planar biped at dt = 1 ms: the
  swing hip servo walks at k_p dt²/m = 0.22 and is reset at 2.2; the stance
  height servo at k_d dt/m = 23 and is reset at 2.3e4);
* speeds [m/s] at most :data:`MAX_SPEED`: the initial velocity, its jitter,
  the landing speed, and the velocity change of a push,
  Δv = |F| max(duration, dt) / M (M the biped's mass; a push lasts at
  least one step of the physics).
"""

from __future__ import annotations

from footplace.errors import ConfigError

__all__ = [
    "GRAVITY_RANGE",
    "MASS_RANGE",
    "MAX_DAMPING_RATIO",
    "MAX_FRICTION",
    "MAX_LENGTH",
    "MAX_SPEED",
    "MAX_STIFFNESS_RATIO",
    "MAX_TORSIONAL_FRICTION",
    "TIMESTEP_RANGE",
    "check_biped",
    "check_gait",
    "check_speeds",
]

MAX_LENGTH = 10.0
"""Largest size of the biped or its gait [m] (the shipped biped is 1.3 m tall)."""

MASS_RANGE = (1e-3, 1e4)
"""Accepted mass of each link [kg]."""

MAX_FRICTION = 10.0
"""Largest sliding friction coefficient [–] (rubber on concrete: about 1)."""

MAX_TORSIONAL_FRICTION = 1.0
"""Largest torsional friction of the foot contact [m] (MuJoCo's unit; default 0.05)."""

TIMESTEP_RANGE = (1e-5, 0.01)
"""Accepted physics step [s] (the shipped scenarios: 1 ms)."""

MAX_STIFFNESS_RATIO = 0.3
"""Largest k_p dt² / m of a servo [–]."""

MAX_DAMPING_RATIO = 10.0
"""Largest k_d dt / m of a servo [–]."""

GRAVITY_RANGE = (0.01, 100.0)
"""Accepted gravity of the biped [m/s²]: the Moon's 1.62 and Earth's 9.81 inside, a margin around them
(at 1000 m/s² and the stiffest stance servo MuJoCo's accelerations overflow)."""

MAX_SPEED = 10.0
"""Largest speed the biped is started with or pushed to [m/s] (the shipped walks: 0.3-0.5 m/s)."""

_LENGTHS = (
    "torso_depth",
    "torso_width",
    "torso_height",
    "torso_com_above_hip",
    "hip_width",
    "leg_length",
    "thigh_length",
    "shank_length",
    "foot_radius",
)
_MASSES = ("torso_mass", "thigh_mass", "shank_mass", "foot_mass")


def _at_most(field: str, value: float, limit: float, unit: str) -> None:
    if not abs(value) <= limit:
        raise ConfigError(field, value, f"must be at most {limit:g} {unit}".rstrip())


def _moved(biped) -> dict[str, tuple[float, str]]:
    """What each servo moves: (mass [kg] or moment of inertia [kg·m²], its unit), by servo name.

    Stance height: the whole biped. Torso: the torso box about the hip line,
    m (c² + (h² + d²)/12). Swing hip: the leg about the hip, its links as point
    masses at their centres (thigh at half its length, shank at
    leg_length − shank_length/2, foot at leg_length). Swing knee: shank and foot.
    """
    b = biped
    torso = b.torso_mass * (b.torso_com_above_hip**2 + (b.torso_height**2 + b.torso_depth**2) / 12.0)
    leg = (
        b.thigh_mass * (b.thigh_length / 2.0) ** 2
        + b.shank_mass * (b.leg_length - b.shank_length / 2.0) ** 2
        + b.foot_mass * b.leg_length**2
    )
    return {
        "stance_height": (b.total_mass, "kg"),
        "torso": (torso, "kg·m²"),
        "swing_hip": (leg, "kg·m²"),
        "swing_knee": (b.shank_mass + b.foot_mass, "kg"),
    }


def check_biped(biped) -> None:
    """Raise unless every field of a :class:`~footplace.sim.mujoco.BipedSpec` lies in its range.

    Its fields are single numbers already (the spec checks that first).
    """
    for name in _LENGTHS:
        _at_most(f"biped.{name}", getattr(biped, name), MAX_LENGTH, "m")
    for name in ("knee_min", "knee_max"):
        _at_most(f"biped.{name}", getattr(biped, name), MAX_LENGTH, "m")
    low, high = MASS_RANGE
    for name in _MASSES:
        if not low <= getattr(biped, name) <= high:
            raise ConfigError(f"biped.{name}", getattr(biped, name), f"must lie in [{low:g}, {high:g}] kg")
    _at_most("biped.friction", biped.friction, MAX_FRICTION, "")
    _at_most("biped.torsional_friction", biped.torsional_friction, MAX_TORSIONAL_FRICTION, "m")
    low, high = GRAVITY_RANGE
    if not low <= biped.gravity <= high:
        raise ConfigError("biped.gravity", biped.gravity, f"must lie in [{low:g}, {high:g}] m/s²")
    low, high = TIMESTEP_RANGE
    if not low <= biped.timestep <= high:
        raise ConfigError("biped.timestep", biped.timestep, f"must lie in [{low:g}, {high:g}] s")
    dt = biped.timestep
    for servo, (moved, unit) in _moved(biped).items():
        kp, kd = getattr(biped, f"{servo}_kp"), getattr(biped, f"{servo}_kd")
        if kp * dt**2 / moved > MAX_STIFFNESS_RATIO:
            raise ConfigError(
                f"biped.{servo}_kp",
                kp,
                f"too stiff for biped.timestep={dt:g} s: k_p dt²/m = {kp * dt**2 / moved:.3g} > "
                f"{MAX_STIFFNESS_RATIO:g} (m = {moved:.3g} {unit} moved by the servo); MuJoCo would "
                "diverge: lower it, or the timestep",
            )
        if kd * dt / moved > MAX_DAMPING_RATIO:
            raise ConfigError(
                f"biped.{servo}_kd",
                kd,
                f"too large for biped.timestep={dt:g} s: k_d dt/m = {kd * dt / moved:.3g} > "
                f"{MAX_DAMPING_RATIO:g} (m = {moved:.3g} {unit} moved by the servo)",
            )


def check_gait(gait) -> None:
    """Raise unless the sizes, times and speeds of a :class:`~footplace.sim.mujoco.GaitSpec` are in range."""
    for name in ("com_height", "swing_height", "reach"):
        _at_most(f"gait.{name}", getattr(gait, name), MAX_LENGTH, "m")
    _at_most("gait.landing_speed", gait.landing_speed, MAX_SPEED, "m/s")


def check_speeds(initial_velocity, jitter: float, push, biped) -> None:
    """Raise unless the biped starts and is pushed at speeds of at most :data:`MAX_SPEED`.

    Args:
        initial_velocity: ``walker.initial_velocity`` [m/s], a number or a tuple.
        jitter: ``walker.initial_velocity_jitter`` [m/s].
        push: the :class:`~footplace.sim.mujoco.PushSpec` or None.
        biped: the :class:`~footplace.sim.mujoco.BipedSpec` (its mass and timestep), or None for a
            humanoid (whose mass is the model's: its pushes are not bounded here).
    """
    for v in initial_velocity if isinstance(initial_velocity, tuple) else (initial_velocity,):
        if not abs(v) <= MAX_SPEED:
            raise ConfigError(
                "walker.initial_velocity",
                list(initial_velocity) if isinstance(initial_velocity, tuple) else initial_velocity,
                f"must be at most {MAX_SPEED:g} m/s on each axis on a MuJoCo robot",
            )
    _at_most("walker.initial_velocity_jitter", jitter, MAX_SPEED, "m/s")
    if push is None or push.count == 0 or biped is None:  # a humanoid: MuJoCo's reset is detected (unstable)
        return
    change = abs(push.force) * max(push.duration, biped.timestep) / biped.total_mass
    if not change <= MAX_SPEED:
        raise ConfigError(
            "push.force",
            push.force,
            f"with push.duration={push.duration:g} s changes the biped's velocity by "
            f"|F| max(duration, dt)/M = {change:.3g} m/s (M = {biped.total_mass:.3g} kg), "
            f"above {MAX_SPEED:g} m/s",
        )
