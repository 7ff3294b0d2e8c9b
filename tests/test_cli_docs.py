"""The documented command line is the parsers': docs/index.md's listing names every subcommand
and every flag of planexec_env/cli.py and no other (and each flag's choices where it lists
them), and every ``planexec CMD --flag`` line elsewhere in README.md and docs/ names flags
that exist (in code blocks and inline code alike)."""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Dict, List, Set

from planexec_env.cli import build_parser

ROOT = Path(__file__).resolve().parent.parent
LISTING = ROOT / "docs" / "index.md"
FLAG = re.compile(r"--[a-z][a-z0-9-]*")
#: ``--flag a|b|c``: a flag with its choices
CHOICES = re.compile(r"(--[a-z][a-z0-9-]*)[ =]([A-Za-z0-9_.-]+(?:\|[A-Za-z0-9_.-]+)+)")


def subcommands() -> Dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def parser_flags(parser: argparse.ArgumentParser) -> Dict[str, object]:
    """``{--flag: its choices or None}``, help left out."""
    return {s: a.choices for a in parser._actions if not isinstance(a, argparse._HelpAction)
            for s in a.option_strings if s.startswith("--")}


def command_lines(text: str) -> List[tuple]:
    """``(subcommand, text)`` of each ``planexec CMD ...`` entry in the text's ``` blocks
    (not python ones), its continuation lines (indented) joined, comments cut."""
    out: List[tuple] = []
    for block in re.findall(r"^```[ \t]*\n(.*?)^```", text, re.S | re.M):
        for line in block.splitlines():
            code = line.split("#", 1)[0].rstrip()
            m = re.match(r"planexec ([a-z][a-z-]*)\b(.*)", code)
            if m:
                out.append((m.group(1), m.group(2)))
            elif out and line.startswith(" ") and code.strip():
                out[-1] = (out[-1][0], out[-1][1] + " " + code.strip())
            elif not code.strip() and line.startswith(" "):
                continue
            else:
                out.append(("", ""))  # a line of something else ends an entry
    return [(cmd, body) for cmd, body in out if cmd]


def inline_commands(text: str) -> List[tuple]:
    """``(subcommand, text)`` of each inline code span ``planexec CMD ...`` of the text
    (one that wraps across lines included), outside the ``` blocks."""
    prose = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    return [(m.group(1), m.group(2).replace("\n", " "))
            for m in re.finditer(r"`planexec ([a-z][a-z-]*)\b([^`]*)`", prose)]


def listing() -> str:
    text = LISTING.read_text()
    start = text.index("## Command line")
    return text[start:text.index("\n## ", start + 1)]


def test_the_listing_has_every_subcommand_and_flag_and_no_other():
    documented: Dict[str, Set[str]] = {}
    for cmd, body in command_lines(listing()):
        documented.setdefault(cmd, set()).update(FLAG.findall(body))
    commands = subcommands()
    assert sorted(documented) == sorted(commands)
    for name, parser in commands.items():
        flags = set(parser_flags(parser))
        assert documented[name] == flags, (
            f"planexec {name}: undocumented {sorted(flags - documented[name])}, documented but "
            f"not parsed {sorted(documented[name] - flags)}")


def test_the_listed_choices_are_the_parsers():
    commands = subcommands()
    listed = 0
    for cmd, body in command_lines(listing()):
        flags = parser_flags(commands[cmd])
        for flag, values in CHOICES.findall(body):
            choices = flags[flag]
            if choices is None:  # a free value shown by example (``--tables 1,2,3``)
                continue
            listed += 1
            assert set(values.split("|")) == set(choices), (cmd, flag, values, choices)
        for flag, choices in flags.items():  # a flag with choices shows them all
            if choices is not None and flag in body:
                assert re.search(re.escape(flag) + r"[ =][^ \]]*\|", body), (cmd, flag)
    assert listed >= 8


def test_every_documented_command_line_names_real_flags():
    commands = subcommands()
    pages = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
    seen = 0
    for page in pages:
        text = page.read_text()
        for cmd, body in command_lines(text) + inline_commands(text):
            assert cmd in commands, f"{page.name}: planexec {cmd} is no subcommand"
            unknown = set(FLAG.findall(body)) - set(parser_flags(commands[cmd]))
            assert not unknown, f"{page.name}: planexec {cmd} has no {sorted(unknown)}"
            seen += 1
    assert seen >= 40


def test_the_reader_sees_a_flag_that_is_missing():
    """The checks' own parser: a listing without --problems, or with a made-up flag, differs."""
    text = "```\nplanexec situated [--tables 1,2,3] [--robots 2,3,4]\n" \
           "                  [--bogus X]  # paper 001\nnot a command --seed\n```\n"
    ((cmd, body),) = command_lines(text)
    assert cmd == "situated" and set(FLAG.findall(body)) == {"--tables", "--robots", "--bogus"}
    assert set(FLAG.findall(body)) != set(parser_flags(subcommands()["situated"]))
