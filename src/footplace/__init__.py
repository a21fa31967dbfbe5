"""footplace: robust foot-placement control for walking robots.

Layers, importing downward only: ``models`` → ``estimation`` → ``control``
→ ``sensing`` → ``sim`` → ``experiments`` → ``plots`` / ``cli``.
"""

from footplace.errors import ConfigError, FootplaceError, MeasurementError, ScenarioError, UnknownNameError

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "FootplaceError",
    "MeasurementError",
    "ScenarioError",
    "UnknownNameError",
    "__version__",
]
