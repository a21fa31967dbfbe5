"""Policies by name, for configuration files, the command line and the benchmark.

A method name is resolved (:func:`resolve_policy`) as

1. a built-in controller (:data:`POLICIES`: ``lip``, ``online``, …);
2. a controller a package registers under the entry-point group
   :data:`ENTRY_POINT_GROUP` (``footplace.policies``), e.g. in its
   ``pyproject.toml``::

       [project.entry-points."footplace.policies"]
       damped_lip = "mypkg.module:DampedLipPolicy"

3. an import path ``package.module:ClassName`` (``--method mypkg.module:MyPolicy``).

The benchmark sends the method *string* to its Dask workers, which resolve it
the same way: a plug-in works there when its package is importable by the
workers (installed, or on their ``PYTHONPATH``).
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import os
import sys
from importlib.metadata import entry_points
from typing import Any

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
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name not in POLICIES}


def _checked(cls, method: str, origin: str) -> type[Policy]:
    if not (inspect.isclass(cls) and issubclass(cls, Policy)) or inspect.isabstract(cls):
        raise ConfigError("method", method, f"{origin} is not a concrete footplace.control.Policy subclass")
    return cls


def _import_path(method: str) -> type[Policy]:
    module_name, _, attribute = method.partition(":")
    dotted = all(part.isidentifier() for part in module_name.split(".")) and all(
        part.isidentifier() for part in attribute.split(".")
    )
    if not module_name or not attribute or not dotted:
        raise ConfigError("method", method, "an import path must read package.module:ClassName")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ConfigError(
            "method", method, f"cannot import {module_name!r} ({_one_line(exc)}); is its package installed?"
        ) from None
    except (Exception, SystemExit) as exc:  # a plug-in that raises at import (a SyntaxError too)
        raise ConfigError(
            "method", method, f"importing {module_name!r} raised {type(exc).__name__}: {_one_line(exc)}"
        ) from None
    obj = module
    for part in attribute.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ConfigError("method", method, f"module {module_name!r} has no {attribute!r}") from None
        except Exception as exc:  # a module __getattr__ that raises
            raise ConfigError(
                "method", method, f"{attribute!r} raised {type(exc).__name__}: {_one_line(exc)}"
            ) from None
    return _checked(obj, method, f"{attribute!r}")


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def resolve_policy(method: str) -> type[Policy]:
    """The policy class of ``method``: a built-in name, an entry-point name or ``module:Class``.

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
        return _import_path(method)
    plugins = _plugin_entry_points()
    if method in plugins:
        try:
            cls = plugins[method].load()
        except (Exception, SystemExit) as exc:  # a broken plug-in names itself, it does not crash the CLI
            raise ConfigError(
                "method", method, f"entry point {plugins[method].value!r} fails to load: {_one_line(exc)}"
            ) from None
        return _checked(cls, method, f"entry point {plugins[method].value!r}")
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
    digest = hashlib.sha256(method.encode())
    modules = [cls.__module__]
    if ":" in method:
        modules.append(method.partition(":")[0])
    else:
        entry = _plugin_entry_points().get(method)
        dist = getattr(entry, "dist", None)
        if dist is not None:
            digest.update(f"\0{dist.name} {dist.version}".encode())
    for name in dict.fromkeys(modules):
        path = getattr(sys.modules.get(name), "__file__", None)
        digest.update(f"\0{name}\0".encode())
        if path and os.path.isfile(path):
            with open(path, "rb") as file:
                digest.update(file.read())
    return digest.hexdigest()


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
