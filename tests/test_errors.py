"""Bad PDDL gives a PDDLError naming the file and line; the CLI prints one line, exits 2."""

import math
import re
import subprocess
import sys

import pytest

from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.errors import (PDDLError, PDDLSyntaxError, PDDLUnknownSymbolError,
                                 PDDLUnsupportedError)
from planexec_env.task import load_task

DOMAIN = DOMAIN_FILE.read_text()
PROBLEM = RUNNING_EXAMPLE.read_text()


def line_of(text, needle):
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def load(domain, problem):
    return load_task(domain, problem, use_cache=False)


def test_unbalanced_parenthesis(tmp_path):
    bad = DOMAIN.replace("(at start (robot_at ?r ?from))", "(at start (robot_at ?r ?from)")
    d = write(tmp_path, "d.pddl", bad)
    with pytest.raises(PDDLSyntaxError) as e:
        load(d, RUNNING_EXAMPLE)
    assert e.value.file == d and e.value.line is not None
    assert str(e.value).startswith(f"{d}:")


def test_unknown_predicate(tmp_path):
    bad = DOMAIN.replace("(at start (localised ?r))", "(at start (localized ?r))")
    d = write(tmp_path, "d.pddl", bad)
    with pytest.raises(PDDLUnknownSymbolError) as e:
        load(d, RUNNING_EXAMPLE)
    assert e.value.file == d
    assert e.value.line == line_of(bad, "(localized ?r)")
    assert "localized" in str(e.value)


def test_unknown_type(tmp_path):
    bad = DOMAIN.replace("(?r - robot ?m - machine)", "(?r - robbot ?m - machine)")
    d = write(tmp_path, "d.pddl", bad)
    with pytest.raises(PDDLUnknownSymbolError) as e:
        load(d, RUNNING_EXAMPLE)
    assert e.value.line == line_of(bad, "robbot") and "robbot" in str(e.value)


def test_unknown_object_blames_the_problem_file(tmp_path):
    bad = PROBLEM.replace("r0 r1 - robot", "r0 - robot")
    p = write(tmp_path, "p.pddl", bad)
    with pytest.raises(PDDLUnknownSymbolError) as e:
        load(DOMAIN_FILE, p)
    assert e.value.file == p
    assert e.value.line == line_of(bad, "(robot_at r1 wp0)")


def test_unsupported_requirement(tmp_path):
    bad = DOMAIN.replace(":timed-initial-literals", ":timed-initial-literals :derived-predicates")
    d = write(tmp_path, "d.pddl", bad)
    with pytest.raises(PDDLUnsupportedError) as e:
        load(d, RUNNING_EXAMPLE)
    assert e.value.line == line_of(bad, ":derived-predicates")
    assert ":derived-predicates" in str(e.value)


def test_unsupported_construct_names_the_action(tmp_path):
    bad = DOMAIN.replace("(at start (localised ?r))",
                         "(at start (or (localised ?r) (carrying_order ?r)))")
    d = write(tmp_path, "d.pddl", bad)
    with pytest.raises(PDDLUnsupportedError, match="goto_waypoint"):
        load(d, RUNNING_EXAMPLE)


def test_missing_file(tmp_path):
    with pytest.raises(PDDLError, match="file not found"):
        load(DOMAIN_FILE, tmp_path / "nope.pddl")


def test_cli_one_line_exit_2(tmp_path):
    bad = DOMAIN.replace("(at start (localised ?r))", "(at start (localized ?r))")
    d = write(tmp_path, "d.pddl", bad)
    proc = subprocess.run([sys.executable, "-m", "planexec_env.cli", "plan", d,
                           str(RUNNING_EXAMPLE)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"planexec: error: {d}:{line_of(bad, '(localized ?r)')}:")
    assert "Traceback" not in proc.stderr


# --- the stochastic model, the CLI, the sweep and baselines.make: bad input up front ---------

SHIPPED_MODEL = (DOMAIN_FILE.parent / "stochastic.toml").read_text()


def bad_model(tmp_path, old, new):
    assert old in SHIPPED_MODEL
    return write(tmp_path, "stochastic.toml", SHIPPED_MODEL.replace(old, new, 1))


@pytest.mark.parametrize("old, new, field", [
    ("failure_probability = 0.03", "failure_probability = nan",
     "actions.goto_waypoint.failure_probability: must be a number in [0, 1], got nan"),
    ("low = 0.7, high = 1.6", "low = 0.7, high = inf",
     "actions.goto_waypoint.duration.high: must be a finite number > 0, got inf"),
    ("rate = 0.004", "rate = -inf", "events[1].rate: must be a finite number >= 0"),
    ("half_life = 49.5", "half_life = nan", "sensing[0].half_life: must be a finite number > 0"),
    ("low = 0.9, high = 1.2 }", "low = 0.9, high = 1.2, sd = 0.1 }",
     "defaults.duration.sd: not a field of a uniform duration"),
])
def test_stochastic_model_rejects_non_finite_and_out_of_range_fields(tmp_path, old, new, field):
    from planexec_env.errors import StochasticModelError
    from planexec_env.sim import StochasticModel

    path = bad_model(tmp_path, old, new)
    with pytest.raises(StochasticModelError) as e:
        StochasticModel.resolve(path, ["goto_waypoint", "switch_machine_on",
                                       "wait_load_at_machine", "wait_unload"])
    assert str(e.value).startswith(f"{path}: {field}")


def test_stochastic_model_built_in_code_is_validated_too():
    from planexec_env.errors import StochasticModelError
    from planexec_env.sim import StochasticModel
    from planexec_env.sim.model import ActionModel, DurationModel

    model = StochasticModel(defaults=ActionModel(0.1, DurationModel("uniform", 0.9, math.inf)))
    with pytest.raises(StochasticModelError, match=r"defaults\.duration\.high: .* got inf"):
        StochasticModel.resolve(model)


def run_cli(capsys, *argv):
    """(exit code, stderr) of ``planexec ARGV`` run in this process."""
    from planexec_env.cli import main

    try:
        code = main(list(argv))
    except SystemExit as e:
        code = e.code
    return code, capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["eval", "--runs", "0"], "planexec eval: error: argument --runs: must be a positive "
                              "integer, got '0'"),
    (["eval", "--runs", "-2"], "argument --runs: must be a positive integer, got '-2'"),
    (["eval", "--policies", ","], "argument --policies: must list at least one name"),
    (["eval", "--policies", "ro,zz"], "planexec: error: unknown policy 'zz'"),
    (["eval", "--tasks", "delivery_99"], "planexec: error: suite 'paper' has no task(s) "
                                         "delivery_99"),
    (["eval", "--stochastic", "/missing.toml"], "planexec: error: /missing.toml: file not found"),
    (["eval", "--workers", "0"], "workers: must be an integer >= 1 with the local backend"),
    (["eval", "--time-limit", "nan"], "argument --time-limit: must be a finite number > 0"),
    (["train", "--n-envs", "0"], "planexec train: error: argument --n-envs: must be a positive"),
    (["train", "--timesteps", "-5"], "argument --timesteps: must be a positive integer"),
    (["situated", "--instances", "0"], "argument --instances: must be a positive integer"),
    (["macro-repair", "--domains", "mars"], "--domains: unknown domain(s) mars"),
])
def test_cli_bad_arguments_one_line_exit_2(tmp_path, capsys, argv, message):
    code, err = run_cli(capsys, *argv, "--out", str(tmp_path / "out"))
    assert code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_cli_eval_bad_stochastic_field_one_line_exit_2(tmp_path, capsys):
    path = bad_model(tmp_path, "failure_probability = 0.03", "failure_probability = nan")
    code, err = run_cli(capsys, "eval", "--stochastic", path, "--out", str(tmp_path / "out"))
    assert code == 2
    assert err.strip() == (f"planexec: error: {path}: actions.goto_waypoint.failure_probability:"
                           f" must be a number in [0, 1], got nan")


@pytest.mark.parametrize("change, message", [
    ({"stochastic": "MODEL"}, "actions.goto_waypoint.failure_probability: must be a number in "
                              "[0, 1], got nan"),
    ({"policies": ("ro", "zz")}, "unknown policy 'zz'"),
    ({"policies": ()}, "policies: give at least one policy"),
    ({"tasks": ("delivery_99",)}, "has no task(s) delivery_99"),
    ({"runs": 0}, "runs: must be a positive integer, got 0"),
    ({"plan_time_limit": math.nan}, "plan_time_limit: must be a finite number > 0, got nan"),
])
def test_sweep_checks_its_configuration_before_any_episode(tmp_path, change, message):
    from planexec_env.domains.delivery.suite import load_suite
    from training.evaluate import EvalConfig, run_sweep

    model = bad_model(tmp_path, "failure_probability = 0.03", "failure_probability = nan")
    if change.get("stochastic") == "MODEL":
        change = {"stochastic": model}
    config = EvalConfig(**{"tasks": (load_suite()[0].name,), "runs": 1, **change})
    results = tmp_path / "results.sqlite"
    with pytest.raises(ValueError) as e:
        run_sweep(config, results, progress=False)
    assert message in str(e.value)
    if "stochastic" in change:
        assert str(e.value).startswith(f"{model}: ")
    assert not results.exists()  # nothing ran, nothing was stored


@pytest.mark.parametrize("name", ["ro", "rp"])
def test_baselines_make_accepts_a_gym_made_env(name):
    import gymnasium as gym

    import baselines
    import planexec_env  # noqa: F401  (registers the planexec/... ids)

    env = gym.make("planexec/Dispatch-v0", domain=str(DOMAIN_FILE), problem=str(RUNNING_EXAMPLE))
    assert env.unwrapped is not env
    policy = baselines.make(name, env)
    obs, info = env.reset(seed=0)
    policy.reset()
    for _ in range(500):
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        if terminated or truncated:
            break
    assert terminated and info["success"]


@pytest.mark.parametrize("field, value", [("max_nodes", 0), ("max_nodes", -3),
                                          ("max_props", 0), ("plan_time_limit", 0.0),
                                          ("plan_time_limit", math.inf)])
def test_env_sizes_and_limits_are_checked_at_construction(field, value):
    from planexec_env.envs import make_dispatch_env

    with pytest.raises(ValueError, match=field):
        make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=None,
                          **{field: value})


def test_a_bad_stochastic_model_fails_at_make_not_at_reset(tmp_path):
    from planexec_env.envs import make_dispatch_env
    from planexec_env.sim.model import StochasticModelError

    model = tmp_path / "bad.toml"
    model.write_text("[actions.goto_waypoint]\nfailure_probability = nan\n")
    with pytest.raises(StochasticModelError, match="failure_probability"):
        make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=str(model))


@pytest.mark.parametrize("old, new, field", [
    ('fact = "(machine_on ?m)"', 'fact = "(machine_onn ?m)"', "sensing[0].fact"),
    ('when = "(robot_at ?r ?m)"', 'when = "(robot_att ?r ?m)"', "sensing[0].when"),
    ('literal = "(machine_on ?m)"', 'literal = "(machine_onn ?m)"', "events[0].literal"),
])
def test_a_misspelt_predicate_in_a_stochastic_model_fails_when_the_env_is_made(
        tmp_path, old, new, field):
    """Not at the first reset, and not silently ignored: the file and the field are named."""
    from planexec_env.domains.delivery import STOCHASTIC_FILE
    from planexec_env.envs import make_dispatch_env
    from planexec_env.errors import StochasticModelError

    text = STOCHASTIC_FILE.read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new, 1))
    with pytest.raises(StochasticModelError, match=rf"bad.toml: {re.escape(field)}: unknown "
                                                   r"predicate"):
        make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=str(bad))
