"""The classical domains of paper 003: Mars exploration (STRIPS Rovers with seek actions)
and vehicle routing (IPC Logistics), with their seeded generators."""

from __future__ import annotations

import pytest

from planexec_env.domains import logistics, mars
from planexec_env.planning import make_planner
from planexec_env.planning.validate import validate_texts
from planexec_env.task import load_task
from planexec_env.task.sequential import simulate

DOMAINS = {"mars": mars, "logistics": logistics}


@pytest.fixture(scope="module")
def tasks(tmp_path_factory):
    """name -> (problem, task) for every paper problem of both domains."""
    folder = tmp_path_factory.mktemp("tree_domains")
    out = {}
    for module in DOMAINS.values():
        for problem in module.paper_suite():
            path = folder / f"{problem.name}.pddl"
            path.write_text(problem.to_pddl())
            out[problem.name] = (problem, load_task(module.DOMAIN_FILE, path))
    return out


def _goals(task, prefix):
    return sum(task.propositions[g].startswith(prefix) for g in task.goal_pos)


def test_generators_are_deterministic():
    assert mars.generate(3, 2, 6, 3, 3).to_pddl() == mars.generate(3, 2, 6, 3, 3).to_pddl()
    assert mars.generate(3, 2, 6, 3, 3).to_pddl() != mars.generate(4, 2, 6, 3, 3).to_pddl()
    a = logistics.generate(3, 3, 3, 3, 1).to_pddl()
    assert a == logistics.generate(3, 3, 3, 3, 1).to_pddl()
    assert a != logistics.generate(4, 3, 3, 3, 1).to_pddl()
    assert [p.to_pddl() for p in mars.paper_suite()] == [p.to_pddl() for p in mars.paper_suite()]
    assert len({p.to_pddl() for p in mars.paper_suite()}) == 12
    assert len({p.to_pddl() for p in logistics.paper_suite()}) == 10


def test_bad_sizes_are_refused():
    with pytest.raises(ValueError):
        mars.generate(0, 1, 3, 4, 0)
    with pytest.raises(ValueError):
        logistics.generate(0, 1, 2, 2, 1)   # a city without a truck
    with pytest.raises(ValueError):
        logistics.generate(0, 2, 2, 2, 0)   # two cities, no airplane


def test_mars_paper_problems_load_with_their_sizes(tasks):
    assert len(mars.PAPER_SIZES) == 12
    for k, (rovers, waypoints, soil, rock, images) in enumerate(mars.PAPER_SIZES):
        problem, task = tasks[f"mars_{k + 1:02d}"]
        assert (problem.soil_goals, problem.rock_goals,
                problem.image_goals) == (soil, rock, images)
        assert len(task.objects_of_type("rover")) == rovers
        assert len(task.objects_of_type("waypoint")) == waypoints
        assert _goals(task, "(communicated_soil_data ") == soil
        assert _goals(task, "(communicated_rock_data ") == rock
        assert _goals(task, "(communicated_image_data ") == images
        assert len(task.goal_pos) == soil + rock + images
        assert {a.schema for a in task.actions} >= {"navigate", "sample_soil", "drop",
                                                     "communicate_soil_data", "seek_soil"}
        assert not task.fluents


def test_logistics_paper_problems_load_with_their_sizes(tasks):
    assert len(logistics.PAPER_SIZES) == 10
    for k, (trucks, cities, packages, airplanes) in enumerate(logistics.PAPER_SIZES):
        problem, task = tasks[f"logistics_{k + 1:02d}"]
        assert len(task.objects_of_type("truck")) == trucks
        assert len(task.objects_of_type("city")) == cities
        assert len(task.objects_of_type("airport")) == cities
        assert len(task.objects_of_type("package")) == packages
        assert len(task.objects_of_type("airplane")) == airplanes
        assert len(task.goal_pos) == packages
        assert all(problem.goals[p] != problem.packages[p] for p in problem.packages)
        truck_cities = {problem.places[w] for w in problem.trucks.values()}
        assert truck_cities == set(problem.cities)


@pytest.mark.parametrize("name", ["mars_03", "mars_08", "logistics_01", "logistics_04"])
def test_lpg_plans_are_valid_and_simulate(tasks, name):
    problem, task = tasks[name]
    domain = DOMAINS[name.split("_")[0]].DOMAIN_FILE.read_text()
    result = make_planner("lpg").solve_pddl(domain, problem.to_pddl(), 20.0)
    assert result.solved, result.reason
    assert validate_texts(domain, problem.to_pddl(), result.plan)
    indices = [task.action_index[(s.action.lower(), tuple(a.lower() for a in s.args))]
               for s in result.plan.steps]
    ok, props, values, failed = simulate(task, indices)
    assert ok and failed == -1
    assert task.goal_reached(props, values)


def test_seek_soil_finds_a_new_sample(tmp_path):
    problem = mars.MarsProblem(
        "seek", ("waypoint0", "waypoint1"), (("waypoint0", "waypoint1"),),
        soil=("waypoint0",), rock=(), soil_seekable=("waypoint0",), rock_seekable=(),
        objectives={"objective0": ("waypoint1",)}, rovers={"rover0": "waypoint0"},
        calibration={"rover0": "objective0"}, lander="waypoint1",
        goals=("(communicated_soil_data waypoint0)",))
    path = tmp_path / "seek.pddl"
    path.write_text(problem.to_pddl())
    task = load_task(mars.DOMAIN_FILE, path)
    sample = task.prop_index["(at_soil_sample waypoint0)"]
    seek = task.action("seek_soil", ("rover0", "waypoint0"))
    assert sample in seek.start.add.tolist()
    assert not any(a.schema == "seek_soil" and a.args[1] == "waypoint1" for a in task.actions)
    take = task.action("sample_soil", ("rover0", "store0", "waypoint0")).index
    drop = task.action("drop", ("rover0", "store0")).index
    # the sample is used up: a second analysis needs a seek first
    ok, props, _, failed = simulate(task, [take, drop, take])
    assert not ok and failed == 2 and not props >> sample & 1
    ok, props, _, _ = simulate(task, [take, drop, seek.index, take])
    assert ok
    send = task.action("communicate_soil_data",
                       ("rover0", "general", "waypoint0", "waypoint0", "waypoint1")).index
    ok, props, values, _ = simulate(task, [take, drop, seek.index, take, send])
    assert ok and task.goal_reached(props, values)
