"""A third-party footplace backend: a LIP walker whose COM feels viscous drag (air, joint friction).

Per axis, x the COM relative to the stance foot [m]:

    ẍ = ω² x − c ẋ,   ω² = g / z,

integrated every ``dt`` by the exact solution of this linear ODE over the
tick, [x, ẋ]_{k+1} = e^{A dt} [x, ẋ]_k with A = [[0, 1], [ω², −c]] (its
eigenvalues λ± = (−c ± sqrt(c² + 4ω²)) / 2). With c = 0 it is footplace's own
LIP walker; with c > 0 the LIP model every controller believes in is wrong
by a force it cannot see, and the step-to-step map changes: a fixed LIP
placement misses the target, an estimator of the map learns it.

The backend contract (footplace.sim.plugins): the footplace.sim.Backend
protocol, an ``Options`` dataclass validated in ``__post_init__`` (the
scenario's ``[backend]`` table), and a constructor from one
footplace.sim.BackendSetup. The foot is a point, the support exchange
instantaneous; on two axes the stance foot alternates left/right. The swing
foot lands ``placement`` from the *measured* COM. A walker falls when its
COM is farther than ``walker.reach`` from the stance foot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from footplace.errors import ConfigError
from footplace.sim import BackendSetup, Status, TrueState


@dataclass(frozen=True)
class DragOptions:
    """The backend's own settings (``[backend]`` in a scenario).

    Attributes:
        drag: c, the COM's viscous drag per unit mass [1/s], >= 0.
        gravity: g [m/s²].
    """

    drag: float = 0.3
    gravity: float = 9.81

    def __post_init__(self) -> None:
        for name in ("drag", "gravity"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"backend.{name}", value, "must be a finite number")
        if self.drag < 0 or self.drag > 100:
            raise ConfigError("backend.drag", self.drag, "must lie in [0, 100] 1/s")
        if not 0.1 <= self.gravity <= 100:
            raise ConfigError("backend.gravity", self.gravity, "must lie in [0.1, 100] m/s²")


def _flow(omega2, drag, dt):
    """e^{A dt} of A = [[0, 1], [ω², −c]] per walker: four ``(n,)`` entries (a, b, c, d) row-major."""
    root = np.sqrt(drag * drag + 4.0 * omega2)
    up, down = (-drag + root) / 2.0, (-drag - root) / 2.0  # λ+ > 0 > λ−
    e_up, e_down = np.exp(up * dt), np.exp(down * dt)
    span = up - down
    a = (up * e_down - down * e_up) / span
    b = (e_up - e_down) / span
    c = omega2 * b
    d = (up * e_up - down * e_down) / span
    return a, b, c, d


class DragLipWalker:
    """``n`` LIP walkers with COM drag on ``axes`` axes, built from a footplace BackendSetup."""

    name = "drag_lip"
    Options = DragOptions

    def __init__(self, setup: BackendSetup) -> None:
        self.setup = setup
        self.options = setup.options if setup.options is not None else DragOptions()
        self.n, self.axes = setup.n, setup.axes
        self.dt, self.step_time = float(setup.dt), float(setup.step_time)
        self.ticks_per_step = int(round(self.step_time / self.dt))
        omega2 = self.options.gravity / np.asarray(setup.com_height, dtype=float)  # (n,)
        self._phi = [
            np.repeat(e, self.axes).reshape(self.n, self.axes)
            for e in _flow(omega2, self.options.drag, self.dt)
        ]
        self.status = np.zeros(self.n, np.int8)
        self.stance_side = np.ones(self.n, np.int8)
        self.velocity_end = np.zeros((self.n, self.axes))

    @property
    def key(self) -> tuple:
        return (self.name, self.dt, self.step_time, self.options)

    # the state: COM relative to the stance foot, its velocity, the stance foot (world), all (n, d)
    def reset(self, sensor) -> None:
        s = self.setup
        self._x = np.array(s.initial_com_rel_stance, dtype=float)
        self._v = np.array(s.initial_velocity, dtype=float)
        self._foot = np.zeros((self.n, self.axes))
        self._frozen = np.zeros(self.n, bool)
        self._tick = 0
        self._ticks = 0
        self.status[:] = Status.WALKING
        self.stance_side[:] = s.initial_stance_side if self.axes == 2 else 1
        self.velocity_end[:] = 0.0
        sensor.reset(self._signal())

    def _signal(self):
        """The true signal the sensor chain measures, ``(2 d, n)``: COM position (world), velocity."""
        return np.concatenate([(self._foot + self._x).T, self._v.T])

    def state(self) -> TrueState:
        return TrueState(self._x.copy(), self._v.copy(), self._foot.copy(), self.stance_side.copy())

    def stance_foot(self):
        return self._foot.copy()

    def freeze(self, walkers) -> None:
        self._frozen |= np.asarray(walkers, bool)

    def advance(self, ticks, placement, sensor, on_tick=None) -> None:
        left = self.ticks_per_step - self._tick
        if isinstance(ticks, bool) or not isinstance(ticks, (int, np.integer)) or not 0 <= ticks <= left:
            raise ConfigError("ticks", ticks, f"must be an integer that fits in the step ({left} left)")
        a, b, c, d = self._phi
        moving = ~self._frozen[:, None]
        for _ in range(int(ticks)):
            x, v = self._x, self._v
            self._x = np.where(moving, a * x + b * v, x)
            self._v = np.where(moving, c * x + d * v, 0.0)
            sensor.tick(self._signal())
            self._tick += 1
            self._ticks += 1
            if on_tick is not None:
                on_tick(self._ticks, self._x.T.copy(), self._v.T.copy())
        self._check_falls()

    def touchdown(self, placement, sensor, on_tick=None):
        self.advance(self.ticks_per_step - self._tick, placement, sensor, on_tick)
        self.velocity_end = np.where(self._frozen[:, None], 0.0, self._v)
        p = np.nan_to_num(np.asarray(placement, dtype=float).reshape(self.n, self.axes))
        measured = sensor.output[: self.axes].T  # the leg places the foot from the COM it measures
        com = self._foot + self._x
        walking = ~self._frozen
        new_foot = np.where(walking[:, None], measured + p, self._foot)
        self._x = np.where(walking[:, None], com - new_foot, self._x)
        self._foot = new_foot
        if self.axes == 2:
            self.stance_side[:] = np.where(walking, -self.stance_side, self.stance_side)
        self._tick = 0
        self._check_falls()
        return new_foot - com

    def _check_falls(self):
        far = np.hypot(*self._x.T) if self.axes == 2 else np.abs(self._x[:, 0])
        fell = (far > self.setup.reach) & (self.status == Status.WALKING)
        if fell.any():
            self.status[fell] = Status.FALLEN
            self.freeze(fell)
