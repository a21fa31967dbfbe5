"""Your own simulator as a backend: ``walker.backend = NAME`` for a plug-in, found like a controller.

``walker.backend`` names a built-in (:data:`BUILTIN_BACKENDS`: the LIP walker,
MuJoCo), a backend a package registers under the entry-point group
:data:`ENTRY_POINT_GROUP` (``footplace.backends``)::

    [project.entry-points."footplace.backends"]
    drag_lip = "footplace_drag_lip:DragLipWalker"

or an import path ``package.module:ClassName`` (the module found on
``sys.path`` or in the current folder, :mod:`footplace._plugins`).

A plug-in backend is a class that

* implements :class:`~footplace.sim.Backend` (the protocol's docstrings say
  what each member must do);
* has a class attribute ``Options``: a frozen dataclass of its own settings,
  validated in its ``__post_init__`` (raise
  ``ConfigError("backend.FIELD", value, reason)``); the scenario's
  ``[backend]`` table reaches it (``--set backend.FIELD=VALUE``). Default:
  :class:`NoBackendOptions`;
* is built as ``Class(setup)`` from one :class:`~footplace.sim.BackendSetup`:
  the walkers the scenarios describe (count, axes, tick, step time, true
  COM heights, initial state, seeds) and the validated options.

It runs in ``footplace simulate``, ``noise-study`` (``--set
walker.backend=...``) and ``benchmark`` (whose Dask workers import it the
same way: install it where they run). ``examples/backend/`` is a complete one.
"""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass
from typing import Any

from footplace._plugins import entry_point_table, fingerprint, import_path, load_entry_point
from footplace.errors import ConfigError, UnknownNameError

__all__ = [
    "BUILTIN_BACKENDS",
    "ENTRY_POINT_GROUP",
    "NoBackendOptions",
    "backend_fingerprint",
    "backend_options",
    "is_builtin",
    "resolve_backend",
]

BUILTIN_BACKENDS = ("lip", "mujoco")
"""The backends footplace builds itself (:mod:`footplace.experiments.backends`)."""

ENTRY_POINT_GROUP = "footplace.backends"
"""The entry-point group under which packages register their backends."""

_PROTOCOL = ("reset", "state", "stance_foot", "advance", "touchdown", "freeze")


@dataclass(frozen=True)
class NoBackendOptions:
    """A backend without options of its own."""


def is_builtin(name: object) -> bool:
    """``name`` is one of :data:`BUILTIN_BACKENDS`."""
    return isinstance(name, str) and name in BUILTIN_BACKENDS


def _entry_points() -> dict:
    return entry_point_table(ENTRY_POINT_GROUP, BUILTIN_BACKENDS)


def _checked_for(name: str):
    def check(cls, origin: str) -> type:
        missing = (
            [m for m in _PROTOCOL if not callable(getattr(cls, m, None))] if inspect.isclass(cls) else []
        )
        if not inspect.isclass(cls) or missing:
            what = "a class" if not inspect.isclass(cls) else f"a footplace Backend (no {', '.join(missing)})"
            raise ConfigError("walker.backend", name, f"{origin} is not {what}")
        options = getattr(cls, "Options", NoBackendOptions)
        if not (inspect.isclass(options) and dataclasses.is_dataclass(options)):
            raise ConfigError("walker.backend", name, f"{origin}.Options is not a dataclass")
        return cls

    return check


def resolve_backend(name: str) -> type:
    """The class of a plug-in backend ``name`` (an entry-point name or ``module:Class``).

    Raises:
        UnknownNameError: (``walker.backend``) a plain name neither built in nor registered.
        ConfigError: (``walker.backend``) an import path that does not import or
            names no backend class; an entry point that fails to load.
    """
    if not isinstance(name, str) or not name:
        raise ConfigError("walker.backend", name, "must be a backend name or package.module:Class")
    if is_builtin(name):
        raise ConfigError("walker.backend", name, "is built in, not a plug-in")
    if ":" in name:
        return import_path(name, "walker.backend", _checked_for(name))
    plugins = _entry_points()
    if name in plugins:
        return load_entry_point(plugins[name], "walker.backend", name, _checked_for(name))
    raise UnknownNameError("walker.backend", name, sorted([*BUILTIN_BACKENDS, *plugins]))


def backend_options(name: str, table: dict | None) -> Any:
    """The plug-in ``name``'s ``Options`` built from the scenario's ``[backend]`` table, validated.

    Raises:
        UnknownNameError: (``key``) a key the options do not have.
        ConfigError: a value its ``__post_init__`` refuses (named ``backend.FIELD``).
    """
    cls = resolve_backend(name)
    options = getattr(cls, "Options", NoBackendOptions)
    table = {} if table is None else table
    if not isinstance(table, dict):
        raise ConfigError("backend", table, "must be a table of the backend's options")
    known = [f.name for f in dataclasses.fields(options)]
    for key in table:
        if key not in known:
            raise UnknownNameError("key", f"backend.{key}", [f"backend.{k}" for k in known])
    try:
        return options(**table)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:  # a plug-in's own validation that is not a ConfigError
        raise ConfigError(
            "backend", table, f"{name}'s Options refused it: {' '.join(str(exc).split())}"
        ) from None


def backend_fingerprint(name: str) -> str:
    """SHA-256 of the code a plug-in backend runs (its module, an entry point's version); "" if built in."""
    if is_builtin(name):
        return ""
    cls = resolve_backend(name)
    entry = None if ":" in name else _entry_points().get(name)
    return fingerprint(name, cls, entry)
