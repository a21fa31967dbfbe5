"""Control: foot-placement policies behind one interface (layer 3)."""

from footplace.control.base import Policy, StepRecord, check_measurement
from footplace.control.lip import LipPolicy
from footplace.control.online import OnlineEstimationPolicy
from footplace.control.registry import POLICIES, make_policy

__all__ = [
    "POLICIES",
    "LipPolicy",
    "OnlineEstimationPolicy",
    "Policy",
    "StepRecord",
    "check_measurement",
    "make_policy",
]
