"""Simple temporal networks with time-dependent durations (paper 001, Algorithm 1).

A bail-out action interrupts an executing action and takes the agent somewhere safe. How long
it takes depends on when it starts. In the paper's rover example the rover drives from A to B
and can bail out to C: the bail-out's *duration* first shrinks while the rover approaches the
point of AB closest to C and then grows, so the duration is not monotone in the start time. Its
*end time* is: bailing out later means driving further along AB first, and the straight line
from there to C is never shorter than driving on from the earlier point, so the rover arrives
at C no earlier. Algorithm 1 needs exactly this property, **monotonicity: the end time
``s + duration(s)`` is non-decreasing in the start time ``s``**. An optimal low-level planner
gives it by construction; for any other generator (RRT, sampled paths) the paper
post-processes: the end time at ``s`` becomes the earliest end over all starts ``s' >= s``,
"because it is always possible to bail out later" (keep executing the original action until
``s'``, then bail out). :meth:`TimeDependentDuration.made_monotone` is that post-processing.

:class:`TimeDependentDuration` is a piecewise-linear duration over start-time windows
``[breaks[k], breaks[k+1])`` (the last window is ``[breaks[-1], latest_start]``):
``duration(s) = durations[k] + slopes[k] * (s - breaks[k])``. The common case, a bail-out
generator that gives each window a constant end time ``e_k`` (the paper's robot: "while the
time is between t_{i-1} and t_i, the duration of bailing out to C is t_i plus the time of the
path from x_i to C"), is slope ``-1``: :meth:`TimeDependentDuration.from_end_times`.

:func:`solve_time_dependent` is Algorithm 1. Before it starts, each time-dependent action gets
the interval of its global minimum and maximum durations (what the planner adds during search:
an admissible relaxation of the time dependency) and its start is confined to the function's
domain ``[breaks[0], latest_start]``. Then, repeatedly: solve the STN of the constraints plus
the cuts ``T_td`` for the earliest timestamps ``ts``; return None if it is inconsistent; replace
``T_td`` by, for every action ``(i, j, f)`` with ``dur = f.duration(ts[i])``, the end cut
``t_j >= ts[i] + dur`` and the duration cut ``min_dur <= t_j - t_i <= max_dur`` (bounds over
the starts at-or-after ``ts[i]``); stop when every action has ``ts[j] - ts[i] == dur``.
Monotonicity makes every cut hold in every schedule that gives each action its exact duration,
so ``ts`` never passes such a schedule; when the loop stops, ``ts`` is one, hence the
componentwise earliest.

Resolved here, where the paper leaves it open or is wrong:

- The paper's cuts can stall. When other constraints push an action's end *later* than
  ``end(ts[i])`` (say the end must be >= 11 and the end times are 10 for starts in [0, 4) and 12
  for [4, 8)), the only push on the start is ``t_i >= t_j - max_dur``, and ``max_dur`` is the
  largest duration of any later start (12 - 4 = 8 at start 4), so ``t_i`` creeps to 3, where
  ``ts`` satisfies every cut and stops changing while ``11 - 3 != dur(3) = 7``: Algorithm 1
  loops forever, although start 4, end 12 is a schedule (it stalls on instances without a
  schedule too). The default (``start_cuts=True``) adds a third cut, the *start cut*
  ``t_i >= min{s : end(s) >= ts[j]}`` (monotonicity: a start with an earlier end cannot reach
  ``ts[j]``, and ``ts[j]`` is a lower bound of ``t_j``); with no such ``s`` there is no schedule
  and the result is None. The start cut holds in every exact schedule, so the argument above is
  unchanged, and a non-converged iteration now always moves ``ts``. ``start_cuts=False`` is the
  paper's algorithm as written; a stall (``ts`` unchanged and not converged, so the next
  iteration would be identical) raises RuntimeError.
- Convergence is ``|ts[j] - ts[i] - dur| <= tolerance``; the start cut uses ``ts[j] -
  tolerance / 2``, so rounding noise cannot push a start past a break. Piecewise-constant end
  times converge in a few iterations. Sloped end times can approach the fixed point
  geometrically (each iteration halving the gap, say), hence ``max_iterations``
  (RuntimeError), and the answer is then exact up to the tolerance only: where the iterates
  creep up on a window's open right end at which the end time jumps up, that limit is returned
  although no exact schedule starts in the window. With end ``2s - 1`` for starts in [1, 2),
  ``2s + 1`` in [2, 3] and a duration of at least 1, the answer is start ``2 - 1e-9``, end
  ``3 - 1e-9`` (duration ``1 - 1e-9``), where the earliest exact schedule is start 2, end 5.
  Piecewise-constant end times cannot do this (the start cut jumps to the break).
- Durations are taken as given: nothing requires ``duration(s) >= 0`` (a window end time before
  the window's starts gives negative durations there). ``min_duration_from`` and
  ``max_duration_from`` are the infimum and supremum: a window's right end is open, so its limit
  value counts although no start attains it (the STN bounds are closed anyway).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Iterable, List, Optional, Sequence, Tuple

import numpy as np

from .stn import INF, STN, TOLERANCE

Constraint = Tuple[int, int, float, float]


@dataclass(frozen=True)
class TimeDependentDuration:
    """A piecewise-linear duration of the start time ``s``.

    Window ``k`` holds the starts ``[breaks[k], breaks[k+1])``, the last one ``[breaks[-1],
    latest_start]``; there ``duration(s) = durations[k] + slopes[k] * (s - breaks[k])``. Times
    are absolute, in the STN's frame (node 0 is time 0). ``breaks[0]`` is the earliest allowed
    start, ``latest_start`` the latest (``inf``: the last window is open-ended).

    Args:
        breaks: strictly increasing window start times.
        durations: the duration at each window's first start.
        slopes: the duration's slope in each window (``-1``: a constant end time).
        latest_start: the last allowed start, ``>= breaks[-1]``.
    """

    breaks: Tuple[float, ...]
    durations: Tuple[float, ...]
    slopes: Tuple[float, ...]
    latest_start: float = INF

    def __post_init__(self):
        breaks = tuple(float(b) for b in self.breaks)
        durations = tuple(float(a) for a in self.durations)
        slopes = tuple(float(b) for b in self.slopes)
        latest = float(self.latest_start)
        if not breaks:
            raise ValueError("a time-dependent duration needs at least one window")
        if not len(breaks) == len(durations) == len(slopes):
            raise ValueError(f"{len(breaks)} breaks, {len(durations)} durations and "
                             f"{len(slopes)} slopes: need one of each per window")
        if not all(math.isfinite(x) for x in breaks + durations + slopes):
            raise ValueError("breaks, durations and slopes must be finite")
        if any(b >= c for b, c in zip(breaks, breaks[1:])):
            raise ValueError(f"breaks must be strictly increasing: {breaks}")
        if math.isnan(latest) or latest < breaks[-1]:
            raise ValueError(f"latest_start {latest} is before the last window's start "
                             f"{breaks[-1]}")
        object.__setattr__(self, "breaks", breaks)
        object.__setattr__(self, "durations", durations)
        object.__setattr__(self, "slopes", slopes)
        object.__setattr__(self, "latest_start", latest)

    # -- construction ------------------------------------------------------------------------

    @classmethod
    def from_end_times(cls, breaks: Sequence[float], ends: Sequence[float],
                       latest_start: float = INF) -> "TimeDependentDuration":
        """Window ``k`` ends at the constant time ``ends[k]``: ``duration(s) = ends[k] - s``."""
        breaks = tuple(float(b) for b in breaks)
        if len(ends) != len(breaks):
            raise ValueError(f"{len(breaks)} breaks and {len(ends)} end times")
        return cls(breaks, tuple(float(e) - b for e, b in zip(ends, breaks)),
                   (-1.0,) * len(breaks), latest_start)

    @classmethod
    def monotone_envelope(cls, breaks: Sequence[float], ends: Sequence[float],
                          latest_start: float = INF) -> "TimeDependentDuration":
        """The paper's post-processing of constant window end times: window ``k`` ends at
        ``min(ends[k:])``, the earliest end of bailing out now or in any later window."""
        suffix_min: List[float] = []
        best = INF
        for e in reversed(ends):
            best = min(best, float(e))
            suffix_min.append(best)
        return cls.from_end_times(breaks, suffix_min[::-1], latest_start)

    def made_monotone(self) -> "TimeDependentDuration":
        """This duration with monotone end times (:meth:`monotone_envelope` of its window end
        times). A monotone function is returned as it is; a non-monotone one with sloped end
        times raises ValueError (only constant window end times are post-processed)."""
        if self.has_constant_end():
            return self.monotone_envelope(self.breaks, self.end_times(), self.latest_start)
        if self.is_monotone(tolerance=0.0):
            return self
        raise ValueError("made_monotone supports constant end times per window (slopes -1) "
                         "only; this function has sloped, non-monotone end times")

    # -- evaluation --------------------------------------------------------------------------

    @property
    def earliest_start(self) -> float:
        return self.breaks[0]

    def _window(self, s: float) -> int:
        return bisect.bisect_right(self.breaks, s) - 1

    def _upper(self, k: int) -> float:
        """Window ``k``'s right end (open, except the last window's ``latest_start``)."""
        return self.breaks[k + 1] if k + 1 < len(self.breaks) else self.latest_start

    def _check_domain(self, s: float) -> None:
        if not self.breaks[0] <= s <= self.latest_start:
            raise ValueError(f"start time {s} is outside the domain [{self.breaks[0]}, "
                             f"{self.latest_start}]")

    def duration(self, s: float) -> float:
        """The duration when started at ``s`` (ValueError outside the domain)."""
        self._check_domain(s)
        k = self._window(s)
        return self.durations[k] + self.slopes[k] * (s - self.breaks[k])

    def end(self, s: float) -> float:
        """The end time when started at ``s``."""
        return s + self.duration(s)

    def duration_bounds_from(self, s: float) -> Tuple[float, float]:
        """``(min_duration_from(s), max_duration_from(s))`` in one pass."""
        if s > self.latest_start:
            raise ValueError(f"start time {s} is after the latest start {self.latest_start}")
        s = max(s, self.breaks[0])
        lo, hi = INF, -INF
        for k in range(self._window(s), len(self.breaks)):
            a, b, left, right = self.durations[k], self.slopes[k], self.breaks[k], self._upper(k)
            first = max(left, s)
            values = [a + b * (first - left)]
            if math.isinf(right):
                if b > 0:
                    values.append(INF)
                elif b < 0:
                    values.append(-INF)
            else:
                values.append(a + b * (right - left))
            lo, hi = min(lo, *values), max(hi, *values)
        return lo, hi

    def min_duration_from(self, s: float) -> float:
        """The infimum of the duration over the starts at-or-after ``s`` (within the domain)."""
        return self.duration_bounds_from(s)[0]

    def max_duration_from(self, s: float) -> float:
        """The supremum of the duration over the starts at-or-after ``s`` (within the domain)."""
        return self.duration_bounds_from(s)[1]

    def global_bounds(self) -> Tuple[float, float]:
        """``(min, max)`` duration over the whole domain: the interval the planner gives the
        action during search."""
        return self.duration_bounds_from(self.breaks[0])

    def earliest_start_ending_at_or_after(self, t: float) -> Optional[float]:
        """``min{s : end(s) >= t}`` (None if no start ends that late). End times are
        right-continuous (windows are closed on the left), so the minimum exists."""
        for k in range(len(self.breaks)):
            left, right = self.breaks[k], self._upper(k)
            end_left = left + self.durations[k]
            if end_left >= t:
                return left
            rate = 1.0 + self.slopes[k]  # the end time's slope
            if rate > 0:
                s = left + (t - end_left) / rate
                if s < right or (k + 1 == len(self.breaks) and s <= right):
                    return s
        return None

    # -- properties --------------------------------------------------------------------------

    def has_constant_end(self) -> bool:
        """Whether every window has a constant end time (all slopes exactly ``-1``)."""
        return all(b == -1.0 for b in self.slopes)

    def end_times(self) -> Tuple[float, ...]:
        """The windows' constant end times (ValueError unless :meth:`has_constant_end`)."""
        if not self.has_constant_end():
            raise ValueError("the end time is not constant in every window")
        return tuple(b + a for b, a in zip(self.breaks, self.durations))

    def is_monotone(self, tolerance: float = TOLERANCE) -> bool:
        """Whether the end time is non-decreasing in the start time (up to ``tolerance``):
        within each window (end slope ``1 + slope >= 0``) and across each break (the left
        limit of the end time is not above the end time at the break)."""
        for k in range(len(self.breaks)):
            if 1.0 + self.slopes[k] < -tolerance:
                return False
            if k + 1 < len(self.breaks):
                width = self.breaks[k + 1] - self.breaks[k]
                if self.durations[k] + self.slopes[k] * width > self.durations[k + 1] + tolerance:
                    return False
        return True


@dataclass(frozen=True, eq=False)
class TimeDependentSolution:
    """Algorithm 1's answer: the earliest timestamps (``timestamps[k]`` for node ``k``,
    ``timestamps[0] == 0``) and the number of STN solves it took."""

    timestamps: np.ndarray
    iterations: int


def solve_time_dependent(n: int, constraints: Iterable[Constraint],
                         td_actions: Iterable[Tuple[int, int, TimeDependentDuration]],
                         tolerance: float = 1e-9, max_iterations: int = 1000,
                         start_cuts: bool = True) -> Optional[TimeDependentSolution]:
    """Algorithm 1: the earliest schedule in which every time-dependent action ``(i, j, f)``
    (start node ``i``, end node ``j``) has exactly the duration ``f.duration(t_i)``.

    Args:
        n: number of STN nodes (node 0 is the time reference).
        constraints: ``(u, v, lb, ub)``: ``lb <= t_v - t_u <= ub`` (the paper's ``T``).
        td_actions: ``(i, j, f)`` triples; every ``f`` must have monotone end times.
        tolerance: the convergence test ``|ts[j] - ts[i] - dur| <= tolerance`` (and the slack
            of start times just outside ``f``'s domain through rounding).
        max_iterations: the most STN solves before RuntimeError.
        start_cuts: add the start cut (module docstring); False is the paper as written,
            which can stall (RuntimeError).

    Returns:
        The :class:`TimeDependentSolution` (the componentwise earliest such schedule; for
        sloped end times, up to the tolerance, see the module docstring), or None if no such
        schedule exists.

    Raises:
        ValueError: a node index is out of range, an action's start is its end, or an action's
            end time is not monotone (use :meth:`TimeDependentDuration.made_monotone`).
        RuntimeError: no convergence within ``max_iterations`` solves, or (paper mode) a stall.
    """
    constraints = list(constraints)
    actions = list(td_actions)
    for i, j, f in actions:
        if not (0 <= i < n and 0 <= j < n) or i == j:
            raise ValueError(f"time-dependent action ({i}, {j}): needs two distinct nodes "
                             f"in 0..{n - 1}")
        if not f.is_monotone(tolerance):
            raise ValueError(f"time-dependent action ({i}, {j}): its end time is not "
                             "non-decreasing in its start time, which Algorithm 1 needs; "
                             "post-process it with made_monotone()")
    # The relaxation used during search: the start in the domain, the duration in the global
    # interval.
    base = STN(n, constraints + [(0, i, f.earliest_start, f.latest_start) for i, _, f in actions]
               + [(i, j, *f.global_bounds()) for i, j, f in actions])
    cuts: List[Constraint] = []
    previous = None
    for iteration in range(1, max_iterations + 1):
        stn = base.copy()
        for cut in cuts:
            if not stn.add_constraint(*cut):
                break
        if not stn.consistent:
            return None
        ts = 0.0 - stn.d[:, 0]  # earliest times (0.0 - : no -0.0 for node 0)
        converged = True
        cuts = []
        for i, j, f in actions:
            if ts[i] > f.latest_start + tolerance:
                return None
            s = min(max(float(ts[i]), f.earliest_start), f.latest_start)
            dur = f.duration(s)
            lo, hi = f.duration_bounds_from(s)  # min_dur, max_dur
            cuts.append((0, j, s + dur, INF))
            cuts.append((i, j, lo, hi))
            if start_cuts:
                # Half the tolerance: rounding noise on ts[j] must not push a start past a
                # break, and a sloped iteration that creeps up on its fixed point must end with
                # a gap below the tolerance (tolerance itself would be a fixed point exactly at
                # the convergence threshold).
                first = f.earliest_start_ending_at_or_after(float(ts[j]) - tolerance / 2)
                if first is None:
                    return None
                cuts.append((0, i, first, INF))
            if abs(ts[j] - ts[i] - dur) > tolerance:
                converged = False
        if converged:
            return TimeDependentSolution(ts.copy(), iteration)
        if previous is not None and np.array_equal(ts, previous):
            raise RuntimeError(f"Algorithm 1 stalled at iteration {iteration}: the timestamps "
                               "no longer change but some duration is not its time-dependent "
                               "value (start_cuts=True avoids this)")
        previous = ts.copy()
    raise RuntimeError(f"Algorithm 1 did not converge within {max_iterations} iterations")
