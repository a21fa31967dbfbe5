"""Policies by name, for configuration files, the command line and the benchmark.

A method name is resolved (:func:`resolve_policy`) as

1. a built-in controller (:data:`POLICIES`: ``lip``, ``online``, …);
2. a controller a package registers under the entry-point group
   :data:`ENTRY_POINT_GROUP` (``footplace.policies``), e.g. in its
   ``pyproject.toml``::

       [project.entry-points."footplace.policies"]
       damped_lip = "mypkg.module:DampedLipPolicy"

3. an import path ``package.module:ClassName`` (``--method mypkg.module:MyPolicy``),
   the module found on ``sys.path`` or in the current folder.

The benchmark sends the method *string* to its Dask workers, which resolve it
the same way: a plug-in works there when its package is importable by the
workers (installed, or on their ``PYTHONPATH``).
"""

from __future__ import annotations

import inspect
from typing import Any

from footplace._plugins import entry_point_table, fingerprint, import_path, load_entry_point
from footplace.control.adaptive import AdaptivePolicy
from footplace.control.alip import AlipPolicy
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
from footplace.errors import ConfigError, UnknownNameError

__all__ = [
    "ENTRY_POINT_GROUP",
    "POLICIES",
    "SAME_AS_LIP",
    "available_policies",
    "make_policy",
    "plugin_fingerprint",
    "resolve_policy",
]

ENTRY_POINT_GROUP = "footplace.policies"
"""The entry-point group under which packages register their controllers."""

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
    AlipPolicy.name: AlipPolicy,
    AdaptivePolicy.name: AdaptivePolicy,
}
"""The built-in controllers by name, in the order ``footplace controllers`` lists them."""

SAME_AS_LIP: dict[str, str] = {
    "hlip": "without double support (its default) H-LIP's deadbeat law is algebraically eq. (9)",
    "alip": "ALIP on the point-mass angular momentum z_c x̃̇ is eq. (2) then eq. (9) written in momentum",
}
"""Built-in controllers that, with their default options, are the ``lip`` policy to rounding, and why.

Tables show them marked as ``lip`` (the benchmark leaderboard) or leave them
out (the noise study, the recovery table) rather than count one law several
times. ALIP leaves this list when a centroidal angular-momentum estimate
reaches the policy interface."""


def _plugin_entry_points() -> dict:
    """Entry points of :data:`ENTRY_POINT_GROUP` by name (a built-in name is not overridden)."""
    return entry_point_table(ENTRY_POINT_GROUP, POLICIES)


def _checked_for(method: str):
    def check(cls, origin: str) -> type[Policy]:
        if not (inspect.isclass(cls) and issubclass(cls, Policy)) or inspect.isabstract(cls):
            reason = f"{origin} is not a concrete footplace.control.Policy subclass"
            raise ConfigError("method", method, reason)
        return cls

    return check


def resolve_policy(method: str) -> type[Policy]:
    """The policy class of ``method``: a built-in name, an entry-point name or ``module:Class``.

    An import path's module is found on ``sys.path`` or in the current folder
    (:mod:`footplace._plugins`).

    Raises:
        UnknownNameError: a plain name that is neither built in nor registered
            (its ``known`` lists every available name).
        ConfigError: an import path that does not import, or that names
            something other than a concrete :class:`~footplace.control.Policy`
            subclass; an entry point that fails to load.
    """
    if isinstance(method, str) and method in POLICIES:
        return POLICIES[method]
    if not isinstance(method, str):
        raise UnknownNameError("method", method, sorted(POLICIES))
    if ":" in method:
        return import_path(method, "method", _checked_for(method))
    plugins = _plugin_entry_points()
    if method in plugins:
        return load_entry_point(plugins[method], "method", method, _checked_for(method))
    raise UnknownNameError("method", method, sorted([*POLICIES, *plugins]))


def plugin_fingerprint(method: str) -> str:
    """SHA-256 of the code a plug-in ``method`` runs; ``""`` for a built-in controller.

    Hashes the source file of the module defining the controller class and of
    the module an import path names (if another), and for an entry point also
    its distribution's name and version: a benchmark part computed by other
    plug-in code never counts as done (the built-ins are covered by the
    benchmark's own code fingerprint).

    Raises:
        UnknownNameError, ConfigError: as :func:`resolve_policy`.
    """
    if isinstance(method, str) and method in POLICIES:
        return ""
    cls = resolve_policy(method)
    entry = None if ":" in method else _plugin_entry_points().get(method)
    return fingerprint(method, cls, entry)


def available_policies() -> dict[str, str]:
    """Every name :func:`resolve_policy` knows without an import path → where it comes from.

    Built-ins map to their module; plug-ins to ``"entry point module:Class"``
    (not imported: listing does not load plug-ins).
    """
    names = {name: cls.__module__ for name, cls in POLICIES.items()}
    names.update({name: f"entry point {ep.value}" for name, ep in _plugin_entry_points().items()})
    return names


def make_policy(method: str, **kwargs: Any) -> Policy:
    """Construct the policy ``method`` resolves to (see :func:`resolve_policy`).

    ``kwargs`` are :class:`~footplace.control.Policy` arguments (``robot``,
    ``options``, ``n``, ``axes``) and fields of :class:`RobotKnowledge` or of
    the policy's ``Options`` dataclass.

    Raises:
        UnknownNameError: unknown method, or an option the policy does not take.
        ConfigError: an import path or entry point that does not give a policy.
    """
    return resolve_policy(method)(**kwargs)
