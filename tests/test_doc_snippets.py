"""Every ```python block of README.md and docs/*.md runs, from a directory outside the
repository, with an empty cache: the snippets use the package's files, not paths relative to
a checkout.

A page's blocks run in order in one fresh process and share one namespace (a later block may
use an earlier block's ``env``), as a reader pasting them into one session would. A block
preceded by ``<!-- not run: REASON -->`` is skipped; the reason must be given, and the set
stays tiny. ``docs/libraries.md`` has its own runner (tests/test_libraries.py).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md"] + sorted(p for p in (ROOT / "docs").glob("*.md")
                                      if p.name != "libraries.md")
#: ```python blocks, each optionally preceded by a not-run marker (an html comment)
BLOCK = re.compile(r"(?:^<!--\s*not run:(?P<reason>[^\n]*?)-->\s*\n)?^```python[ \t]*\n"
                   r"(?P<code>.*?)^```", re.S | re.M)
#: the blocks that may be marked not run, at most
MAX_NOT_RUN = 2

RUNNER = """
import json, sys, time
blocks = json.load(open(sys.argv[1]))
namespace = {"__name__": "__main__"}
for block in blocks:
    began = time.perf_counter()
    exec(compile(block["code"], block["where"], "exec"), namespace)
    print(f"--- {block['where']} ran in {time.perf_counter() - began:.1f} s", flush=True)
"""


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """One empty cache for the pages (what a reader's first session starts from)."""
    return tmp_path_factory.mktemp("snippet-cache")


def blocks(page: Path):
    """``[(line, code, reason)]`` of a page's python blocks (reason None: run it)."""
    text = page.read_text()
    out = []
    for m in BLOCK.finditer(text):
        line = text.count("\n", 0, m.start("code")) + 1
        reason = m.group("reason")
        out.append((line, m.group("code"), None if reason is None else reason.strip()))
    return out


def _name(page: Path) -> str:
    return str(page.relative_to(ROOT))


def test_the_block_parser_sees_every_python_fence():
    for page in PAGES:
        text = page.read_text()
        assert len(blocks(page)) == len(re.findall(r"^```python", text, re.M)), _name(page)


def test_not_run_blocks_are_few_and_say_why():
    skipped = [(_name(p), line, reason) for p in PAGES for line, _, reason in blocks(p)
               if reason is not None]
    assert all(reason for _, _, reason in skipped), skipped
    assert len(skipped) <= MAX_NOT_RUN, skipped


@pytest.mark.parametrize("page", [p for p in PAGES if any(r is None for *_, r in blocks(p))],
                         ids=_name)
def test_the_pages_snippets_run_from_outside_the_repository(page, tmp_path, cache):
    work = tmp_path / "work"
    work.mkdir()
    assert ROOT not in work.resolve().parents
    runnable = [{"where": f"{_name(page)}:{line}", "code": code}
                for line, code, reason in blocks(page) if reason is None]
    (tmp_path / "blocks.json").write_text(json.dumps(runnable))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(PLANEXEC_CACHE_DIR=str(cache), MPLBACKEND="Agg",
               PYTHONPATH=str(ROOT))  # the package under test, as installed (editable)
    result = subprocess.run([sys.executable, "-c", RUNNER, str(tmp_path / "blocks.json")],
                            cwd=work, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, (result.stdout[-3000:] + result.stderr[-6000:])
    assert result.stdout.count("--- ") == len(runnable)
    print(result.stdout)
