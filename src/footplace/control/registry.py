"""Policies by name, for configuration files and the command line."""

from __future__ import annotations

import inspect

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
    """Construct the policy registered as ``method`` (see :data:`POLICIES`).

    Raises:
        UnknownNameError: unknown method, or an option the policy does not take.
    """
    try:
        cls = POLICIES[method]
    except (KeyError, TypeError):
        raise UnknownNameError("method", method, sorted(POLICIES)) from None
    params = inspect.signature(cls.__init__).parameters
    known = [p for p in params if p != "self" and params[p].kind is not inspect.Parameter.VAR_KEYWORD]
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        for key in kwargs:
            if key not in known:
                raise UnknownNameError(f"option of policy {method!r}", key, known)
    return cls(**kwargs)
