"""Simulation backends: the batched sagittal LIP walker (layer 5)."""

from footplace.sim.walker import SagittalWalker, Status, StepLog, TickTrace

__all__ = ["SagittalWalker", "Status", "StepLog", "TickTrace"]
