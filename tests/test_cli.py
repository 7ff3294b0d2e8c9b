"""The ``planexec`` command: every subcommand's help, and ``planexec plan`` end to end."""

import subprocess
import sys

import pytest

from planexec_env.cli import build_parser, main
from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE

COMMANDS = ("plan", "suite", "eval", "dataset", "train", "situated", "macro-repair",
            "repair-tree", "table", "leaderboard")


def test_the_parser_has_exactly_these_commands():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert set(sub.choices) == set(COMMANDS)


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_help(command, capsys):
    with pytest.raises(SystemExit) as e:
        main([command, "--help"])
    assert e.value.code == 0
    out, err = capsys.readouterr()
    assert out.startswith(f"usage: planexec {command}") and err == ""
    assert "--help" in out


def test_top_level_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert all(command in out for command in COMMANDS)


def test_plan_prints_a_plan_that_validates():
    from planexec_env.planning import TimeTriggeredPlan
    from planexec_env.planning.validate import validate
    from planexec_env.task import load_task

    proc = subprocess.run([sys.executable, "-m", "planexec_env.cli", "plan", str(DOMAIN_FILE),
                           str(RUNNING_EXAMPLE)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith("; task ") and lines[1].startswith("; planner ")
    assert lines[-1] == "; valid: yes"
    # the printed steps, read back, are a plan of the task that unified-planning accepts
    plan = TimeTriggeredPlan.from_text(proc.stdout, "planexec plan")
    assert len(plan) == len(lines) - 3 > 0
    task = load_task(DOMAIN_FILE, RUNNING_EXAMPLE)
    check = validate(task, plan)
    assert check.valid, check.reason
    assert f"makespan {plan.makespan:.3f}" in lines[1]
