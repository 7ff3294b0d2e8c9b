"""Situated replanning (paper 001): the replanning task of Figure 1, baseline B, and the
executor starting a new plan while the old plan's actions still run."""

import numpy as np
import pytest

from baselines import PlanOrderPolicy
from baselines.replanner import SituatedReplanRepairer, executing_actions
from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.envs.dispatch import DispatchEnv
from planexec_env.planning import TimeTriggeredPlan, make_planner
from planexec_env.planning.situated import ExecutingAction, situated_problem
from planexec_env.plans import PlanContext, build_plan_graph
from planexec_env.task import load_task
from planexec_env.task import sexpr


def _compile(tmp_path, problem, tag="pi"):
    """Pi' compiled by unified-planning's grounder: an implementation independent of ours."""
    d, p = tmp_path / f"{tag}_domain.pddl", tmp_path / f"{tag}_problem.pddl"
    d.write_text(problem.domain)
    p.write_text(problem.problem)
    return load_task(d, p)


def _start_state(task, *names):
    props, values = task.init_bits(), task.init_values.copy()
    for name in names:
        a = task.action(*name)
        props, values = a.start.apply_props(props), a.start.apply_values(values)
    return props, values


def test_sexpr_round_trip_and_errors():
    text = DOMAIN_FILE.read_text()
    expr = sexpr.parse(text)
    assert sexpr.parse(sexpr.to_text(expr)) == expr
    with pytest.raises(sexpr.PddlSyntaxError, match=r"line 1: '\(' is never closed"):
        sexpr.parse("(define\n (domain x)")
    with pytest.raises(sexpr.PddlSyntaxError, match="line 1: unexpected"):
        sexpr.parse("(a))")


def test_locks_guard_exactly_the_actions_that_break_an_executing_invariant(tmp_path,
                                                                           example_task):
    """Figure 1: cond(a') = cond(a) + {e_b | del(a) & inv(b) != 0}. r0 is localising at wp1
    (over all: robot_at r0 wp1): every ground action deleting that fact needs the lock gone;
    no other action does. The oracle is the original task's own ground actions."""
    task = example_task
    b = task.action("localise", ["r0", "wp1"])
    props, values = _start_state(task, ("localise", ["r0", "wp1"]))
    pi = situated_problem(task, props, values, [ExecutingAction(b.index, 0.0, 5.0)], now=2.0)
    compiled = _compile(tmp_path, pi)
    lock = compiled.prop_index["(planexec_lock_robot_at r0 wp1)"]
    protected = {int(p) for p in b.inv_pos}
    for a in task.actions:
        a2 = compiled.action(a.schema, a.args)
        for snap, snap2 in zip(a.snaps, a2.snaps):
            breaks = bool(protected & {task.prop_index[compiled.propositions[q]]
                                       for q in snap2.delete if compiled.propositions[q]
                                       in task.prop_index})
            assert (lock in set(snap2.pre_neg.tolist())) == breaks, a.name
            assert set(snap.delete.tolist()) & protected == (
                protected if breaks else set()), a.name
    # the lock is released by a TIL at the executing action's end, relative to now
    assert [(t.time, compiled.propositions[t.prop], t.value) for t in compiled.tils] == [
        (3.0, "(localised r0)", True), (3.0, "(planexec_lock_robot_at r0 wp1)", False)]


def test_end_effects_become_tils_and_tils_shift(tmp_path, deadline_example):
    """A goto (r0 wp1 -> wp0, 0..10) executing at t = 4 with a deadline TIL at 60: robot_at
    r0 wp0 arrives at 6 and the deadline is at 56; with 8 time units allowed for planning the
    origin is 12, the goto has ended by then (in the initial state) and the deadline is at
    48."""
    task = load_task(DOMAIN_FILE, deadline_example(60))
    goto = task.action("goto_waypoint", ["r0", "wp1", "wp0"])
    props, values = _start_state(task, ("goto_waypoint", ["r0", "wp1", "wp0"]))
    tils = [(t.time, t.prop, t.value) for t in task.tils]
    at_wp0 = "(robot_at r0 wp0)"
    pi = situated_problem(task, props, values, [ExecutingAction(goto.index, 0.0, 10.0)],
                          now=4.0, tils=tils)
    c = _compile(tmp_path, pi, "now")
    assert not c.init_props[c.prop_index[at_wp0]]
    assert (6.0, at_wp0, True) in [(t.time, c.propositions[t.prop], t.value) for t in c.tils]
    assert (56.0, "(delivery_destination wp1)", False) in [
        (t.time, c.propositions[t.prop], t.value) for t in c.tils]
    assert c.action("goto_waypoint", ["r0", "wp1", "wp0"]).start.num_pre  # battery kept
    assert values[task.fluent_index["(battery r0)"]] == pytest.approx(990.0)

    later = situated_problem(task, props, values, [ExecutingAction(goto.index, 0.0, 10.0)],
                             now=4.0, tils=tils, delay=8.0)
    c = _compile(tmp_path, later, "later")
    assert later.origin == 12.0
    assert c.init_props[c.prop_index[at_wp0]]
    assert [(t.time, c.propositions[t.prop], t.value) for t in c.tils] == [
        (48.0, "(delivery_destination wp1)", False)]
    assert later.context.tils == ((48.0, task.prop_index["(delivery_destination wp1)"],
                                   False),)


def test_plan_context_moves_til_edges():
    """A plan graph built from a context takes its TIL times, not the task's."""
    task = load_task(DOMAIN_FILE, RUNNING_EXAMPLE)
    plan = TimeTriggeredPlan.from_text("6.001: (goto_waypoint r0 wp0 m0) [9.000]")
    at = task.prop_index["(robot_at r0 wp0)"]
    graph = build_plan_graph(task, plan, 0.001, PlanContext(0, ((6.0, at, True),)))
    edge = next(e for e in graph.edges if e.source == 0 and e.target == 1 and
                e.label == "causal")
    assert edge.lb == pytest.approx(6.001)
    locked = build_plan_graph(task, plan, 0.001, PlanContext(
        0, ((6.0, at, True),), ((1 << at, 0, 7.5),)))
    assert max(e.lb for e in locked.edges if e.source == 0 and e.target == 1) == \
        pytest.approx(7.501)


@pytest.fixture(scope="module")
def kairos():
    return make_planner("kairos")


def test_waiting_baseline_starts_nothing_before_the_executing_actions_end(example_task,
                                                                         kairos):
    task = example_task
    goto = task.action("goto_waypoint", ["r0", "wp1", "wp0"])
    props, values = _start_state(task, ("goto_waypoint", ["r0", "wp1", "wp0"]))
    running = [ExecutingAction(goto.index, 0.0, 10.0)]
    plans = {}
    for wait in (False, True):
        pi = situated_problem(task, props, values, running, now=2.0, wait_for_executing=wait)
        result = kairos.solve_pddl(pi.domain, pi.problem, 30, 0.001)
        assert result.solved, result.reason
        plans[wait] = result.plan
    assert min(s.start for s in plans[True].steps) >= 8.0   # the goto ends 8 after now
    # R: r1 is idle at wp0 and heads for the machine at once
    assert min(s.start for s in plans[False].steps) < 8.0
    assert plans[False].makespan <= plans[True].makespan + 1e-6


def test_executing_actions_expected_ends(example_task):
    goto = example_task.action("goto_waypoint", ["r0", "wp1", "wp0"])
    [ex] = executing_actions(example_task, [(goto.index, 3.0)], 5.0, example_task.init_values)
    assert ex.expected_end == 13.0
    [late] = executing_actions(example_task, [(goto.index, 3.0)], 20.0,
                               example_task.init_values)
    assert late.expected_end == 20.0


def _replan_midway(wait: bool, at: float = 4.0):
    """The running example in a deterministic world: follow the plan, replan at ``at`` (both
    first gotos are executing), then follow the new plan to the goal."""
    env = DispatchEnv([("running_example", str(DOMAIN_FILE), str(RUNNING_EXAMPLE))],
                      stochastic=None, plan_time_limit=60,
                      repairer=SituatedReplanRepairer(time_limit=60, wait_for_executing=wait),
                      max_nodes=64)
    policy = PlanOrderPolicy(env)
    obs, info = env.reset(seed=0)
    ex = env.executor
    replanned = None
    while True:
        action = policy.act(obs, info)
        if replanned is None and action == env.WAIT and ex.next_decision_time() > at:
            ex.advance_to(at)
            running = {a: r.end_time for a, r in ex.world.running.items()}
            action, replanned = env.REPAIR, (ex.now, running)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info, ex, replanned


@pytest.mark.parametrize("wait", [False, True])
def test_executor_starts_the_new_plan_while_old_actions_run(wait):
    info, ex, (t, running) = _replan_midway(wait)
    assert info["success"], ex.metrics.failure_reason
    assert info["failures"] == 0 and info["replans"] == 1
    assert running, "the first gotos should still be executing at the replan"
    ends = {e.action: e.time for e in ex.events if e.kind == "end"}
    for a, end in running.items():
        assert ends[a] == pytest.approx(end)   # the old actions finished as they were
    starts = [e for e in ex.events if e.kind == "start" and e.time > t]
    assert starts
    if wait:
        assert min(e.time for e in starts) >= max(running.values())
    # nothing the new plan started broke an old action's over-all condition
    assert not [e for e in ex.events if e.kind == "failure"]


def test_situated_replanning_is_not_slower_here():
    r, _, _ = _replan_midway(False)
    b, _, _ = _replan_midway(True)
    assert r["gat"] <= b["gat"] + 1e-6


def test_world_schedules_known_future_facts(example_task):
    from planexec_env.sim import GroundModel, StochasticModel
    from planexec_env.sim.world import World

    world = World(example_task, GroundModel(example_task, StochasticModel.deterministic()),
                  np.random.default_rng(0))
    p = example_task.prop_index["(machine_on m0)"]
    world.schedule_til(7.0, p, True)
    assert world.future_tils() == [(7.0, p, True)]
    events = world.advance_to(10.0)
    assert [(e.kind, e.time) for e in events] == [("til", 7.0)]
    assert world.props >> p & 1
    with pytest.raises(ValueError, match="before now"):
        world.schedule_til(3.0, p, False)


# --- bail-outs (paper 001, "Replanning with Interruptible Actions") ---------------------------

# positions that give the running example's distances (wp0-wp1 10, wp0-m0 9, wp1-m0 14)
POSITIONS = {"wp0": (0.0, 0.0), "wp1": (10.0, 0.0), "m0": (-0.75, (81 - 0.5625) ** 0.5)}
FIRST_PLAN = """0.000: (goto_waypoint r0 wp1 wp0) [10.000]
0.000: (goto_waypoint r1 wp0 m0) [9.000]
9.001: (switch_machine_on r1 m0) [5.000]
10.001: (goto_waypoint r0 wp0 m0) [9.000]
19.002: (wait_load_at_machine r0 r1 m0) [15.000]
34.003: (goto_waypoint r0 m0 wp1) [14.000]
48.004: (ask_unload r0 wp1) [5.000]
53.005: (wait_unload r0 wp1) [15.000]"""


def test_goto_bailout_end_times_are_hand_worked_and_monotone(example_task):
    from baselines.bailout import GotoBailouts

    goto = example_task.action("goto_waypoint", ["r0", "wp1", "wp0"])
    ex = ExecutingAction(goto.index, 0.0, 10.0)
    options = {o.target: o for o in GotoBailouts(POSITIONS).options(example_task, ex, 1.0)}
    assert set(options) == {"wp0", "wp1", "m0"}
    # samples at 0, 4, 8, 10 along wp1 -> wp0 (x = 10 - t); from 1 the windows are
    # [1, 4), [4, 8), [8, 10]
    cont = options["wp0"].end
    assert cont.breaks == (1.0, 4.0, 8.0) and cont.end_times() == (10.0, 10.0, 10.0)
    back = options["wp1"].end        # drive on to x_i, then back: t_i + (10 - x_i)
    assert back.end_times() == pytest.approx((8.0, 16.0, 20.0))
    m0 = options["m0"].end           # t_i + |x_i m0|
    mx, my = POSITIONS["m0"]
    expected = [t + ((10 - t - mx) ** 2 + my ** 2) ** 0.5 for t in (4.0, 8.0, 10.0)]
    assert m0.end_times() == pytest.approx(expected)
    for option in options.values():
        assert option.end.is_monotone()
        assert option.add == (f"(robot_at r0 {option.target})",)


def test_bailout_makes_a_deadline_reachable(deadline_example):
    """r0 is driving wp1 -> wp0 when replanning starts at t = 1; the delivery is due at 66.
    Finishing the drive, the best plan ends at 68.006 (r0 reaches m0 at 19, loads until 34,
    delivers at wp1 by 68): no plan. Bailing out to m0 (drive on to the sample at t = 4, then
    straight to m0: there at 15.22) makes it: the episode reaches the goal before 66."""
    from baselines.bailout import BailoutReplanRepairer, GotoBailouts
    from planexec_env.sim import GroundModel, StochasticModel
    from planexec_env.sim.executor import Executor

    task = load_task(DOMAIN_FILE, deadline_example(66))

    def start(repairer):
        ex = Executor(task, GroundModel(task, StochasticModel.deterministic()),
                      np.random.default_rng(0), repairer)
        ex.reset(TimeTriggeredPlan.from_text(FIRST_PLAN))
        for node in np.flatnonzero(ex.mask()):
            ex.dispatch(int(node))   # both first gotos
        ex.advance_to(1.0)
        return ex, ex.repair()

    _, plain = start(SituatedReplanRepairer("kairos", time_limit=5))
    assert not plain.ok
    ex, result = start(BailoutReplanRepairer(GotoBailouts(POSITIONS), "lpg", time_limit=30))
    assert result.ok, result.reason
    assert any(b.action == task.action("goto_waypoint", ["r0", "wp1", "wp0"]).index
               and b.name.endswith("-> m0") for b in result.interrupts)
    for _ in range(500):
        if ex.done:
            break
        nodes = np.flatnonzero(ex.mask())
        if len(nodes):
            ex.dispatch(int(nodes[0]))
        else:
            ex.wait()
    assert ex.done and ex.metrics.goal_time < 66
    assert not [e for e in ex.events if e.kind == "failure"]
    bailed = [e for e in ex.events if e.kind == "end" and e.reason == "bail-out"]
    assert bailed and min(e.time for e in bailed) < 10.0   # earlier than the drive's end
    assert ex.world.props >> task.prop_index["(order_delivered wp1)"] & 1


def test_algorithm1_schedules_and_checks_a_plan_with_a_bailout(deadline_example):
    """The planner saw the bail-out's worst duration in its window (14.225 from t = 1);
    Algorithm 1 gives the real end (4 + |x(4) m0| = 15.225 absolute, 14.225 in the plan's
    frame) and moves the load to just after it. A deadline the plan cannot meet with the
    real durations makes it fail the check."""
    from baselines.bailout import GotoBailouts, retime_with_bailouts

    task = load_task(DOMAIN_FILE, deadline_example(500))  # (delivery_destination wp1) dynamic
    goto = task.action("goto_waypoint", ["r0", "wp1", "wp0"])
    [m0] = [o for o in GotoBailouts(POSITIONS).options(
        task, ExecutingAction(goto.index, 0.0, 10.0), 1.0) if o.target == "m0"]
    plan = TimeTriggeredPlan.from_text("""0.000: (planexec_bailout_0_0_0) [14.300]
0.000: (goto_waypoint r1 wp0 m0) [9.000]
9.001: (switch_machine_on r1 m0) [5.000]
14.301: (wait_load_at_machine r1 r0 m0) [15.000]
29.302: (goto_waypoint r1 m0 wp1) [14.000]
43.303: (ask_unload r1 wp1) [5.000]
48.304: (wait_unload r1 wp1) [15.000]""")
    props, _ = _start_state(task, ("goto_waypoint", ["r0", "wp1", "wp0"]))
    dest = task.prop_index["(delivery_destination wp1)"]
    mx, my = POSITIONS["m0"]
    real_end = 4.0 + ((6.0 - mx) ** 2 + my ** 2) ** 0.5 - 1.0
    chosen = {"planexec_bailout_0_0_0": m0}
    times, _ = retime_with_bailouts(task, plan, chosen, 1.0,
                                    PlanContext(props, ((65.0, dest, False),)))
    k = {s.action: i for i, s in enumerate(plan.steps)}   # steps come sorted by time
    assert times[k["planexec_bailout_0_0_0"]] == pytest.approx((0.0, real_end))
    assert times[k["wait_load_at_machine"]][0] == pytest.approx(real_end + 0.001)
    assert times[k["wait_unload"]][1] == pytest.approx(real_end + 0.001 + 49.003)  # < 65
    assert retime_with_bailouts(task, plan, chosen, 1.0,
                                PlanContext(props, ((60.0, dest, False),))) is None


def test_registry_has_the_situated_baselines():
    import baselines

    for name, waits in (("rp_situated", False), ("rp_wait", True)):
        spec = baselines.spec(name)
        repairer = spec.repairer(planner="kairos", time_limit=5)
        assert isinstance(repairer, SituatedReplanRepairer)
        assert repairer.wait_for_executing == waits and not repairer.needs_idle
        assert spec.policy is PlanOrderPolicy


def test_bailout_windows_shrink_to_the_planners_time_resolution():
    """Plan times come back with three decimals: a window opening at 1234.5648 opens at
    1234.565 in the PDDL, one closing at 1299.9996 closes at 1299.999, and the worst duration
    10.0004 becomes 10.001, so that a planned bail-out lies in its real window and its planned
    end is never before the real one (six significant digits, as ``:g`` wrote them, opened
    the window at 1234.56 and closed it at 1300: both outside)."""
    from baselines.bailout import BailoutOption, compile_options
    from planexec_env.plans.td_stn import TimeDependentDuration

    task = load_task(DOMAIN_FILE, RUNNING_EXAMPLE)
    end = TimeDependentDuration([1234.5648], [10.0004], [-1.0], latest_start=1299.9996)
    assert end.end(1250.0) == pytest.approx(1244.5652)   # a constant end in the window
    compiled = compile_options(task, [BailoutOption(0, "wp0", end, ("(robot_at r0 wp0)",))],
                               origin=0.0)
    assert "(at 1234.565 (planexec_window_0_0_0))" in compiled.init
    assert "(at 1299.999 (not (planexec_window_0_0_0)))" in compiled.init
    (action,) = compiled.actions
    assert action[action.index(":duration") + 1] == ["=", "?duration", "10.001"]
