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
