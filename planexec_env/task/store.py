"""Compiled tasks as JSON data, for the on-disk task cache.

Reading a cache file must never run code, so this is not pickle: the encoder writes plain
JSON, and the decoder only ever builds the planexec classes in :data:`CLASSES`, tuples,
dicts, ``str``/``int``/``float``/``bool``/``None`` and numpy arrays of the dtypes in
:data:`DTYPES`. Anything else in a file is a :class:`TaskDecodeError`.

A value is written as

- ``None``, a bool, an int, a str or a finite float: itself;
- a tuple: a JSON array (a Task holds no lists);
- a non-finite float: ``{"$float": "nan" | "inf" | "-inf"}``;
- a dict: ``{"$dict": [[key, value], ...]}``, in insertion order;
- a 1-D index array (int32): ``{"$index": [i, ...]}``;
- another numpy array: ``{"$ndarray": [dtype, shape, base64 of its C-order bytes]}``;
- an instance of a class in :data:`CLASSES`: ``{"$obj": [class name, [field values]]}``, the
  fields in the order the file's ``schema`` lists them: the ``__init__`` fields, and for a
  Task its ``content_hash``. Other derived fields (bitsets, indices) are recomputed.

The file is ``{"format": FORMAT, "version": FORMAT_VERSION, "schema": {class: [fields]},
"task": ...}``; a file whose schema is not the current classes' is rejected.
"""

from __future__ import annotations

import base64
import binascii
import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any, Callable, Dict, List, Tuple, Union

import numpy as np

from .model import INDEX_DTYPE, GroundAction, NumericEffect, SnapAction, Task, TimedLiteral

FORMAT = "planexec-task"
#: Bump when the encoding changes: the loader puts it in the cache key.
FORMAT_VERSION = 1

#: The only classes a file may name.
CLASSES: Dict[str, type] = {cls.__name__: cls for cls in (
    Task, GroundAction, SnapAction, NumericEffect, TimedLiteral)}
#: The fields written for each class: its ``__init__`` fields, and a Task's content hash.
_FIELDS: Dict[str, Tuple[str, ...]] = {
    name: tuple(f.name for f in dataclasses.fields(cls) if f.init)
    for name, cls in CLASSES.items()}
_FIELDS["Task"] += ("content_hash",)

#: The only array dtypes a file may hold (little-endian, no objects).
DTYPES: Dict[str, np.dtype] = {d.str: d for d in map(np.dtype, ("<i4", "<i8", "<f8", "|b1"))}

_NON_FINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


class TaskDecodeError(ValueError):
    """The data is not a task in the current format (corrupt, old, foreign or planted)."""


# --- encoding -------------------------------------------------------------------------------

def _encode(value: Any) -> Any:
    """``value`` as JSON-ready data; TypeError for a type the format does not hold."""
    kind = type(value)
    if value is None or kind in (str, int, bool):
        return value
    if kind is float:
        return value if math.isfinite(value) else {"$float": repr(value)}
    if kind is tuple:
        return [_encode(v) for v in value]
    if kind is dict:
        return {"$dict": [[_encode(k), _encode(v)] for k, v in value.items()]}
    if kind is np.ndarray:
        return _encode_array(value)
    if kind.__name__ in CLASSES and CLASSES[kind.__name__] is kind:
        return {"$obj": [kind.__name__, [_encode(getattr(value, f))
                                         for f in _FIELDS[kind.__name__]]]}
    raise TypeError(f"cannot store a {kind.__module__}.{kind.__qualname__} in a task file")


def _encode_array(array: np.ndarray) -> dict:
    if array.dtype == INDEX_DTYPE and array.ndim == 1:
        return {"$index": array.tolist()}
    if array.dtype.str not in DTYPES:
        raise TypeError(f"cannot store a numpy array of dtype {array.dtype} in a task file")
    data = base64.b64encode(np.ascontiguousarray(array).tobytes()).decode("ascii")
    return {"$ndarray": [array.dtype.str, list(array.shape), data]}


def _schema() -> Dict[str, List[str]]:
    return {name: list(fields) for name, fields in _FIELDS.items()}


def encode_task(task: Task) -> bytes:
    """The task file's bytes (strict JSON: no NaN or Infinity literals)."""
    document = {"format": FORMAT, "version": FORMAT_VERSION, "schema": _schema(),
                "task": _encode(task)}
    return json.dumps(document, allow_nan=False, separators=(",", ":")).encode()


# --- decoding -------------------------------------------------------------------------------
# The JSON parser calls _hook on every object, innermost first: each tagged object becomes its
# value as soon as it is read, and _tuples turns the arrays within a value into tuples.

class _Untagged(dict):
    """A JSON object without a tag: the document or its schema, never a value in a task."""


def _hook(data: Dict[str, Any]) -> Any:
    """A tagged JSON object as its value; other objects as :class:`_Untagged`."""
    if len(data) == 1:
        (tag, payload), = data.items()
        if tag.startswith("$"):
            decoder = _TAGS.get(tag)
            if decoder is None:
                raise TaskDecodeError(f"unknown tag {_excerpt(tag)}")
            return decoder(payload)
    return _Untagged(data)


_LEAVES = frozenset((str, int, float, bool, type(None), np.ndarray, *CLASSES.values()))


def _tuples(value: Any) -> Any:
    """``value`` with every list in it a tuple; TaskDecodeError for an untagged object."""
    kind = type(value)
    if kind is list:
        return tuple([v if type(v) in _LEAVES else _tuples(v) for v in value])
    if kind is _Untagged:
        raise TaskDecodeError(f"unexpected JSON object {_excerpt(dict(value))}")
    return value


def _decode_float(payload: Any) -> float:
    if type(payload) is not str or payload not in _NON_FINITE:
        raise TaskDecodeError(f"bad $float {_excerpt(payload)}")
    return _NON_FINITE[payload]


def _decode_dict(payload: Any) -> dict:
    if type(payload) is not list or any(type(p) is not list or len(p) != 2 for p in payload):
        raise TaskDecodeError("a $dict holds [key, value] pairs")
    try:
        return {_tuples(k): _tuples(v) for k, v in payload}
    except TypeError as e:  # an unhashable key
        raise TaskDecodeError(f"bad $dict key: {e}") from None


def _decode_array(payload: Any) -> np.ndarray:
    try:
        if type(payload) is not list:
            raise TypeError("not a list")
        dtype_name, shape, data = payload
        dtype = DTYPES[dtype_name]
        raw = bytearray(base64.b64decode(data, validate=True))  # bytearray: a writable array
        if type(shape) is not list or any(type(n) is not int or n < 0 for n in shape):
            raise TypeError("bad shape")
        return np.frombuffer(raw, dtype=dtype).reshape(shape)
    except (TypeError, ValueError, KeyError, binascii.Error) as e:
        raise TaskDecodeError(f"bad $ndarray {_excerpt(payload)}: {e}") from None


def _decode_index(payload: Any) -> np.ndarray:
    if type(payload) is not list or any(type(i) is not int for i in payload):
        raise TaskDecodeError(f"bad $index {_excerpt(payload)}")
    try:
        return np.array(payload, dtype=INDEX_DTYPE)
    except OverflowError:
        raise TaskDecodeError(f"bad $index {_excerpt(payload)}") from None


def _decode_object(payload: Any) -> Any:
    if type(payload) is not list or len(payload) != 2 or type(payload[1]) is not list:
        raise TaskDecodeError(f"bad $obj {_excerpt(payload)}")
    name, values = payload
    cls = CLASSES.get(name) if type(name) is str else None
    if cls is None:
        raise TaskDecodeError(f"unknown class {_excerpt(name)}")
    if len(values) != len(_FIELDS[name]):
        raise TaskDecodeError(f"{name} with {len(values)} fields, expected {len(_FIELDS[name])}")
    args = [v if type(v) in _LEAVES else _tuples(v) for v in values]
    try:
        return _restore_task(args) if cls is Task else cls(*args)
    except Exception as e:  # a constructor fed wrong data fails in any way
        raise TaskDecodeError(f"cannot build a {name}: {type(e).__name__}: {e}") from None


def _restore_task(values: List[Any]) -> Task:
    """A Task from its fields and stored content hash, built as unpickling builds one (its
    constructor would spend a third of the load time recomputing the hash)."""
    state = dict(zip(_FIELDS["Task"], values))
    if type(state["content_hash"]) is not str:
        raise TypeError("the content hash is not a string")
    task = Task.__new__(Task)
    task.__setstate__(state)
    return task


_TAGS: Dict[str, Callable[[Any], Any]] = {
    "$float": _decode_float, "$dict": _decode_dict, "$ndarray": _decode_array,
    "$index": _decode_index, "$obj": _decode_object}


def _excerpt(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _reject_constant(name: str) -> None:
    raise TaskDecodeError(f"non-standard JSON constant {name}")


def decode_task(data: Union[bytes, str]) -> Task:
    """The task that :func:`encode_task` wrote; TaskDecodeError for anything else."""
    try:
        document = json.loads(data, object_hook=_hook, parse_constant=_reject_constant)
        return _checked(document)
    except TaskDecodeError:
        raise
    except (ValueError, TypeError, RecursionError) as e:  # not JSON, not UTF-8, too deep...
        raise TaskDecodeError(f"not a task file: {type(e).__name__}: {e}") from None


def _checked(document: Any) -> Task:
    """The task in a decoded document, after checking its header."""
    if type(document) is not _Untagged or document.get("format") != FORMAT:
        raise TaskDecodeError("not a planexec task file")
    version = document.get("version")
    if type(version) is not int or version != FORMAT_VERSION:
        raise TaskDecodeError(f"format version {_excerpt(version)}, expected {FORMAT_VERSION}")
    if document.get("schema") != _schema():
        raise TaskDecodeError("written for other planexec classes (the model changed)")
    task = document.get("task")
    if type(task) is not Task:
        raise TaskDecodeError(f"the file holds a {type(task).__name__}, not a Task")
    return task


# --- files ----------------------------------------------------------------------------------

def write_task(path: Path, task: Task) -> None:
    """Writes the task file atomically: a reader sees the old file or the whole new one."""
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    try:
        tmp.write_bytes(encode_task(task))
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def read_task(path: Path) -> Task:
    """The task in a file written by :func:`write_task`; OSError or TaskDecodeError."""
    return decode_task(Path(path).read_bytes())


__all__: List[str] = ["CLASSES", "DTYPES", "FORMAT", "FORMAT_VERSION", "TaskDecodeError",
                      "decode_task", "encode_task", "read_task", "write_task"]
