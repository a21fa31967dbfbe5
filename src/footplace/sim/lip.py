"""The batched LIP walker on one or two horizontal axes: the exact LIP backend.

N walkers advance together as arrays. Within a step each follows the true
LIP dynamics of its own COM height on every axis, integrated in closed form
every ``dt``: [x, ẋ]_{k+1} = Φ(dt) [x, ẋ]_k with Φ of eqs. (1)-(2) (exact,
no integration error), x the COM relative to the stance foot. The LIP is
isotropic: the lateral axis obeys the same Φ as the sagittal one. The foot
is a point, the step time fixed and the support exchange instantaneous; on
two axes the stance foot alternates left/right at every touchdown.

At the touchdown ending step n the swing foot lands at the commanded offset
p from the robot's *measured* COM (the leg places the foot in the frame
where the COM estimate lives), so a COM reading error shifts the real
foothold, and x̃_0 = −p̃ holds for the measurement, as the paper assumes for
eq. (12).

Process noise (optional, :meth:`LipWalker.set_process_noise`): every tick
each walker's COM gets a white random acceleration e_k of standard deviation
σ_w per axis, held over the tick, [x, ẋ] += [dt²/2, dt] e_k (unmodelled
forces; the model the ``kalman`` estimators assume, with σ_a = σ_w when the
sensor samples every tick).

A walker falls when its COM is farther than ``reach`` from its stance foot
(the horizontal distance). On one axis |x − p*| over a LIP arc is largest
at one of its ends (x is convex where positive, concave where negative), so
checking at touchdowns and at pushes is exact; on two axes each axis'
distance peaks at an end, and the check at the ends is exact to within the
smaller of the two axes' excursions. A fallen or frozen walker stops where
it is; every array stays finite.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import (
    DEFAULT_LIMITS,
    ResourceLimits,
    check_gravity,
    check_step_exponent,
    finite,
    non_negative,
    positive,
    positive_int,
    positive_number,
    shown,
    whole_ratio,
)
from footplace.errors import ConfigError
from footplace.models import GRAVITY, propagate, relative_placement_for_velocity, time_constant
from footplace.sensing.chain import SensorChain, position_rows
from footplace.sensing.stages import WhiteNoise, empty_aligned
from footplace.sim.backend import Status, TrueState

__all__ = ["LipWalker"]


class LipWalker:
    """A batch of ``n`` LIP walkers on ``axes`` horizontal axes (a :class:`~footplace.sim.Backend`).

    Args:
        com_height: true COM height z [m], scalar or ``(n,)``.
        step_time: step duration T [s] (one for the batch).
        dt: integration tick [s]; must divide ``step_time``.
        n: walkers.
        axes: d = 1 (sagittal) or 2 (sagittal x, lateral y to the left).
        reach: largest horizontal |COM − stance foot| before a fall [m].
        initial_com_rel_stance: x_0 − p* at t = 0 [m], broadcasting to ``(n, d)``.
        initial_velocity: ẋ_0 at t = 0 [m/s], broadcasting to ``(n, d)``.
        initial_stance_side: +1 (left foot in stance at t = 0) or −1, scalar or ``(n,)``.
        pushes: ``{tick: Δẋ}`` velocity impulses [m/s] applied at those ticks
            (tick 0 is the first of the run, an integer >= 0), each
            broadcasting to ``(n, d)``, world axes.
        gravity: g [m/s²], in [0.01, 1000].
        limits: resource bounds (:class:`~footplace._validate.ResourceLimits`):
            ``n`` at most ``limits.walkers``.

    Raises:
        ConfigError: naming the field; besides each field's own range,
            com_height, step_time and gravity must give 1e-3 <= T/T_c <= 20.
    """

    name = "lip"

    def __init__(
        self,
        com_height: ArrayLike = 1.2,
        step_time: float = 0.5,
        dt: float = 0.001,
        *,
        n: int = 1,
        axes: int = 1,
        reach: float = 1.0,
        initial_com_rel_stance: ArrayLike = 0.0,
        initial_velocity: ArrayLike = 0.0,
        initial_stance_side: ArrayLike = 1,
        pushes: dict | None = None,
        gravity: float = GRAVITY,
        limits: ResourceLimits | None = None,
    ) -> None:
        self.n = positive_int("n", n, (limits or DEFAULT_LIMITS).walkers, "ResourceLimits.walkers")
        self.axes = positive_int("walker.axes", axes)
        if self.axes > 2:
            raise ConfigError("walker.axes", axes, "must be 1 (sagittal) or 2 (sagittal and lateral)")
        self.com_height = _per_walker("walker.com_height", positive("walker.com_height", com_height), self.n)
        self.step_time = positive_number("walker.step_time", step_time)
        self.dt = positive_number("walker.dt", dt)
        self.ticks_per_step = whole_ratio(self.step_time, self.dt)
        if self.ticks_per_step is None:
            raise ConfigError("walker.dt", dt, f"must divide walker.step_time={step_time}")
        self.reach = positive_number("walker.reach", reach)
        shape = (self.n, self.axes)
        self.initial_com_rel_stance = _per_axis(
            "walker.initial_com_rel_stance", initial_com_rel_stance, shape
        )
        self.initial_velocity = _per_axis("walker.initial_velocity", initial_velocity, shape)
        side = np.asarray(initial_stance_side)
        if side.dtype.kind not in "iu" or not np.all((side == 1) | (side == -1)):
            raise ConfigError("walker.initial_stance_side", side.tolist(), "must be +1 (left) or -1 (right)")
        self.initial_stance_side = _per_walker("walker.initial_stance_side", side, self.n).astype(np.int8)
        self.gravity = check_gravity("gravity", gravity)
        check_step_exponent(
            "walker.com_height", self.com_height, "walker.step_time", self.step_time, self.gravity
        )
        if pushes is not None and not isinstance(pushes, dict):
            raise ConfigError("pushes", type(pushes).__name__, "must be a dict {tick: velocity change}")
        self.pushes = {}
        for tick, dv in (pushes or {}).items():
            if isinstance(tick, (bool, np.bool_)) or not isinstance(tick, (int, np.integer)) or tick < 0:
                raise ConfigError("pushes", tick, "keys must be ticks, integers >= 0")
            self.pushes[int(tick)] = np.ascontiguousarray(_per_axis(f"pushes[{tick}]", dv, shape).T)  # (d, n)
        self.t_c = time_constant(self.com_height, self.gravity)
        tau = self.dt / self.t_c
        self._phi = (np.cosh(tau), self.t_c * np.sinh(tau), np.sinh(tau) / self.t_c)
        self.status = np.zeros(self.n, np.int8)
        self.stance_side = self.initial_stance_side.copy()
        self.velocity_end = np.zeros(shape)
        self._process: WhiteNoise | None = None
        self._still: NDArray[np.float64] | None = None  # the zero input the process noise is added to

    def set_process_noise(self, acceleration_std: ArrayLike, seeds: ArrayLike) -> None:
        """Add a white random acceleration to every walker's COM, every tick (see the module docstring).

        Args:
            acceleration_std: σ_w [m/s²], scalar or ``(n,)``, the same on every axis (0: none).
            seeds: one integer seed per walker ``(n,)``: its own stream, whatever its batch-mates.

        Raises:
            ConfigError: ``walker.acceleration_std`` negative or not finite, or a shape that does not fit.
        """
        std = non_negative("walker.acceleration_std", acceleration_std)
        try:
            std = np.broadcast_to(std, (self.n,))
        except ValueError:
            raise ConfigError(
                "walker.acceleration_std", std.tolist(), f"must be a number or {self.n} values"
            ) from None
        if not np.any(std > 0):
            self._process = None
            return
        self._process = WhiteNoise(np.broadcast_to(std, (self.axes, self.n)), seeds)
        self._process_kick = np.array([self.dt**2 / 2, self.dt])[:, None, None]  # [x; ẋ] per unit e
        self._still = np.zeros((self.axes, self.n))

    @property
    def key(self) -> tuple:
        """Walkers with equal keys can share one backend."""
        return (self.name, self.axes, self.step_time, self.dt)

    # -- the backend protocol ------------------------------------------------
    def reset(self, sensor: SensorChain) -> None:
        n, d = self.n, self.axes
        # One (3, d, n) array holds the sensor input in blocks 0-1 ([position; velocity])
        # and the LIP state [ẋ; x − p*] in blocks 1-2: no copy between them per tick.
        rows = empty_aligned((3, d, n))
        self._signal = rows[:2].reshape(2 * d, n)  # a view, rows [position per axis; velocity per axis]
        self._lip_state = rows[1:]  # [ẋ; x], (2, d, n), a view
        self._position, self._v, self._x = rows[0], rows[1], rows[2]
        self._swapped = self._lip_state[::-1]  # [x; ẋ], a view
        # Φ(dt) on [ẋ, x]: ẋ ← a ẋ + c x, x ← a x + b ẋ
        self._a = empty_aligned(n)  # cosh τ, on every row
        self._a[:] = self._phi[0]
        self._cross = empty_aligned((2, 1, n))  # [c; b]
        self._cross[0, 0], self._cross[1, 0] = self._phi[2], self._phi[1]
        self._cross_terms = empty_aligned((2, d, n))
        self._x[:] = self.initial_com_rel_stance.T
        self._v[:] = self.initial_velocity.T
        self._stance = empty_aligned((d, n))  # p*, world frame [m]
        self._stance[:] = 0.0
        np.add(self._stance, self._x, out=self._position)
        self.stance_side = self.initial_stance_side.copy()
        self.status = np.zeros(n, np.int8)
        self._tick = 0
        self._in_step = 0  # ticks done in the current step
        if self._process is not None:
            self._process.reset(None)  # the same random accelerations in every run
        sensor.reset(self._signal)
        if abs(sensor.dt - self.dt) > 1e-12:
            raise ConfigError("sensor.dt", sensor.dt, f"must equal walker.dt={self.dt}")

    def state(self) -> TrueState:
        return TrueState(
            com_rel_stance=self._x.T.copy(),
            velocity=self._v.T.copy(),
            stance_foot=self._stance.T.copy(),
            stance_side=self.stance_side.copy(),
        )

    def stance_foot(self) -> NDArray[np.float64]:
        return self._stance.T.copy()

    def advance(
        self,
        ticks: int,
        placement: NDArray[np.float64],
        sensor: SensorChain,
        on_tick: Callable[[int, NDArray[np.float64], NDArray[np.float64]], None] | None = None,
    ) -> None:
        """Advance ``ticks`` ticks of the current step (the LIP has no swing leg: ``placement`` is unused)."""
        if ticks < 0 or self._in_step + ticks > self.ticks_per_step:
            raise ConfigError(
                "ticks", ticks, f"must fit in the step ({self.ticks_per_step - self._in_step} left)"
            )
        a, cross, cross_terms = self._a, self._cross, self._cross_terms
        lip_state, swapped = self._lip_state, self._swapped
        position, stance, x, v = self._position, self._stance, self._x, self._v
        signal, pushes, m = self._signal, self.pushes, self.ticks_per_step
        process, still = self._process, self._still
        tick, in_step = self._tick, self._in_step  # locals in the loop, stored back after it
        for _ in range(ticks):
            dv = pushes.get(tick)
            tick += 1
            if dv is not None:
                v += np.where(self.status == Status.WALKING, dv, 0.0)
                self._fall_check(self._leaves_reach(x, v, (m - in_step) * self.dt))
                self._freeze_stopped()
            np.multiply(cross, swapped, out=cross_terms)  # [c x; b ẋ]
            lip_state *= a
            lip_state += cross_terms
            if process is not None:
                kick = process.process(still)  # e_k, (d, n) [m/s²]
                swapped += self._process_kick * np.where(self.status == Status.WALKING, kick, 0.0)
            np.add(stance, x, out=position)
            sensor.tick(signal)
            in_step += 1
            if on_tick is not None:
                on_tick(tick, x, v)
        self._tick, self._in_step = tick, in_step

    def touchdown(
        self,
        placement: NDArray[np.float64],
        sensor: SensorChain,
        on_tick: Callable[[int, NDArray[np.float64], NDArray[np.float64]], None] | None = None,
    ) -> NDArray[np.float64]:
        self.advance(self.ticks_per_step - self._in_step, placement, sensor, on_tick)
        d = self.axes
        x, stance = self._x, self._stance
        active = self.status == Status.WALKING
        self.velocity_end = self._v.T.copy()
        measured = sensor.output[position_rows(d)]  # (d, n)
        x_world = stance + x
        new_stance = measured + np.asarray(placement).T
        realized = new_stance - x_world  # (d, n)
        fell = active & ((self._distance(x) > self.reach) | (self._distance(realized) > self.reach))
        self._fall_check(fell)
        moving = self.status == Status.WALKING
        np.copyto(x, -realized, where=moving)
        np.copyto(stance, new_stance, where=moving)
        np.add(stance, x, out=self._position)
        if d > 1:
            np.negative(self.stance_side, out=self.stance_side, where=moving)
        self._freeze_stopped()
        self._in_step = 0
        return realized.T.copy()

    def freeze(self, walkers: NDArray[np.bool_]) -> None:
        self._freeze_stopped()

    # -- the oracle (optional per backend) -------------------------------------
    def ideal_placement(self, velocity_final: ArrayLike, target_velocity: ArrayLike) -> NDArray[np.float64]:
        """The LIP oracle: the placement reaching the next target exactly, eq. (9).

        From the true end velocity of step n and the true model (this walker's
        own COM height), p = T_c ẋ_f^n coth τ_s − T_c ẋ_d^{n+1} csch τ_s, per
        axis [m].

        Args:
            velocity_final: true ẋ_f, ``(steps, n, d)`` [m/s].
            target_velocity: ẋ_d^{n+1} for each step, ``(steps, n, d)`` [m/s].
        """
        return relative_placement_for_velocity(
            velocity_final, target_velocity, self.step_time, self.t_c[:, None]
        )

    # -- internals -------------------------------------------------------------
    def _distance(self, offset):
        """Horizontal |offset| per walker, ``(n,)``, from ``(d, n)``."""
        return np.abs(offset[0]) if self.axes == 1 else np.hypot(offset[0], offset[1])  # no overflow

    def _leaves_reach(self, x, v, remaining):
        """Whether the arc from (x, ẋ) over ``remaining`` [s] ends beyond reach (or now is).

        A push so large that the arc overflows counts as a fall.
        """
        with np.errstate(over="ignore", invalid="ignore"):
            x_end, _ = propagate(x, v, remaining, self.t_c)
            return (self._distance(x) > self.reach) | ~(self._distance(x_end) <= self.reach)

    def _fall_check(self, fell):
        self.status[fell & (self.status == Status.WALKING)] = Status.FALLEN

    def _freeze_stopped(self):
        """Stop the dynamics of every walker that is not walking (in place).

        Φ becomes the identity for it (``a`` = 1, ``cross`` = 0) and ẋ = 0.
        """
        stopped = self.status != Status.WALKING
        if stopped.any():
            self._a[stopped] = 1.0
            self._cross[:, :, stopped] = 0.0
            self._v[:, stopped] = 0.0


def _per_walker(field, arr, n):
    """``arr`` broadcast to ``(n,)``: one value, or one per walker."""
    try:
        return np.broadcast_to(arr, (n,))
    except ValueError:
        raise ConfigError(field, shown(arr), f"needs one value or one per walker (n = {n})") from None


def _per_axis(field, value, shape):
    """``value`` broadcast to ``(n, d)``: a scalar, ``(n,)`` (d = 1), ``(d,)`` or ``(n, d)``."""
    arr = finite(field, value)
    n, d = shape
    if arr.ndim == 1 and d == 1 and arr.shape[0] == n:
        arr = arr[:, None]
    try:
        return np.broadcast_to(arr, shape)
    except ValueError:
        raise ConfigError(field, arr.tolist(), f"must broadcast to (n, d) = ({n}, {d})") from None
