"""Stochastic execution: the model (TOML), the World, the Belief, the Executor, repairers."""

from .belief import Belief
from .executor import DONE, EXECUTING, PENDING, TRIGGERS, Executor, Metrics
from .ground import GroundModel
from .model import StochasticModel
from .repair import RepairRequest, RepairResult, Repairer, ReplanRepairer
from .world import World, WorldEvent

__all__ = ["Belief", "DONE", "EXECUTING", "Executor", "GroundModel", "Metrics",
           "PENDING", "RepairRequest", "RepairResult", "Repairer", "ReplanRepairer",
           "StochasticModel", "TRIGGERS", "World", "WorldEvent"]
