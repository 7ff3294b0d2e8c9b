"""A shipped suite's env compiles a task only when a reset draws it (its recorded summary sizes
the spaces), and gives the same spaces, agents and episodes as the env that compiles every
task at make."""

import json
from dataclasses import replace

import numpy as np
import pytest

from planexec_env.domains.delivery import SUITE_DIR, generate
from planexec_env.domains.delivery.suite import HARD_DIR, SUMMARIES, load_suite, summaries
from planexec_env.envs import make_delivery_env
from planexec_env.envs.parallel import parallel_env
from planexec_env.envs.summary import TaskSummary


def test_the_paper_suites_summaries_are_what_its_files_give():
    entries = load_suite("paper")
    recorded = json.loads((SUITE_DIR / SUMMARIES).read_text())
    assert list(recorded) == [e.name for e in entries]
    assert list(recorded.values()) == summaries(entries)


def test_the_hard_tiers_summaries_that_size_its_spaces_are_what_its_files_give():
    """The tasks with the most of each measure (they set the layout; compiling all 40 takes
    minutes, and a reset checks any task's summary when it first draws it)."""
    entries = load_suite("hard")
    recorded = json.loads((HARD_DIR / SUMMARIES).read_text())
    assert list(recorded) == [e.name for e in entries]
    measures = [lambda s: s["props"], lambda s: s["fluents"], lambda s: s["tils"],
                lambda s: len(s["owners"]), lambda s: s["plan_steps"], lambda s: s["plan_edges"]]
    largest = sorted({max(range(len(entries)), key=lambda i: m(recorded[entries[i].name]))
                      for m in measures})
    assert summaries([entries[i] for i in largest]) == [recorded[entries[i].name]
                                                        for i in largest]


def test_a_summary_round_trips_and_a_malformed_one_is_refused():
    summary = TaskSummary(61, 3, 0, ("r0", "r1"), ("goto_waypoint",), 11, 59)
    assert TaskSummary.from_json(json.loads(json.dumps(summary.to_json()))) == summary
    with pytest.raises(ValueError, match="keys"):
        TaskSummary.from_json({"props": 61})


def test_make_compiles_nothing_and_a_reset_compiles_the_task_it_draws():
    env = make_delivery_env(stochastic=None)
    assert env.loaded_tasks() == []
    env.reset(seed=0)
    assert [t.name for t in env.loaded_tasks()] == [env.task.name]
    eager = make_delivery_env(stochastic=None, task_summaries=None)
    assert len(eager.loaded_tasks()) == 39
    assert env.layout_kwargs() == eager.layout_kwargs()
    assert env.observation_space == eager.observation_space
    assert env.task_summaries() == eager.task_summaries()


def same(a: dict, b: dict) -> bool:
    """Two observations or infos hold equal values (arrays compared element by element)."""
    return a.keys() == b.keys() and all(
        np.array_equal(a[k], b[k]) if isinstance(a[k], np.ndarray) else a[k] == b[k]
        for k in a)


def test_lazy_and_eager_envs_give_the_same_episodes():
    lazy = make_delivery_env(task=["delivery_03", "delivery_deadline_01"])
    eager = make_delivery_env(task=["delivery_03", "delivery_deadline_01"],
                              task_summaries=None)
    assert lazy.layout_kwargs() == eager.layout_kwargs()
    for seed in (0, 1):
        records = []
        for env in (lazy, eager):
            obs, info = env.reset(seed=seed)
            record = [(env.task_name, {k: v.copy() for k, v in obs.items()}, info)]
            rng = np.random.default_rng(seed)
            for _ in range(30):  # no REPAIR (a planner call) unless nothing else is valid
                valid = np.flatnonzero(env.action_masks()[:env.REPAIR]) if \
                    env.action_masks()[:env.REPAIR].any() else [env.REPAIR]
                obs, reward, terminated, truncated, info = env.step(int(rng.choice(valid)))
                record.append((reward, {k: v.copy() for k, v in obs.items()}, info))
                if terminated or truncated:
                    break
            records.append(record)
        a, b = records
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert x[0] == y[0] and same(x[1], y[1]) and same(x[2], y[2])


def test_the_multi_agent_env_keeps_the_robots_names():
    lazy = parallel_env(stochastic=None)
    eager = parallel_env(stochastic=None, task_summaries=None)
    assert lazy.possible_agents == eager.possible_agents == ["r0", "r1", "r2"]
    assert lazy.dispatch_env.loaded_tasks() == []


def test_a_stale_summary_is_named_at_the_first_reset():
    entry = load_suite("paper")[0]
    stale = replace(TaskSummary.from_json(entry.summary), props=1)
    env = make_delivery_env(task=entry.name, task_summaries={entry.problem_file: stale})
    assert env.layout.max_props == 1  # it sized the spaces
    with pytest.raises(ValueError, match=f"task {entry.name}: .* stale"):
        env.reset(seed=0)


def test_planning_at_make_shows_a_progress_bar(tmp_path, capfd):
    problem = generate(90_417, machines=2, locations=3, name="unplanned")
    (tmp_path / "unplanned.pddl").write_text(problem.to_pddl())
    capfd.readouterr()
    make_delivery_env(suite=str(tmp_path), stochastic=None)
    err = capfd.readouterr().err
    assert "planexec: planning initial plans" in err and "1/1" in err
    make_delivery_env(suite=str(tmp_path), stochastic=None)  # cached now: no bar
    assert "planning" not in capfd.readouterr().err
