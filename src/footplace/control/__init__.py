"""Control: foot-placement policies behind one interface (layer 3)."""

from footplace.control.base import Policy, StepRecord, check_measurement
from footplace.control.capture_point import CapturePointPolicy
from footplace.control.hlip import HlipPolicy
from footplace.control.integral import LipIntegralPolicy
from footplace.control.lip import LipPolicy
from footplace.control.online import OnlineEstimationPolicy
from footplace.control.raibert import RaibertPolicy
from footplace.control.registry import POLICIES, make_policy
from footplace.control.robust import OnlineRobustPolicy
from footplace.control.variants import OnlineLagPolicy, OnlineRlsPolicy
from footplace.control.you import YouRegressionPolicy, YouWithVelocityMapPolicy

__all__ = [
    "POLICIES",
    "CapturePointPolicy",
    "HlipPolicy",
    "LipIntegralPolicy",
    "LipPolicy",
    "OnlineEstimationPolicy",
    "OnlineLagPolicy",
    "OnlineRobustPolicy",
    "OnlineRlsPolicy",
    "RaibertPolicy",
    "YouRegressionPolicy",
    "YouWithVelocityMapPolicy",
    "Policy",
    "StepRecord",
    "check_measurement",
    "make_policy",
]
