"""Policies by name, for configuration files and the command line."""

from __future__ import annotations

from footplace.control.base import Policy
from footplace.control.lip import LipPolicy
from footplace.control.online import OnlineEstimationPolicy
from footplace.errors import UnknownNameError

__all__ = ["POLICIES", "make_policy"]

POLICIES: dict[str, type[Policy]] = {
    LipPolicy.name: LipPolicy,
    OnlineEstimationPolicy.name: OnlineEstimationPolicy,
}


def make_policy(method: str, **kwargs) -> Policy:
    """Construct the policy registered as ``method`` (see :data:`POLICIES`)."""
    try:
        cls = POLICIES[method]
    except (KeyError, TypeError):
        raise UnknownNameError("method", method, sorted(POLICIES)) from None
    return cls(**kwargs)
