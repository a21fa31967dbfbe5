"""The exception family of footplace.

Every error a user can provoke (bad configuration, bad measurement, unknown
names, malformed files) is a subclass of :class:`FootplaceError`, so a caller
can catch the whole family in one place. Each message names the offending
field and the value it had.
"""

from __future__ import annotations

__all__ = [
    "FootplaceError",
    "ConfigError",
    "MeasurementError",
    "NonFinitePlacementError",
    "PolicyError",
    "ScenarioError",
    "UnknownNameError",
]


class FootplaceError(Exception):
    """Root of every error footplace raises on purpose."""


class ConfigError(FootplaceError, ValueError):
    """A configuration value is invalid (raised at construction).

    Attributes:
        field: dotted name of the offending field, e.g. ``walker.dt``.
        value: the rejected value.
    """

    def __init__(self, field: str, value: object, reason: str) -> None:
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field}={value!r}: {reason}")


class MeasurementError(FootplaceError, ValueError):
    """A measurement given to a policy or estimator was rejected.

    The receiver's state is left exactly as it was before the call.
    """

    def __init__(self, field: str, value: object, reason: str) -> None:
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field}={value!r}: {reason}")


class PolicyError(FootplaceError):
    """A controller broke its contract: a hook raised, or returned what is not a placement.

    Raised by :class:`~footplace.control.Policy` around a subclass's hooks
    (``place``, ``learn``, ``setup``, ``forget``, ``current_alpha``,
    ``current_beta``), so that a plug-in's bug is one line naming it; the
    original exception is chained (``__cause__``).

    Attributes:
        policy: the controller, ``'name' (module.Class)``.
        hook: the hook that misbehaved.
        reason: what it did.
    """

    def __init__(self, policy: str, hook: str, reason: str) -> None:
        self.policy = policy
        self.hook = hook
        self.reason = reason
        super().__init__(f"controller {policy}: {hook} {reason}")


class NonFinitePlacementError(PolicyError):
    """A controller planned a non-finite placement for some walkers (its own law, not the input).

    :meth:`~footplace.control.Policy.plan` raises it instead of returning a
    NaN; the episode loop freezes those walkers (status ``NONFINITE_PLACEMENT``)
    and walks the others with :attr:`placement`.

    Attributes:
        walkers: ``(n,)`` bool, the walkers without a finite placement.
        placement: the planned placements with those walkers' rows 0 [m], as
            :meth:`~footplace.control.Policy.plan` would have returned them.
        clamped: ``(n,)`` bool, the walkers whose placement was clamped to the reach.
    """

    def __init__(self, policy: str, reason: str, walkers, placement, clamped) -> None:
        self.walkers = walkers
        self.placement = placement
        self.clamped = clamped
        super().__init__(policy, "place", reason)


class ScenarioError(FootplaceError):
    """A scenario file is missing, malformed or contradictory."""


class UnknownNameError(FootplaceError, KeyError):
    """An unknown method, scenario or key was asked for."""

    def __init__(self, kind: str, name: object, known: list[str] | tuple[str, ...]) -> None:
        self.kind = kind
        self.name = name
        self.known = tuple(known)
        super().__init__(f"unknown {kind} {name!r}; known: {', '.join(self.known)}")

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return self.args[0]
