"""What a simulator must provide to run footplace's controllers: the backend protocol.

A backend owns physics only. The touchdown protocol (observe the completed
step, plan, command the foothold, lost records, freezing, logging) lives in
one place, :func:`footplace.sim.episode.run_episode`, used by every backend;
noise and filtering live in :mod:`footplace.sensing`, so a policy cannot tell
which backend it runs on.

Axes and frames. A backend simulates ``n`` walkers over ``d`` horizontal axes
(``axes``: 1 = sagittal only, 2 = sagittal x and lateral y, y to the left).
Horizontal quantities are ``(n, d)`` arrays [m], [m/s], on world axes
(``com_rel_stance`` = COM − stance foot). A turning walker's step frame is
the episode loop's business: a backend never sees a heading.

The sensor signal. Every tick the backend hands the sensor chain the true
COM signal, a ``(2 d, n)`` array: rows ``0..d−1`` the COM position (world,
per axis) [m], rows ``d..2d−1`` the COM velocity [m/s]
(:data:`footplace.sensing.POSITION`, :data:`~footplace.sensing.VELOCITY`
are the first row of each block). What the controller later reads is
``sensor.output`` of the same layout.

Placement. The episode loop commands ``placement``: the swing foot's target
relative to the robot's *measured* COM at the coming touchdown [m], ``(n, d)``
world axes (eq. (9)'s p; the loop turns step-frame placements into world
axes). A backend places the foot by reading ``sensor.output`` (the
leg places the foot in the frame where the COM estimate lives), so a COM
reading error moves the real foothold, as on a robot.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from footplace.sensing import SensorChain

__all__ = ["Backend", "BackendSetup", "Status", "TrueState"]


class Status(IntEnum):
    """Walker status codes (one ``int8`` per walker and step in logs)."""

    WALKING = 0
    FALLEN = 1
    NONFINITE_PLACEMENT = 2
    UNSTABLE = 3
    """The physics engine reset the simulation: its state blew up (MuJoCo's "Nan, Inf or huge value")."""


@dataclass(frozen=True)
class TrueState:
    """The simulator's true state of every walker, for logs and metrics only.

    A policy never sees it. Arrays are copies.

    Attributes:
        com_rel_stance: COM − stance foot, ``(n, d)`` [m].
        velocity: COM velocity, ``(n, d)`` [m/s].
        stance_foot: stance foot (contact point), world, ``(n, d)`` [m].
        stance_side: +1 left foot in stance, −1 right, ``(n,)`` (sagittal: +1).
    """

    com_rel_stance: NDArray[np.float64]
    velocity: NDArray[np.float64]
    stance_foot: NDArray[np.float64]
    stance_side: NDArray[np.int8]


@dataclass(frozen=True)
class BackendSetup:
    """What the scenarios of a batch tell a simulator about its ``n`` walkers.

    A plug-in backend (:mod:`footplace.sim.plugins`) is built from this one
    record, ``Class(setup)``. Arrays are per walker.

    Attributes:
        n: walkers.
        axes: d, horizontal axes (1 sagittal, 2 sagittal + lateral).
        dt: the tick the sensor chain runs at [s] (``walker.dt``).
        step_time: T [s].
        com_height: the true COM heights, ``(n,)`` [m].
        reach: ``walker.reach`` [m] (a backend may use it for its falls).
        initial_com_rel_stance: COM − stance foot at reset, ``(n, d)`` [m].
        initial_velocity: COM velocity at reset, ``(n, d)`` [m/s] (with the
            per-seed jitter already added).
        initial_stance_side: +1 left, −1 right, ``(n,)``.
        seeds: the walkers' seeds ``(n,)`` (derive a stream of your own from
            them with :func:`footplace.experiments.stream_seed`).
        options: the backend's validated ``Options`` (the scenario's
            ``[backend]`` table).
    """

    n: int
    axes: int
    dt: float
    step_time: float
    com_height: NDArray[np.float64]
    reach: float
    initial_com_rel_stance: NDArray[np.float64]
    initial_velocity: NDArray[np.float64]
    initial_stance_side: NDArray[np.int8]
    seeds: NDArray[np.int64]
    options: object = None


@runtime_checkable
class Backend(Protocol):
    """A batch of ``n`` simulated walkers on ``axes`` horizontal axes.

    ``isinstance(backend, Backend)`` checks that these attributes and methods
    exist; a backend that creates its arrays in :meth:`reset` is not an
    instance until then. The episode loop calls :meth:`reset` first.

    Attributes:
        n: walkers.
        axes: d, horizontal axes (1 or 2).
        dt: simulation tick [s].
        step_time: nominal step duration T [s].
        ticks_per_step: T / dt.
        status: ``(n,)`` :class:`Status` codes, updated by the backend.
        stance_side: ``(n,)`` +1 left foot in stance, −1 right (d = 1: +1).
        velocity_end: ``(n, d)`` true COM velocity at the last touchdown, before
            the support exchange [m/s] (set by :meth:`touchdown`).
        key: what walkers must share to run in one backend (grouping key of
            a batch: backend name, dt, step time, model file, ...).
        starts_standing: optional (default False): step 0 begins from a
            start that is not a state of the gait (a humanoid walking out of
            double support); the episode loop keeps its record from the policy.
    """

    n: int
    axes: int
    dt: float
    step_time: float
    ticks_per_step: int
    status: NDArray[np.int8]
    stance_side: NDArray[np.int8]
    velocity_end: NDArray[np.float64]

    @property
    def key(self) -> tuple: ...

    def reset(self, sensor: SensorChain) -> None:
        """Put every walker in its initial state and settle ``sensor`` at the true signal.

        Step 0 begins; ``status`` is all :attr:`Status.WALKING`.
        """

    def state(self) -> TrueState:
        """The true state now (copies)."""

    def stance_foot(self) -> NDArray[np.float64]:
        """Stance foot position, world ``(n, d)`` [m]: what the robot's leg kinematics report."""

    def advance(
        self,
        ticks: int,
        placement: NDArray[np.float64],
        sensor: SensorChain,
        on_tick: Callable[[int, NDArray[np.float64], NDArray[np.float64]], None] | None = None,
    ) -> None:
        """Advance ``ticks`` ticks within the current step, ticking ``sensor`` every tick.

        ``placement`` ``(n, d)`` is the swing foot's current target (see the
        module docstring); a backend with a swing leg steers towards it.
        Walkers whose status is not WALKING stay frozen. ``on_tick``, if
        given, is called after every tick as ``on_tick(tick, com_rel_stance,
        velocity)`` with the true ``(d, n)`` state (for traces); ``tick``
        counts from :meth:`reset` across steps (global, not within the step).
        """

    def touchdown(
        self,
        placement: NDArray[np.float64],
        sensor: SensorChain,
        on_tick: Callable[[int, NDArray[np.float64], NDArray[np.float64]], None] | None = None,
    ) -> NDArray[np.float64]:
        """Run the rest of the step, land the swing foot, and exchange support.

        Marks falls in ``status``. Returns the realized placement: new stance
        foot minus true COM at the touchdown, ``(n, d)`` [m].
        """

    def freeze(self, walkers: NDArray[np.bool_]) -> None:
        """Stop the dynamics of ``walkers`` (already marked in ``status``)."""
