"""The optional MuJoCo dependency, imported only when a MuJoCo object is built."""

from __future__ import annotations

from footplace.errors import ConfigError

__all__ = ["require_mujoco"]

_INSTALL = "needs the optional extra: pip install 'footplace[mujoco]'"


def require_mujoco():
    """Return the ``mujoco`` module, or raise a one-line :class:`ConfigError`.

    Raises:
        ConfigError: ``walker.backend='mujoco'`` when mujoco (or its batch
            module, MuJoCo ≥ 4) is not installed.
    """
    try:
        import mujoco
        import mujoco.batch  # noqa: F401  (the batched stepper, MuJoCo >= 4)
    except ImportError:
        raise ConfigError("walker.backend", "mujoco", _INSTALL) from None
    return mujoco
