"""Crash-safe Minari datasets: each episode its own HDF5 file, committed atomically.

A dataset directory ``PATH`` has Minari's HDF5 layout, so ``minari.MinariDataset(PATH / "data")``
(or ``minari.load_dataset(name)`` with ``MINARI_DATASETS_PATH`` set to ``PATH``'s parent) reads it::

    PATH/data/metadata.json              Minari's dataset metadata + the hcs-gym manifest (commit record)
    PATH/data/main_data.hdf5             Minari's index: group episode_i = external link to its file
    PATH/data/episodes/episode_00000.hdf5  one episode: observations, actions, rewards, terminations,
                                          truncations, infos/<key>; attrs id, total_steps, metadata

Minari's own writer appends every episode to ``main_data.hdf5`` in place, and its ``DataCollector``
keeps episodes in memory until it is told to flush: a process killed mid-append can damage the file
and lose everything. Here an episode is written to a temporary file, flushed with ``fsync`` and
renamed into place (``os.replace`` is atomic on POSIX); then the small index is rewritten the same
way; then ``metadata.json`` — the commit record — is replaced. A kill at any instant therefore
leaves either the old or the new set of committed episodes, never a half-written one, and an append
never rewrites an earlier episode's file. ``metadata.json["hcs_gym"]`` lists every committed
episode's file, step count and SHA-256, so a truncated or altered file is detected on load.
Arrays are gzip-compressed (level 4, byte shuffle; one chunk per array): the standard HDF5 filter
every reader has (about 170 bytes per step of HCSDriving-v0 with all its infos).

Nothing a file claims is trusted before it is checked (:mod:`hcs_gym.recording.manifest` reads
them: files only inside the dataset, bounded step counts, every array's shape checked before it is
read). A writer appending to a dataset deletes only its own temporary files (``.<name>.tmp-<pid>``);
anything else in ``data/episodes/`` that the manifest does not list (an episode file renamed but
never committed, a file a user put there) is moved to ``data/unlisted/``, with a warning.

One writer at a time per dataset (an ``fcntl`` lock on ``data/.lock``, released when the process
ends, however it ends; the file is removed when a writer closes). POSIX only, like the rest of the
project's tooling.
"""

from __future__ import annotations

import fcntl
import hashlib
import io
import json
import os
import re
import shutil
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import h5py
import numpy as np

from hcs_gym.recording.manifest import (
    DATA_DIR,
    EPISODE_DIR,
    EPISODE_METADATA_ATTR,
    FORMAT_VERSION,
    INDEX_FILE,
    MANIFEST_KEY,
    METADATA_FILE,
    DatasetError,
    EpisodeArrays,
    Manifest,
    data_dir_of,
    read_episode,
    read_manifest,
)

__all__ = [
    "EPISODE_METADATA_ATTR",
    "FORMAT_VERSION",
    "DatasetError",
    "DatasetWriter",
    "EpisodeArrays",
    "Manifest",
    "WriteMode",
    "data_dir_of",
    "dataset_id_for",
    "read_episode",
    "read_manifest",
]

LOCK_FILE = ".lock"
UNLISTED_DIR = "unlisted"
"""Where an appending writer moves files of ``data/episodes/`` that the manifest does not list."""
WriteMode = Literal["create", "append", "overwrite"]
"""Where an appending writer moves files of ``data/episodes/`` that the manifest does not list."""
_COMPRESSION = {"compression": "gzip", "compression_opts": 4, "shuffle": True}
_TEMP_MARK = ".tmp-"
_TEMP_NAME = re.compile(rf"\.[^/]+{re.escape(_TEMP_MARK)}\d+")
"""The names :func:`_temp_path` and :meth:`DatasetWriter._create` give temporary files."""


def dataset_id_for(path: Path) -> str:
    """A Minari dataset id from the directory name: ``name-vN`` kept, else ``-v0`` appended.

    ``minari.load_dataset(id)`` looks for ``$MINARI_DATASETS_PATH/<id>/data``: name the directory
    ``<name>-v<N>`` for the two to agree.
    """
    name = re.sub(r"[^-\w]", "_", path.name) or "dataset"
    return name if re.fullmatch(r"[-\w]+?-v\d+", name) else f"{name}-v0"


def _fsync_dir(directory: Path) -> None:
    descriptor = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def _temp_path(final: Path) -> Path:
    return final.with_name(f".{final.name}{_TEMP_MARK}{os.getpid()}")


def _atomic_write(final: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(temp)`` then fsync and rename ``temp`` onto ``final`` (atomic on POSIX)."""
    temp = _temp_path(final)
    try:
        write(temp)
        with open(temp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(temp, final)
    finally:
        temp.unlink(missing_ok=True)
    _fsync_dir(final.parent)


def _write_json(final: Path, document: Mapping[str, Any]) -> None:
    text = json.dumps(document, indent=1, sort_keys=True)
    _atomic_write(final, lambda temp: temp.write_text(text, encoding="utf-8"))


def _compressed(group: h5py.Group, name: str, array: np.ndarray) -> None:
    """One gzip-compressed chunk per array (4 % smaller than h5py's automatic chunks here)."""
    chunks = array.shape if array.size else None
    group.create_dataset(name, data=array, chunks=chunks, **(_COMPRESSION if array.size else {}))


def _write_episode_file(final: Path, episode: EpisodeArrays, attrs: Mapping[str, Any]) -> None:
    def write(temp: Path) -> None:
        with h5py.File(temp, "w", track_order=True) as file:
            file.attrs.update(dict(attrs))
            for name in ("observations", "actions", "rewards", "terminations", "truncations"):
                _compressed(file, name, getattr(episode, name))
            infos = file.create_group("infos", track_order=True)
            for key, values in episode.infos.items():
                _compressed(infos, key, np.asarray(values))

    _atomic_write(final, write)


def _write_index(data_dir: Path, episode_files: tuple[Path, ...]) -> None:
    def write(temp: Path) -> None:
        with h5py.File(temp, "w", track_order=True) as file:
            for index, episode_file in enumerate(episode_files):
                relative = episode_file.relative_to(data_dir).as_posix()
                file[f"episode_{index}"] = h5py.ExternalLink(relative, "/")

    _atomic_write(data_dir / INDEX_FILE, write)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _episode_file(data_dir: Path, index: int) -> Path:
    return data_dir / EPISODE_DIR / f"episode_{index:05d}.hdf5"


def _space_json(space: gym.Space) -> str:
    from minari.serialization import serialize_space

    return serialize_space(space)


def _release_lock(data_dir: Path, handle: io.TextIOWrapper) -> None:
    """Remove the lock file while still holding it (so no dataset ships one), then unlock."""
    (data_dir / LOCK_FILE).unlink(missing_ok=True)
    handle.close()


class DatasetWriter:
    """Appends episodes to a Minari dataset at ``path``, committing each one atomically.

    ``mode``: ``"create"`` refuses an existing non-empty ``path``; ``"append"`` adds to an existing
    dataset of the same spaces and env (or creates it); ``"overwrite"`` replaces an existing
    dataset (never a directory that is not a dataset): only its own ``data/`` directory is replaced,
    any other file beside it (a user's notes) is kept.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        observation_space: gym.Space,
        action_space: gym.Space,
        env_spec: gym.envs.registration.EnvSpec | None = None,
        mode: WriteMode = "create",
        description: str | None = None,
    ) -> None:
        if mode not in ("create", "append", "overwrite"):
            raise ValueError(f"mode must be 'create', 'append' or 'overwrite', got {mode!r}")
        self.path = Path(path)
        self._spaces = {
            "observation_space": _space_json(observation_space),
            "action_space": _space_json(action_space),
        }
        self._env_spec_json = env_spec.to_json() if env_spec is not None else None
        self._description = description
        is_dataset = (self.path / DATA_DIR / METADATA_FILE).is_file()
        if is_dataset and mode == "overwrite":
            self._remove_dataset()
            is_dataset = False
        elif self.path.exists() and not is_dataset and any(self.path.iterdir()):
            raise DatasetError(
                f"{self.path}: exists and is not a dataset; choose another path (refusing to "
                f"{'delete' if mode == 'overwrite' else 'write into'} it)"
            )
        elif is_dataset and mode == "create":
            raise DatasetError(
                f"{self.path}: a dataset already exists here; pass --append (append=True) to add "
                f"episodes to it or --overwrite (overwrite=True) to replace it"
            )
        if not is_dataset:
            self._create()
        self.data_dir = self.path / DATA_DIR
        self._lock = self._acquire_lock(self.data_dir)
        manifest = read_manifest(self.path)
        self._check_compatible(manifest)
        self._metadata = manifest.metadata
        self._episode_files = manifest.episode_files
        self._set_aside_unlisted()

    @property
    def n_episodes(self) -> int:
        """Number of episodes committed so far (earlier sessions included)."""
        return len(self._episode_files)

    def append(self, episode: EpisodeArrays, metadata_json: str, seed: int | None = None) -> int:
        """Write ``episode`` with its metadata document and commit it; returns its index."""
        if self._lock is None:
            raise ValueError(f"{self.path}: writer is closed")
        index = self.n_episodes
        episode_file = _episode_file(self.data_dir, index)
        attrs: dict[str, Any] = {
            "id": index,
            "total_steps": episode.n_steps,
            EPISODE_METADATA_ATTR: metadata_json,
        }
        if seed is not None:
            attrs["seed"] = int(seed)
        _write_episode_file(episode_file, episode, attrs)
        files = (*self._episode_files, episode_file)
        _write_index(self.data_dir, files)
        manifest = self._metadata[MANIFEST_KEY]
        metadata = {
            **self._metadata,
            "total_episodes": len(files),
            "total_steps": self._metadata["total_steps"] + episode.n_steps,
            MANIFEST_KEY: {
                **manifest,
                "episodes": [
                    *manifest["episodes"],
                    {
                        "file": episode_file.relative_to(self.data_dir).as_posix(),
                        "sha256": _sha256(episode_file),
                        "total_steps": episode.n_steps,
                    },
                ],
            },
        }
        metadata["dataset_size"] = round(sum(p.stat().st_size for p in files) / 1e6, 1)
        _write_json(self.data_dir / METADATA_FILE, metadata)  # the commit
        self._metadata, self._episode_files = metadata, files
        return index

    def close(self) -> None:
        """Release the dataset's lock; committed episodes are already on disk."""
        if self._lock is not None:
            _release_lock(self.data_dir, self._lock)
            self._lock = None

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _create(self) -> None:
        """Build an empty dataset in a hidden sibling directory and rename it into place."""
        from minari import __version__ as minari_version

        self.path.parent.mkdir(parents=True, exist_ok=True)
        staging = self.path.with_name(f".{self.path.name}.creating{_TEMP_MARK}{os.getpid()}")
        shutil.rmtree(staging, ignore_errors=True)
        staging.mkdir()  # mode 0o777 & ~umask, like any directory the user makes
        try:
            data_dir = staging / DATA_DIR
            (data_dir / EPISODE_DIR).mkdir(parents=True)
            _write_index(data_dir, ())
            metadata: dict[str, Any] = {
                "dataset_id": dataset_id_for(self.path),
                "data_format": "hdf5",
                "jpeg_encoding": False,
                "minari_version": minari_version,
                "total_episodes": 0,
                "total_steps": 0,
                "dataset_size": 0.0,
                "algorithm_name": "hcs-gym recorder",
                "requirements": ["hcs-gym"],
                MANIFEST_KEY: {"format_version": FORMAT_VERSION, "episodes": []},
                **self._spaces,
            }
            if self._env_spec_json is not None:
                metadata["env_spec"] = self._env_spec_json
            if self._description is not None:
                metadata["description"] = self._description
            _write_json(data_dir / METADATA_FILE, metadata)
            if self.path.exists():  # empty, or the files an overwrite kept (checked by the caller)
                os.rename(data_dir, self.path / DATA_DIR)
            else:
                os.rename(staging, self.path)
        finally:
            shutil.rmtree(staging, ignore_errors=True)

    def _remove_dataset(self) -> None:
        """Delete the dataset's ``data/`` directory (overwrite), after taking its writer lock; any
        other file in ``self.path`` is the user's and stays."""
        lock = self._acquire_lock(self.path / DATA_DIR)
        trash = self.path.with_name(f".{self.path.name}.removing{_TEMP_MARK}{os.getpid()}")
        shutil.rmtree(trash, ignore_errors=True)
        os.rename(self.path / DATA_DIR, trash)
        _release_lock(trash, lock)
        shutil.rmtree(trash)

    @staticmethod
    def _acquire_lock(data_dir: Path) -> io.TextIOWrapper:
        """Lock ``data/.lock`` (created if absent; removed again by :func:`_release_lock`)."""
        path = data_dir / LOCK_FILE
        while True:
            handle = open(path, "a")  # noqa: SIM115 - held open for the writer's life
            try:
                fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                raise DatasetError(f"{data_dir}: another writer (process) is writing this dataset") from None
            try:
                if os.stat(path).st_ino == os.fstat(handle.fileno()).st_ino:
                    return handle
            except FileNotFoundError:
                pass
            handle.close()  # the previous holder removed the file we locked: lock the new one

    def _check_compatible(self, manifest: Manifest) -> None:
        metadata_file = manifest.data_dir / METADATA_FILE
        stored_id = _spec_id(manifest.metadata.get("env_spec"), metadata_file)
        new_id = _spec_id(self._env_spec_json, metadata_file)
        if stored_id != new_id:
            without_env = " (a dataset without an env, e.g. imported from a log)" if stored_id is None else ""
            raise DatasetError(f"{metadata_file}: recorded in env {stored_id!r}{without_env}, not {new_id!r}")
        for key, value in self._spaces.items():
            if manifest.metadata.get(key) != value:
                raise DatasetError(
                    f"{metadata_file}: {key} {manifest.metadata.get(key)!r:.200} differs from the env's "
                    f"{value}"
                )

    def _set_aside_unlisted(self) -> None:
        """Delete this writer's kind of temporary files; move anything else the manifest does not list
        out of ``data/episodes/`` into ``data/unlisted/`` (never overwriting), warning about each."""
        committed = set(self._episode_files)
        for leftover in (*self.data_dir.iterdir(), *(self.data_dir / EPISODE_DIR).iterdir()):
            if _TEMP_NAME.fullmatch(leftover.name) and (leftover.is_file() or leftover.is_symlink()):
                leftover.unlink()
        unlisted = self.data_dir / UNLISTED_DIR
        for leftover in sorted((self.data_dir / EPISODE_DIR).iterdir()):
            if leftover in committed:
                continue
            unlisted.mkdir(exist_ok=True)
            target = unlisted / leftover.name
            suffix = 1
            while target.exists() or target.is_symlink():
                target = unlisted / f"{leftover.name}.{suffix}"
                suffix += 1
            os.rename(leftover, target)
            warnings.warn(
                f"{leftover}: not listed in the dataset's manifest (an episode never committed, or not "
                f"written by hcs-gym); moved to {target}",
                stacklevel=3,
            )


def _spec_id(spec_json: Any, metadata_file: Path) -> str | None:
    """The env id in a stored ``env_spec`` JSON string (None when there is none)."""
    if spec_json is None:
        return None
    try:
        spec = json.loads(spec_json)
    except (TypeError, json.JSONDecodeError, RecursionError):
        spec = None
    if not isinstance(spec, dict):
        raise DatasetError(f"{metadata_file}: env_spec is not a JSON object in a string")
    return spec.get("id")
