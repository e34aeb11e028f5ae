"""A dataset's commit record and episode files, read and checked before anything in them is trusted.

The layout is :mod:`hcs_gym.recording.storage`'s. :func:`read_manifest` refuses a manifest whose
entries name files outside the dataset, whose counts are not bounded integers or whose index
disagrees; :func:`read_episode` checks an episode file's SHA-256, then every array's shape against
the manifest (and lets the caller check the attributes) before reading a single array.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

import h5py
import numpy as np

from hcs_gym.checks import is_integer

FORMAT_VERSION = 1
"""Version of the layout in :mod:`hcs_gym.recording.storage` (the manifest ``metadata.json["hcs_gym"]``)."""
MANIFEST_KEY = "hcs_gym"
EPISODE_METADATA_ATTR = "hcs_gym_metadata"
DATA_DIR = "data"
METADATA_FILE = "metadata.json"
INDEX_FILE = "main_data.hdf5"
EPISODE_DIR = "episodes"
MAX_EPISODE_STEPS = 24 * 3600 * 50
"""Ceiling on any episode's step count (a day of driving at 50 Hz): no file makes a reader allocate more."""
MAX_VALUES_PER_STEP = 1024
"""Ceiling on the values of one step of one array (HCSDriving-v0's observation has 35)."""
MAX_INFO_KEYS = 256
"""Ceiling on the info arrays of one episode (HCSDriving-v0 stores 11)."""
_ARRAYS = ("observations", "actions", "rewards", "terminations", "truncations")


class DatasetError(ValueError):
    """A dataset file is missing, damaged, incompatible or in the way; the message names the file."""


@dataclass(frozen=True)
class EpisodeArrays:
    """One episode in Minari's field layout: T steps, T + 1 observations and infos (reset first)."""

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    terminations: np.ndarray
    truncations: np.ndarray
    infos: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n_steps = len(self.actions)
        if len(self.observations) != n_steps + 1:
            raise ValueError(
                f"observations have {len(self.observations)} rows, expected T + 1 = {n_steps + 1}"
            )
        for name in ("rewards", "terminations", "truncations"):
            if getattr(self, name).shape != (n_steps,):
                raise ValueError(f"{name} has shape {getattr(self, name).shape}, expected ({n_steps},)")
        for key, values in self.infos.items():
            if len(values) != n_steps + 1:
                raise ValueError(f"infos[{key!r}] has {len(values)} rows, expected T + 1 = {n_steps + 1}")

    @property
    def n_steps(self) -> int:
        """T, the number of actions."""
        return len(self.actions)


@dataclass(frozen=True)
class Manifest:
    """The committed state of a dataset, read from its ``metadata.json``."""

    data_dir: Path
    metadata: dict[str, Any]
    episode_files: tuple[Path, ...]
    episode_sha256: tuple[str, ...]
    episode_steps: tuple[int, ...]

    @property
    def n_episodes(self) -> int:
        """Number of committed episodes."""
        return len(self.episode_files)


def data_dir_of(path: str | os.PathLike[str]) -> Path:
    """The Minari ``data`` directory of a dataset given as its directory or as the data directory."""
    path = Path(path)
    if path.name == DATA_DIR and (path / METADATA_FILE).exists():
        return path
    return path / DATA_DIR


def _is_count(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _episode_path(data_dir: Path, entry: Any, metadata_file: Path) -> Path:
    """The file a manifest entry names, refused unless it is a relative path inside ``data_dir``."""
    relative = PurePosixPath(entry) if isinstance(entry, str) else None
    if (
        relative is None
        or not entry
        or relative.is_absolute()
        or ".." in relative.parts
        or "\\" in entry
        or "\0" in entry
    ):
        raise DatasetError(
            f"{metadata_file}: manifest entry file {entry!r:.80} is not a relative path inside the dataset"
        )
    path = data_dir / relative
    try:
        inside = path.resolve().is_relative_to(data_dir.resolve())
    except (OSError, RuntimeError):  # a link loop
        inside = False
    if not inside:
        raise DatasetError(
            f"{metadata_file}: manifest entry file {entry!r} leads out of the dataset (a link)"
        )
    return path


def _manifest_entry(data_dir: Path, k: int, entry: Any, metadata_file: Path) -> tuple[Path, str, int]:
    """Episode ``k``'s (file, SHA-256, step count), each checked (DatasetError naming the key)."""
    if not isinstance(entry, dict):
        raise DatasetError(
            f"{metadata_file}: manifest episode {k} is a {type(entry).__name__}, not an object"
        )
    missing = sorted({"file", "sha256", "total_steps"} - entry.keys())
    if missing:
        raise DatasetError(f"{metadata_file}: manifest episode {k} lacks {missing}")
    digest, steps = entry["sha256"], entry["total_steps"]
    if not (isinstance(digest, str) and re.fullmatch(r"[0-9a-f]{64}", digest)):
        raise DatasetError(f"{metadata_file}: manifest episode {k} sha256 {digest!r:.80} is not a SHA-256")
    if not _is_count(steps) or steps > MAX_EPISODE_STEPS:
        raise DatasetError(
            f"{metadata_file}: manifest episode {k} total_steps {steps!r:.40} is not an integer in "
            f"[0, {MAX_EPISODE_STEPS}]"
        )
    return _episode_path(data_dir, entry["file"], metadata_file), digest, steps


def _check_index(data_dir: Path, files: tuple[Path, ...]) -> None:
    """Minari's index must link the manifest's files, in order (its links are never followed here).

    More entries than the manifest lists are those of a writer killed before its commit (the next
    append rewrites the index)."""
    index_file = data_dir / INDEX_FILE
    if not index_file.is_file():
        raise DatasetError(f"{index_file}: Minari's episode index is missing")
    expected = {f"episode_{k}": file.relative_to(data_dir).as_posix() for k, file in enumerate(files)}
    try:
        with h5py.File(index_file, "r") as index:
            for name, target in expected.items():
                link = index.get(name, getlink=True)
                if not isinstance(link, h5py.ExternalLink) or (link.filename, link.path) != (target, "/"):
                    raise DatasetError(f"{index_file}: entry {name} does not link the manifest's {target}")
    except OSError as error:
        raise DatasetError(f"{index_file}: unreadable episode index ({error})") from None


def read_manifest(path: str | os.PathLike[str]) -> Manifest:
    """Read and check a dataset's commit record; ``DatasetError`` names the file (and key) that is wrong."""
    data_dir = data_dir_of(path)
    metadata_file = data_dir / METADATA_FILE
    if not metadata_file.is_file():
        raise DatasetError(f"{path}: not a dataset (missing {metadata_file})")
    try:
        metadata = json.loads(metadata_file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as error:
        raise DatasetError(f"{metadata_file}: unreadable dataset metadata ({error})") from None
    if not isinstance(metadata, dict):
        raise DatasetError(
            f"{metadata_file}: dataset metadata is a JSON {type(metadata).__name__}, not an object"
        )
    if not isinstance(metadata.get(MANIFEST_KEY), dict):
        raise DatasetError(f"{metadata_file}: no {MANIFEST_KEY!r} manifest object (not written by hcs-gym)")
    manifest = metadata[MANIFEST_KEY]
    version = manifest.get("format_version")
    if version != FORMAT_VERSION:
        raise DatasetError(
            f"{metadata_file}: hcs-gym dataset format version {version!r}, this hcs-gym reads "
            f"version {FORMAT_VERSION}"
        )
    entries = manifest.get("episodes")
    if not isinstance(entries, list):
        raise DatasetError(
            f"{metadata_file}: manifest key 'episodes' is not a list ({type(entries).__name__})"
        )
    checked = [_manifest_entry(data_dir, k, entry, metadata_file) for k, entry in enumerate(entries)]
    files = tuple(entry[0] for entry in checked)
    digests = tuple(entry[1] for entry in checked)
    steps = tuple(entry[2] for entry in checked)
    if metadata.get("total_episodes") != len(files) or metadata.get("total_steps") != sum(steps):
        raise DatasetError(
            f"{metadata_file}: total_episodes/total_steps ({metadata.get('total_episodes')!r:.40}, "
            f"{metadata.get('total_steps')!r:.40}) disagree with the manifest ({len(files)}, {sum(steps)})"
        )
    _check_index(data_dir, files)
    return Manifest(data_dir, metadata, files, digests, steps)


def _check_shapes(file: h5py.File, n_steps: int, source: str) -> None:
    """Every array is numeric, has the manifest's T (T + 1) rows and a bounded row: checked before reading."""

    def check(dataset: Any, name: str, rows: int) -> None:
        if not isinstance(dataset, h5py.Dataset):
            raise DatasetError(f"{source}: {name} is not an HDF5 dataset")
        shape, kind = dataset.shape, dataset.dtype.kind
        if kind not in "biuf" or not shape or shape[0] != rows or math.prod(shape[1:]) > MAX_VALUES_PER_STEP:
            raise DatasetError(
                f"{source}: {name} has shape {shape} and dtype {dataset.dtype}, expected {rows} rows of "
                f"at most {MAX_VALUES_PER_STEP} numbers (the manifest says {n_steps} steps)"
            )

    for name in _ARRAYS:
        check(file.get(name), name, n_steps + (name == "observations"))
    infos = file.get("infos")
    if not isinstance(infos, h5py.Group) or len(infos) > MAX_INFO_KEYS:
        raise DatasetError(f"{source}: infos is not an HDF5 group of at most {MAX_INFO_KEYS} arrays")
    for key in infos:
        check(infos.get(key), f"infos[{key!r}]", n_steps + 1)


def check_episode_index(manifest: Manifest, index: Any) -> int:
    """``index`` as an int naming one of the dataset's episodes (0..n-1), else ``DatasetError`` naming
    the dataset, the index and the valid range."""
    if not is_integer(index) or not 0 <= index < manifest.n_episodes:
        valid = f"0..{manifest.n_episodes - 1}" if manifest.n_episodes else "none: it has no episodes"
        raise DatasetError(
            f"{manifest.data_dir}: episode index {index!r} is not one of the dataset's episodes "
            f"(valid: {valid})"
        )
    return int(index)


def read_episode(
    manifest: Manifest, index: int, check_attrs: Callable[[dict[str, Any]], None] | None = None
) -> tuple[EpisodeArrays, dict[str, Any]]:
    """Episode ``index`` of a dataset and its HDF5 attributes, checked against the manifest.

    ``check_attrs(attrs)`` is called once the attributes are read, before any array is (it raises
    to refuse the episode).
    """
    index = check_episode_index(manifest, index)
    episode_file = manifest.episode_files[index]
    try:
        content = episode_file.read_bytes()
    except FileNotFoundError:
        raise DatasetError(f"{episode_file}: episode {index} file is missing") from None
    except OSError as error:
        raise DatasetError(f"{episode_file}: episode {index} file is unreadable ({error})") from None
    if hashlib.sha256(content).hexdigest() != manifest.episode_sha256[index]:
        raise DatasetError(
            f"{episode_file}: episode {index} is damaged (SHA-256 differs from the manifest: "
            f"the file was truncated or altered, {len(content)} bytes on disk)"
        )
    source = f"{episode_file}: episode {index}"
    try:
        with h5py.File(io.BytesIO(content), "r") as file:
            attrs = {
                key: value.item() if isinstance(value, np.generic) else value
                for key, value in file.attrs.items()
            }
            if check_attrs is not None:
                check_attrs(attrs)
            _check_shapes(file, manifest.episode_steps[index], source)
            arrays = {name: file[name][()] for name in _ARRAYS}
            infos = {key: dataset[()] for key, dataset in file["infos"].items()}
        episode = EpisodeArrays(infos=infos, **arrays)
    except DatasetError:
        raise
    except (OSError, KeyError, ValueError, TypeError) as error:
        raise DatasetError(f"{source} is not a valid episode file ({error})") from None
    return episode, attrs
