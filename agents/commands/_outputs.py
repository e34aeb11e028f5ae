"""Checks that a command's outputs can be written, run right after argument parsing, before any work.

Each check raises ValueError ``"OPTION PATH: what is wrong"`` (``agents.cli`` prints it on one line and
exits 2). The checks create nothing that stays: a directory still to be made is judged by its nearest
existing ancestor, which must be a directory this process may write into - by ``os.access`` and by
creating and removing a temporary file there (which also catches a read-only mount).

Datasets (``hcs-gym record``, ``drive``, ``rollout --record``) follow the write modes of
:class:`hcs_gym.recording.storage.DatasetWriter`, checked here before the dataset is opened; and
:func:`removed_if_left_empty` takes away an empty dataset a failed first episode would leave behind.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from hcs_gym.recording.storage import WriteMode

WRITE_CHECK_PREFIX = ".hcs-gym-write-check-"
"""Name prefix of the temporary file that proves a directory writable (removed at once)."""


def nearest_existing(path: Path) -> Path:
    """``path`` itself if it exists, else its nearest existing ancestor (``.`` or ``/`` at the latest)."""
    for candidate in (path, *path.parents):
        if candidate.exists():
            return candidate
    return Path(".")


def directory_problem(directory: Path) -> str | None:
    """What stops this process writing into ``directory`` (made first if missing), or None."""
    existing = nearest_existing(directory)
    if not existing.is_dir():
        return f"{existing} is not a directory"
    if not os.access(existing, os.W_OK | os.X_OK):
        return f"{existing} is not writable"
    try:
        with tempfile.NamedTemporaryFile(dir=existing, prefix=WRITE_CHECK_PREFIX):
            pass
    except OSError as error:
        return f"{existing} is not writable ({error.strerror or error})"
    return None


def _refuse(option: str, path: Path, problem: str | None) -> None:
    if problem is not None:
        raise ValueError(f"{option} {path}: {problem}")


def check_writable_dir(path: Path, option: str) -> Path:
    """``path``, an output directory that exists or can be made and is writable; else ValueError
    naming ``option``, the path and the problem."""
    if path.exists() and not path.is_dir():
        _refuse(option, path, "is a file, expected a directory")
    _refuse(option, path, directory_problem(path))
    return path


def check_writable_file(path: Path, option: str) -> Path:
    """``path``, an output file (an existing one is replaced) whose directory exists or can be made and
    is writable; else ValueError naming ``option``, the path and the problem."""
    if path.is_dir():
        _refuse(option, path, "is a directory, expected a file")
    _refuse(option, path, directory_problem(path.parent))
    return path


def is_dataset(path: Path) -> bool:
    """Whether ``path`` holds a dataset (its ``data/metadata.json``, :mod:`hcs_gym.recording.storage`)."""
    from hcs_gym.recording.storage import DATA_DIR, METADATA_FILE

    return (path / DATA_DIR / METADATA_FILE).is_file()


def check_dataset_dir(path: Path, option: str, mode: WriteMode) -> Path:
    """``path``, a dataset directory :class:`~hcs_gym.recording.storage.DatasetWriter` can open in
    ``mode``: "create" refuses an existing dataset, no mode writes into a non-empty directory that is
    not one, and the location is writable - the parent too unless appending to an existing dataset
    (a new or replaced dataset is built beside it and renamed into place). Else ValueError."""
    from hcs_gym.recording.storage import DATA_DIR

    check_writable_dir(path, option)
    if is_dataset(path):
        if mode == "create":
            _refuse(option, path, "a dataset already exists here; pass --append or --overwrite")
        _refuse(option, path, directory_problem(path / DATA_DIR))
        if mode == "append":
            return path
    elif path.exists() and any(path.iterdir()):
        _refuse(option, path, "exists and is not a dataset; choose another path")
    _refuse(option, path, directory_problem(path.parent))
    return path


def _created_empty_dataset(path: Path) -> bool:
    """Whether ``path`` now holds a readable dataset of 0 episodes."""
    from hcs_gym.recording.storage import read_manifest

    if not is_dataset(path):
        return False
    try:
        return read_manifest(path).n_episodes == 0
    except ValueError:
        return False


@contextmanager
def removed_if_left_empty(path: Path) -> Iterator[None]:
    """Run the block that records into the dataset ``path``; if it fails or is interrupted, remove the
    dataset when this block created it (``path`` did not exist before) and it holds no episode, so a
    rerun is not blocked. A dataset that existed before is never removed."""
    existed = path.exists()
    try:
        yield
    except BaseException:
        if not existed and _created_empty_dataset(path):
            shutil.rmtree(path)
        raise
