"""Paper 003: state variables, regressed plans, repairing structures, repairs and the
estimation model, against the paper's rover example, brute force and simulation."""

from __future__ import annotations

import itertools
from collections import deque
from pathlib import Path

import numpy as np
import pytest

from baselines.repair_tree import (EstimationModel, ReactiveMonitor, RepairTreeRepairer,
                                   build_tree, multi_valued, reused, window_features)
from planexec_env.sim.repair import RepairRequest
from planexec_env.task import load_task
from planexec_env.task.sas import regressed_plan
from planexec_env.task.sequential import sequential_view

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def rover():
    task = load_task(DATA / "tree_rover_domain.pddl", DATA / "tree_rover_problem.pddl")
    plan = [task.action(*a).index for a in (
        ("navigate", ["b", "w2", "w3"]), ("analyze", ["r", "b", "w3"]),
        ("communicate", ["r", "b", "l", "w3", "w2"]), ("navigate", ["b", "w3", "w1"]),
        ("navigate", ["b", "w1", "w2"]))]
    return task, multi_valued(task), plan


def _props(task, *atoms):
    bits = 0
    for atom in atoms:
        bits |= 1 << task.prop_index[atom]
    return bits


def _runs_to_goal(task, actions, props):
    view = sequential_view(task)
    values = task.init_values.copy()
    for a in actions:
        if not view[a].applicable(props, values):
            return False
        props, values = view[a].apply(props, values)
    return task.goal_reached(props, values)


def test_invariant_analysis_finds_the_rover_location(rover):
    task, mv, _ = rover
    names = {v.name: v for v in mv.variables}
    loc = names["(at b *)"]
    assert not loc.binary and set(loc.values) == {"(at b w1)", "(at b w2)", "(at b w3)",
                                                  "<none>"}
    assert names["(communicated r)"].binary and names["(has b r)"].binary
    # one fluent per variable in a full state
    state = mv.state(task.init_bits())
    assert bin(state).count("1") == len(mv.variables)


def test_regressed_plan_of_figure_3(rover):
    """Hand-worked from Eq. (1) along the plan of Figure 4 (static facts are compiled away)."""
    task, mv, plan = rover
    expected = [
        {"(at b w2)", "(rock_at r w3)"},            # G0
        {"(at b w3)", "(rock_at r w3)"},            # G1: analyze needs the rock at w3
        {"(at b w3)", "(has b r)"},                 # G2: communicate needs the rock analysed
        {"(at b w3)", "(communicated r)"},          # G3
        {"(at b w1)", "(communicated r)"},          # G4
        {"(at b w2)", "(communicated r)"},          # G5 = the goal
    ]
    got = []
    for g in regressed_plan(mv, plan):
        pos, neg = mv.props_of(g)
        assert neg == 0
        got.append(set(task.describe_props(pos)))
    assert got == expected


def test_repair_of_section_5_2(rover):
    """Rover B is at w1, not w2. {B at w1, rock at w3} is in T1 below G1 (breadth-first
    reaches it first by (navigate b w1 w3); the repeated state under G0 is pruned), so
    <S, G0> finds nothing and <S, G1> returns (navigate b w1 w3), then a2 .. a5."""
    task, mv, plan = rover
    tree = build_tree(mv, plan, 0, 3, 6)
    assert [tree.nodes[n] for n in tree.path] == regressed_plan(mv, plan)[:4]
    state = _props(task, "(at b w1)", "(rock_at r w3)")
    t, recovery = tree.repair(mv.state(state), 0)
    assert t == 1 and [task.actions[a].name for a in recovery] == ["(navigate b w1 w3)"]
    assert _runs_to_goal(task, recovery + plan[t:], state)


def test_positive_failure_skips_the_action(rover):
    task, mv, plan = rover
    tree = build_tree(mv, plan, 0, 3, 6)
    state = _props(task, "(at b w3)", "(rock_at r w3)")        # already where a1 goes
    t, recovery = tree.repair(mv.state(state), 0)
    assert (t, recovery) == (1, [])


def _brute_force(mv, path, expandable, depth):
    """Backward breadth-first search over partial states as {variable: value} dicts, from the
    definitions (Eq. 1, Definition 3), without superset pruning, from the window's regressed
    states ``path`` (root last; each at its distance from the root)."""
    def as_dict(bits):
        return {int(mv.fluent_var[f]): f for f in range(len(mv.fluent_var)) if bits >> f & 1}

    actions = [(as_dict(a.pre), as_dict(a.eff)) for a in mv.actions if a is not None]
    seen = {}
    for k, state in enumerate(reversed(path)):
        seen.setdefault(frozenset(as_dict(state).items()), k)
    queue = deque(sorted(seen, key=seen.get))
    while queue:
        g = queue.popleft()
        if seen[g] >= depth:
            continue
        gd = dict(g)
        for pre, eff in actions:
            if not any(gd.get(v) == f and expandable >> f & 1 for v, f in eff.items()):
                continue
            if any(v in gd and gd[v] != f for v, f in eff.items()):
                continue
            kept = {v: f for v, f in gd.items() if eff.get(v) != f}
            if any(v in kept and kept[v] != f for v, f in pre.items()):
                continue
            new = frozenset({**kept, **pre}.items())
            if new not in seen:
                seen[new] = seen[g] + 1
                queue.append(new)
    return {sum(1 << f for _, f in g): d for g, d in seen.items()}


def test_tree_against_brute_force(rover):
    task, mv, plan = rover
    for start, length in ((0, 3), (0, 5), (2, 2), (3, 2)):
        tree = build_tree(mv, plan, start, length, depth=50)
        expandable = 0
        for v in tree.relevant_vars:
            expandable |= mv.var_masks[v]
        brute = _brute_force(mv, [tree.nodes[n] for n in tree.path], expandable, 50)
        nodes = set(tree.nodes)
        assert nodes <= set(brute)
        for node, d in zip(tree.nodes, tree.depth):
            assert d >= brute[node]
        # what superset pruning drops is covered: every state the definitions reach holds a
        # tree node, so a state S that satisfies some regressed state satisfies a tree node
        for g in brute:
            assert any(not n & ~g for n in nodes)


def test_every_recovery_is_valid_from_every_state(rover):
    """All 2 * 3 * 4 * 2 assignments of the rover task's variables, failures at each window
    position: a recovery plan found always reaches the goal (simulated on propositions)."""
    task, mv, plan = rover
    tree = build_tree(mv, plan, 0, 3, 6)
    found = 0
    for loc, rock, has, comm in itertools.product(
            ["w1", "w2", "w3"], ["w1", "w2", "w3", None], [0, 1], [0, 1]):
        atoms = [f"(at b {loc})"] + ([f"(rock_at r {rock})"] if rock else [])
        atoms += ["(has b r)"] * has + ["(communicated r)"] * comm
        state = _props(task, *atoms)
        for failed in range(3):
            result = tree.repair(mv.state(state), failed)
            if result is not None:
                found += 1
                t, recovery = result
                assert t >= failed
                assert _runs_to_goal(task, recovery + plan[t:], state)
    assert found > 0


def test_estimation_model_choice_hand_worked(rover):
    """b = 1.66 + 0.5 * x3 (relevant variables: 2 for l = 2, 3 for l >= 3), t_Gamma = 1 ms:
    delta(2, d) = 3^d ms, delta(l >= 3, d) = 3.5^d ms. Under t_s = 1 s: (2, 6) at 729 ms beats
    (3, 5) and (4, 5) at 525 ms."""
    task, mv, plan = rover
    model = EstimationModel((1.66, 0, 0, 0.5, 0, 0, 0, 0), 0.001)
    regressed = regressed_plan(mv, plan)
    assert window_features(mv, regressed[2], plan[:2], 3)[2] == 2
    assert window_features(mv, regressed[3], plan[:3], 4)[2] == 3
    length, depth, estimate, trace = model.choose(mv, plan, 0, 1.0, regressed)
    assert (length, depth) == (2, 6) and estimate == pytest.approx(0.729)
    assert [(n, d) for n, d, _ in trace] == [(2, 3), (2, 4), (2, 5), (2, 6), (2, 7), (3, 4),
                                             (3, 5), (3, 6), (4, 5), (4, 6), (5, 6)]
    assert trace[4][2] == pytest.approx(2.187)


def test_estimation_model_fit_and_file_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    truth = EstimationModel((1.2, 0.05, 0.02, 0.1, 0.01, 0.002, 0.003, 0.04), 0.0002)
    samples = []
    for _ in range(40):
        x = (float(rng.integers(3, 9)),) + tuple(float(v) for v in rng.integers(1, 30, 6))
        n = truth.nodes(x)
        samples.append((x, n, n * truth.t_gamma))
    fitted = EstimationModel.fit(samples)
    assert np.allclose(fitted.weights, truth.weights, atol=1e-6)
    assert fitted.t_gamma == pytest.approx(truth.t_gamma)
    path = tmp_path / "model.json"
    fitted.save(path)
    assert EstimationModel.load(path) == fitted
    path.write_text('{"weights": [1, 2]}')
    with pytest.raises(ValueError, match="model.json"):
        EstimationModel.load(path)


def test_monitor_windows_cover_the_plan_with_growing_limits(rover):
    task, mv, plan = rover
    model = EstimationModel((1.66, 0, 0, 0.5, 0, 0, 0, 0), 0.001)
    monitor = ReactiveMonitor(task, plan, latency=1.0, model=model)
    while monitor.build_next() is not None:
        pass
    records = monitor.records
    assert sum(r.length for r in records) == len(plan)
    assert records[0].time_limit == 1.0
    # the next limit: latency * l of the window before, plus the unused estimate
    assert records[1].time_limit == pytest.approx(
        1.0 * records[0].length + records[0].time_limit - records[0].estimate)


def test_repairer_repairs_and_falls_back(rover):
    task, mv, plan = rover
    model = EstimationModel((1.66, 0, 0, 0.5, 0, 0, 0, 0), 0.001)
    state = _props(task, "(at b w1)", "(rock_at r w3)")
    request = RepairRequest(task, state, task.init_values.copy(), [], None, 0.0,
                            pending=tuple(plan))
    repairer = RepairTreeRepairer(latency=1.0, model=model, fallback=False)
    result = repairer.repair(request)
    assert result.ok and repairer.last["method"] == "tree"
    steps = [task.action(s.action, s.args).index for s in result.plan.steps]
    assert _runs_to_goal(task, steps, state) and reused(plan, steps) == 4
    # the rock is gone and nothing brings it back: no repair in the tree, no fallback
    lost = _props(task, "(at b w2)")
    result = repairer.repair(RepairRequest(task, lost, task.init_values.copy(), [], None, 0.0,
                                           pending=tuple(plan)))
    assert not result.ok and "holds no repair" in result.reason


def test_mars_failures_repaired_validly(tmp_path):
    """Failures of every type in the first window of two Mars problems: each repair found by
    the tree reaches the goal from the changed state (run_failure simulates it)."""
    from training import tree_experiments as tx

    items = {i.name: i for i in tx.instances("mars", tmp_path, planner="lpg")
             if i.name in ("mars_04", "mars_06")}
    assert len(items) == 2
    trees = {}
    rows = []
    for item in items.values():
        for case in tx.failure_cases(item, window=4):
            rows.append(tx.run_failure(case, "tree", items, trees))
    assert {r["kind"] for r in rows} >= {"A1", "A2", "D"}
    assert all(r["reason"] != "the plan does not reach the goal from the changed state"
               for r in rows)
    assert sum(r["found"] for r in rows) >= len(rows) // 2


def test_delivery_env_repairs_from_the_tree_without_replanning():
    """The running example with machine m0 switched on by an event: switch_on cannot start
    (its (not (machine_on m0)) is false), the tree's repair skips it; no planner is called."""
    from baselines.dispatchers import PlanOrderPolicy
    from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
    from planexec_env.envs import make_dispatch_env
    from planexec_env.sim import StochasticModel
    from planexec_env.sim.model import EventModel, parse_literal

    model = StochasticModel(events=[EventModel("on", parse_literal("(machine_on ?m)"), 50.0)],
                            source="test")
    repairer = RepairTreeRepairer(fallback=False)
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=model,
                            repairer=repairer)
    policy = PlanOrderPolicy(env)
    obs, info = env.reset(seed=0)
    for _ in range(500):
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        if terminated or truncated:
            break
    assert info["success"], env.failure_reason
    assert info["replans"] >= 1 and repairer.last["method"] == "tree"
    names = [env.task.actions[e.action].schema for e in env.executor.events
             if e.kind == "start"]
    assert "switch_machine_on" not in names


def test_registry_has_repair_tree():
    import baselines

    spec = baselines.spec("repair_tree")
    repairer = spec.repairer(planner="kairos", time_limit=5)
    assert isinstance(repairer, RepairTreeRepairer) and repairer.needs_idle


def test_a_repaired_plan_that_misses_a_deadline_is_no_repair(deadline_example):
    """The running example's plan, re-timed from the sequential view, delivers to wp1 at about
    t = 40: with the delivery due at 1000 it is kept, due at 20 it is refused (and with the
    fallback off, the reason says why)."""
    from planexec_env.planning import plan_task
    from planexec_env.planning.schedule import ground_steps

    loose = load_task(*_delivery_files(deadline_example(1000)))
    plan = plan_task(loose, "kairos", time_limit=30)
    assert plan.solved
    steps = tuple(a.index for a in ground_steps(loose, plan.plan))
    repairer = RepairTreeRepairer(fallback=False)
    ok = repairer.repair(RepairRequest(loose, loose.init_bits(), loose.init_values.copy(), [],
                                       None, 0.0, [(1000.0, loose.tils[0].prop, False)],
                                       pending=steps))
    assert ok.ok and repairer.last["method"] == "unchanged"
    tight = load_task(*_delivery_files(deadline_example(20)))
    steps = tuple(tight.action(loose.actions[a].schema, loose.actions[a].args).index
                  for a in steps)
    late = repairer.repair(RepairRequest(tight, tight.init_bits(), tight.init_values.copy(),
                                         [], None, 0.0, [(20.0, tight.tils[0].prop, False)],
                                         pending=steps))
    assert not late.ok and "deadline" in late.reason


def _delivery_files(problem):
    from planexec_env.domains.delivery import DOMAIN_FILE

    return str(DOMAIN_FILE), problem


def test_state_variables_round_trip_on_delivery(example_task):
    """Every reachable state of the running example (random walks) reads back: each variable
    has one value, and the propositions a full state requires true are the state's own."""
    from hypothesis import given, settings, strategies as st

    task = example_task
    mv = multi_valued(task)
    view = sequential_view(task)
    tils = {t.prop for t in task.tils}
    for v in mv.variables:
        if not v.binary:
            assert not any(task.prop_index[p] in tils for p in v.values[:-1])

    @settings(max_examples=60, deadline=None)
    @given(st.lists(st.integers(0, 10 ** 6), max_size=12))
    def walk(choices):
        props, values = task.init_bits(), task.init_values.copy()
        for c in choices:
            options = [a for a in view if a.applicable(props, values)]
            if not options:
                break
            props, values = options[c % len(options)].apply(props, values)
            state = mv.state(props)
            assert bin(state).count("1") == len(mv.variables)
            pos, neg = mv.props_of(state)
            assert pos == props and not pos & neg
    walk()
