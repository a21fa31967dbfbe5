"""Policies by name, for configuration files and the command line."""

from __future__ import annotations

from footplace.control.base import Policy
from footplace.control.capture_point import CapturePointPolicy
from footplace.control.hlip import HlipPolicy
from footplace.control.integral import LipIntegralPolicy
from footplace.control.lip import LipPolicy
from footplace.control.online import OnlineEstimationPolicy
from footplace.control.raibert import RaibertPolicy
from footplace.control.robust import OnlineRobustPolicy
from footplace.control.variants import OnlineLagPolicy, OnlineRlsPolicy
from footplace.control.you import YouRegressionPolicy, YouWithVelocityMapPolicy
from footplace.errors import UnknownNameError

__all__ = ["POLICIES", "make_policy"]

POLICIES: dict[str, type[Policy]] = {
    LipPolicy.name: LipPolicy,
    OnlineEstimationPolicy.name: OnlineEstimationPolicy,
    RaibertPolicy.name: RaibertPolicy,
    YouRegressionPolicy.name: YouRegressionPolicy,
    YouWithVelocityMapPolicy.name: YouWithVelocityMapPolicy,
    CapturePointPolicy.name: CapturePointPolicy,
    HlipPolicy.name: HlipPolicy,
    LipIntegralPolicy.name: LipIntegralPolicy,
    OnlineRlsPolicy.name: OnlineRlsPolicy,
    OnlineLagPolicy.name: OnlineLagPolicy,
    OnlineRobustPolicy.name: OnlineRobustPolicy,
}


def make_policy(method: str, **kwargs) -> Policy:
    """Construct the policy registered as ``method`` (see :data:`POLICIES`).

    ``kwargs`` are :class:`~footplace.control.Policy` arguments (``robot``,
    ``options``, ``n``, ``axes``) and fields of :class:`RobotKnowledge` or of
    the policy's ``Options`` dataclass.

    Raises:
        UnknownNameError: unknown method, or an option the policy does not take.
    """
    try:
        cls = POLICIES[method]
    except (KeyError, TypeError):
        raise UnknownNameError("method", method, sorted(POLICIES)) from None
    return cls(**kwargs)
