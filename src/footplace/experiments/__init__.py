"""Experiments: scenarios from TOML, batched runs, metrics, Table I (layer 6)."""

from footplace.experiments.calibrate import Calibration, calibrate_lowpass
from footplace.experiments.metrics import Metrics, Outcome, Recovery, evaluate, recoveries, settle_time
from footplace.experiments.recovery import RecoveryTable, run_recovery_table
from footplace.experiments.runner import Batch, build_batch, robot_knowledge, run_batch, simulate, stream_seed
from footplace.experiments.scenario import (
    CommandSpec,
    DisturbanceSpec,
    ModelSpec,
    Scenario,
    SensorSpec,
    WalkerSpec,
    list_scenarios,
    load_scenario,
    parse_override,
)
from footplace.experiments.table import CASES, METHODS, PAPER, TableOne, run_table_one
from footplace.experiments.table3d import CASES_3D, Table3D, run_table_3d

__all__ = [
    "CASES_3D",
    "Table3D",
    "run_table_3d",
    "CASES",
    "METHODS",
    "PAPER",
    "Batch",
    "Calibration",
    "CommandSpec",
    "DisturbanceSpec",
    "Metrics",
    "ModelSpec",
    "Outcome",
    "Recovery",
    "RecoveryTable",
    "Scenario",
    "SensorSpec",
    "TableOne",
    "WalkerSpec",
    "build_batch",
    "robot_knowledge",
    "run_batch",
    "calibrate_lowpass",
    "evaluate",
    "list_scenarios",
    "load_scenario",
    "parse_override",
    "recoveries",
    "run_recovery_table",
    "run_table_one",
    "settle_time",
    "simulate",
    "stream_seed",
]
