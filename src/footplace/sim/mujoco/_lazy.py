"""The optional MuJoCo dependency, imported only when a MuJoCo object is built.

MuJoCo reports a warning (e.g. "Nan, Inf or huge value in QACC", after which
it resets the simulation) by printing it and appending it to
``MUJOCO_LOG.TXT`` in the current folder. While footplace steps a model,
:func:`quiet_warnings` collects them into :data:`WARNINGS` instead (the
backend reads MuJoCo's own warning counters to mark such a robot
``unstable``): no file appears, nothing is printed. The user's own handler,
if any, is put back afterwards.
"""

from __future__ import annotations

import collections
import contextlib

from footplace.errors import ConfigError

__all__ = ["WARNINGS", "quiet_warnings", "require_mujoco"]

WARNINGS: collections.deque = collections.deque(maxlen=100)
"""The latest MuJoCo warning messages (text) raised while footplace stepped a model."""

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


@contextlib.contextmanager
def quiet_warnings():
    """Collect MuJoCo's warnings into :data:`WARNINGS` for the duration (no print, no log file)."""
    import mujoco

    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(WARNINGS.append)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)
