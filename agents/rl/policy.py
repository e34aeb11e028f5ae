"""A trained RL policy of this project: raw observations in, physical actions out.

:class:`RLPolicy` wraps the acting network of an SB3 model trained on
:class:`~agents.rl.vec_env.HCSVecEnv` (actions rescaled to [-1, 1], observations normalised, decisions
every ``action_repeat`` physics steps) and undoes all of it, so it drives the plain 50 Hz
``HCSDriving-v0`` like any other SB3-style policy: ``predict(observation (35,) or (n, 35) in physical
units, state, episode_start, deterministic)`` -> ``(action (2,) or (n, 2) [delta_rad, P_f_N], state)``.
With ``action_repeat`` k > 1 it holds each decision for k calls, carrying the held action and the calls
left in SB3's ``state`` (:class:`HoldState`; pass it back each call; ``episode_start`` or
``state=None`` starts a new decision) - in the env that is exactly the trajectory of an env with
``action_repeat=k``.

A saved policy is one pickle-free file, ``policy.npz`` (:mod:`agents.rl.policy_file`), usually in the
training run's directory. :func:`load_rl_policy` reads it; SB3 zips - the policy directories of earlier
hcs-gym versions (:mod:`agents.rl.sb3_zip`) - load only with ``trust_pickle=True``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.utils import set_random_seed

from agents.rl.network import acting_network
from agents.rl.normalization import NormalizationState
from agents.rl.policy_file import POLICY_FILE, check_spaces, read_policy_file, write_policy_file
from agents.rl.sb3_zip import SB3_MODEL_FILE, SB3_POLICY_RECORD, read_sb3_policy_dir
from agents.rl.vec_env import rescaled_action_space
from hcs_gym.checks import check_positive_int
from hcs_gym.env import action_space
from hcs_gym.layout import OBS_SIZE


class HoldState(NamedTuple):
    """SB3 ``state`` of an :class:`RLPolicy` with action repeat: per car, the held physical action and
    how many more calls hold it."""

    action: np.ndarray  # (n, 2) float32
    calls_left: np.ndarray  # (n,) int64


class RLPolicy:
    """SB3-style policy of a trained RL baseline (module docstring).

    ``model``: a PPO, SAC or TD3 model or its acting network (:func:`agents.rl.network.acting_network`;
    kept as ``model``, on the CPU); ``normalization``: the statistics training used; ``action_repeat``:
    physics steps per decision during training; ``metadata``: the training record (``algo``,
    ``training``, ...), the file's header when loaded from disk.
    """

    def __init__(
        self,
        model: BaseAlgorithm | BasePolicy,
        normalization: NormalizationState,
        action_repeat: int,
        metadata: Mapping[str, Any] | None = None,
        source: str = "RLPolicy",
    ) -> None:
        self.algo, self.model = acting_network(model, source)
        check_spaces(self.model.observation_space, self.model.action_space, source)
        self.normalization = normalization
        self.action_repeat = check_positive_int(action_repeat, "action_repeat")
        self.metadata = {**(metadata or {}), "algo": self.algo}
        _, self._to_physical = rescaled_action_space(action_space())

    def __getstate__(self) -> dict[str, Any]:
        """Picklable (for process workers of :func:`hcs_gym.evaluation.evaluate`): the action map is
        rebuilt on unpickling."""
        return {k: v for k, v in self.__dict__.items() if k != "_to_physical"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        _, self._to_physical = rescaled_action_space(action_space())

    def set_random_seed(self, seed: int) -> None:
        """Seed the network's sampling (``deterministic=False``) as SB3's ``set_random_seed`` of the
        model does; :func:`hcs_gym.evaluation.evaluate` calls it with each evaluation seed."""
        set_random_seed(seed)
        self.model.action_space.seed(seed)

    def predict(
        self,
        observation: np.ndarray,
        state: HoldState | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, HoldState | None]:
        """Physical actions for raw observations (35,) or (n, 35); see the module docstring."""
        obs = np.asarray(observation, dtype=np.float32)
        if obs.shape[-1:] != (OBS_SIZE,) or obs.ndim not in (1, 2):
            raise ValueError(f"observation must have shape ({OBS_SIZE},) or (n, {OBS_SIZE}), got {obs.shape}")
        batch = obs.reshape(-1, OBS_SIZE)
        if self.action_repeat == 1:
            actions, new_state = self._decide(batch, deterministic), None
        else:
            actions, new_state = self._hold(batch, state, episode_start, deterministic)
        return (actions[0] if obs.ndim == 1 else actions), new_state

    def _hold(
        self,
        batch: np.ndarray,
        state: HoldState | None,
        episode_start: np.ndarray | None,
        deterministic: bool,
    ) -> tuple[np.ndarray, HoldState]:
        n = batch.shape[0]
        if state is None:
            held, calls_left = np.zeros((n, 2), dtype=np.float32), np.zeros(n, dtype=np.int64)
        else:
            held, calls_left = np.array(state.action, dtype=np.float32), np.asarray(state.calls_left)
            if held.shape != (n, 2) or calls_left.shape != (n,):
                raise ValueError(f"state holds {calls_left.shape[0]} cars, the observation {n}")
        due = calls_left <= 0
        if episode_start is not None:
            due = due | np.asarray(episode_start, dtype=bool).reshape(n)
        if due.any():
            held[due] = self._decide(batch[due], deterministic)
        calls_left = np.where(due, self.action_repeat - 1, calls_left - 1)
        return held.copy(), HoldState(held, calls_left)

    def _decide(self, batch: np.ndarray, deterministic: bool) -> np.ndarray:
        scaled, _ = self.model.predict(self.normalization.normalize_obs(batch), deterministic=deterministic)
        return self._to_physical(np.asarray(scaled, dtype=np.float32)).astype(np.float32)

    # -- files -----------------------------------------------------------------------------------
    def save(self, directory: str | os.PathLike[str], metadata: Mapping[str, Any] | None = None) -> Path:
        """Write ``directory/policy.npz`` (:mod:`agents.rl.policy_file`); ``metadata`` updates the
        training record kept in its header. Returns the file's path."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        record = {**self.metadata, **(metadata or {}), "algo": self.algo}
        path = write_policy_file(
            directory / POLICY_FILE, self.algo, self.model, self.normalization, self.action_repeat, record
        )
        self.metadata = record
        return path


def load_rl_policy(path: str | os.PathLike[str], trust_pickle: bool = False) -> RLPolicy:
    """Load ``policy.npz`` (written by :meth:`RLPolicy.save`), given as the file or its directory.

    No file content is executed: a missing, damaged or foreign file, a network that does not fit its
    header, or spaces that are not HCSDriving-v0's raise ValueError naming the file. An SB3 zip (a
    policy directory of earlier hcs-gym versions: ``policy.json`` + ``model.zip``) unpickles on load,
    which can run code: it is refused unless ``trust_pickle`` (then load only files you trust).
    """
    path = Path(path)
    sb3_directory = _sb3_zip_directory(path)
    if sb3_directory is not None:
        parts = read_sb3_policy_dir(sb3_directory, trust_pickle)
        source = sb3_directory
    else:
        source = path / POLICY_FILE if path.is_dir() else path
        parts = read_policy_file(source)
    return RLPolicy(parts.network, parts.normalization, parts.action_repeat, parts.record, str(source))


def _sb3_zip_directory(path: Path) -> Path | None:
    """The SB3-zip policy directory ``path`` names (the directory, its policy.json or a zip), or None."""
    if path.is_dir():
        if (path / POLICY_FILE).is_file():
            return None
        return path if any((path / name).is_file() for name in (SB3_POLICY_RECORD, SB3_MODEL_FILE)) else None
    return path.parent if path.name == SB3_POLICY_RECORD or path.suffix == ".zip" else None
