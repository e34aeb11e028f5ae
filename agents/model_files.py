"""Model files without pickle: one ``.npz`` holding a JSON header and named float arrays.

The header carries ``format`` (a name such as ``hcs-gym/bc-agent``) and ``format_version``;
:func:`read_model_file` reads with ``allow_pickle=False`` and refuses a missing, damaged or foreign
file, or one of another format version, with the caller's error class and a message naming the
file. :func:`write_model_file` writes beside the target and renames, so a failed save leaves an
existing file intact.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

HEADER_ENTRY = "header"


def write_model_file(
    path: str | os.PathLike[str],
    format_name: str,
    format_version: int,
    header: Mapping[str, Any],
    arrays: Mapping[str, np.ndarray],
) -> Path:
    """Write ``header`` (JSON-able; ``format`` and ``format_version`` are added) and ``arrays`` to
    ``path`` atomically (module docstring); returns the path."""
    if HEADER_ENTRY in arrays:
        raise ValueError(f"an array may not be called {HEADER_ENTRY!r}")
    path = Path(path)
    record = {"format": format_name, "format_version": format_version, **header}
    directory = path.parent if str(path.parent) else Path(".")
    descriptor, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(descriptor, "wb") as handle:
            np.savez_compressed(handle, **{HEADER_ENTRY: np.array(json.dumps(record))}, **arrays)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def read_model_file(
    path: str | os.PathLike[str],
    format_name: str,
    format_version: int,
    error: type[ValueError] = ValueError,
    what: str = "model",
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(header, arrays) of a file written by :func:`write_model_file` with this format name and
    version; otherwise ``error`` naming the file (``what`` names the kind of file in messages)."""
    path = Path(path)
    if not path.is_file():
        raise error(f"{path}: no such {what} file")
    try:
        with np.load(path, allow_pickle=False) as data:
            if HEADER_ENTRY not in data.files:
                raise error(f"{path}: not a {what} file (entries {sorted(data.files)})")
            header = json.loads(str(data[HEADER_ENTRY]))
            arrays = {name: np.array(data[name]) for name in data.files if name != HEADER_ENTRY}
    except error:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, json.JSONDecodeError, EOFError) as problem:
        raise error(f"{path}: not a readable {what} file ({problem})") from problem
    if not isinstance(header, dict) or header.get("format") != format_name:
        name = header.get("format") if isinstance(header, dict) else None
        raise error(f"{path}: not a {what} file (format {name!r}, expected {format_name!r})")
    if header.get("format_version") != format_version:
        raise error(
            f"{path}: {what} format version {header.get('format_version')!r}, but this version of hcs-gym "
            f"reads format version {format_version}"
        )
    return header, arrays
