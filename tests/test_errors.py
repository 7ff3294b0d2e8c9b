"""Bad PDDL gives a PDDLError naming the file and line; the CLI prints one line, exits 2."""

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
