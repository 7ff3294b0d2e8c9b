"""Errors raised on bad input: each names the file and, where known, the line."""

from __future__ import annotations

from typing import Optional


class PlanexecError(Exception):
    """Base class of every error planexec raises on purpose."""


class PDDLError(PlanexecError):
    """A PDDL file that cannot be read or compiled.

    Args:
        message: what is wrong, in one sentence.
        file: the file at fault (domain or problem).
        line: the 1-based line in ``file``, where the parser gives it.
    """

    def __init__(self, message: str, file: Optional[str] = None, line: Optional[int] = None):
        self.message = message
        self.file = file
        self.line = line
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = ""
        if self.file:
            where = f"{self.file}:{self.line}: " if self.line else f"{self.file}: "
        return f"{where}{self.message}"

    def __reduce__(self):
        return (type(self), (self.message, self.file, self.line))


class PDDLSyntaxError(PDDLError):
    """The file is not well-formed PDDL (unbalanced parentheses, a missing section...)."""


class PDDLUnknownSymbolError(PDDLError):
    """A predicate, function, type, object or parameter is used but never declared."""


class PDDLUnsupportedError(PDDLError):
    """The file uses a requirement or construct that planexec does not compile."""


class StochasticModelError(PlanexecError):
    """A stochastic model file (TOML) with a missing, unknown or out-of-range field."""
