"""The foot-placement policy interface every controller implements.

Timing (fixed step time T). At the touchdown that starts step n a policy is

1. told the completed step n−1 as the robot measured it
   (:meth:`Policy.observe` with a :class:`StepRecord`), then
2. asked for the placement p^{n+1} that the swing foot will take at the end
   of step n (:meth:`Policy.plan`), given the measured state at the start of
   step n and the target velocity for the end of step n+1 (a
   :class:`Touchdown`).

p is the foothold relative to the COM at that touchdown [m] (eq. (9)); the
policy never sees the true state.

Axes. A policy runs ``n`` walkers on ``axes`` = d horizontal axes (1:
sagittal; 2: sagittal x and lateral y, y to the left). Inputs and outputs
are ``(n, d)`` arrays; with d = 1 an ``(n,)`` array is accepted too, and the
result then has shape ``(n,)``. Every controller is written once, per axis:
the base class folds the axes into the batch (``n·d`` independent 1-D
problems, walker-major). The LIP is isotropic, so each axis obeys the same
maps; on the lateral axis the gait of alternating feet is period-two (the
COM sways towards each stance foot, the end-of-step target alternates in
sign, :func:`footplace.models.lateral_target_velocity`).

The lateral frame (``lateral_frame``) decides what an estimator's offsets
(α3, β3) can absorb:

* ``"stance"`` (default): mirrored by the stance side, so that the
  period-two gait looks period-one: a quantity of step n is multiplied by
  s_n (+1 left stance foot, −1 right), and the end velocity of step n starts
  step n+1 multiplied by the *carry* c = s_{n+1}/s_n = −1. Side-symmetric
  errors become a constant offset: a filter's lag on the swaying lateral
  velocity (3D Cases 2, 3), a swing foot that lands wide on both sides. A
  constant lateral offset (a COM reading bias) alternates in this frame.
* ``"world"``: lateral quantities as measured. A constant lateral error is a
  constant offset, as in the sagittal plane; the filter's lag alternates.

Either way one kind of error alternates; an estimator absorbs it only with a
regressor in the stance side s_n (the online policies' ``side_offset``, on
by default: :attr:`plan_side` and ``StepRecord.stance_side`` carry s_n to
:meth:`place` and :meth:`learn`). Without it, measured: 3D Case 4 lateral
error 0.22 m/s in the stance frame (LIP 0.21), 3D Case 2 lateral 6e-2 m/s in
the world frame.

Controllers apply :meth:`Policy.next_start` between their end-of-step
prediction and their placement law (c = +1 except on the mirrored lateral
axis).

Reach. Whatever a controller computes, :meth:`Policy.plan` returns at most
``RobotKnowledge.max_placement`` (default 10 m): a longer placement is
scaled back to that length by its norm over the axes (its direction kept),
and :attr:`Policy.clamped` says which walkers were clamped.
"""

from __future__ import annotations

import warnings
from abc import ABC, abstractmethod
from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from footplace._validate import DEFAULT_LIMITS, ResourceLimits, positive_int, shown
from footplace.control.knowledge import RobotKnowledge
from footplace.errors import (
    ConfigError,
    FootplaceError,
    MeasurementError,
    NonFinitePlacementError,
    PolicyError,
    UnknownNameError,
)
from footplace.models import lateral_sway_velocity, nominal_alpha, nominal_beta, time_constant

__all__ = ["HOOK_NAMES", "NoOptions", "Policy", "StepRecord", "Touchdown", "check_measurement"]

HOOK_NAMES = {
    "_plan": "place",
    "_observe": "learn",
    "_reset": "forget",
    "_build": "setup",
    "_alpha": "current_alpha",
    "_beta": "current_beta",
}
"""Hook names before release 1.0 → their public names (the old ones work, with a warning, for one release)."""

_BYTES_PER_WINDOW_ROW = 128
"""Estimated memory of one window row of one folded entry of a learning policy [B] (2 stages × 8 floats)."""


@dataclass(frozen=True)
class StepRecord:
    """One completed step as measured by the robot, ``(n, d)`` arrays (``(n,)`` for d = 1).

    Attributes:
        com_rel_stance: COM position relative to the stance foot at the start
            of the step, x̃_0 = −p̃ [m].
        velocity_initial: measured velocity at its start, x̃̇_0 [m/s].
        velocity_final: measured velocity at its end, x̃̇_f [m/s].
        placement: the placement that began the step, p̃ (foot relative to
            COM at its touchdown) [m].
        target_velocity: the target ẋ_d the step was planned to end at [m/s]
            (what the robot commanded; optional for policies that do not use it).
        stance_side: +1 left foot in stance during the step, −1 right, ``(n,)``
            (optional for d = 1).
    """

    com_rel_stance: ArrayLike
    velocity_initial: ArrayLike
    velocity_final: ArrayLike
    placement: ArrayLike
    target_velocity: ArrayLike | None = None
    stance_side: ArrayLike | None = None


@dataclass(frozen=True)
class Touchdown:
    """What a policy plans from at the touchdown starting step n.

    Attributes:
        com_rel_stance: measured x̃_0^n, COM relative to the new stance foot [m], ``(n, d)``.
        velocity: measured x̃̇_0^n [m/s], ``(n, d)``.
        target_velocity: ẋ_d^{n+1}, the target for the end of step n+1 [m/s], ``(n, d)``.
        stance_side: s_n, +1 left foot in stance during step n, −1 right, ``(n,)``
            (optional for d = 1).
    """

    com_rel_stance: ArrayLike
    velocity: ArrayLike
    target_velocity: ArrayLike
    stance_side: ArrayLike | None = None


@dataclass(frozen=True)
class NoOptions:
    """A policy without options of its own."""


def _reject_kind(name, value):
    """Refuse what numpy would quietly turn into a float: strings, bools, complex, times."""
    try:
        kind = value.dtype.kind if isinstance(value, np.ndarray) else np.asarray(value).dtype.kind
    except (TypeError, ValueError, OverflowError):  # ragged nesting
        raise MeasurementError(name, shown(value), "must be a number or an array of one shape") from None
    if kind not in "fiu":
        raise MeasurementError(name, shown(value), "must be a real number or an array of real numbers")


def _ndim(value):
    """``np.ndim`` of ``value``, 0 for what is not an array (rejected by the checks after)."""
    try:
        return np.ndim(value)
    except (TypeError, ValueError, OverflowError):
        return 0


def check_measurement(
    name: str, value: ArrayLike, n: int, valid: NDArray[np.bool_] | None = None
) -> NDArray[np.float64]:
    """Return ``value`` as a float array of shape ``(n,)``, or raise.

    Entries where ``valid`` is False are not checked (they will be ignored).

    Raises:
        MeasurementError: naming ``name`` and the first non-finite value.
    """
    _reject_kind(name, value)
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,))
    except (TypeError, ValueError):
        raise MeasurementError(name, shown(value), f"must be a number or an array of shape ({n},)") from None
    finite = np.isfinite(arr)
    if valid is not None:
        finite = finite | ~valid
    if not finite.all():
        index = int(np.flatnonzero(~finite)[0])
        raise MeasurementError(f"{name}[{index}]", float(arr[index]), "must be finite")
    return arr


def _check_axes(name, value, n, d, valid=None):
    """``value`` as a float ``(n, d)`` array (an ``(n,)`` one for d = 1), or raise.

    Raises:
        MeasurementError: naming ``name``: not real numbers, a shape that does
            not fit ``(n, d)``, or a non-finite (valid) entry.
    """
    _reject_kind(name, value)
    arr = np.asarray(value, dtype=float)
    if d == 1 and arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim > 2 or (arr.ndim == 2 and arr.shape[1] != d) or (arr.ndim == 1 and arr.shape[0] != d):
        expected = f"({n},) or ({n}, 1)" if d == 1 else f"({n}, {d})"
        raise MeasurementError(name, shown(arr), f"must have shape {expected} for a policy on {d} axes")
    try:
        arr = np.broadcast_to(arr, (n, d))
    except ValueError:
        raise MeasurementError(name, shown(arr), f"must have shape ({n}, {d})") from None
    finite = np.isfinite(arr)
    if valid is not None:
        finite = finite | ~valid[:, None]
    if not finite.all():
        i, a = (int(k) for k in np.argwhere(~finite)[0])
        index = f"[{i}]" if d == 1 else f"[{i}, {a}]"
        raise MeasurementError(f"{name}{index}", float(arr[i, a]), "must be finite")
    return arr


_RECORD_FIELDS = ("com_rel_stance", "velocity_initial", "velocity_final", "placement")
_PLAN_FIELDS = ("com_rel_stance", "velocity", "target_velocity")


def _check_stacked(names, values, n, d, valid=None):
    """:func:`_check_axes` of each of ``values``, stacked: a new ``(len(values), n, d)`` array.

    The usual case, every value a float ``(n, d)`` (or, d = 1, ``(n,)``) array of
    finite numbers, costs one conversion and one finiteness test; anything else
    is checked value by value, in order, so the same :class:`MeasurementError`
    is raised.
    """
    fast = all(isinstance(v, np.ndarray) and v.dtype.kind == "f" for v in values)
    if fast:
        try:
            stacked = np.array(values, dtype=float)
        except (TypeError, ValueError):
            stacked = None
        if stacked is not None:
            if d == 1 and stacked.shape == (len(values), n):
                stacked = stacked[..., None]
            if stacked.shape == (len(values), n, d) and np.isfinite(stacked).all():
                return stacked
    checked = [_check_axes(name, value, n, d, valid) for name, value in zip(names, values, strict=True)]
    return np.stack(checked)


class Policy(ABC):
    """A batch of ``n`` foot-placement controllers on ``axes`` axes sharing one configuration.

    Writing a controller (the subclassing contract). Set :attr:`name` and,
    if it has options, :attr:`Options` (a frozen dataclass validating its
    fields in ``__post_init__``, raising ``ConfigError("policy.FIELD", ...)``;
    the base class renames the field to ``policy.NAME.FIELD``). Then
    implement, on *folded* arrays — the ``n`` walkers × d axes flattened
    walker-major to ``(n·d,)``, the lateral axis already mirrored into the
    policy's frame, every value validated (finite where valid, right shape):

    * :meth:`place` ``(x0, v0, vd) -> (n·d,)`` (required): the placement
      p^{n+1} [m] from the measured x̃_0^n [m], x̃̇_0^n [m/s] and the target
      ẋ_d^{n+1} [m/s]; :attr:`plan_side` holds s_n. It must not change the
      policy's state (``plan`` may be called again mid-step). It must return
      real numbers of that shape (None, another shape or a complex value is
      a :class:`~footplace.errors.PolicyError`, never cast). A non-finite
      entry where the fixed LIP law is finite is the controller's own fault:
      :meth:`plan` raises :class:`~footplace.errors.NonFinitePlacementError`
      (the episode freezes those walkers, status ``NONFINITE_PLACEMENT``),
      unless the class declares :attr:`lip_fallback` (the built-ins do),
      which uses the LIP placement there. The base class then clamps to the
      reach and unfolds.
    * :meth:`learn` ``(record, valid)`` (optional): take in a completed step,
      a :class:`StepRecord` of ``(n·d,)`` arrays; ``valid`` is None (all
      present) or a ``(n·d,)`` bool mask, never all False. Entries where
      ``valid`` is False may hold anything and must change nothing.
    * :meth:`setup` (optional): build the state from :attr:`options`, called
      once by ``__init__`` after the base attributes (``n``, ``axes``,
      ``batch`` = n·d, ``com_height``, ``step_time``, ``t_c`` (n·d,),
      ``_alpha0``, ``_beta0`` (n·d, 3), ``carry``) exist.
    * :meth:`forget` (optional): return the learned state to that after
      :meth:`setup` (called by :meth:`reset`).
    * :meth:`current_alpha`, :meth:`current_beta` (optional): the current
      coefficients, folded ``(n·d, 3)`` (default α0, β0), read by
      :attr:`alpha`, :attr:`beta` and logged each step.

    The base class owns validation, folding, mirroring, the fallback and
    the clamp, so a rejected call (a :class:`MeasurementError`) reaches no
    hook and changes no state. Anything a hook raises but a
    :class:`~footplace.errors.FootplaceError` becomes a
    :class:`~footplace.errors.PolicyError` naming the class and the hook (the
    original chained), so a plug-in's bug is one line at the command line. The hooks' names before release 1.0
    (``_plan``, ``_observe``, ``_reset``, ``_build``, ``_alpha``, ``_beta``,
    :data:`HOOK_NAMES`) still work for one release, with a
    ``DeprecationWarning`` when the subclass is defined.

    Args:
        robot: what the robot knows (:class:`RobotKnowledge`; default: the
            paper's robot, z_c = 1.2 m, T = 0.5 s, no known filter).
        options: the policy's own options, an instance of its
            :attr:`Options` dataclass (default: the controller's defaults).
        n: batch size (walkers); default: the length of the array-valued
            fields of ``robot``, else 1.
        axes: d, horizontal axes (1 sagittal, 2 sagittal + lateral).
        lateral_frame: ``"world"`` or ``"stance"`` (mirrored by the stance
            side); see the module docstring.
        limits: resource bounds (:class:`~footplace._validate.ResourceLimits`;
            default: 10^6 walkers, integer options up to 10^4, 2 GiB).
        **changes: fields of :class:`RobotKnowledge` or of :attr:`Options` to
            change, by name (``com_height=1.32``, ``k_fp=8``): shorthand for
            ``dataclasses.replace`` of ``robot`` or ``options``.

    Raises:
        UnknownNameError: a name in ``changes`` is neither a knowledge field
            nor an option of this policy.
        ConfigError: a value is invalid (its field is named as
            ``policy.METHOD.OPTION`` or ``model.FIELD``), or the batch or an
            integer option exceeds ``limits``.

    Attributes:
        clamped: ``(n,)`` bool, which walkers' last planned placement was
            longer than ``robot.max_placement`` and scaled back to it.
        plan_side: s_n per folded entry during the last plan (0 sagittal).
    """

    name: ClassVar[str] = "policy"
    Options: ClassVar[type] = NoOptions
    """The frozen dataclass of this policy's own options (validated on construction)."""
    lip_fallback: ClassVar[bool] = False
    """Where :meth:`place` gives a non-finite placement from finite inputs, use the fixed-LIP one.

    Declared by a class for itself, never inherited (a subclass that does not
    set it has it False): the built-in controllers declare it (an estimate
    that an absurd but finite record overflowed falls back to the model);
    for any other class such a walker is frozen (:class:`NonFinitePlacementError`,
    status ``nonfinite`` in the benchmark), never silently given LIP's placement.
    """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "lip_fallback" not in cls.__dict__:
            cls.lip_fallback = False
        for old, new in HOOK_NAMES.items():  # the deprecated names, for one release
            if old in cls.__dict__ and new not in cls.__dict__:
                warnings.warn(
                    f"{cls.__qualname__}.{old} is deprecated: name the hook {new!r} "
                    "(footplace.control.HOOK_NAMES)",
                    DeprecationWarning,
                    stacklevel=2,
                )
                setattr(cls, new, cls.__dict__[old])

    @classmethod
    def option_names(cls) -> tuple[str, ...]:
        """Names of the fields of :attr:`Options` (what ``[policy.NAME]`` may set)."""
        return tuple(f.name for f in fields(cls.Options))

    def __init__(
        self,
        robot: RobotKnowledge | None = None,
        options: Any = None,
        *,
        n: int | None = None,
        axes: int = 1,
        lateral_frame: str = "stance",
        limits: ResourceLimits | None = None,
        **changes: Any,
    ) -> None:
        limits = DEFAULT_LIMITS if limits is None else limits
        if not isinstance(limits, ResourceLimits):
            raise ConfigError("limits", limits, "must be a ResourceLimits")
        self.limits = limits
        """The :class:`~footplace._validate.ResourceLimits` of this policy (its episodes reuse them)."""
        if robot is not None and not isinstance(robot, RobotKnowledge):
            raise ConfigError("robot", robot, "must be a RobotKnowledge (pass com_height=... by keyword)")
        known = RobotKnowledge.field_names()
        option_names = tuple(f.name for f in fields(self.Options))
        for key in changes:
            if key not in known and key not in option_names:
                raise UnknownNameError(
                    f"option of policy {self.name!r}", key, sorted((*option_names, *known))
                )
        robot = replace(robot or RobotKnowledge(), **{k: v for k, v in changes.items() if k in known})
        try:
            if options is None:
                options = self._hook("Options", self.Options)
            elif not isinstance(options, self.Options):
                raise ConfigError("options", options, f"must be a {self.Options.__qualname__}")
            options = self._hook(
                "Options", replace, options, **{k: v for k, v in changes.items() if k in option_names}
            )
        except ConfigError as exc:
            field = exc.field
            if field.startswith("policy.") and not field.startswith(f"policy.{self.name}."):
                field = f"policy.{self.name}.{field[len('policy.') :]}"
            raise ConfigError(field, exc.value, exc.reason) from None
        if n is None:
            n = robot.size() or 1
        self.n = positive_int("n", n, limits.walkers, "ResourceLimits.walkers")
        self.axes = positive_int("axes", axes)
        if self.axes > 2:
            raise ConfigError("axes", axes, "must be 1 (sagittal) or 2 (sagittal and lateral)")
        if lateral_frame not in ("world", "stance"):
            raise ConfigError("lateral_frame", lateral_frame, "must be 'world' or 'stance'")
        self.lateral_frame = lateral_frame
        self._mirrored = self.axes > 1 and lateral_frame == "stance"
        self.robot = robot
        self.options = options
        self.batch = self.n * self.axes
        """n·d: the folded batch every controller computes on, walker-major."""
        self._check_option_sizes(limits)

        def folded(name):
            return np.repeat(robot.per_walker(name, self.n), self.axes)  # (n·d,)

        self.com_height = folded("com_height")
        self.step_time = folded("step_time")
        self.gravity = robot.gravity
        self.t_c = time_constant(self.com_height, self.gravity)
        width = np.zeros((self.n, self.axes))
        if self.axes > 1:
            width[:, 1] = robot.per_walker("step_width", self.n)
        self.step_width = width.reshape(self.batch)
        """w per folded entry [m]: the commanded step width on the lateral axis, 0 on the sagittal one."""
        self.sway = lateral_sway_velocity(self.step_width, self.step_time, self.t_c)
        """S per folded entry [m/s]: the period-two orbit's sway speed (0 on the sagittal axis)."""
        self._alpha0 = nominal_alpha(self.com_height, self.step_time, self.gravity)  # (n·d, 3)
        self._beta0 = nominal_beta(self.com_height, self.step_time, self.gravity)  # (n·d, 3)
        self.carry = np.tile(np.array([1.0, -1.0 if self._mirrored else 1.0][: self.axes]), self.n)
        """c per folded entry: +1, or −1 on the mirrored lateral axis (see the module docstring)."""
        self._no_side = np.zeros(self.batch)
        self._no_side.flags.writeable = False
        self.plan_side = self._no_side
        self.max_placement = robot.max_placement
        self.clamped = np.zeros(self.n, dtype=bool)
        try:
            self._hook("setup", self.setup)
        except ConfigError as exc:
            field = exc.field
            if field.startswith("policy.") and not field.startswith(f"policy.{self.name}."):
                field = f"policy.{self.name}.{field[len('policy.') :]}"
            raise ConfigError(field, exc.value, exc.reason) from None

    def __repr__(self) -> str:
        opts = ", ".join(f"{f.name}={getattr(self.options, f.name)!r}" for f in fields(self.options))
        frame = f", lateral_frame={self.lateral_frame!r}" if self.axes > 1 else ""
        return f"{type(self).__name__}(n={self.n}, axes={self.axes}{frame}{', ' if opts else ''}{opts})"

    def _who(self) -> str:
        """This controller in a message: its name and class, ``'mine' (mypkg.module.Mine)``."""
        cls = type(self)
        return f"{self.name!r} ({cls.__module__}.{cls.__qualname__})"

    def _hook(self, hook: str, call, *args, **kwargs):
        """``call(*args, **kwargs)``; anything it raises but a FootplaceError is a :class:`PolicyError`."""
        try:
            return call(*args, **kwargs)
        except FootplaceError:
            raise
        except Exception as exc:
            reason = " ".join(f"raised {type(exc).__name__}: {exc}".split())
            raise PolicyError(self._who(), hook, reason) from exc

    def _check_option_sizes(self, limits):
        """Integer options (window lengths) within ``limits.policy_int``, and their memory within bounds."""
        largest = 1
        for f in fields(self.options):
            value = getattr(self.options, f.name)
            if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
                if value > limits.policy_int:
                    raise ConfigError(
                        f"policy.{self.name}.{f.name}",
                        int(value),
                        f"is above the limit of {limits.policy_int} for an integer option "
                        "(raise ResourceLimits.policy_int)",
                    )
                largest = max(largest, int(value))
        size = self.batch * largest * _BYTES_PER_WINDOW_ROW
        if size > limits.memory_bytes:
            raise ConfigError(
                "n",
                self.n,
                f"{self.name} on {self.n} walkers × {self.axes} axes with windows of {largest} rows "
                f"needs about {size / 2**20:.4g} MB, above the limit of {limits.memory_bytes / 2**20:.4g} MB "
                "(raise ResourceLimits.memory_bytes)",
            )

    def setup(self) -> None:  # noqa: B027 -- optional: a policy without state builds nothing
        """Set up the policy's own state from :attr:`options` (called by ``__init__``)."""

    # -- the interface ---------------------------------------------------
    def reset(self) -> None:
        """Forget everything learned; back to the state after construction."""
        self.plan_side = self._no_side
        self.clamped = np.zeros(self.n, dtype=bool)
        self._hook("forget", self.forget)

    def forget(self) -> None:  # noqa: B027 -- an optional hook: a policy without memory has nothing to forget
        """Forget the subclass's learned state."""

    def observe(self, record: StepRecord, valid: ArrayLike | None = None) -> None:
        """Take in a completed step; entries where ``valid`` is False are missing.

        Args:
            record: the step, ``(n, d)`` arrays (or ``(n,)`` for d = 1).
            valid: optional booleans ``(n,)``, one per walker.

        Raises:
            MeasurementError: a (valid) entry is not finite, a shape does not
                fit, or ``record`` is not a :class:`StepRecord`; nothing changes.
        """
        if not isinstance(record, StepRecord):
            raise MeasurementError("record", type(record).__name__, "must be a StepRecord")
        if valid is not None:
            raw = np.asarray(valid)
            if raw.dtype.kind not in "biu" or (raw.dtype.kind != "b" and not np.isin(raw, (0, 1)).all()):
                raise MeasurementError("valid", shown(raw), "must be booleans, one per walker")
            valid = raw.astype(bool)
            if valid.shape != (self.n,):
                try:
                    valid = np.broadcast_to(valid, (self.n,))
                except ValueError:
                    raise MeasurementError("valid", shown(raw), f"must have shape ({self.n},)") from None
        n, d = self.n, self.axes
        checked = _check_stacked(
            _RECORD_FIELDS,
            (record.com_rel_stance, record.velocity_initial, record.velocity_final, record.placement),
            n,
            d,
            valid,
        )  # (4, n, d)
        target = None
        if record.target_velocity is not None:
            target = _check_axes("target_velocity", record.target_velocity, n, d, valid)
        side = self._check_side(record.stance_side)
        if valid is not None:
            if valid.all():
                valid = None  # nothing missing: the unmasked path
            elif not valid.any():
                return
        if self._mirrored:
            mirror = self._mirror(side)  # (n, d)
            checked = checked * mirror
            target = None if target is None else target * mirror
        if d > 1 and valid is not None:
            valid = np.repeat(valid, d)
        shape = (self.batch,)
        folded = [a.reshape(shape) for a in checked]
        folded_record = StepRecord(
            *folded, None if target is None else target.reshape(shape), self._folded_side(side)
        )
        # finite but absurd records (1e300) may overflow a learned estimate; plan() then falls
        # back to the LIP placement and clamps to the reach, so no warning is raised here
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            self._hook("learn", self.learn, folded_record, valid)

    def plan(
        self,
        touchdown: Touchdown | ArrayLike,
        velocity: ArrayLike | None = None,
        target_velocity: ArrayLike | None = None,
        *,
        stance_side: ArrayLike | None = None,
    ) -> NDArray[np.float64]:
        """Placement p^{n+1} [m] for the touchdown ending the current step.

        Call as ``plan(Touchdown(...))`` or ``plan(com_rel_stance, velocity,
        target_velocity, stance_side=...)``.

        Args:
            touchdown: a :class:`Touchdown`, or the measured x̃_0^n [m].
            velocity: measured x̃̇_0^n [m/s] (without a :class:`Touchdown`).
            target_velocity: ẋ_d^{n+1} [m/s] (without a :class:`Touchdown`).
            stance_side: s_n ``(n,)`` (without a :class:`Touchdown`).

        Returns:
            finite placements relative to the COM at touchdown [m]: ``(n, d)``,
            or ``(n,)`` when d = 1 and the inputs were ``(n,)`` arrays or
            numbers (a scalar robot, n = 1, gets a ``(1,)`` array). Planning does
            not change the policy's state: it may be called again with
            fresher measurements during a step.

            Placements longer than ``robot.max_placement`` are scaled back to
            it (:attr:`clamped`).

        Raises:
            MeasurementError: an input is not a real number, not finite or does
                not fit ``(n, d)``, or even the fixed LIP law gives no finite
                placement from it; the policy's state is unchanged.
            NonFinitePlacementError: the controller's own law gave some
                walkers a non-finite placement where the LIP law is finite
                (and the class does not declare :attr:`lip_fallback`); it
                carries the other walkers' placements; the state is unchanged.
            PolicyError: :meth:`place` raised, or returned what is not an
                ``(n·d,)`` array of real numbers.
        """
        if isinstance(touchdown, Touchdown):
            x0, v0, vd, stance_side = (
                touchdown.com_rel_stance,
                touchdown.velocity,
                touchdown.target_velocity,
                touchdown.stance_side,
            )
        else:
            if velocity is None or target_velocity is None:
                raise MeasurementError(
                    "touchdown",
                    type(touchdown).__name__,
                    "must be a Touchdown, or give com_rel_stance, velocity and target_velocity",
                )
            x0, v0, vd = touchdown, velocity, target_velocity
        n, d = self.n, self.axes
        flat = d == 1 and max(_ndim(x0), _ndim(v0), _ndim(vd)) <= 1
        x0, v0, vd = _check_stacked(_PLAN_FIELDS, (x0, v0, vd), n, d)  # (n, d) each
        side = self._check_side(stance_side)
        if self._mirrored:
            now = self._mirror(side)
            nxt = self._mirror(-side)
            x0, v0, vd = x0 * now, v0 * now, vd * nxt
        shape = (self.batch,)
        x0, v0, vd = x0.reshape(shape), v0.reshape(shape), vd.reshape(shape)
        previous_side = self.plan_side
        self.plan_side = self._folded_side(side)
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                placement = self._placement_array(self._hook("place", self.place, x0, v0, vd), shape)
                own = np.isfinite(placement)
                everywhere = bool(own.all())
                if not everywhere:  # the input's fault if even the fixed LIP law is not finite there
                    fallback = self.lip_placement(x0, v0, vd)
                    if not np.isfinite(fallback[~own]).all():
                        i = int(np.flatnonzero(~own & ~np.isfinite(fallback))[0])
                        raise MeasurementError(
                            f"velocity[{i // d}]" + (f"[{i % d}]" if d > 1 else ""),
                            float(v0[i]),
                            "gives a non-finite placement",
                        )
                    if self.lip_fallback:
                        placement, everywhere = np.where(own, placement, fallback), True
        except BaseException:
            self.plan_side = previous_side  # a rejected plan changes nothing
            raise
        placement = placement.reshape(n, d)
        frozen = None if everywhere else ~own.reshape(n, d).all(axis=1)  # (n,): the controller's fault
        if frozen is not None:
            first = placement[frozen][0].tolist()
            placement = np.where(frozen[:, None], 0.0, placement)
        if self._mirrored:
            placement = placement * nxt
        placement, clamped = self._clamp(placement)
        if frozen is not None:
            self.plan_side = previous_side
            i = int(np.flatnonzero(frozen)[0])
            raise NonFinitePlacementError(
                self._who(),
                f"returned a non-finite placement for {int(frozen.sum())} of {n} walkers "
                f"(walker {i}: {first[0] if d == 1 else first}); they are frozen",
                frozen,
                placement[:, 0] if flat else placement,
                clamped,
            )
        self.clamped = clamped
        return placement[:, 0] if flat else placement

    def _placement_array(self, value, shape) -> NDArray[np.float64]:
        """What :meth:`place` returned as a float array of ``shape``, or a :class:`PolicyError`.

        A complex value is refused, never cast (its imaginary part would be lost).
        """
        if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == shape:
            return value  # the usual case, checked in one go
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError, OverflowError):
            arr = None
        if arr is None or arr.dtype.kind not in "fiuc":
            raise PolicyError(self._who(), "place", f"returned {shown(value)!r}, not an array of numbers")
        if arr.dtype.kind == "c":
            raise PolicyError(self._who(), "place", "returned complex placements (a placement is real)")
        if arr.shape != shape:
            raise PolicyError(
                self._who(), "place", f"returned shape {arr.shape}, not the folded {shape} (n·d)"
            )
        return arr.astype(float)

    def _clamp(self, placement):
        """``placement`` ``(n, d)`` scaled back to ``max_placement`` where longer (norm over the axes).

        Returns:
            the placement (the same values where not clamped) and the ``(n,)`` clamp mask.
        """
        length = np.abs(placement[:, 0]) if self.axes == 1 else np.hypot(placement[:, 0], placement[:, 1])
        clamped = length > self.max_placement
        if clamped.any():
            scale = np.where(clamped, self.max_placement / np.where(clamped, length, 1.0), 1.0)
            placement = np.where(clamped[:, None], placement * scale[:, None], placement)
        return placement, clamped

    def _check_side(self, stance_side):
        """s ``(n,)`` of ±1 (int8); None means +1, allowed only for d = 1."""
        if stance_side is None:
            if self._mirrored:
                raise MeasurementError(
                    "stance_side", None, "is needed on the lateral axis (+1 left, -1 right)"
                )
            return None
        side = np.asarray(stance_side)
        if side.dtype.kind not in "iuf":
            raise MeasurementError("stance_side", shown(side), "must be +1 (left) or -1 (right)")
        try:
            side = np.broadcast_to(side, (self.n,))
        except ValueError:
            raise MeasurementError("stance_side", shown(side), f"must have shape ({self.n},)") from None
        if not np.all((side == 1) | (side == -1)):
            raise MeasurementError("stance_side", shown(side), "must be +1 (left) or -1 (right)")
        return side.astype(np.int8)

    def _folded_side(self, side):
        """s_n per folded entry ``(n·d,)``: the stance side on the lateral axis (d = 2), else 0."""
        if self.axes == 1 or side is None:
            return self._no_side  # shared and read-only: nothing alternates
        folded = np.zeros((self.n, self.axes))
        folded[:, 1] = side
        return folded.reshape(self.batch)

    def _mirror(self, side):
        """σ ``(n, d)``: 1 on the sagittal axis, the stance side on the lateral one."""
        mirror = np.ones((self.n, self.axes))
        mirror[:, 1] = side
        return mirror

    def _unfold(self, coefficients):
        """A folded ``(n·d, 3)`` array as ``(n, d, 3)``."""
        return np.asarray(coefficients).reshape(self.n, self.axes, -1)

    @property
    def alpha(self) -> NDArray[np.float64]:
        """Current velocity-map coefficients α, ``(n, d, 3)`` (eq. (13)), in the mirrored frame."""
        return self._unfold(self._hook("current_alpha", self.current_alpha))

    @property
    def beta(self) -> NDArray[np.float64]:
        """Current placement-map coefficients β, ``(n, d, 3)`` (eq. (20)), in the mirrored frame."""
        return self._unfold(self._hook("current_beta", self.current_beta))

    @property
    def alpha0(self) -> NDArray[np.float64]:
        """Nominal LIP α0 of the robot's model, ``(n, d, 3)`` (eqs. (12)-(13))."""
        return self._unfold(self._alpha0)

    @property
    def beta0(self) -> NDArray[np.float64]:
        """Nominal LIP β0 of the robot's model, ``(n, d, 3)`` (eqs. (19)-(20))."""
        return self._unfold(self._beta0)

    # -- for subclasses: folded (n·d,) arrays ------------------------------
    def current_alpha(self) -> NDArray[np.float64]:
        """Current α, folded ``(n·d, 3)``."""
        return self._alpha0

    def current_beta(self) -> NDArray[np.float64]:
        """Current β, folded ``(n·d, 3)``."""
        return self._beta0

    def learn(self, record: StepRecord, valid: NDArray[np.bool_] | None) -> None:  # noqa: B027 -- optional: not every policy learns
        """Learn from a validated, mirrored record of folded ``(n·d,)`` arrays.

        ``record.stance_side`` is s_n per folded entry on the lateral axis,
        0 on the sagittal one.
        """

    @abstractmethod
    def place(
        self, x0: NDArray[np.float64], v0: NDArray[np.float64], vd: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Placement from validated, mirrored, folded ``(n·d,)`` inputs (in step n+1's frame).

        :attr:`plan_side` holds s_n of the step being planned from, per folded
        entry on the lateral axis (0 on the sagittal one); step n+1's side is −s_n.
        """

    def next_start(self, velocity_end: NDArray[np.float64]) -> NDArray[np.float64]:
        """The end velocity of step n in step n+1's frame: c · ẋ_f (see the module docstring)."""
        return self.carry * velocity_end if self._mirrored else velocity_end

    def next_side(self) -> NDArray[np.float64]:
        """σ per folded entry: the stance side of step n+1 as the policy's lateral frame sees it.

        +1 on the mirrored lateral axis (every step looks like a left step
        there), s_{n+1} = −s_n in the world frame, 0 on the sagittal axis.
        During :meth:`place` (it reads :attr:`plan_side`).
        """
        return np.abs(self.plan_side) if self._mirrored else -self.plan_side

    def orbit_start_velocity(self, vd: NDArray[np.float64]) -> NDArray[np.float64]:
        """The end velocity of step n, in step n+1's frame, on the orbit whose step n+1 ends at ẋ_d [m/s].

        The period-two orbit of the commanded step width
        (:func:`footplace.models.lateral_target_velocity`): step n+1 starts at
        ẋ_d + 2σS and ends at ẋ_d, with S = :attr:`sway` and σ =
        :meth:`next_side`; on the sagittal axis (S = 0) the period-one orbit,
        which starts where it ends. During :meth:`place`.
        """
        return vd + 2 * self.next_side() * self.sway

    def lip_placement(
        self, x0: NDArray[np.float64], v0: NDArray[np.float64], vd: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The fixed-LIP placement: eq. (2) prediction then eq. (7)/(9), folded."""
        v_end = self.next_start(self._alpha0[:, 0] * x0 + self._alpha0[:, 1] * v0)
        return self._beta0[:, 0] * v_end + self._beta0[:, 1] * vd
