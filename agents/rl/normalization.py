"""Observation (and reward) normalisation of the RL baselines, saved without pickle.

Every training run wraps its :class:`~agents.rl.vec_env.HCSVecEnv` in SB3's ``VecNormalize``, in one
of three modes (``normalize_obs``):

* ``"fixed"``: constant physical scales (:func:`physical_scales`; frozen ``VecNormalize``
  statistics, no clipping) and a constant reward factor ``reward_scale``;
* ``"running"``: SB3's running mean/variance of observations and of the discounted return
  (``VecNormalize`` defaults: clip at 10 standard deviations);
* ``"none"``: raw physical observations, rewards times ``reward_scale``.

:class:`NormalizationState` holds the statistics; it is saved inside the policy file
(:mod:`agents.rl.policy_file`: its arrays under ``normalization/``, its flags, clips and epsilon in the
JSON header; earlier policy directories kept the arrays in ``normalization.npz``, a model file of
:mod:`hcs_gym.files`, format ``hcs-gym/rl-normalization``) and applies ``VecNormalize``'s own formula,
``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)`` cast to float32, so a loaded policy
normalises raw observations exactly as training did.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from agents.rl.settings import Normalization, check_normalization
from hcs_gym.files import read_model_file, write_model_file
from hcs_gym.layout import (
    COMMAND_SLICE,
    N_PREVIEW,
    OBS_SIZE,
    PREVIEW_SPACING_M,
    PREVIEW_X_SLICE,
    PREVIEW_Y_SLICE,
)

NORMALIZATION_FILE = "normalization.npz"
NORMALIZATION_FORMAT = "hcs-gym/rl-normalization"
NORMALIZATION_FORMAT_VERSION = 1
_ARRAYS = ("obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count")
# VecNormalize's defaults for "running"
RUNNING_CLIP = 10.0
RUNNING_EPSILON = 1e-8
_RMS_START_COUNT = 1e-4  # RunningMeanStd's initial count
# the fixed physical scales (see physical_scales)
START_SPEED_MPS, SPEED_SCALE_MPS = 20.0, 10.0
LATERAL_SPEED_SCALE_MPS = 1.0
YAW_RATE_SCALE_RADPS = 0.5
STEER_SCALE_RAD, FORCE_SCALE_N = 0.2, 4000.0
BEARING_SCALE_RAD = 0.3


def physical_scales() -> tuple[np.ndarray, np.ndarray]:
    """(offset, scale), each (35,) float64: the ``"fixed"`` normalisation ``(obs - offset) / scale``.

    Chosen from the physics, not from data: lateral velocity in units of 1 m/s; longitudinal velocity
    relative to the 20 m/s start speed in units of 10 m/s; yaw rate in units of 0.5 rad/s (25 m/s on a
    50 m radius); the previous command over its limits (0.2 rad, 4000 N); preview point j, nominally
    d_j = j * 100/15 m ahead, as (x_j - d_j) / d_j (0 on a straight) and y_j / (0.3 d_j) (about its
    bearing from the car's axis in units of 0.3 rad).
    """
    distance = PREVIEW_SPACING_M * np.arange(1, N_PREVIEW + 1)
    offset = np.zeros(OBS_SIZE)
    scale = np.ones(OBS_SIZE)
    offset[1] = START_SPEED_MPS
    scale[0:3] = (LATERAL_SPEED_SCALE_MPS, SPEED_SCALE_MPS, YAW_RATE_SCALE_RADPS)
    scale[COMMAND_SLICE] = (STEER_SCALE_RAD, FORCE_SCALE_N)
    offset[PREVIEW_X_SLICE] = distance
    scale[PREVIEW_X_SLICE] = distance
    scale[PREVIEW_Y_SLICE] = BEARING_SCALE_RAD * distance
    return offset, scale


@dataclass(frozen=True)
class NormalizationState:
    """VecNormalize's statistics and flags (see module docstring); arrays float64."""

    kind: Normalization
    norm_obs: bool
    norm_reward: bool
    clip_obs: float  # math.inf: no clipping
    clip_reward: float
    epsilon: float
    gamma: float
    obs_mean: np.ndarray
    obs_var: np.ndarray
    obs_count: float
    ret_mean: float
    ret_var: float
    ret_count: float

    @classmethod
    def initial(cls, kind: Normalization, reward_scale: float, gamma: float) -> NormalizationState:
        """The statistics a run starts from: physical scales / running from scratch / identity."""
        check_normalization(kind)
        if kind == "running":
            return cls(
                kind=kind,
                norm_obs=True,
                norm_reward=True,
                clip_obs=RUNNING_CLIP,
                clip_reward=RUNNING_CLIP,
                epsilon=RUNNING_EPSILON,
                gamma=gamma,
                obs_mean=np.zeros(OBS_SIZE),
                obs_var=np.ones(OBS_SIZE),
                obs_count=_RMS_START_COUNT,
                ret_mean=0.0,
                ret_var=1.0,
                ret_count=_RMS_START_COUNT,
            )
        offset, scale = physical_scales() if kind == "fixed" else (np.zeros(OBS_SIZE), np.ones(OBS_SIZE))
        return cls(
            kind=kind,
            norm_obs=kind == "fixed",
            norm_reward=True,
            clip_obs=math.inf,
            clip_reward=math.inf,
            epsilon=0.0,
            gamma=gamma,
            obs_mean=offset,
            obs_var=scale**2,
            obs_count=0.0,
            ret_mean=0.0,
            ret_var=1.0 / reward_scale**2,
            ret_count=0.0,
        )

    @property
    def training(self) -> bool:
        """Whether the statistics follow the data (only ``"running"``)."""
        return self.kind == "running"

    def wrap(self, venv: VecEnv) -> VecNormalize:
        """A VecNormalize over ``venv`` holding these statistics (updating them if ``training``)."""
        wrapped = VecNormalize(
            venv,
            training=self.training,
            norm_obs=self.norm_obs,
            norm_reward=self.norm_reward,
            clip_obs=self.clip_obs,
            clip_reward=self.clip_reward,
            gamma=self.gamma,
            epsilon=self.epsilon,
        )
        wrapped.obs_rms.mean = self.obs_mean.copy()
        wrapped.obs_rms.var = self.obs_var.copy()
        wrapped.obs_rms.count = self.obs_count
        wrapped.ret_rms.mean = np.float64(self.ret_mean)
        wrapped.ret_rms.var = np.float64(self.ret_var)
        wrapped.ret_rms.count = self.ret_count
        return wrapped

    @classmethod
    def of(cls, wrapped: VecNormalize, kind: Normalization) -> NormalizationState:
        """A snapshot of a VecNormalize's current statistics."""
        return cls(
            kind,
            bool(wrapped.norm_obs),
            bool(wrapped.norm_reward),
            float(wrapped.clip_obs),
            float(wrapped.clip_reward),
            float(wrapped.epsilon),
            float(wrapped.gamma),
            np.array(wrapped.obs_rms.mean, dtype=np.float64),
            np.array(wrapped.obs_rms.var, dtype=np.float64),
            float(wrapped.obs_rms.count),
            float(wrapped.ret_rms.mean),
            float(wrapped.ret_rms.var),
            float(wrapped.ret_rms.count),
        )

    def normalize_obs(self, observations: np.ndarray) -> np.ndarray:
        """VecNormalize.normalize_obs on raw observations (..., 35) -> float32."""
        obs = np.asarray(observations, dtype=np.float32)
        if not self.norm_obs:
            return obs.copy()
        scaled = (obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon)
        return np.clip(scaled, -self.clip_obs, self.clip_obs).astype(np.float32)

    # -- files -----------------------------------------------------------------------------------
    def to_parts(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """(JSON part: flags, clips, epsilon, gamma; arrays: the statistics, float64) for a model file."""
        arrays = {name: np.array(getattr(self, name), dtype=np.float64) for name in _ARRAYS}
        meta = {
            "kind": self.kind,
            "norm_obs": self.norm_obs,
            "norm_reward": self.norm_reward,
            "clip_obs": None if math.isinf(self.clip_obs) else self.clip_obs,
            "clip_reward": None if math.isinf(self.clip_reward) else self.clip_reward,
            "epsilon": self.epsilon,
            "gamma": self.gamma,
        }
        return meta, arrays

    @classmethod
    def from_parts(cls, meta: Any, stored: dict[str, np.ndarray], source: str) -> NormalizationState:
        """The state :meth:`to_parts` described, read off ``source`` (ValueError naming it if the parts
        are incomplete, of other shapes or not finite)."""
        missing = [name for name in _ARRAYS if name not in stored]
        if missing:
            raise ValueError(f"{source}: damaged normalisation, missing {missing}")
        try:
            arrays = {name: np.asarray(stored[name], dtype=np.float64) for name in _ARRAYS}
            clips = {k: math.inf if meta[k] is None else float(meta[k]) for k in ("clip_obs", "clip_reward")}
            state = cls(
                kind=check_normalization(meta["kind"]),
                norm_obs=bool(meta["norm_obs"]),
                norm_reward=bool(meta["norm_reward"]),
                epsilon=float(meta["epsilon"]),
                gamma=float(meta["gamma"]),
                obs_mean=arrays["obs_mean"],
                obs_var=arrays["obs_var"],
                **clips,
                **{k: float(arrays[k]) for k in ("obs_count", "ret_mean", "ret_var", "ret_count")},
            )
        except (KeyError, TypeError, ValueError) as error:
            raise ValueError(f"{source}: not a valid normalisation ({error})") from error
        for name in ("obs_mean", "obs_var"):
            values = getattr(state, name)
            if values.shape != (OBS_SIZE,) or not np.all(np.isfinite(values)):
                raise ValueError(
                    f"{source}: {name} must be {OBS_SIZE} finite values, got shape {values.shape}"
                )
        if np.any(state.obs_var + state.epsilon <= 0.0):
            raise ValueError(f"{source}: obs_var + epsilon must be > 0")
        return state

    def save(self, directory: Path) -> dict[str, Any]:
        """Write ``normalization.npz`` into ``directory`` (the file of hcs-gym's earlier SB3-zip policy
        directories); returns the JSON part."""
        meta, arrays = self.to_parts()
        write_model_file(
            directory / NORMALIZATION_FILE, NORMALIZATION_FORMAT, NORMALIZATION_FORMAT_VERSION, {}, arrays
        )
        return meta

    @classmethod
    def load(cls, directory: Path, meta: dict[str, Any]) -> NormalizationState:
        """Read what :meth:`save` wrote (ValueError naming the file if it is missing or damaged)."""
        path = directory / NORMALIZATION_FILE
        _, stored = read_model_file(
            path, NORMALIZATION_FORMAT, NORMALIZATION_FORMAT_VERSION, what="normalisation", required=_ARRAYS
        )
        return cls.from_parts(meta, stored, str(path))
