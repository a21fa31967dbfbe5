"""Plug-ins by name: built-in, then an entry point, then an import path (one rule for every kind).

A controller (``--method``, :mod:`footplace.control.registry`) and a
simulator (``walker.backend``, :mod:`footplace.sim.plugins`) are found the
same way:

1. a built-in name;
2. a name a package registers under an entry-point group
   (``footplace.policies``, ``footplace.backends``) in its ``pyproject.toml``;
3. an import path ``package.module:ClassName``. The module is looked up on
   ``sys.path`` and, failing that, in the current folder, as ``python -m``
   does: ``cd examples/plugin && footplace simulate --method
   footplace_offset_lip:OffsetLipPolicy`` works without ``PYTHONPATH``.

Every failure is one line naming the field and the plug-in: a module that
does not import or raises at import (a ``SyntaxError`` too), a missing
attribute, an entry point that fails to load.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
from collections.abc import Callable
from importlib.metadata import entry_points
from typing import Any

from footplace.errors import ConfigError

__all__ = ["entry_point_table", "fingerprint", "import_path", "load_entry_point", "one_line"]


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (its type's name if it has none)."""
    return " ".join(str(exc).split()) or type(exc).__name__


def _importable(module_name: str) -> bool:
    try:
        return importlib.util.find_spec(module_name.split(".")[0]) is not None
    except (ImportError, ValueError):
        return False


def _from_current_folder(module_name: str) -> None:
    """Put the current folder on ``sys.path`` (first, as ``python -m`` does) if only it has the module."""
    cwd = os.getcwd()
    if _importable(module_name) or cwd in sys.path or "" in sys.path:
        return
    top = module_name.split(".")[0]
    if os.path.isfile(os.path.join(cwd, f"{top}.py")) or os.path.isdir(os.path.join(cwd, top)):
        sys.path.insert(0, cwd)
        importlib.invalidate_caches()


def import_path(text: str, field: str, check: Callable[[Any, str], Any]) -> Any:
    """The object ``package.module:Attr`` names, passed through ``check(obj, origin)``.

    Raises:
        ConfigError: naming ``field`` and ``text``: not an import path, a
            module that cannot be imported or raises when imported, no such
            attribute (``check`` raises its own).
    """
    module_name, _, attribute = text.partition(":")
    dotted = all(part.isidentifier() for part in module_name.split(".")) and all(
        part.isidentifier() for part in attribute.split(".")
    )
    if not module_name or not attribute or not dotted:
        raise ConfigError(field, text, "an import path must read package.module:ClassName")
    _from_current_folder(module_name)
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ConfigError(
            field, text, f"cannot import {module_name!r} ({one_line(exc)}); is its package installed?"
        ) from None
    except (Exception, SystemExit) as exc:  # a plug-in that raises at import (a SyntaxError too)
        raise ConfigError(
            field, text, f"importing {module_name!r} raised {type(exc).__name__}: {one_line(exc)}"
        ) from None
    obj = module
    for part in attribute.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ConfigError(field, text, f"module {module_name!r} has no {attribute!r}") from None
        except Exception as exc:  # a module __getattr__ that raises
            reason = f"{attribute!r} raised {type(exc).__name__}: {one_line(exc)}"
            raise ConfigError(field, text, reason) from None
    return check(obj, f"{attribute!r}")


def entry_point_table(group: str, builtins) -> dict:
    """Entry points of ``group`` by name; a built-in name is never overridden."""
    return {ep.name: ep for ep in entry_points(group=group) if ep.name not in builtins}


def load_entry_point(entry, field: str, name: str, check: Callable[[Any, str], Any]) -> Any:
    """Load ``entry`` (of name ``name``), passed through ``check``; a failure is one line naming ``field``."""
    try:
        obj = entry.load()
    except (Exception, SystemExit) as exc:  # a broken plug-in names itself, it does not crash the CLI
        reason = f"entry point {entry.value!r} fails to load: {one_line(exc)}"
        raise ConfigError(field, name, reason) from None
    return check(obj, f"entry point {entry.value!r}")


def fingerprint(name: str, cls: type, entry=None) -> str:
    """SHA-256 of the code plug-in ``name`` runs: the source of its class's module (and of the module
    an import path names), and an entry point's distribution name and version."""
    digest = hashlib.sha256(name.encode())
    modules = [cls.__module__]
    if ":" in name:
        modules.append(name.partition(":")[0])
    dist = getattr(entry, "dist", None)
    if dist is not None:
        digest.update(f"\0{dist.name} {dist.version}".encode())
    for module in dict.fromkeys(modules):
        path = getattr(sys.modules.get(module), "__file__", None)
        digest.update(f"\0{module}\0".encode())
        if path and os.path.isfile(path):
            with open(path, "rb") as file:
                digest.update(file.read())
    return digest.hexdigest()
