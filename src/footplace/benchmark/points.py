"""Which scenarios a benchmark runs, and where each one sits in a sweep.

Shipped scenarios are chosen by glob over
:func:`~footplace.experiments.list_scenarios` (``case*``, ``sweeps/lag_*``,
``*``). The shipped sweeps are one ordinary scenario file per point, named
``sweeps/<sweep>_<point>``; the sweep of a point is the ``<sweep>`` part of
its name and its sweep value is read from the scenario by the matching
:data:`SWEEP_AXES` entry, so every shipped point also runs alone with
``footplace simulate --scenario sweeps/noise_snr40``.

A pattern ending in ``.toml`` is a file glob instead. Each file is either a
plain scenario, or a *sweep file* that expands into one scenario per value:

.. code-block:: toml

    base = "case2"        # shipped scenario name, or a .toml path relative to this file
    name = "tau"          # optional; default: the file's stem
    description = "..."   # optional
    [set]                 # optional: overrides for every point, as for --set
    walker.steps = 20     # (a dotted key: the same as [set.walker] steps = 20)
    [sweep]
    key = "sensor.lowpass_time_constant"
    values = [0.0, 0.005, 0.01]
    # or several keys set together, one list per point:
    # keys = ["walker.com_height", "model.com_height"]
    # values = [[0.8, 0.8], [1.0, 1.0]]

Its points are named ``NAME/FIELD=VALUE`` (``tau/lowpass_time_constant=0.005``),
their sweep is NAME and their sweep value the (first) key's value.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import glob
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from footplace.errors import ConfigError, ScenarioError, UnknownNameError
from footplace.experiments.scenario import Scenario, list_scenarios, load_scenario, per_axis, read_toml

__all__ = ["SWEEP_AXES", "ScenarioPoint", "SweepAxis", "load_points_file", "select_points"]


class SweepAxis(NamedTuple):
    """How to read a shipped sweep's factor from one of its scenarios.

    Attributes:
        label: axis label with unit, for tables and plots.
        value: scenario → sweep value, in SI units.
    """

    label: str
    value: Callable[[Scenario], float]


SWEEP_AXES: dict[str, SweepAxis] = {
    "noise": SweepAxis("noise SNR [dB]", lambda s: s.sensor.snr_db),
    "lag": SweepAxis(
        "sensor lag: filter τ + transport delay [s]",
        lambda s: s.sensor.lowpass_time_constant + s.sensor.transport_delay,
    ),
    "height": SweepAxis(
        "model COM height error z_c/z − 1", lambda s: s.model.com_height / s.walker.com_height - 1
    ),
    "bias": SweepAxis("COM reading bias [m]", lambda s: per_axis(s.sensor.com_position_bias, 1)[0]),
    "command": SweepAxis("target schedule", lambda s: math.nan),
    "push": SweepAxis(
        "push magnitude [m/s]", lambda s: s.disturbance.push_velocity if s.disturbance.push_count else 0.0
    ),
    "loss": SweepAxis("record loss probability", lambda s: s.disturbance.record_loss_probability),
    "scale": SweepAxis("COM height z [m] (true = model)", lambda s: s.walker.com_height),
    "noise3d": SweepAxis("3D: noise SNR [dB]", lambda s: s.sensor.snr_db),
    "lag3d": SweepAxis("3D: filter τ [s]", lambda s: s.sensor.lowpass_time_constant),
    "height3d": SweepAxis(
        "3D: model COM height error z_c/z − 1", lambda s: s.model.com_height / s.walker.com_height - 1
    ),
    "bias3d": SweepAxis(
        "3D: lateral COM reading bias [m]", lambda s: per_axis(s.sensor.com_position_bias, 2)[1]
    ),
    "push3d": SweepAxis(
        "3D: lateral push magnitude [m/s]",
        lambda s: s.disturbance.push_velocity if s.disturbance.push_count else 0.0,
    ),
}
"""Shipped sweeps (``sweeps/<sweep>_*``) → their swept factor."""

_SHIPPED_SWEEP_PREFIX = "sweeps/"


@dataclass(frozen=True)
class ScenarioPoint:
    """One scenario of a benchmark and its place in a sweep.

    Attributes:
        scenario: the validated scenario (its ``name`` identifies the point).
        sweep: the sweep it belongs to (``"noise"``), ``""`` if none.
        sweep_value: the swept factor's value [SI unit of the factor]; NaN
            outside sweeps or for non-numeric factors.
    """

    scenario: Scenario
    sweep: str = ""
    sweep_value: float = math.nan

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self.scenario.name


def shipped_point(scenario: Scenario) -> ScenarioPoint:
    """Attach the sweep metadata of a shipped scenario (see :data:`SWEEP_AXES`)."""
    name = scenario.name
    if not name.startswith(_SHIPPED_SWEEP_PREFIX):
        return ScenarioPoint(scenario)
    sweep = name[len(_SHIPPED_SWEEP_PREFIX) :].split("_", 1)[0]
    axis = SWEEP_AXES.get(sweep)
    return ScenarioPoint(scenario, sweep, math.nan if axis is None else float(axis.value(scenario)))


def _toml_literal(value) -> str:
    """``value`` as TOML source, for :meth:`Scenario.with_overrides`."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_literal(v) for v in value) + "]"
    raise ConfigError("sweep value", value, "must be a number, string, boolean or list")


def _flatten(mapping: dict, prefix: str = "") -> dict:
    """``{"walker": {"steps": 20}}`` (or ``{"walker.steps": 20}``) → ``{"walker.steps": 20}``."""
    flat = {}
    for key, value in mapping.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


_SWEEP_FILE_KEYS = ("base", "name", "description", "set", "sweep")
_SWEEP_KEYS = ("key", "keys", "values")


def _sweep_points(data: dict, path: Path) -> list[ScenarioPoint]:
    for key in data:
        if key not in _SWEEP_FILE_KEYS:
            raise UnknownNameError(f"key of sweep file {str(path)!r}", key, _SWEEP_FILE_KEYS)
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise ConfigError("name", name, f"must be a non-empty string ({path})")
    base = data.get("base")
    if not isinstance(base, str) or not base:
        raise ConfigError("base", base, f"must name a shipped scenario or a .toml file ({path})")
    base_path = path.parent / base
    scenario = load_scenario(base_path if base.endswith(".toml") else base)
    common = data.get("set", {})
    if not isinstance(common, dict):
        raise ConfigError("set", common, f"must be a table of KEY = VALUE ({path})")
    common = _flatten(common)
    scenario = scenario.with_overrides([f"{k}={_toml_literal(v)}" for k, v in common.items()])

    sweep = data["sweep"]
    if not isinstance(sweep, dict):
        raise ConfigError("sweep", sweep, f"must be a table with key (or keys) and values ({path})")
    for key in sweep:
        if key not in _SWEEP_KEYS:
            raise UnknownNameError(f"key of [sweep] in {str(path)!r}", key, _SWEEP_KEYS)
    if ("key" in sweep) == ("keys" in sweep):
        raise ScenarioError(f"{path}: [sweep] needs exactly one of 'key' or 'keys'")
    single = "key" in sweep
    keys = [sweep["key"]] if single else sweep["keys"]
    if not isinstance(keys, list) or not keys or not all(isinstance(k, str) and k for k in keys):
        raise ConfigError("sweep.keys", keys, f"must be a non-empty list of dotted keys ({path})")
    if len(set(keys)) != len(keys):
        raise ScenarioError(f"{path}: [sweep] names a key twice: {keys}")
    for key in keys:
        if key in common:
            raise ScenarioError(f"{path}: {key!r} is both in [set] and swept")
    values = sweep.get("values")
    if not isinstance(values, list) or not values:
        raise ConfigError("sweep.values", values, f"must be a non-empty list ({path})")

    points, names = [], set()
    for value in values:
        row = [value] if single else value
        if not isinstance(row, list) or len(row) != len(keys):
            raise ConfigError("sweep.values", value, f"needs one value per key {keys} ({path})")
        assignments = [f"{k}={_toml_literal(v)}" for k, v in zip(keys, row, strict=True)]
        label = ",".join(
            f"{k.rsplit('.', 1)[-1]}={v!r}" if isinstance(v, str) else f"{k.rsplit('.', 1)[-1]}={v}"
            for k, v in zip(keys, row, strict=True)
        )
        point_name = f"{name}/{label}"
        if point_name in names:
            raise ScenarioError(f"{path}: sweep value {value!r} is listed twice")
        names.add(point_name)
        description = data.get("description") or scenario.description
        if not isinstance(description, str):
            raise ConfigError("description", description, f"must be a string ({path})")
        point = dataclasses.replace(
            scenario.with_overrides(assignments), name=point_name, description=f"{description}; {label}"
        )
        first = row[0]
        numeric = isinstance(first, (int, float)) and not isinstance(first, bool)
        points.append(ScenarioPoint(point, name, float(first) if numeric else math.nan))
    return points


def load_points_file(path) -> list[ScenarioPoint]:
    """The points of a scenario file or a sweep file (see the module docstring).

    Raises:
        ScenarioError: unreadable or malformed file, contradictory sweep.
        UnknownNameError: an unknown key or base scenario.
        ConfigError: a bad value.
    """
    path = Path(path)
    data = read_toml(path)
    if "sweep" in data:
        return _sweep_points(data, path)
    data.setdefault("name", path.stem)
    return [ScenarioPoint(Scenario.from_dict(data, source=str(path)))]


DEFAULT_EXCLUDED = ("mujoco/", "humanoid/", "grid/")
"""Shipped scenarios the default selection leaves out (name them with ``--scenarios``):
the MuJoCo biped's (~100x a LIP walk per step) and the humanoids' (~1000x)."""


def _split(patterns: Iterable[str] | str | None) -> list[str]:
    if patterns is None:
        return ["*"]
    if isinstance(patterns, str):
        patterns = [patterns]
    out = [p.strip() for text in patterns for p in str(text).split(",") if p.strip()]
    if not out:
        raise ConfigError(
            "--scenarios", list(patterns), "selects nothing; give a glob such as 'case*' or '*'"
        )
    return out


def select_points(patterns=None, overrides: Iterable[str] = ()) -> tuple[ScenarioPoint, ...]:
    """Resolve scenario globs into validated :class:`ScenarioPoint` s.

    Args:
        patterns: globs, each possibly comma-separated; a glob ending in
            ``.toml`` matches files, any other the shipped scenario names
            (``None``: every shipped scenario but the MuJoCo ones,
            :data:`DEFAULT_EXCLUDED`).
        overrides: ``KEY=VALUE`` assignments applied to every point (``--set``).

    Returns:
        the points in the order their patterns name them, each once.

    Raises:
        UnknownNameError: a glob matches no shipped scenario.
        ScenarioError: a file glob matches no file, a file is malformed, or
            two different scenarios carry the same name.
    """
    overrides = list(overrides)
    shipped = list_scenarios()
    chosen: dict[str, ScenarioPoint] = {}
    if patterns is None:
        shipped = [n for n in shipped if not n.startswith(DEFAULT_EXCLUDED)]
    for pattern in _split(patterns):
        if pattern.lower().endswith(".toml"):
            files = sorted(glob.glob(pattern, recursive=True))
            if not files:
                raise ScenarioError(f"no scenario file matches {pattern!r}")
            found = [(p, False) for f in files for p in load_points_file(f)]
        else:
            names = [n for n in shipped if fnmatch.fnmatchcase(n, pattern)]
            if not names:
                raise UnknownNameError("scenario", pattern, shipped)
            found = [(shipped_point(load_scenario(n)), True) for n in names]
        for point, is_shipped in found:
            if overrides:
                scenario = point.scenario.with_overrides(overrides)
                point = (
                    shipped_point(scenario) if is_shipped else dataclasses.replace(point, scenario=scenario)
                )
            previous = chosen.get(point.name)
            if previous is not None and not _same(previous, point):
                raise ScenarioError(f"two different scenarios are named {point.name!r}")
            chosen[point.name] = point
    return tuple(chosen.values())


def _same(a: ScenarioPoint, b: ScenarioPoint) -> bool:
    both_nan = math.isnan(a.sweep_value) and math.isnan(b.sweep_value)
    return a.scenario == b.scenario and a.sweep == b.sweep and (both_nan or a.sweep_value == b.sweep_value)
