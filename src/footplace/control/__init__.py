"""Control: foot-placement policies behind one interface (layer 3)."""

from footplace._validate import DEFAULT_LIMITS, ResourceLimits
from footplace.control.adaptive import AdaptiveOptions, AdaptivePolicy
from footplace.control.alip import AlipPolicy
from footplace.control.base import HOOK_NAMES, NoOptions, Policy, StepRecord, Touchdown, check_measurement
from footplace.control.capture_point import CapturePointPolicy
from footplace.control.hlip import HlipOptions, HlipPolicy
from footplace.control.integral import IntegralOptions, LipIntegralPolicy
from footplace.control.knowledge import RobotKnowledge
from footplace.control.lip import LipPolicy
from footplace.control.online import OnlineEstimationPolicy, OnlineOptions, VelocityMapOptions
from footplace.control.raibert import RaibertOptions, RaibertPolicy
from footplace.control.registry import POLICIES, SAME_AS_LIP, make_policy
from footplace.control.robust import OnlineRobustPolicy, RobustOptions
from footplace.control.variants import OnlineLagPolicy, OnlineRlsPolicy, RlsOptions
from footplace.control.you import YouAlphaOptions, YouOptions, YouRegressionPolicy, YouWithVelocityMapPolicy

__all__ = [
    "DEFAULT_LIMITS",
    "HOOK_NAMES",
    "POLICIES",
    "SAME_AS_LIP",
    "ResourceLimits",
    "AdaptivePolicy",
    "AlipPolicy",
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
    "RobotKnowledge",
    "StepRecord",
    "Touchdown",
    "NoOptions",
    "OnlineOptions",
    "VelocityMapOptions",
    "RlsOptions",
    "RobustOptions",
    "AdaptiveOptions",
    "RaibertOptions",
    "HlipOptions",
    "IntegralOptions",
    "YouOptions",
    "YouAlphaOptions",
    "check_measurement",
    "make_policy",
]
