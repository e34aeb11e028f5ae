"""Stable-Baselines3 ``VecEnv`` over the natively batched ``HCSDriving-v0`` vector env.

SB3 steps N environments through its own ``VecEnv`` interface; the usual route, ``DummyVecEnv`` over N
``gym.make`` envs, advances the cars one Python call at a time. :class:`HCSVecEnv` instead drives all N
cars of one :class:`hcs_gym.vector_env.HCSDrivingVectorEnv` (one compiled kernel call per step) and
presents SB3's conventions, step for step equal to ``DummyVecEnv([lambda: RescaleAction(gym.make(
"HCSDriving-v0", **kwargs), -1, 1)] * N)`` with the same seeds (tests/test_rl_baselines.py checks
observations, rewards, dones, infos and terminal observations):

* same-step autoreset (the vector env's ``AutoresetMode.SAME_STEP``): a done env's returned observation
  is its next episode's first one; the final observation is ``infos[i]["terminal_observation"]`` and
  ``infos[i]`` is the final step's info (with ``"end_reason"``); ``reset_infos[i]`` the new episode's;
* ``infos[i]["TimeLimit.truncated"]`` = truncated and not terminated (SB3's bootstrap flag);
* rewards float32, dones bool, one info dict per car with the single env's keys and types;
* seeding: :meth:`seed` (SB3's base method) makes the next :meth:`reset` seed car i with ``seed + i``,
  which equals a single env reset with that seed; :meth:`set_options` per car (cars with equal options
  are reset together);
* actions: with ``rescale_actions`` (default) the action space is ``Box(-1, 1, (2,))`` and actions are
  mapped to physical units by the very function ``gymnasium.wrappers.RescaleAction`` applies
  (:func:`gymnasium.wrappers.utils.rescale_box`), vectorised over cars; out-of-range actions are clipped
  by the env, as there.

``get_attr``/``env_method`` see each car as a read-only :class:`CarView` (``road``, ``car_state``,
``episode_metadata``, ``config``, the spaces, ``render_mode``); ``set_attr`` raises AttributeError,
since the cars share one simulation whose configuration is fixed at construction. Nothing renders.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.wrappers import RescaleAction
from gymnasium.wrappers.utils import rescale_box
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from hcs_gym.road import Road
from hcs_gym.simulation import INFO_KEYS, EnvConfig
from hcs_gym.vector_env import HCSDrivingVectorEnv

ACTION_LOW, ACTION_HIGH = -1.0, 1.0  # the rescaled action range (RescaleAction(env, -1, 1))
_KEYS = ("pose", *INFO_KEYS)  # the single env's info keys (besides "end_reason" at the final step)


class CarView:
    """Read-only view of car i, answering ``get_attr``/``env_method`` as a single env would."""

    __slots__ = ("_index", "_owner")

    def __init__(self, owner: HCSVecEnv, index: int) -> None:
        self._owner = owner
        self._index = index

    @property
    def render_mode(self) -> None:
        return None

    @property
    def observation_space(self) -> spaces.Box:
        return self._owner.observation_space

    @property
    def action_space(self) -> spaces.Box:
        return self._owner.action_space

    @property
    def config(self) -> EnvConfig:
        return self._owner.vector_env.config

    @property
    def road(self) -> Road:
        """The Road this car drives in its current episode."""
        return self._owner.vector_env.road(self._index)

    @property
    def car_state(self) -> np.ndarray:
        """(6,) float64: x_m, y_m, psi_rad, v_xi_mps, v_eta_mps, yaw_rate_radps."""
        return self._owner.vector_env.car_states[self._index]

    @property
    def episode_metadata(self) -> dict[str, Any]:
        """JSON-serialisable record of this car's episode (HCSDrivingEnv.episode_metadata)."""
        return self._owner.vector_env.episode_metadata(self._index)

    def get_wrapper_attr(self, name: str) -> Any:
        return getattr(self, name)


class HCSVecEnv(VecEnv):
    """N cars of HCSDriving-v0 as one SB3 VecEnv (module docstring).

    ``env_kwargs`` are :class:`~hcs_gym.vector_env.HCSDrivingVectorEnv`'s (= ``gym.make``'s) keyword
    arguments: ``road``, ``random_road``, ``speed_mps``, ``action_repeat``, ``time_limit_s``,
    ``lateral_penalty_mps``, ``vehicle``. ``vector_env`` is the underlying Gymnasium vector env.
    """

    def __init__(self, num_envs: int, *, rescale_actions: bool = True, **env_kwargs: Any) -> None:
        for reserved in ("render_mode", "autoreset_mode", "num_envs"):
            if reserved in env_kwargs:
                raise ValueError(f"HCSVecEnv sets {reserved!r} itself; do not pass it")
        self.vector_env = HCSDrivingVectorEnv(num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **env_kwargs)
        self.rescale_actions = bool(rescale_actions)
        env_space = self.vector_env.single_action_space
        if self.rescale_actions:
            action_space, self._to_env_action = rescaled_action_space(env_space)
        else:
            action_space, self._to_env_action = env_space, _identity
        self._views = [CarView(self, i) for i in range(num_envs)]
        self._actions: np.ndarray | None = None
        super().__init__(num_envs, self.vector_env.single_observation_space, action_space)

    # -- VecEnv API --------------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        """Start every car's next episode (with the seeds/options set by ``seed``/``set_options``)."""
        obs = np.empty((self.num_envs, *self.observation_space.shape), dtype=self.observation_space.dtype)
        for options, mask in _option_groups(self._options):
            group_obs, infos = self.vector_env.reset(
                seed=list(self._seeds), options={**options, "reset_mask": mask}
            )
            obs[mask] = group_obs[mask]
            cars = np.flatnonzero(mask)
            for i, info in zip(cars, _info_dicts(infos, cars), strict=True):
                self.reset_infos[i] = info
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() called without a pending step_async(actions)")
        actions = np.asarray(self._actions)
        self._actions = None
        if actions.shape != (self.num_envs, *self.action_space.shape):
            raise ValueError(
                f"actions must have shape ({self.num_envs}, 2) (one action per car), got {actions.shape}"
            )
        obs, reward, terminated, truncated, infos = self.vector_env.step(self._to_env_action(actions))
        dones = terminated | truncated
        if dones.any():
            cars = np.flatnonzero(dones)
            final = infos["final_info"]
            step_infos = _info_dicts({key: _replace_rows(infos[key], cars, final[key]) for key in _KEYS})
            for i, info in zip(cars, _info_dicts(infos, cars), strict=True):
                step_infos[i]["end_reason"] = final["end_reason"][i]
                step_infos[i]["terminal_observation"] = infos["final_obs"][i]
                self.reset_infos[i] = info
        else:
            step_infos = _info_dicts(infos)
        for info, flag in zip(step_infos, (truncated & ~terminated).tolist(), strict=True):
            info["TimeLimit.truncated"] = flag
        return obs, reward.astype(np.float32), dones, step_infos

    def close(self) -> None:
        self.vector_env.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self._views[i], attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"HCSVecEnv cannot set {attr_name!r}: its cars share one simulation configured at construction "
            "(pass env keyword arguments to HCSVecEnv, or reset options through set_options)"
        )

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        return [
            getattr(self._views[i], method_name)(*method_args, **method_kwargs)
            for i in self._get_indices(indices)
        ]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """True for ``RescaleAction`` when actions are rescaled (the wrapper this adapter stands for)."""
        wrapped = self.rescale_actions and issubclass(RescaleAction, wrapper_class)
        return [wrapped for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs


def rescaled_action_space(
    env_space: spaces.Box,
) -> tuple[spaces.Box, Callable[[np.ndarray], np.ndarray]]:
    """``RescaleAction(env, -1, 1)``'s action space and its map from it to ``env_space`` (physical units):
    the function that wrapper applies, which works on batches (n, 2) as well."""
    bounds = (np.full(env_space.shape, v, dtype=env_space.dtype) for v in (ACTION_LOW, ACTION_HIGH))
    space, _, to_env = rescale_box(env_space, *bounds)
    return space, to_env


def _identity(actions: np.ndarray) -> np.ndarray:
    return actions


def _replace_rows(values: np.ndarray, rows: np.ndarray, source: np.ndarray) -> np.ndarray:
    """A copy of ``values`` with ``rows`` taken from ``source``."""
    merged = values.copy()
    merged[rows] = source[rows]
    return merged


def _info_dicts(infos: dict[str, Any], cars: np.ndarray | None = None) -> list[dict[str, Any]]:
    """Per-car info dicts (all cars, or ``cars``) with the single env's keys and Python types, from the
    vector env's batched arrays; each car gets its own ``pose`` array."""
    rows = slice(None) if cars is None else cars
    poses = np.array(infos["pose"][rows], dtype=np.float64)
    columns = [infos[key][rows].tolist() for key in INFO_KEYS]
    return [
        {"pose": pose, **dict(zip(INFO_KEYS, values, strict=True))}
        for pose, values in zip(poses, zip(*columns, strict=True), strict=True)
    ]


def _option_groups(options: list[dict[str, Any]]) -> list[tuple[dict[str, Any], np.ndarray]]:
    """Cars with equal reset options, as (options, mask) pairs, so each group resets in one call."""
    groups: list[tuple[dict[str, Any], np.ndarray]] = []
    for i, car_options in enumerate(options):
        for known, mask in groups:
            if known == car_options:
                mask[i] = True
                break
        else:
            mask = np.zeros(len(options), dtype=np.bool_)
            mask[i] = True
            groups.append((dict(car_options), mask))
    return groups


def make_reference_vec_env(num_envs: int, **env_kwargs: Any) -> VecEnv:
    """SB3's ``DummyVecEnv`` over ``RescaleAction(gym.make("HCSDriving-v0", **env_kwargs), -1, 1)``: the
    slow path :class:`HCSVecEnv` reproduces (tests compare them step by step)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    import hcs_gym

    def make() -> Callable[[], gym.Env]:
        low, high = np.float32(ACTION_LOW), np.float32(ACTION_HIGH)
        return lambda: RescaleAction(gym.make(hcs_gym.ENV_ID, **env_kwargs), low, high)

    return DummyVecEnv([make() for _ in range(num_envs)])
