"""Results that are a function of their inputs, kept on disk between runs (JSON).

A training run starts by computing things that do not change between runs with the same
code and tasks: the suite's layout and the baselines' scores on the validation pool. They are
deterministic (the planners and RO are bounded by effort), so they are computed once and
read back, keyed by the inputs' contents and the code digest
(:func:`training.evaluate.code_sha`).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any, Callable, Iterable

from planexec_env.task.loader import cache_dir

from .evaluate import code_sha


def _folder(kind: str) -> Path:
    path = cache_dir() / "training" / kind
    path.mkdir(parents=True, exist_ok=True)
    return path


def file_digest(paths: Iterable[str]) -> str:
    """A digest of the files' contents (not their names), in order."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(Path(path).read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


def remembered(kind: str, key: Any, compute: Callable[[], Any]) -> Any:
    """``compute()``, or its JSON result from an earlier call with the same ``key`` (any
    JSON-able value) and the same code. A file that cannot be read is computed again."""
    text = json.dumps([code_sha(), key], sort_keys=True, default=str)
    path = _folder(kind) / f"{hashlib.sha256(text.encode()).hexdigest()}.json"
    try:
        return json.loads(path.read_text())["value"]
    except (OSError, ValueError, KeyError, TypeError):
        pass
    value = compute()
    temporary = path.with_suffix(f".{os.getpid()}.tmp")
    temporary.write_text(json.dumps({"key": text, "value": value}))
    os.replace(temporary, path)
    return value
