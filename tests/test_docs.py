"""The documentation: the mkdocs site builds with --strict, and README.md stays a short front
page."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
MAX_README_LINES = 250

# what README.md starts with, after its title: the two commands and the sentence after them
README_START = """```
make run     # creates .venv, installs everything, runs the main job
make test    # creates .venv, installs everything, runs the test suite
```

Nothing else is needed on a fresh machine with Python 3.11 (torch is installed first as
`torch==2.13.0`, the CPU build).
"""


def test_mkdocs_build_strict(tmp_path):
    pytest.importorskip("mkdocs", reason="mkdocs is not installed (pip install -e '.[docs]')")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet",
         "--config-file", str(ROOT / "mkdocs.yml"), "--site-dir", str(tmp_path / "site")],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    for page in ("index.html", "delivery-v0/index.html", "dispatch-v0/index.html",
                 "architecture/index.html", "assets/running_example.png"):
        assert (tmp_path / "site" / page).is_file(), page
    # mkdocstrings rendered the env's manual (the class docstring) into its card
    card = (tmp_path / "site" / "dispatch-v0" / "index.html").read_text()
    assert "planexec_env.envs.dispatch.DispatchEnv" in card
    assert "Observation Space" in card


def test_readme_is_a_short_front_page():
    text = README.read_text()
    lines = text.splitlines()
    assert len(lines) <= MAX_README_LINES, f"README.md has {len(lines)} lines"
    assert lines[0].startswith("# "), "README.md starts with its title"
    assert "\n".join(lines[1:]).lstrip("\n").startswith(README_START), (
        "README.md must start with the `make run` / `make test` block and the sentence after it")
    assert "../" not in text, "README.md names a path outside the repository"


def test_readme_links_exist():
    text = README.read_text()
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    assert targets, "README.md links into docs/"
    missing = [t for t in targets if "://" not in t and not (ROOT / t).exists()]
    assert not missing, f"README.md links to missing files: {missing}"
