"""footplace: robust foot-placement control for walking robots.

Layers, importing downward only: ``models`` → ``estimation`` → ``control``
→ ``sensing`` → ``sim`` → ``experiments`` → ``plots`` / ``cli``.

The subpackages load on first use, so ``import footplace`` stays cheap and
``footplace.control.LipPolicy`` works after a plain ``import footplace``.
"""

from __future__ import annotations

import importlib

from footplace.errors import ConfigError, FootplaceError, MeasurementError, ScenarioError, UnknownNameError

__version__ = "0.1.0"

_SUBPACKAGES = (
    "benchmark",
    "control",
    "estimation",
    "experiments",
    "models",
    "plots",
    "sensing",
    "sim",
)

__all__ = [
    "ConfigError",
    "FootplaceError",
    "MeasurementError",
    "ScenarioError",
    "UnknownNameError",
    "__version__",
    *(name for name in _SUBPACKAGES if name != "benchmark"),  # benchmark needs the [benchmark] extra
]


def __getattr__(name: str):
    """Import a subpackage on first attribute access (PEP 562)."""
    if name in _SUBPACKAGES:
        return importlib.import_module(f"footplace.{name}")
    raise AttributeError(f"module 'footplace' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_SUBPACKAGES))
