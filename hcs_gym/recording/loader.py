"""``load(path)``: a recorded dataset's episodes as named arrays."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hcs_gym.layout import COMMAND_SLICE, STATE_SLICE
from hcs_gym.recording.schema import EpisodeMetadata
from hcs_gym.recording.storage import (
    EPISODE_METADATA_ATTR,
    DatasetError,
    Manifest,
    read_episode,
    read_manifest,
)

INTENDED_ACTION_INFO = "intended_action"
"""Info key of the driver's own command when perturbations were injected (row 0, the reset, is NaN)."""
POSE_INFO = "pose"


@dataclass(frozen=True, eq=False)
class Episode:
    """One episode of T steps. Arrays are read-only views of what is on disk.

    ``states`` (T, 3) x_0..x_{T-1} = (v_xi m/s, v_eta m/s, theta_dot rad/s); ``commands`` (T, 2)
    u_0..u_{T-1} = (delta rad, P_f N), u_k applied at x_k; ``observations`` (T + 1, 35) o_0..o_T;
    ``poses`` (T + 1, 3) world (x_m, y_m, psi_rad); ``intended_commands`` (T, 2) the driver's own
    commands when perturbations were injected into the applied ones, else ``None``; ``rewards``
    (T,); ``infos`` every per-step info key, (T + 1, ...) with the reset's info first.
    """

    states: np.ndarray
    commands: np.ndarray
    observations: np.ndarray
    poses: np.ndarray
    intended_commands: np.ndarray | None
    rewards: np.ndarray
    infos: Mapping[str, np.ndarray]
    metadata: EpisodeMetadata
    source: Path
    index: int

    @property
    def n_steps(self) -> int:
        """T, the number of commands."""
        return len(self.commands)

    @property
    def trajectory(self) -> np.ndarray:
        """``np.column_stack([states, commands])``, (T, 5): what similarity and fitting consume."""
        return np.column_stack([self.states, self.commands])


def _read_only(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def _episode(manifest: Manifest, index: int) -> Episode:
    arrays, attrs = read_episode(manifest, index)
    source = manifest.episode_files[index]
    if EPISODE_METADATA_ATTR not in attrs:
        raise DatasetError(f"{source}: episode {index} has no {EPISODE_METADATA_ATTR!r} attribute")
    try:
        metadata = EpisodeMetadata.from_json(str(attrs[EPISODE_METADATA_ATTR]), str(source))
    except ValueError as error:
        raise DatasetError(str(error)) from None
    n_steps = arrays.n_steps
    observations = arrays.observations
    if observations.ndim != 2 or observations.shape[1] <= COMMAND_SLICE.stop:
        raise DatasetError(f"{source}: observations of shape {observations.shape} are not HCSDriving's")
    if arrays.actions.shape != (n_steps, 2):
        raise DatasetError(f"{source}: commands have shape {arrays.actions.shape}, expected ({n_steps}, 2)")
    if not np.array_equal(observations[1:, COMMAND_SLICE], arrays.actions):
        raise DatasetError(f"{source}: commands disagree with the command slots of the next observations")
    if metadata.n_steps != n_steps:
        raise DatasetError(f"{source}: metadata says {metadata.n_steps} steps, arrays hold {n_steps}")
    if POSE_INFO not in arrays.infos:
        raise DatasetError(f"{source}: infos lack {POSE_INFO!r}")
    infos = {key: _read_only(values) for key, values in arrays.infos.items()}
    intended = infos.pop(INTENDED_ACTION_INFO, None)
    return Episode(
        states=_read_only(observations[:-1, STATE_SLICE]),
        commands=_read_only(arrays.actions),
        observations=_read_only(observations),
        poses=infos[POSE_INFO],
        intended_commands=None if intended is None else intended[1:],
        rewards=_read_only(arrays.rewards),
        infos=infos,
        metadata=metadata,
        source=source,
        index=index,
    )


def load(path: str | os.PathLike[str], episodes: Iterable[int] | None = None) -> list[Episode]:
    """The episodes (all, or the given indices) of the dataset at ``path``.

    ``path`` is a dataset directory as written by the recorder (or its ``data`` subdirectory).
    Every file is checked; ``DatasetError`` (a ``ValueError``) names the file and what is wrong.
    """
    manifest = read_manifest(path)
    indices = range(manifest.n_episodes) if episodes is None else list(episodes)
    return [_episode(manifest, int(index)) for index in indices]
