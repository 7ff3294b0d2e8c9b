"""Reading PDDL files into a compiled Task, with clear errors and an on-disk cache."""

from __future__ import annotations

import functools
import hashlib
import os
import re
import warnings
from pathlib import Path
from typing import Dict, Iterable, Optional, Tuple, Union

from ..errors import PDDLError, PDDLSyntaxError, PDDLUnknownSymbolError, PDDLUnsupportedError
from .grounding import compile_problem
from .model import Task
from .store import FORMAT_VERSION, TaskDecodeError, read_task, write_task

#: Bump when the compiled format changes: cached tasks of another version are recompiled.
#: (The cache key also holds the file format's :data:`~.store.FORMAT_VERSION`.)
COMPILER_VERSION = "2"

SUPPORTED_REQUIREMENTS = frozenset({
    ":strips", ":typing", ":negative-preconditions", ":equality", ":durative-actions",
    ":duration-inequalities", ":numeric-fluents", ":fluents", ":timed-initial-literals",
    ":action-costs",
})

PathLike = Union[str, os.PathLike]


def cache_dir() -> Path:
    """Where compiled tasks are cached: ``$PLANEXEC_CACHE_DIR`` or ``~/.cache/planexec``."""
    root = os.environ.get("PLANEXEC_CACHE_DIR") or os.path.join(
        os.path.expanduser("~"), ".cache", "planexec")
    return Path(root)


def _read(path: PathLike) -> str:
    try:
        return Path(path).read_text()
    except FileNotFoundError:
        raise PDDLError("file not found", str(path)) from None
    except (OSError, UnicodeDecodeError) as e:
        raise PDDLError(f"cannot read file: {e}", str(path)) from None


def check_requirements(text: str, file: str) -> None:
    """Rejects requirements that planexec does not compile, naming the line."""
    match = re.search(r"\(\s*:requirements([^)]*)\)", text, re.IGNORECASE)
    if not match:
        return
    for req in re.finditer(r"\S+", match.group(1)):
        name = req.group(0).lower()
        if name not in SUPPORTED_REQUIREMENTS:
            line = text.count("\n", 0, match.start(1) + req.start()) + 1
            raise PDDLUnsupportedError(
                f"unsupported requirement {name} (supported: "
                f"{' '.join(sorted(SUPPORTED_REQUIREMENTS))})", file, line)


def _check_balanced(text: str, file: str) -> None:
    line, opened = 1, []
    in_comment = False
    for ch in text:
        if in_comment:
            if ch == "\n":
                in_comment = False
                line += 1
            continue
        if ch == ";":
            in_comment = True
        elif ch == "\n":
            line += 1
        elif ch == "(":
            opened.append(line)
        elif ch == ")":
            if not opened:
                raise PDDLSyntaxError("unmatched ')'", file, line)
            opened.pop()
    if opened:
        raise PDDLSyntaxError("unbalanced parentheses: '(' opened here is never closed",
                              file, opened[0])


_LINE_PATTERNS = (r"line:\s*(\d+)", r"line\s+(\d+)", r"line:(\d+)")


def _translate(error: Exception, file: str) -> PDDLError:
    """A unified-planning / pyparsing exception as a PDDLError naming the file and line."""
    text = str(error).strip().replace("\n", " ")
    line = getattr(error, "lineno", None)
    if not isinstance(line, int):
        line = None
        for pattern in _LINE_PATTERNS:
            m = re.search(pattern, text)
            if m:
                line = int(m.group(1))
                break
    msg = getattr(error, "msg", None) if type(error).__module__.startswith("pyparsing") else None
    if msg:
        return PDDLSyntaxError(f"syntax error: {msg}", file, line)
    lowered = text.lower()
    unknown = ("undefined", "not able to handle", "invalid expression", "not found", "unknown")
    if any(u in lowered for u in unknown):
        text = re.sub(r"\.?\s*(Error )?[Ff]rom line.*$", "", text)
        text = re.sub(r"\s*found at line.*$", "", text)
        return PDDLUnknownSymbolError(f"unknown symbol: {text}", file, line)
    return PDDLError(text, file, line)


def _blank_comments(text: str) -> str:
    """``text`` with each ``;`` comment replaced by spaces: same offsets, same lines."""
    return re.sub(r";[^\n]*", lambda m: " " * len(m.group(0)), text)


_DOMAIN_DEFINITION = re.compile(r"\(\s*define\s*\(\s*domain\s+([^\s()]+)\s*\)", re.IGNORECASE)
_DOMAIN_CLAUSE = re.compile(r"\(\s*:domain\s+([^\s()]+)\s*\)", re.IGNORECASE)


def check_domain_name(domain_text: str, problem_text: str, problem_file: str) -> None:
    """Rejects a problem whose ``(:domain NAME)`` is not the domain file's name (names are
    case-insensitive), naming the clause's line; does nothing when either name is missing
    (the parser reports that)."""
    defined = _DOMAIN_DEFINITION.search(_blank_comments(domain_text))
    declared = _DOMAIN_CLAUSE.search(_blank_comments(problem_text))
    if not defined or not declared:
        return
    if declared.group(1).lower() != defined.group(1).lower():
        line = problem_text.count("\n", 0, declared.start()) + 1
        raise PDDLError(f"problem declares domain '{declared.group(1)}' but the domain file "
                        f"defines '{defined.group(1)}'", problem_file, line)


@functools.lru_cache(maxsize=8)
def _domain_parses(domain_text: str) -> bool:
    """Parses a domain alone (so that its errors name the domain file), once per text."""
    _parse_texts(domain_text, None)
    return True


@functools.lru_cache(maxsize=64)
def up_problem(domain_text: str, problem_text: str):
    """unified-planning's Problem of two PDDL texts, parsed once per process (the compile and
    the validation of a task's plans share it; read it, never change it)."""
    return _parse_texts(domain_text, problem_text)


def _parse_texts(domain_text: str, problem_text: Optional[str]):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # unified-planning (0.5 s) loads with the first parse: a cached task never needs it
        from unified_planning.io import PDDLReader

        return PDDLReader().parse_problem_string(
            domain_text.lstrip("\ufeff"),
            None if problem_text is None else problem_text.lstrip("\ufeff"))


def parse_up_problem(domain_file: PathLike, problem_file: PathLike):
    """Parses the two files with unified-planning's PDDLReader; PDDLError on bad input."""
    domain_file, problem_file = str(domain_file), str(problem_file)
    domain_text, problem_text = _read(domain_file), _read(problem_file)
    for text, file in ((domain_text, domain_file), (problem_text, problem_file)):
        _check_balanced(text, file)
    check_requirements(domain_text, domain_file)
    check_domain_name(domain_text, problem_text, problem_file)
    try:
        _domain_parses(domain_text)
    except Exception as e:  # the parser raises pyparsing, SyntaxError, UPException...
        raise _translate(e, domain_file) from None
    try:
        problem = up_problem(domain_text, problem_text)
    except Exception as e:
        raise _translate(e, problem_file) from None
    return problem, domain_text, problem_text


def compile_files(domain_file: PathLike, problem_file: PathLike,
                  dynamic: Iterable[str] = ()) -> Task:
    """Parses and compiles without the cache."""
    problem, domain_text, problem_text = parse_up_problem(domain_file, problem_file)
    return compile_problem(problem, domain_file=str(domain_file), problem_file=str(problem_file),
                           domain_pddl=domain_text, problem_pddl=problem_text, dynamic=dynamic)


def _cache_key(domain_text: str, problem_text: str, dynamic: Tuple[str, ...]) -> str:
    h = hashlib.sha256()
    for part in (COMPILER_VERSION, f"json{FORMAT_VERSION}", domain_text, problem_text,
                 ",".join(dynamic)):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def _read_cached(path: Path) -> Optional[Task]:
    """The task cached in ``path``; None, with a warning naming the file, when it does not
    decode (corrupt, of another version, planted): the caller recompiles and overwrites it."""
    try:
        return read_task(path)
    except FileNotFoundError:
        return None
    except (OSError, TaskDecodeError) as e:
        warnings.warn(f"ignoring the cached task {path}: {e}; recompiling", stacklevel=3)
        return None


#: tasks this process decoded or compiled, by (cache folder, key, paths), with their cache
#: file's signature: envs built one after another (a training run builds the suite's, the
#: pool's and the evaluation's) decode each file once; a file changed since is read again
_LOADED: Dict[Tuple[str, str, str, str], Tuple[object, Task]] = {}
_LOADED_MAX = 1024


def load_task(domain_file: PathLike, problem_file: PathLike, *, dynamic: Iterable[str] = (),
              use_cache: bool = True, cache: Optional[Path] = None) -> Task:
    """The compiled Task of a domain and problem file, compiled once and cached on disk.

    The cache key is the content of both files (not their paths or times), the ``dynamic``
    predicates, :data:`COMPILER_VERSION` and the file format's version. Cache files are JSON
    data (:mod:`.store`), never code; one that does not decode is recompiled, with a warning.
    """
    dynamic = tuple(sorted(d.lower() for d in dynamic))
    if not use_cache:
        return compile_files(domain_file, problem_file, dynamic)
    domain_text, problem_text = _read(domain_file), _read(problem_file)
    check_domain_name(domain_text, problem_text, str(problem_file))
    folder = (cache or cache_dir()) / "tasks"
    key = _cache_key(domain_text, problem_text, dynamic)
    memo = (str(folder), key, str(domain_file), str(problem_file))
    path = folder / (key + ".json")
    hit = _LOADED.get(memo)
    if hit is not None and hit[0] == _signature(path):  # the file is as this process left it
        return hit[1]
    task = _read_cached(path)
    if task is not None:
        object.__setattr__(task, "source", (str(domain_file), str(problem_file)))
    else:
        task = compile_files(domain_file, problem_file, dynamic)
        folder.mkdir(parents=True, exist_ok=True)
        write_task(path, task)
    if len(_LOADED) >= _LOADED_MAX:
        _LOADED.clear()
    _LOADED[memo] = (_signature(path), task)
    return task


def _signature(path: Path) -> Optional[Tuple[int, int, int]]:
    """What tells a cache file apart from a later one at the same path (None: no file)."""
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size, st.st_ino
