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
import math
import os
import tempfile
import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.lib.npyio import NpzFile

from hcs_gym.limits import check_memory

HEADER_ENTRY = "header"
"""The npz entry holding the JSON header."""
_STORABLE_KINDS = "biufU"
"""numpy dtype kinds a model file stores: bool, integers, floats, text (never objects)."""


class ModelFileError(ValueError):
    """A saved model file is missing, damaged, foreign, or of another format version (names the file)."""


ZIP_MAGIC = b"PK\x03\x04"
"""The first bytes of every npz archive (a zip file's local header)."""
NPY_MAGIC = b"\x93NUMPY"
"""The first bytes of a lone .npy array."""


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
    format_version: int | tuple[int, ...],
    error: type[ValueError] = ModelFileError,
    what: str = "model",
    required: Iterable[str] = (),
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(header, arrays) of a file written by :func:`write_model_file` with this format name and
    version (or one of these versions, the newest last) and holding every ``required`` array;
    otherwise ``error`` naming the file (``what`` names the kind of file in messages)."""
    path = Path(path)
    versions = (format_version,) if isinstance(format_version, int) else tuple(format_version)
    if not path.is_file():
        raise error(f"{path}: no such {what} file")
    try:
        with path.open("rb") as file:
            start = file.read(len(NPY_MAGIC))
        if start.startswith(NPY_MAGIC):
            raise ValueError("one array, not an npz archive")
        if not start.startswith(ZIP_MAGIC):  # numpy would call any other file "pickled data"
            raise ValueError(f"not an npz archive: it starts with {start!r}")
        data = np.load(path, mmap_mode="r", allow_pickle=False)  # a lone .npy is mapped, not read
        if not isinstance(data, NpzFile):
            raise ValueError("one array, not an npz archive")
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as problem:
        raise error(f"{path}: not a readable {what} file ({problem})") from problem
    with data:
        try:
            declared = declared_bytes(data)
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as problem:
            raise error(f"{path}: not a readable {what} file ({problem})") from problem
        try:
            check_memory(declared, f"{path}: loading this {what} file", "the array sizes its entries declare")
        except ValueError as problem:
            raise error(str(problem)) from None
        try:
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
    if header.get("format_version") not in versions:
        older = f" (and older {', '.join(str(v) for v in versions[:-1])})" if len(versions) > 1 else ""
        raise error(
            f"{path}: {what} format version {header.get('format_version')!r}, but this version of hcs-gym "
            f"reads format version {versions[-1]}{older}"
        )
    missing = [name for name in required if name not in arrays]
    if missing:
        raise error(f"{path}: damaged {what} file, missing {missing}")
    return header, arrays


def declared_bytes(data: NpzFile) -> int:
    """Bytes the entries of an npz archive declare in their ``.npy`` headers (read without loading
    them); ValueError for an entry that is not an ``.npy`` array."""
    readers = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
    total = 0
    for member in data.zip.namelist():
        with data.zip.open(member) as handle:
            version = np.lib.format.read_magic(handle)
            if version not in readers:
                raise ValueError(f"entry {member} is an .npy file of version {version}, not 1.0 or 2.0")
            shape, _, dtype = readers[version](handle)
        total += math.prod(shape) * dtype.itemsize
    return total


def check_array(
    arrays: Mapping[str, np.ndarray],
    name: str,
    shape: tuple[int, ...],
    path: str | os.PathLike[str] | None = None,
    error: type[ValueError] = ValueError,
    why: str = "",
    positive: bool = False,
) -> np.ndarray:
    """``arrays[name]`` if it exists, is numeric, has ``shape`` and only finite values (and, with
    ``positive``, only values > 0); else ``error`` naming the file (``path``, if given), the array,
    the expected and the found shape or the first bad value. ``why`` says where the expected shape
    comes from (e.g. "the header's n_features_in")."""
    where = f"{path}: " if path is not None else ""
    if name not in arrays:
        raise error(f"{where}missing array {name!r}")
    array = arrays[name]
    because = f" ({why})" if why else ""
    if not isinstance(array, np.ndarray) or array.dtype.kind not in "biuf":
        kind = f"dtype {array.dtype}" if isinstance(array, np.ndarray) else type(array).__name__
        raise error(f"{where}array {name!r} is not numeric ({kind})")
    if array.shape != tuple(shape):
        raise error(f"{where}array {name!r} has shape {array.shape}, expected {tuple(shape)}{because}")
    bad = ~np.isfinite(array) | (array <= 0) if positive else ~np.isfinite(array)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        kind = "positive finite values" if positive else "finite values"
        raise error(f"{where}array {name!r} holds {array[index].item()!r} at index {index}, expected {kind}")
    return array


def with_prefix(prefix: str, arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``arrays`` renamed ``prefix/name``, to store one model's arrays inside another's file."""
    return {f"{prefix}/{name}": array for name, array in arrays.items()}


def under_prefix(prefix: str, arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays stored by :func:`with_prefix` under ``prefix``, with their own names."""
    start = f"{prefix}/"
    return {name[len(start) :]: array for name, array in arrays.items() if name.startswith(start)}
