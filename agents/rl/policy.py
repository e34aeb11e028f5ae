"""A trained SB3 model as a policy of this project: raw observations in, physical actions out.

:class:`RLPolicy` wraps an SB3 model trained on :class:`~agents.rl.vec_env.HCSVecEnv` (actions
rescaled to [-1, 1], observations normalised, decisions every ``action_repeat`` physics steps) and
undoes all of it, so it drives the plain 50 Hz ``HCSDriving-v0`` like any other SB3-style policy:
``predict(observation (35,) or (n, 35) in physical units, state, episode_start, deterministic)`` ->
``(action (2,) or (n, 2) [delta_rad, P_f_N], state)``. With ``action_repeat`` k > 1 it holds each
decision for k calls, carrying the held action and the calls left in SB3's ``state``
(:class:`HoldState`; pass it back each call; ``episode_start`` or ``state=None`` starts a new
decision) - in the env that is exactly the trajectory of an env with ``action_repeat=k``.

A saved policy is a directory: ``model.zip`` (SB3's format - a zip that contains pickled Python
objects, so load only files you trust), ``normalization.npz`` and ``policy.json`` (format name and
version, algorithm, action repeat, env keyword arguments, normalisation flags, training record),
written last so that a directory with a ``policy.json`` is complete.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm

import hcs_gym
from agents.rl.normalization import NormalizationState
from agents.rl.settings import check_algorithm
from agents.rl.vec_env import ACTION_HIGH, ACTION_LOW, rescaled_action_space
from hcs_gym.checks import check_positive_int
from hcs_gym.env import action_space
from hcs_gym.layout import OBS_SIZE

POLICY_FILE = "policy.json"
MODEL_FILE = "model.zip"
POLICY_FORMAT = "hcs-gym-rl-policy"
POLICY_FORMAT_VERSION = 1


def algorithm_class(algo: str) -> type[BaseAlgorithm]:
    """The SB3 class of ``algo`` ("ppo", "sac", "td3")."""
    from stable_baselines3 import PPO, SAC, TD3

    return {"ppo": PPO, "sac": SAC, "td3": TD3}[check_algorithm(algo)]


class HoldState(NamedTuple):
    """SB3 ``state`` of an :class:`RLPolicy` with action repeat: per car, the held physical action and
    how many more calls hold it."""

    action: np.ndarray  # (n, 2) float32
    calls_left: np.ndarray  # (n,) int64


def check_model_spaces(model: BaseAlgorithm, source: str) -> None:
    """ValueError unless ``model`` acts on HCSDriving-v0: Box (35,) observations, Box (2,) actions in
    [-1, 1] (the rescaled physical actions)."""
    obs_space, act_space = model.observation_space, model.action_space
    if not isinstance(obs_space, spaces.Box) or obs_space.shape != (OBS_SIZE,):
        raise ValueError(
            f"{source}: the model's observation space {obs_space} does not match HCSDriving-v0's "
            f"Box of shape ({OBS_SIZE},)"
        )
    if (
        not isinstance(act_space, spaces.Box)
        or act_space.shape != (2,)
        or not np.all(act_space.low == ACTION_LOW)
        or not np.all(act_space.high == ACTION_HIGH)
    ):
        raise ValueError(
            f"{source}: the model's action space {act_space} does not match HCSDriving-v0's rescaled "
            f"actions Box({ACTION_LOW}, {ACTION_HIGH}, (2,))"
        )


class RLPolicy:
    """SB3-style policy of a trained RL baseline (module docstring).

    ``model``: the SB3 algorithm (its policy network is used, on the CPU); ``normalization``: the
    statistics training used; ``action_repeat``: physics steps per decision during training;
    ``metadata``: the policy.json record (``algo``, ``training``, ...) when loaded from disk.
    """

    def __init__(
        self,
        model: BaseAlgorithm,
        normalization: NormalizationState,
        action_repeat: int,
        metadata: Mapping[str, Any] | None = None,
        source: str = "RLPolicy",
    ) -> None:
        check_model_spaces(model, source)
        self.model = model
        self.normalization = normalization
        self.action_repeat = check_positive_int(action_repeat, "action_repeat")
        self.metadata = dict(metadata or {})
        _, self._to_physical = rescaled_action_space(action_space())

    def __getstate__(self) -> dict[str, Any]:
        """Picklable (for process workers of :func:`hcs_gym.evaluation.evaluate`): the action map is
        rebuilt on unpickling."""
        return {k: v for k, v in self.__dict__.items() if k != "_to_physical"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        _, self._to_physical = rescaled_action_space(action_space())

    def set_random_seed(self, seed: int) -> None:
        """Seed the model's sampling (``deterministic=False``); :func:`hcs_gym.evaluation.evaluate`
        calls it with each evaluation seed."""
        self.model.set_random_seed(seed)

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
        """Write the policy directory (module docstring); ``metadata`` updates the policy.json record."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        record = {**self.metadata, **(metadata or {})}
        algo = check_algorithm(record.get("algo", type(self.model).__name__))
        self.model.save(directory / MODEL_FILE)
        normalization = self.normalization.save(directory)
        record.update(
            format=POLICY_FORMAT,
            format_version=POLICY_FORMAT_VERSION,
            algo=algo,
            env_id=hcs_gym.ENV_ID,
            action_repeat=self.action_repeat,
            normalization=normalization,
            model_file=MODEL_FILE,
            package_version=hcs_gym.__version__,
        )
        temporary = directory / (POLICY_FILE + ".tmp")
        temporary.write_text(json.dumps(record, indent=2, sort_keys=True))
        temporary.replace(directory / POLICY_FILE)
        self.metadata = record
        return directory


def load_rl_policy(path: str | os.PathLike[str]) -> RLPolicy:
    """Load a policy directory written by :meth:`RLPolicy.save` (or its policy.json).

    SB3's model.zip contains pickled objects: load only trusted files. A missing or damaged file, a
    format of another version, or a model whose spaces do not match HCSDriving-v0 raise ValueError
    naming the file.
    """
    path = Path(path)
    directory = path.parent if path.name == POLICY_FILE else path
    policy_file = directory / POLICY_FILE
    try:
        record = json.loads(policy_file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"{policy_file}: cannot read an RL policy record ({error})") from error
    if not isinstance(record, dict) or record.get("format") != POLICY_FORMAT:
        raise ValueError(f"{policy_file}: not an {POLICY_FORMAT} file")
    if record.get("format_version") != POLICY_FORMAT_VERSION:
        raise ValueError(
            f"{policy_file}: format version {record.get('format_version')!r} is not supported "
            f"(this hcs-gym reads version {POLICY_FORMAT_VERSION})"
        )
    try:
        algo = check_algorithm(record["algo"])
        action_repeat = check_positive_int(record["action_repeat"], "action_repeat")
        normalization = NormalizationState.load(directory, record["normalization"])
        model_file = directory / str(record["model_file"])
    except (KeyError, TypeError) as error:
        raise ValueError(f"{policy_file}: incomplete RL policy record ({error!r})") from error
    except ValueError as error:
        raise ValueError(f"{policy_file}: {error}") from error
    if not model_file.is_file():
        raise ValueError(f"{model_file}: model file missing")
    try:
        # the schedules are only needed to train on: do not unpickle them
        model = algorithm_class(algo).load(
            model_file,
            device="cpu",
            custom_objects={"learning_rate": 0.0, "lr_schedule": _zero, "clip_range": _zero},
        )
    except Exception as error:  # SB3 raises many kinds for a damaged zip
        raise ValueError(f"{model_file}: cannot load the {algo.upper()} model ({error!r})") from error
    return RLPolicy(model, normalization, action_repeat, record, source=str(model_file))


def _zero(_progress_remaining: float) -> float:
    return 0.0
