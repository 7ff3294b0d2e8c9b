"""Time-triggered plans as plain data, with PDDL plan-text I/O: the value type plans/,
planning/ and every layer above pass around (the planners' output, the executor's input).

Nothing here imports another part of planexec.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Iterable, List, Optional, Tuple

#: Plan times are kept to this many decimals (planners print 3 to 9).
TIME_DECIMALS = 6
#: The one tolerance for comparing two times anywhere in planexec (the clock, plan times, STN
#: distances): plans come at the planners' millisecond resolution and times are sums of
#: durations and epsilons, so two times within 1e-6 are the same instant.
TIME_TOLERANCE = 1e-6


def round_time(t: float) -> float:
    return round(float(t), TIME_DECIMALS)


def format_time(t: float) -> str:
    """At least 3 decimals, as planners print them, and up to 6 when the time needs them."""
    text = f"{t:.{TIME_DECIMALS}f}".rstrip("0")
    whole, _, frac = text.partition(".")
    return f"{whole}.{frac.ljust(3, '0')}"


@dataclass(frozen=True)
class PlanStep:
    """``start: (action args...) [duration]``; duration None for an instantaneous action."""

    start: float
    action: str
    args: Tuple[str, ...]
    duration: Optional[float] = None

    @property
    def name(self) -> str:
        return "(" + " ".join((self.action,) + self.args) + ")"

    @property
    def end(self) -> float:
        return round_time(self.start + (self.duration or 0.0))

    def to_text(self) -> str:
        text = f"{format_time(self.start)}: {self.name}"
        return text + (f" [{format_time(self.duration)}]" if self.duration is not None else "")


_STEP = re.compile(
    r"^\s*(?P<t>[-+]?\d+(?:\.\d*)?)\s*:\s*\(\s*(?P<body>[^()]*?)\s*\)\s*"
    r"(?:\[\s*(?:D:)?\s*(?P<d>\d+(?:\.\d*)?)[^\]]*\]\)?)?\s*(?:;.*)?$")


@dataclass(frozen=True)
class TimeTriggeredPlan:
    """A set of ``<t, a, d>`` tuples (paper 000, section 3), kept sorted by start time."""

    steps: Tuple[PlanStep, ...] = field(default_factory=tuple)

    def __post_init__(self):
        object.__setattr__(self, "steps", tuple(sorted(
            self.steps, key=lambda s: (s.start, s.name))))

    def __len__(self) -> int:
        return len(self.steps)

    def __iter__(self):
        return iter(self.steps)

    @property
    def makespan(self) -> float:
        return max((s.end for s in self.steps), default=0.0)

    def to_text(self) -> str:
        return "\n".join(s.to_text() for s in self.steps)

    @classmethod
    def from_steps(cls, steps: Iterable[PlanStep]) -> "TimeTriggeredPlan":
        return cls(tuple(steps))

    @classmethod
    def from_text(cls, text: str, source: str = "plan") -> "TimeTriggeredPlan":
        """Reads ``t: (a args) [d]`` lines (POPF, OPTIC, Kairos, and LPG's ``[d])`` quirk).

        Comment lines (``;``) and blank lines are skipped; any other line that is not a step
        raises ValueError naming ``source`` and the line.
        """
        steps: List[PlanStep] = []
        for number, line in enumerate(text.splitlines(), 1):
            stripped = line.strip()
            if not stripped or stripped.startswith(";"):
                continue
            m = _STEP.match(line)
            if not m:
                raise ValueError(f"{source}:{number}: not a plan step: {stripped!r}")
            words = m.group("body").lower().split()
            duration = float(m.group("d")) if m.group("d") is not None else None
            steps.append(PlanStep(round_time(float(m.group("t"))), words[0], tuple(words[1:]),
                                  None if duration is None else round_time(duration)))
        return cls(tuple(steps))
