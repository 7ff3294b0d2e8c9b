"""Time-dependent durations (paper 001, Algorithm 1) against hand-worked schedules and a brute
force over integer start times."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planexec_env.plans.stn import INF, STN
from planexec_env.plans.td_stn import (TimeDependentDuration, TimeDependentSolution,
                                       solve_time_dependent)

# The brief's bail-out: starts in [0, 4) end at 10, in [4, 8) at 12, in [8, 20] at 15.
BAILOUT = TimeDependentDuration.from_end_times([0, 4, 8], [10, 12, 15], latest_start=20)


def times(result):
    assert isinstance(result, TimeDependentSolution)
    return [float(t) for t in result.timestamps]


# -- TimeDependentDuration -------------------------------------------------------------------

def test_bailout_function_by_hand():
    f = BAILOUT
    assert f.has_constant_end() and f.end_times() == (10, 12, 15)
    assert [f.duration(s) for s in (0, 2, 3.5, 4, 7, 8, 15, 20)] == [10, 8, 6.5, 8, 5, 7, 0, -5]
    assert [f.end(s) for s in (0, 3.99, 4, 8, 20)] == [10, 10, 12, 15, 15]
    # From 3: window [3, 4) gives (6, 7], [4, 8) gives (4, 8], [8, 20] gives [-5, 7].
    assert f.min_duration_from(3) == -5 and f.max_duration_from(3) == 8
    # From 9: only [9, 20]: durations 6 down to -5.
    assert (f.min_duration_from(9), f.max_duration_from(9)) == (-5, 6)
    assert f.global_bounds() == (-5, 10)
    assert f.is_monotone()
    with pytest.raises(ValueError, match="outside the domain"):
        f.duration(21)
    with pytest.raises(ValueError, match="after the latest start"):
        f.min_duration_from(20.5)


def test_piecewise_linear_bounds_by_hand():
    # [0, 2): 3 + s (end 3 + 2s); [2, 5): 1 (end s + 1, a drop at 2: 7 -> 3); [5, inf): 4 - 2s'.
    f = TimeDependentDuration([0, 2, 5], [3, 1, 4], [1, 0, -2])
    assert [f.duration(s) for s in (0, 1, 2, 4, 5, 6)] == [3, 4, 1, 1, 4, 2]
    assert f.global_bounds() == (-INF, 5)  # sup 5 is the open right end of [0, 2)
    assert (f.min_duration_from(2), f.max_duration_from(2)) == (-INF, 4)
    assert not f.is_monotone()  # end 3 + 2s -> 7 at s = 2-, but 3 at s = 2
    g = TimeDependentDuration([0, 2], [3, 5], [1, 0], latest_start=4)  # end 3+2s, then s+5
    assert g.is_monotone() and g.global_bounds() == (3, 5)
    with pytest.raises(ValueError, match="constant end"):
        f.made_monotone()
    assert g.made_monotone() is g


def test_earliest_start_ending_at_or_after_by_hand():
    f = BAILOUT
    assert [f.earliest_start_ending_at_or_after(t) for t in (-3, 10, 10.5, 12, 13, 15)] == \
        [0, 0, 4, 4, 8, 8]
    assert f.earliest_start_ending_at_or_after(15.5) is None
    sloped = TimeDependentDuration([0], [10], [-0.5], latest_start=10)  # end 10 + s/2
    assert sloped.earliest_start_ending_at_or_after(11) == 2
    assert sloped.earliest_start_ending_at_or_after(15) == 10
    assert sloped.earliest_start_ending_at_or_after(15.1) is None


def test_made_monotone_is_the_suffix_minimum_by_hand():
    # End times 14, 9, 13, 11, 16 (an RRT-like generator); the earliest end of bailing out at
    # or after each window: min(14, 9, 13, 11, 16) = 9, 9, min(13, 11, 16) = 11, 11, 16.
    raw = TimeDependentDuration.from_end_times([0, 2, 4, 6, 8], [14, 9, 13, 11, 16], 10)
    assert not raw.is_monotone()
    fixed = raw.made_monotone()
    assert fixed.end_times() == (9, 9, 11, 11, 16)
    assert fixed.breaks == raw.breaks and fixed.latest_start == 10 and fixed.is_monotone()
    assert fixed == TimeDependentDuration.monotone_envelope([0, 2, 4, 6, 8], [14, 9, 13, 11, 16],
                                                            10)
    assert fixed.duration(1) == 8  # start at 1, keep going, bail out in [2, 4): done at 9
    with pytest.raises(ValueError, match=r"action \(1, 2\).*made_monotone"):
        solve_time_dependent(3, [], [(1, 2, raw)])
    assert times(solve_time_dependent(3, [], [(1, 2, fixed)])) == [0, 0, 9]


def test_invalid_functions():
    with pytest.raises(ValueError, match="strictly increasing"):
        TimeDependentDuration.from_end_times([0, 4, 4], [1, 2, 3])
    with pytest.raises(ValueError, match="latest_start"):
        TimeDependentDuration.from_end_times([0, 4], [1, 2], latest_start=3)
    with pytest.raises(ValueError, match="one of each"):
        TimeDependentDuration([0, 1], [1, 2], [0])
    with pytest.raises(ValueError, match="distinct nodes"):
        solve_time_dependent(3, [], [(1, 3, BAILOUT)])


# -- Algorithm 1, by hand ----------------------------------------------------------------------

def test_a_start_at_two_ends_at_ten():
    result = solve_time_dependent(3, [(0, 1, 2, INF)], [(1, 2, BAILOUT)])
    assert times(result) == [0, 2, 10]  # duration 10 - 2 = 8
    # Iteration 1: the global interval [-5, 10] lets the end be at -3; the end cut 2 + 8 moves
    # it to 10 and iteration 2 converges.
    assert result.iterations == 2


def test_b_start_pushed_to_five_by_a_predecessor():
    # Node 3 (a predecessor) is released at 5 and the bail-out starts after it.
    result = solve_time_dependent(4, [(0, 3, 5, INF), (3, 1, 0, INF)], [(1, 2, BAILOUT)])
    assert times(result) == [0, 5, 12, 5]


def chain(deadline):
    """Bail-out 1 -> 2; the next action 3 -> 4 (duration 3) starts after the bail-out ends and
    ends by ``deadline``; an observation at node 5, at 7 or later, must come at most 2 after the
    bail-out starts (so the bail-out starts at 5 or later)."""
    constraints = [(2, 3, 0, INF), (3, 4, 3, 3), (0, 4, -INF, deadline), (0, 5, 7, INF),
                   (1, 5, -INF, 2)]
    return solve_time_dependent(6, constraints, [(1, 2, BAILOUT)])


def test_c_chain_start_pushed_by_a_relative_deadline():
    # Start 5 (window [4, 8): end 12), the next action 12..15, the observation at 7.
    assert times(chain(16)) == [0, 5, 12, 12, 15, 7]
    assert times(chain(15)) == [0, 5, 12, 12, 15, 7]


def test_d_deadline_before_the_earliest_end_is_inconsistent():
    assert chain(14) is None  # the next action cannot end before 12 + 3
    # The bail-out cannot end before 10 (start 2), so a deadline of 9 on its end is infeasible.
    assert solve_time_dependent(3, [(0, 1, 2, INF), (0, 2, -INF, 9)], [(1, 2, BAILOUT)]) is None
    # A start forced after the latest start 20.
    assert solve_time_dependent(3, [(0, 1, 21, INF)], [(1, 2, BAILOUT)]) is None
    # An end forced after the last end time 15.
    assert solve_time_dependent(3, [(0, 2, 16, INF)], [(1, 2, BAILOUT)]) is None
    # The base STN itself.
    assert solve_time_dependent(3, [(0, 1, 3, 2)], [(1, 2, BAILOUT)]) is None


def test_end_pushed_later_needs_the_start_cut():
    # The next action (node 3) is released at 12 and starts at most 1 after the bail-out ends,
    # so the end is >= 11: no start ends at 11 (ends 10, 12, 15), the earliest is start 4,
    # end 12. The paper's cuts alone creep the start to 3 (11 - max duration 8 from 3) and
    # stall there.
    constraints = [(0, 1, 2, INF), (0, 3, 12, INF), (2, 3, 0, 1)]
    assert times(solve_time_dependent(4, constraints, [(1, 2, BAILOUT)])) == [0, 4, 12, 12]
    with pytest.raises(RuntimeError, match="stalled at iteration 3"):
        solve_time_dependent(4, constraints, [(1, 2, BAILOUT)], start_cuts=False)


def test_sloped_end_converges_geometrically():
    # End 10 + s/2 (duration 10 - s/2) and a duration of at most 9: the earliest start is 2,
    # end 11. The iterates approach it by halving the gap: (1, 10), (1.5, 10.5), ...
    f = TimeDependentDuration([0], [10], [-0.5], latest_start=10)
    result = solve_time_dependent(3, [(1, 2, -INF, 9)], [(1, 2, f)])
    assert times(result) == pytest.approx([0, 2, 11], abs=1e-8)
    assert 20 < result.iterations < 100
    with pytest.raises(RuntimeError, match="within 5 iterations"):
        solve_time_dependent(3, [(1, 2, -INF, 9)], [(1, 2, f)], max_iterations=5)


def test_sloped_limit_at_an_open_window_end_is_exact_up_to_the_tolerance():
    # The documented limitation: end 2s - 1 on [1, 2), 2s + 1 on [2, 3], duration >= 1. No start
    # in [1, 2) has duration s - 1 >= 1, so the earliest exact schedule is start 2, end 5; the
    # iterates (1, 2), (1.5, 2.5), ... creep up on start 2 from below and stop within the
    # tolerance of duration 1, at end 3.
    f = TimeDependentDuration([1, 2], [0, 3], [1, 1], latest_start=3)
    result = solve_time_dependent(3, [(1, 2, 1, INF)], [(1, 2, f)])
    start, end = result.timestamps[1:]
    assert 2 - 1e-8 < start < 2 and end == pytest.approx(3, abs=1e-8)
    assert abs(end - start - f.duration(start)) <= 1e-9


def test_two_bailouts_one_after_the_other():
    # Bail-out A 1 -> 2 (BAILOUT), bail-out B 3 -> 4 starts after A ends: B's windows
    # [0, 11): end 20, [11, 13): end 14, [13, 30]: end 25. A ends at 10 (start 0), B starts
    # at 10 and ends at 20; released at 11, B ends at 14.
    b = TimeDependentDuration.from_end_times([0, 11, 13], [20, 14, 25], 30).made_monotone()
    assert b.end_times() == (14, 14, 25)  # bailing out at 11 beats bailing out before
    assert times(solve_time_dependent(5, [(2, 3, 0, INF)], [(1, 2, BAILOUT), (3, 4, b)])) == \
        [0, 0, 10, 10, 14]


# -- Algorithm 1 against a brute force ---------------------------------------------------------
#
# Why the integer grid contains the optimum: every input number is an integer (constraint
# bounds, breaks, latest starts, window end times). Take any schedule sigma in which each
# action starts in its window k (breaks[k] <= sigma_i < next break, or <= latest start in the
# last window) and ends at e_k. The plain STN "input constraints + breaks[k] <= t_i <= next
# break + t_j = e_k" has integer bounds, so its earliest solution epsilon is integer, and
# epsilon <= sigma. So epsilon_i lies in [breaks[k], sigma_i], still in window k, epsilon_j =
# e_k = end(epsilon_i): epsilon is a schedule with integer starts, no later than sigma. Hence
# (1) a schedule exists iff one with integer starts does, and (2) the componentwise minimum of
# the earliest solutions over integer start combinations is the componentwise earliest over
# all schedules, which is what Algorithm 1 returns.


def make_instance(randint):
    """A random instance from ``randint(lo, hi)`` (inclusive integers): ``(n, constraints,
    specs)``, ``specs`` the actions ``(i, j, (breaks, ends, latest))`` with integer windows and
    non-decreasing integer end times, none before its window's last start."""
    n = randint(3, 6)
    nodes = list(range(1, n))
    for a in range(len(nodes) - 1, 0, -1):  # Fisher-Yates
        b = randint(0, a)
        nodes[a], nodes[b] = nodes[b], nodes[a]
    specs = []
    for a in range(randint(1, 2) if n >= 5 else 1):
        k = randint(1, 4)
        breaks = [randint(0, 3)]
        for _ in range(k - 1):
            breaks.append(breaks[-1] + randint(1, 3))
        latest = breaks[-1] + randint(0, 3)
        ends = []
        for w in range(k):
            upper = breaks[w + 1] if w + 1 < k else latest
            ends.append(max(ends[-1] if ends else 0, upper) + randint(0, 4))
        specs.append((nodes[2 * a], nodes[2 * a + 1], (breaks, ends, latest)))
    constraints = [(0, v, 0, INF) for v in range(1, n)]  # no step before the plan start
    if len(specs) == 2 and randint(0, 1):  # the second bail-out after the first
        constraints.append((specs[0][1], specs[1][0], randint(0, 2), INF))
    for _ in range(randint(0, 5)):
        u, v = randint(1, n - 1), randint(1, n - 1)
        kind = randint(0, 4)
        if kind == 0:  # a release
            constraints.append((0, v, randint(1, 15), INF))
        elif kind == 1:  # a deadline
            constraints.append((0, v, -INF, randint(3, 25)))
        elif u == v:
            continue
        elif kind == 2:  # v at most so long after u (pushes u later when v is late)
            constraints.append((u, v, -INF, randint(0, 6)))
        else:  # a precedence, maybe bounded
            lb = randint(0, 3)
            constraints.append((u, v, lb, INF if randint(0, 1) else lb + randint(0, 8)))
    return n, constraints, specs


@st.composite
def instances(draw):
    return make_instance(lambda lo, hi: draw(st.integers(lo, hi)))


def end_by_hand(breaks, ends, s):
    """The end time of starting at integer ``s`` (written from the window definition)."""
    return ends[max(k for k, b in enumerate(breaks) if b <= s)]


def brute_force(n, constraints, specs):
    """The componentwise minimum of the earliest times over every integer start combination
    with exact durations; None if no combination is consistent."""
    best = None
    grids = [range(breaks[0], latest + 1) for _, _, (breaks, _, latest) in specs]
    for starts in itertools.product(*grids):
        fixed = list(constraints)
        for (i, j, (breaks, ends, _)), s in zip(specs, starts):
            d = end_by_hand(breaks, ends, s) - s
            fixed += [(0, i, s, s), (i, j, d, d)]
        stn = STN(n, fixed)
        if stn.consistent:
            earliest = -stn.d[:, 0]
            best = earliest if best is None else np.minimum(best, earliest)
    return best


def is_schedule(ts, constraints, specs):
    ok = all(lb - 1e-9 <= ts[v] - ts[u] <= ub + 1e-9 for u, v, lb, ub in constraints)
    for i, j, (breaks, ends, latest) in specs:
        s = round(ts[i])
        ok &= abs(ts[i] - s) < 1e-9 and breaks[0] <= s <= latest and \
            abs(ts[j] - end_by_hand(breaks, ends, s)) < 1e-9
    return ok


def check_against_brute_force(n, constraints, specs):
    """Asserts Algorithm 1 agrees with :func:`brute_force`; returns what happened: "none",
    "solved", "paper stalls" (the paper's cuts alone raise) or "solved, iterated"."""
    actions = [(i, j, TimeDependentDuration.from_end_times(breaks, ends, latest))
               for i, j, (breaks, ends, latest) in specs]
    expected = brute_force(n, constraints, specs)
    result = solve_time_dependent(n, constraints, actions)
    if expected is None:
        assert result is None
    else:
        assert result is not None
        assert is_schedule(result.timestamps, constraints, specs)
        ends = [j for _, j, _ in specs]
        assert result.timestamps[ends] == pytest.approx(expected[ends], abs=1e-9)
        assert result.timestamps == pytest.approx(expected, abs=1e-9)
    # The paper's cuts alone are sound: when they converge, the same answer.
    try:
        paper = solve_time_dependent(n, constraints, actions, start_cuts=False)
    except RuntimeError:  # a stall, with or without a schedule
        return "paper stalls"
    assert (paper is None) == (result is None)
    if paper is None:
        return "none"
    assert paper.timestamps == pytest.approx(result.timestamps, abs=1e-9)
    return "solved, iterated" if result.iterations > 2 else "solved"


@settings(max_examples=300, deadline=None)
@given(instances())
def test_algorithm_1_matches_brute_force(instance):
    check_against_brute_force(*instance)


def test_algorithm_1_matches_brute_force_seeded():
    """The same on a fixed seeded sample, which also shows the comparison is not vacuous:
    infeasible instances, instances where the paper's cuts alone stall, and several rounds."""
    rng = np.random.default_rng(20240601)
    outcomes = [check_against_brute_force(*make_instance(
        lambda lo, hi: int(rng.integers(lo, hi + 1)))) for _ in range(400)]
    counts = {outcome: outcomes.count(outcome) for outcome in set(outcomes)}
    assert all(counts.get(outcome, 0) >= 5 for outcome in
               ("none", "solved", "paper stalls", "solved, iterated")), counts


@st.composite
def linear_functions(draw):
    k = draw(st.integers(1, 4))
    breaks = [draw(st.integers(0, 3))]
    for _ in range(k - 1):
        breaks.append(breaks[-1] + draw(st.integers(1, 3)))
    latest = breaks[-1] + draw(st.integers(1, 3))
    return TimeDependentDuration(breaks, [draw(st.integers(-3, 8)) for _ in range(k)],
                                 [draw(st.integers(-3, 2)) for _ in range(k)], latest)


def samples(f, s):
    """Starts >= s: s, every break, every point 1e-7 before a window's right end, a grid."""
    points = [s, *f.breaks, *(b - 1e-7 for b in f.breaks[1:]), f.latest_start,
              *np.linspace(f.breaks[0], f.latest_start, 50)]
    return sorted(p for p in points if s <= p <= f.latest_start)


@settings(max_examples=300, deadline=None)
@given(linear_functions(), st.floats(0, 1))
def test_bounds_and_monotonicity_match_sampling(f, where):
    s = f.breaks[0] + where * (f.latest_start - f.breaks[0])
    values = [f.duration(p) for p in samples(f, s)]
    # Integer slopes up to 3: the 1e-7 gap to an open window end costs at most 3e-7.
    assert min(values) - 1e-6 <= f.min_duration_from(s) <= min(values) + 1e-9
    assert max(values) - 1e-9 <= f.max_duration_from(s) <= max(values) + 1e-6
    ends = [f.end(p) for p in samples(f, f.breaks[0])]
    # Integer data: a violation is a drop of about 1 or more, well above the sampling error.
    assert f.is_monotone() == all(a <= b + 1e-6 for a, b in zip(ends, ends[1:]))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(0, 20), min_size=1, max_size=5), st.integers(0, 3))
def test_made_monotone_matches_sampled_suffix_minimum(raw_ends, extra):
    breaks = [2 * k for k in range(len(raw_ends))]
    f = TimeDependentDuration.from_end_times(breaks, raw_ends, breaks[-1] + extra)
    g = f.made_monotone()
    assert g.is_monotone()
    points = samples(f, 0)
    for a, p in enumerate(points):
        assert g.end(p) == min(f.end(q) for q in points[a:])
    if f.is_monotone():
        assert g == f


def window_brute_force(n, constraints, specs):
    """Exact for real numbers: for every choice of one window per action, the STN "constraints
    + breaks[k] <= t_i <= next break + t_j = e_k"; its earliest solution is a schedule unless
    some t_i sits on its window's (open) right end, and it is no later than every schedule
    starting in those windows. The componentwise minimum over the choices, or None."""
    best = None
    for windows in itertools.product(*[range(len(breaks)) for _, _, (breaks, _, _) in specs]):
        fixed = list(constraints)
        for (i, j, (breaks, ends, latest)), k in zip(specs, windows):
            upper = breaks[k + 1] if k + 1 < len(breaks) else latest
            fixed += [(0, i, breaks[k], upper), (0, j, ends[k], ends[k])]
        stn = STN(n, fixed)
        if not stn.consistent:
            continue
        earliest = -stn.d[:, 0]
        if any(k + 1 < len(breaks) and earliest[i] >= breaks[k + 1]
               for (i, _, (breaks, _, _)), k in zip(specs, windows)):
            continue
        best = earliest if best is None else np.minimum(best, earliest)
    return best


def test_real_valued_instances_match_the_window_brute_force():
    """Non-integer breaks, end times and bounds (the integer grid does not apply)."""
    rng = np.random.default_rng(7)
    feasible = 0
    for _ in range(300):
        n, constraints, specs = make_instance(lambda lo, hi: int(rng.integers(lo, hi + 1)))
        constraints = [(u, v, lb if lb == -INF else lb + 0.37 * rng.random(),
                        ub if ub == INF else ub + 0.37 + 0.5 * rng.random())
                       for u, v, lb, ub in constraints]
        jittered = []
        for i, j, (breaks, ends, latest) in specs:
            breaks = [b + 0.3 * rng.random() for b in breaks]
            ends = list(np.maximum.accumulate([e + 0.5 * rng.random() for e in ends]))
            jittered.append((i, j, (breaks, ends, max(latest + 0.3 * rng.random(), breaks[-1]))))
        expected = window_brute_force(n, constraints, jittered)
        result = solve_time_dependent(n, constraints, [
            (i, j, TimeDependentDuration.from_end_times(*spec)) for i, j, spec in jittered])
        assert (result is None) == (expected is None)
        if expected is not None:
            feasible += 1
            assert result.timestamps == pytest.approx(expected, abs=1e-7)
    assert feasible >= 50
