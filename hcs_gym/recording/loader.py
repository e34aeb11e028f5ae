"""``load(path)``: a recorded dataset's episodes as named arrays; ``check_dataset``: each one's state.

Everything is checked before it is returned: the files against the manifest
(:mod:`hcs_gym.recording.manifest`), each episode's metadata (:mod:`hcs_gym.recording.schema`:
its env and env arguments, its length against the env's time limit, before any array is read),
the arrays' shapes and agreement, and that no array holds a NaN or inf.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import hcs_gym
from hcs_gym.layout import COMMAND_SLICE, STATE_SLICE
from hcs_gym.recording.manifest import (
    EPISODE_METADATA_ATTR,
    DatasetError,
    EpisodeArrays,
    Manifest,
    check_episode_index,
    read_episode,
    read_manifest,
)
from hcs_gym.recording.schema import NAN_ALLOWED_INFOS, EpisodeMetadata, check_env_spec, episode_step_limit

INTENDED_ACTION_INFO = "intended_action"
"""Info key of the driver's own command when perturbations were injected (row 0, the reset, is NaN)."""
POSE_INFO = "pose"


@dataclass(frozen=True, eq=False)
class Episode:
    """One episode of T steps. Arrays are read-only views of what is on disk.

    ``states`` (T, 3) x_0..x_{T-1} = (v_xi m/s, v_eta m/s, theta_dot rad/s); ``commands`` (T, 2)
    u_0..u_{T-1} = (delta rad, P_f N), u_k applied at x_k and held for :attr:`sample_period_s`;
    ``observations`` (T + 1, 35) o_0..o_T; ``poses`` (T + 1, 3) world (x_m, y_m, psi_rad);
    ``intended_commands`` (T, 2) the driver's own commands when perturbations were injected into the
    applied ones, else ``None``; ``rewards`` (T,); ``infos`` every per-step info key, (T + 1, ...) with
    the reset's info first. An episode imported from another simulator's log (``metadata.imported``)
    holds commands only: ``states``, ``observations``, ``poses`` and ``rewards`` are ``None`` (a
    channel a dataset lacks is absent, never NaN-filled) and ``infos`` holds what the log had
    (``speed_mps``, ``log_row``; :mod:`hcs_gym.recording.log_import`).
    """

    states: np.ndarray | None
    commands: np.ndarray
    observations: np.ndarray | None
    poses: np.ndarray | None
    intended_commands: np.ndarray | None
    rewards: np.ndarray | None
    infos: Mapping[str, np.ndarray]
    metadata: EpisodeMetadata
    source: Path
    index: int

    @property
    def n_steps(self) -> int:
        """T, the number of commands."""
        return len(self.commands)

    @property
    def sample_period_s(self) -> float:
        """The time between consecutive commands, s: ``metadata.dt_s`` (an env recording's step,
        ``DT_S`` = 0.02 s times its ``action_repeat``; an imported log's resampling period)."""
        return float(self.metadata.dt_s)

    @property
    def trajectory(self) -> np.ndarray:
        """``np.column_stack([states, commands])``, (T, 5): what similarity and fitting consume
        (ValueError for an imported episode, which has no states)."""
        require_env_recording(self)
        return np.column_stack([self.states, self.commands])


def require_env_recording(episode: Any) -> None:
    """ValueError naming the episode (its file and index) if it was imported from another simulator's
    log: it holds commands only (no states, observations, road or env), so it cannot be replayed,
    trained on or driven from. Episode-like objects without metadata pass."""
    metadata = getattr(episode, "metadata", None)
    if metadata is not None and getattr(metadata, "imported", False):
        name = f"{getattr(episode, 'source', 'an episode')} episode {getattr(episode, 'index', '?')}"
        raise ValueError(
            f"{name} was imported from a log ({metadata.source}): it holds commands only (no states, "
            f"observations or road); this needs a recording made in {hcs_gym.ENV_ID}"
        )


@dataclass(frozen=True)
class EpisodeStatus:
    """One episode's state in :func:`check_dataset`: intact, or damaged and why."""

    index: int
    file: Path
    n_steps: int
    """T as the manifest says."""
    problem: str | None = None
    """What is wrong (the DatasetError's message, naming the file), ``None`` when intact."""

    @property
    def intact(self) -> bool:
        """Whether the episode loads."""
        return self.problem is None


def _read_only(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def _metadata(attrs: Mapping[str, Any], manifest: Manifest, index: int) -> EpisodeMetadata:
    """Episode ``index``'s metadata, checked (env, env arguments, length) before its arrays are read."""
    source = manifest.episode_files[index]
    text = attrs.get(EPISODE_METADATA_ATTR)
    if text is None:
        raise DatasetError(f"{source}: episode {index} has no {EPISODE_METADATA_ATTR!r} attribute")
    if isinstance(text, bytes):
        text = text.decode("utf-8", errors="replace")
    if not isinstance(text, str):
        raise DatasetError(f"{source}: attribute {EPISODE_METADATA_ATTR!r} is not a JSON string")
    try:
        metadata = EpisodeMetadata.from_json(text, str(source))
        if not metadata.imported:
            check_env_spec(metadata, str(source))
        limit = episode_step_limit(metadata, str(source))
    except ValueError as error:
        raise DatasetError(str(error)) from None
    n_steps = manifest.episode_steps[index]
    if metadata.n_steps != n_steps:
        raise DatasetError(f"{source}: metadata says {metadata.n_steps} steps, the manifest {n_steps}")
    if n_steps > limit:
        raise DatasetError(
            f"{source}: {n_steps} steps, more than the env's time limit allows ({limit} steps)"
        )
    return metadata


def _check_finite(arrays: EpisodeArrays, source: Path) -> None:
    """DatasetError naming the array (as :class:`Episode` names it) and the first step with a NaN or
    inf; the intended command's reset row, NaN by design, is not a step, and p of eq. (39) is NaN
    before its first window (only inf is damage there)."""
    infos = dict(arrays.infos)
    for key in NAN_ALLOWED_INFOS:
        values = infos.pop(key, None)
        if values is not None and values.dtype.kind == "f" and np.isinf(values).any():
            step = int(np.argmax(np.isinf(values)))
            raise DatasetError(f"{source}: infos[{key!r}] holds an inf at step {step}")
    intended = infos.pop(INTENDED_ACTION_INFO, None)
    named = {
        "observations": arrays.observations,
        "commands": arrays.actions,
        "rewards": arrays.rewards,
        "poses": infos.pop(POSE_INFO, None),
        "intended_commands": None if intended is None else intended[1:],
    }
    named.update({f"infos[{key!r}]": values for key, values in infos.items()})
    for name, values in named.items():
        if values is None or values.dtype.kind != "f":
            continue
        bad = ~np.isfinite(values.reshape(len(values), -1)).all(axis=1)
        if bad.any():
            step = int(np.argmax(bad))
            raise DatasetError(f"{source}: {name} holds a NaN or inf at step {step} ({values[step]})")


def _episode(manifest: Manifest, index: int) -> Episode:
    source = manifest.episode_files[index]
    checked: list[EpisodeMetadata] = []
    arrays, _ = read_episode(manifest, index, lambda attrs: checked.append(_metadata(attrs, manifest, index)))
    (metadata,) = checked
    n_steps = arrays.n_steps
    observations = arrays.observations
    if arrays.actions.shape != (n_steps, 2):
        raise DatasetError(f"{source}: commands have shape {arrays.actions.shape}, expected ({n_steps}, 2)")
    _check_finite(arrays, source)
    recorded = not metadata.imported
    if recorded:
        if observations.ndim != 2 or observations.shape[1] <= COMMAND_SLICE.stop:
            raise DatasetError(f"{source}: observations of shape {observations.shape} are not HCSDriving's")
        if not np.array_equal(observations[1:, COMMAND_SLICE], arrays.actions):
            raise DatasetError(f"{source}: commands disagree with the command slots of the next observations")
        if POSE_INFO not in arrays.infos:
            raise DatasetError(f"{source}: infos lack {POSE_INFO!r}")
    infos = {key: _read_only(values) for key, values in arrays.infos.items()}
    intended = infos.pop(INTENDED_ACTION_INFO, None)
    return Episode(
        states=_read_only(observations[:-1, STATE_SLICE]) if recorded else None,
        commands=_read_only(arrays.actions),
        observations=_read_only(observations) if recorded else None,
        poses=infos.get(POSE_INFO),
        intended_commands=None if intended is None else intended[1:],
        rewards=_read_only(arrays.rewards) if recorded else None,
        infos=infos,
        metadata=metadata,
        source=source,
        index=index,
    )


def load(
    path: str | os.PathLike[str], episodes: Iterable[int] | None = None, *, skip_damaged: bool = False
) -> list[Episode]:
    """The episodes (all, or the given indices) of the dataset at ``path``.

    ``path`` is a dataset directory as written by the recorder (or its ``data`` subdirectory).
    Every file is checked; ``DatasetError`` (a ``ValueError``) names the file and what is wrong, or
    the dataset, the index and the valid range 0..n-1 for an index it does not hold (before any episode
    is read).
    ``skip_damaged``: leave out damaged episodes with a warning naming each (file and why) instead;
    a dataset none of whose requested episodes is intact still raises.
    """
    manifest = read_manifest(path)
    indices = (
        range(manifest.n_episodes)
        if episodes is None
        else [check_episode_index(manifest, index) for index in episodes]
    )
    if not skip_damaged:
        return [_episode(manifest, index) for index in indices]
    loaded, problems = [], []
    for index in indices:
        try:
            loaded.append(_episode(manifest, index))
        except DatasetError as error:
            problems.append(str(error))
    if problems:
        if not loaded:
            raise DatasetError(f"{path}: no intact episode to load:\n" + "\n".join(problems))
        warnings.warn(
            f"{path}: skipped {len(problems)} damaged episode(s):\n" + "\n".join(problems), stacklevel=2
        )
    return loaded


def check_dataset(path: str | os.PathLike[str]) -> list[EpisodeStatus]:
    """Every episode of the dataset at ``path``, intact or damaged and why (a missing file, a checksum
    mismatch, unreadable HDF5, wrong shapes, a NaN, bad metadata...). A manifest that cannot be read
    raises ``DatasetError``: then no episode can be listed."""
    manifest = read_manifest(path)
    statuses = []
    for index, (file, n_steps) in enumerate(zip(manifest.episode_files, manifest.episode_steps, strict=True)):
        try:
            _episode(manifest, index)
        except DatasetError as error:
            statuses.append(EpisodeStatus(index, file, n_steps, str(error)))
        else:
            statuses.append(EpisodeStatus(index, file, n_steps))
    return statuses
