"""The suites: the paper tier's reference plans and deadlines, the hard tier's generator and
splits, folders of problem files, and the reference search itself."""

import json
import shutil

import pytest

from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.domains.delivery import make_hard_suite as hard
from planexec_env.domains.delivery.suite import HARD_DIR, load_suite
from planexec_env.plans.time_triggered import TimeTriggeredPlan
from planexec_env.planning.reference import (ReferenceSearch, load_task_text,
                                             makespan_lower_bound, shipped_plan)
from planexec_env.planning.validate import check_texts
from planexec_env.task import load_task

PAPER = load_suite("paper")


def test_paper_deadlines_are_one_and_a_half_best_known_makespans():
    timed = [e for e in PAPER if e.deadlines]
    assert len(timed) == 9
    for e in timed:
        ratio = e.deadline / e.best_makespan
        assert 1.4 <= ratio <= 1.6, (e.name, ratio)
        assert f"(at {e.deadline:g} (not (delivery_destination" in open(e.problem_file).read()


@pytest.mark.parametrize("entry", PAPER, ids=lambda e: e.name)
def test_reference_plans_solve_their_tasks_at_the_recorded_makespan(entry):
    assert entry.plan_file is not None
    task = entry.task()
    plan = TimeTriggeredPlan.from_text(open(entry.plan_file).read(), entry.plan_file)
    assert check_texts(task.domain_pddl, task.problem_pddl, plan)
    assert plan.makespan == pytest.approx(entry.best_makespan, abs=1e-6)
    assert 0 < entry.lower_bound <= entry.best_makespan


def test_the_env_starts_from_the_reference_plan():
    from planexec_env.envs import make_delivery_env

    entry = next(e for e in PAPER if e.deadlines)
    env = make_delivery_env(task=entry.name, stochastic=None)
    env.reset(seed=0)
    assert env.executor.plan.makespan == pytest.approx(entry.best_makespan, abs=1e-6)


def test_a_plan_file_that_does_not_solve_its_task_names_the_file(tmp_path):
    task = load_task(DOMAIN_FILE, RUNNING_EXAMPLE)
    bad = tmp_path / "bad.plan"
    bad.write_text("0.000: (goto_waypoint r0 wp0 wp1) [10.000]\n")
    with pytest.raises(ValueError, match="bad.plan"):
        shipped_plan(task, bad)


def test_reference_search_brackets_the_running_examples_optimum():
    """The running example's optimal makespan is 63 (planning.reachability's docstring):
    the search's plan is valid and no shorter, and its lower bound no larger."""
    task = load_task(DOMAIN_FILE, RUNNING_EXAMPLE)
    text = RUNNING_EXAMPLE.read_text()

    def with_bound(bound):
        return text.replace("(delivery_destination wp1)",
                            f"(delivery_destination wp1) (at {bound:g} (not "
                            "(delivery_destination wp1)))")

    result = ReferenceSearch(seeds=2, rounds=2).search(task, with_bound)
    assert result.plan is not None
    assert check_texts(task.domain_pddl, task.problem_pddl, result.plan)
    assert result.makespan >= 63 - 1e-6
    assert 0 < result.lower_bound <= 63
    # the bound is the relaxation's: a due time just below it is proved lost, just above not
    bounded = load_task_text(task, with_bound(result.makespan))
    assert makespan_lower_bound(bounded, result.makespan) == pytest.approx(result.lower_bound)


# --- the hard tier ---------------------------------------------------------------------------

def test_hard_generator_is_deterministic_by_seed():
    assert hard.draws(hard.TEST_SEED, 10) == hard.draws(hard.TEST_SEED, 10)
    (p, _), = hard.draws(123, 1)
    assert hard.generate(**p, name="a").to_pddl() == hard.generate(**p, name="a").to_pddl()
    assert hard.draws(hard.TEST_SEED, 5) != hard.draws(hard.TRAIN_SEED, 5)


def test_hard_draws_are_in_the_tiers_ranges():
    draws = hard.draws(hard.TEST_SEED, 200)
    for params, factor in draws:
        assert 4 <= params["robots"] <= 6 and 5 <= params["machines"] <= 8
        assert 8 <= params["locations"] <= 12 and 4 <= params["orders"] <= 6
        assert factor is None or 1.2 <= factor <= 1.5
    assert 0.7 <= sum(f is not None for _, f in draws) / len(draws) <= 0.9


def test_hard_splits_are_disjoint_and_the_check_catches_overlap():
    test = hard.draws(hard.TEST_SEED, hard.TEST_SIZE)
    train = hard.draws(hard.TRAIN_SEED, hard.TRAIN_SIZE)
    hard.check_disjoint(test, train)
    with pytest.raises(ValueError, match="share"):
        hard.check_disjoint(test[:3], train[:5] + test[2:3])


def test_the_shipped_test_split_is_the_generators():
    manifest = json.loads((HARD_DIR / "manifest.json").read_text())
    tasks = manifest["tasks"]
    assert len(tasks) >= 40
    for (params, factor), record in zip(hard.draws(manifest["test_seed"], len(tasks)), tasks):
        assert record["params"] == params
        assert record["deadlines"] == (factor is not None)
        if factor is not None:
            assert record["deadline"] == pytest.approx(factor * record["best_makespan"],
                                                       abs=2e-3)
    train_seeds = {p["seed"] for p, _ in hard.draws(manifest["train_seed"], hard.TRAIN_SIZE)}
    assert not train_seeds & {t["params"]["seed"] for t in tasks}
    assert [e.name for e in load_suite("hard")] == [t["name"] for t in tasks]


def test_unknown_suites_and_splits_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown split"):
        load_suite("hard", "validation")
    with pytest.raises(ValueError, match="no splits"):
        load_suite("paper", "test")
    with pytest.raises(ValueError, match="unknown suite"):
        load_suite("nonesuch")
    with pytest.raises(ValueError, match="no PDDL problem files"):
        load_suite(str(tmp_path))


# --- folders -----------------------------------------------------------------------------------

def copy_tasks(folder, names):
    """Three paper tasks with their reference plans, in the shipped suite's layout."""
    (folder / "plans").mkdir(parents=True)
    for e in [e for e in PAPER if e.name in names]:
        shutil.copy(e.problem_file, folder / f"{e.name}.pddl")
        shutil.copy(e.plan_file, folder / "plans" / f"{e.name}.plan")


def test_a_folder_suite_reads_its_files_like_the_manifest(tmp_path):
    names = ("delivery_00", "delivery_20", "delivery_deadline_03")
    copy_tasks(tmp_path, names)
    entries = load_suite(str(tmp_path))
    shipped = {e.name: e for e in PAPER}
    assert [e.name for e in entries] == sorted(names)
    for e in entries:
        assert e.domain_file == str(DOMAIN_FILE)
        assert e.deadlines == shipped[e.name].deadlines
        assert e.orders == shipped[e.name].orders
        assert e.plan_file is not None


def test_a_folder_with_its_own_domain_uses_it(tmp_path):
    shutil.copy(DOMAIN_FILE, tmp_path / "domain.pddl")
    shutil.copy(RUNNING_EXAMPLE, tmp_path / "p1.pddl")
    (entry,) = load_suite(str(tmp_path))
    assert entry.domain_file == str(tmp_path / "domain.pddl") and entry.plan_file is None


def test_eval_on_a_folder_gives_the_shipped_suites_rows(tmp_path):
    from training.evaluate import EvalConfig, EpisodeRunner

    names = ("delivery_00", "delivery_deadline_03", "delivery_16")
    copy_tasks(tmp_path / "suite", names)
    shipped = EpisodeRunner(EvalConfig(policies=("ro",), runs=1, tasks=names))
    folder = EpisodeRunner(EvalConfig(suite=str(tmp_path / "suite"), policies=("ro",), runs=1))
    skip = ("config_hash", "planner_time", "policy_time", "wall_time", "finished_at")
    for name in names:
        a, b = shipped.run((name, "ro", 0)), folder.run((name, "ro", 0))
        assert {k: v for k, v in a.items() if k not in skip} == \
            {k: v for k, v in b.items() if k not in skip}


def test_the_train_split_is_made_on_demand_and_kept(tmp_path):
    entries = hard.train_split(3, tmp_path)
    draws = hard.draws(hard.TRAIN_SEED, 3)
    assert [e.name for e in entries] == ["hard_train_000", "hard_train_001", "hard_train_002"]
    for e, (params, factor) in zip(entries, draws):
        assert e.params == params and e.deadlines == (factor is not None)
        text = open(e.problem_file).read()
        assert ("(at " in text) == (factor is not None)
    before = {e.problem_file: open(e.problem_file).read() for e in entries}
    again = hard.train_split(3, tmp_path)  # from the folder's index: nothing is planned again
    assert [e.problem_file for e in again] == list(before)
    assert {e.problem_file: open(e.problem_file).read() for e in again} == before
