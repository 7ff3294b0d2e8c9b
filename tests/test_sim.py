"""The stochastic model (TOML validation), the World's semantics and the Belief."""

import math

import numpy as np
import pytest

from planexec_env.domains.delivery import DOMAIN_FILE, HERE, RUNNING_EXAMPLE
from planexec_env.errors import StochasticModelError
from planexec_env.sim import Belief, GroundModel, StochasticModel, World
from planexec_env.sim.model import ActionModel, DurationModel, EventModel, parse_literal
from planexec_env.task import load_task

SCHEMAS = ["goto_waypoint", "localise", "switch_machine_on", "wait_load_at_machine",
           "ask_unload", "wait_unload", "recharge"]
PREDICATES = ["robot_at", "localised", "machine_on", "carrying_order", "delivery_destination",
              "unload_requested", "order_delivered", "charging_station", "machine_broken"]


def load_text(tmp_path, text):
    path = tmp_path / "m.toml"
    path.write_text(text)
    return StochasticModel.load(path, SCHEMAS, PREDICATES)


@pytest.mark.parametrize("file", ["stochastic.toml", "stochastic_slow.toml"])
def test_shipped_models_load_with_a_sensing_model_that_matches_their_events(file):
    model = StochasticModel.load(HERE / file, SCHEMAS, PREDICATES)
    assert model.action("goto_waypoint").failure_probability == 0.03
    assert model.action("localise") == model.defaults
    rates = {e.name: e.rate for e in model.events}
    assert set(rates) == {"machine_turns_on", "machine_turns_off"}
    on, off = rates["machine_turns_on"], rates["machine_turns_off"]
    # the two-state chain: stationary probability of "on", and the rate at which it forgets
    assert model.sensing[0].prior == pytest.approx(on / (on + off), abs=1e-3)
    assert model.sensing[0].half_life == pytest.approx(math.log(2) / (on + off), rel=0.01)


@pytest.mark.parametrize("text, field", [
    ("[actions.goto_waypoint]\nfailure_probability = 1.5", "actions.goto_waypoint."
                                                          "failure_probability"),
    ("[actions.fly]\nfailure_probability = 0.1", "actions.fly"),
    ("[actions.goto_waypoint]\nfailure_prob = 0.1", "actions.goto_waypoint"),
    ("[actions.goto_waypoint]\nduration = { kind = \"gamma\" }",
     "actions.goto_waypoint.duration.kind"),
    ("[actions.goto_waypoint]\nduration = { kind = \"truncnormal\", low = 0.5, high = 2 }",
     "actions.goto_waypoint.duration.sd"),
    ("[[events]]\nliteral = \"(machine_on ?m)\"", "events[0].rate"),
    ("[[events]]\nliteral = \"machine_on ?m\"\nrate = 1", "events[0].literal"),
    ("[[events]]\nliteral = \"(machine_off ?m)\"\nrate = 1", "events[0].literal"),
    ("[[events]]\nliteral = \"(machine_on ?m)\"\nrate = -1", "events[0].rate"),
    ("[[sensing]]\nfact = \"(machine_on ?m)\"", "sensing[0].when"),
    ("[[sensing]]\nfact = \"(machine_on ?m)\"\nwhen = \"(robot_at ?r ?m)\"\nprior = 2",
     "sensing[0].prior"),
    ("[weather]\nrain = 1", "top level"),
    ("[defaults]\nfailure_probability = nan", "defaults.failure_probability"),
    ("[defaults]\nduration = { kind = \"uniform\", low = 0.9 }", "defaults.duration.high"),
    ("[defaults]\nduration = { kind = \"uniform\", low = 0.9, high = inf }",
     "defaults.duration.high"),
    ("[[events]]\nliteral = \"(machine_on ?m)\"\nrate = inf", "events[0].rate"),
    ("[[sensing]]\nfact = \"(machine_on ?m)\"\nwhen = \"(robot_at ?r ?m)\"\nhalf_life = nan",
     "sensing[0].half_life"),
    ("events = 3", "events"),
])
def test_bad_fields_are_named(tmp_path, text, field):
    with pytest.raises(StochasticModelError) as e:
        load_text(tmp_path, text)
    assert f": {field}:" in str(e.value) and str(e.value).startswith(str(tmp_path))


def test_not_toml(tmp_path):
    with pytest.raises(StochasticModelError, match="not valid TOML"):
        load_text(tmp_path, "[actions\n")


@pytest.fixture(scope="module")
def task():
    return load_task(DOMAIN_FILE, RUNNING_EXAMPLE)


def world(task, model, seed=0):
    return World(task, GroundModel(task, model), np.random.default_rng(seed))


def test_failed_move_leaves_the_robot_where_it_was(task):
    w = world(task, StochasticModel(actions={"goto_waypoint": ActionModel(1.0)}))
    goto = task.action("goto_waypoint", ["r1", "wp0", "m0"])
    w.start(goto.index)
    assert not w.props >> task.prop_index["(robot_at r1 wp0)"] & 1  # left wp0
    events = w.step()
    assert [e.kind for e in events] == ["failure"] and events[0].time == 9.0
    assert w.props >> task.prop_index["(robot_at r1 wp0)"] & 1
    assert not w.props >> task.prop_index["(robot_at r1 m0)"] & 1
    assert w.values[task.fluent_index["(battery r1)"]] == 1000 - 9  # energy stays spent


def test_durations_follow_the_model(task):
    model = StochasticModel(defaults=ActionModel(0.0, DurationModel("uniform", 1.5, 1.5)))
    w = world(task, model)
    w.start(task.action("goto_waypoint", ["r1", "wp0", "m0"]).index)
    (event,) = w.step()
    assert event.kind == "end" and event.time == pytest.approx(13.5)


def test_conditions_false_at_start_fail_at_once(task):
    w = world(task, StochasticModel())
    load = task.action("wait_load_at_machine", ["r1", "r0", "m0"])
    (event,) = w.start(load.index)
    assert event.kind == "failure" and "start" in event.reason and not w.running


def test_violated_invariant_aborts(task):
    w = world(task, StochasticModel())
    w.props |= 1 << task.prop_index["(robot_at r1 m0)"]
    w.props |= 1 << task.prop_index["(robot_at r0 m0)"]
    w.props &= ~(1 << task.prop_index["(robot_at r1 wp0)"])
    w.props &= ~(1 << task.prop_index["(robot_at r0 wp1)"])
    w.props |= 1 << task.prop_index["(machine_on m0)"]
    load = task.action("wait_load_at_machine", ["r1", "r0", "m0"])
    w.start(load.index)
    events = w.start(task.action("goto_waypoint", ["r0", "m0", "wp1"]).index)
    assert [e.kind for e in events] == ["start", "failure"]
    assert events[1].action == load.index and "over-all" in events[1].reason


def test_exogenous_event_rate(task):
    rate = 0.05
    model = StochasticModel(events=[EventModel("on", parse_literal("(machine_on ?m)"), rate)])
    waits = []
    for seed in range(400):
        w = world(task, model, seed)
        (event,) = w.step()
        assert event.kind == "exogenous" and w.props >> task.prop_index["(machine_on m0)"] & 1
        waits.append(event.time)
    # exponential with mean 1/rate = 20: the sample mean within 4 standard errors
    assert abs(np.mean(waits) - 1 / rate) < 4 * (1 / rate) / math.sqrt(len(waits))


def test_deadline_til_removes_the_destination(deadline_example):
    t = load_task(DOMAIN_FILE, deadline_example(30))
    w = world(t, StochasticModel())
    (event,) = w.step()
    assert event.kind == "til" and event.time == 30
    assert not w.props >> t.prop_index["(delivery_destination wp1)"] & 1


def test_belief_ages_towards_the_prior(task):
    model = StochasticModel.load(HERE / "stochastic.toml", SCHEMAS, PREDICATES)
    ground = GroundModel(task, model)
    props = task.init_bits()
    belief = Belief(task, ground, props)
    on = task.prop_index["(machine_on m0)"]
    assert belief.rho[on] == 0.0  # known off at the start
    rule = model.sensing[0]
    belief.observe(props, rule.half_life)
    assert belief.rho[on] == pytest.approx(rule.prior / 2)  # halfway to the prior
    at = task.prop_index["(robot_at r0 wp1)"]
    assert belief.rho[at] == 1.0  # robots know where they are
    seen = props | (1 << task.prop_index["(robot_at r1 m0)"]) | (1 << on)
    belief.observe(seen, 200.0)
    assert belief.rho[on] == 1.0  # a robot at the machine sees it on
