"""PDDL -> compiled Task, and the sequential view of a temporal task."""

from .loader import COMPILER_VERSION, compile_files, load_task, parse_up_problem
from .model import GroundAction, NumericEffect, SnapAction, Task, TimedLiteral

__all__ = ["COMPILER_VERSION", "GroundAction", "NumericEffect", "SnapAction", "Task",
           "TimedLiteral", "compile_files", "load_task", "parse_up_problem"]
