"""Model files without pickle: one ``.npz`` holding a versioned JSON header and named numpy arrays.

Every saved model of the project (the cascade network, the stochastic similarity, the HCS and BC
agents, the RL observation normalisation) is one such file. The ``header`` entry is a JSON object
carrying ``format`` (a name such as ``hcs-gym/bc-agent``) and ``format_version`` beside the model's
own fields; every other entry is a named array of numbers, booleans or text.

:func:`write_model_file` writes a temporary file beside the target and renames it, so a failed save
leaves an existing file intact. :func:`read_model_file` reads with ``allow_pickle=False`` and refuses
a missing, damaged or foreign file, a header that is not a JSON object, a file of another format
version or one without the arrays the caller requires, with the caller's error class and a message
naming the file. A model stored inside another's file keeps its header under a key of the outer
header and its arrays under a prefix (:func:`with_prefix`, :func:`under_prefix`).
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.lib.npyio import NpzFile

HEADER_ENTRY = "header"
"""The npz entry holding the JSON header."""
_STORABLE_KINDS = "biufU"
"""numpy dtype kinds a model file stores: bool, integers, floats, text (never objects)."""


class ModelFileError(ValueError):
    """A saved model file is missing, damaged, foreign, or of another format version (names the file)."""


def write_model_file(
    path: str | os.PathLike[str],
    format_name: str,
    format_version: int,
    header: Mapping[str, Any],
    arrays: Mapping[str, np.ndarray],
    error: type[ValueError] = ModelFileError,
) -> Path:
    """Write ``header`` (JSON-able; ``format`` and ``format_version`` are added) and ``arrays`` to
    ``path`` atomically (module docstring); returns the path. ValueError for an array of objects or
    one named ``header``; ``error`` when the directory cannot be written."""
    path = Path(path)
    if HEADER_ENTRY in arrays:
        raise ValueError(f"cannot save {path}: an array may not be called {HEADER_ENTRY!r}")
    for name, array in arrays.items():
        if not isinstance(array, np.ndarray) or array.dtype.kind not in _STORABLE_KINDS:
            kind = type(array).__name__ if not isinstance(array, np.ndarray) else f"dtype {array.dtype}"
            raise ValueError(f"cannot save {path}: {name} is not an array of numbers or text ({kind})")
    record = json.dumps({**header, "format": format_name, "format_version": format_version})
    directory = path.parent if str(path.parent) else Path(".")
    try:
        descriptor, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    except OSError as problem:
        raise error(f"{path}: cannot write there ({problem})") from problem
    try:
        with os.fdopen(descriptor, "wb") as handle:
            np.savez_compressed(handle, allow_pickle=False, **{HEADER_ENTRY: np.array(record)}, **arrays)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def read_model_file(
    path: str | os.PathLike[str],
    format_name: str,
    format_version: int,
    error: type[ValueError] = ModelFileError,
    what: str = "model",
    required: Iterable[str] = (),
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(header, arrays) of a file written by :func:`write_model_file` with this format name and
    version and holding every ``required`` array; otherwise ``error`` naming the file (``what``
    names the kind of file in messages)."""
    path = Path(path)
    if not path.is_file():
        raise error(f"{path}: no such {what} file")
    try:
        data = np.load(path, allow_pickle=False)
        if not isinstance(data, NpzFile):
            raise ValueError("one array, not an npz archive")
        with data:
            text = str(data[HEADER_ENTRY]) if HEADER_ENTRY in data.files else None
            arrays = {name: np.array(data[name]) for name in data.files if name != HEADER_ENTRY}
        header = None if text is None else json.loads(text)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as problem:  # JSON errors are ValueErrors
        raise error(f"{path}: not a readable {what} file ({problem})") from problem
    if text is None:
        raise error(f"{path}: not a {what} file (missing its {HEADER_ENTRY!r} entry)")
    if not isinstance(header, dict):
        kind = type(header).__name__
        raise error(f"{path}: not a {what} file (its header is a JSON {kind}, not an object)")
    if header.get("format") != format_name:
        raise error(f"{path}: not a {what} file (format {header.get('format')!r}, expected {format_name!r})")
    if header.get("format_version") != format_version:
        raise error(
            f"{path}: {what} format version {header.get('format_version')!r}, but this version of hcs-gym "
            f"reads format version {format_version}"
        )
    missing = [name for name in required if name not in arrays]
    if missing:
        raise error(f"{path}: damaged {what} file, missing {missing}")
    return header, arrays


def with_prefix(prefix: str, arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``arrays`` renamed ``prefix/name``, to store one model's arrays inside another's file."""
    return {f"{prefix}/{name}": array for name, array in arrays.items()}


def under_prefix(prefix: str, arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays stored by :func:`with_prefix` under ``prefix``, with their own names."""
    start = f"{prefix}/"
    return {name[len(start) :]: array for name, array in arrays.items() if name.startswith(start)}
