"""An RL policy's file without pickle: ``policy.npz``, a model file of :mod:`hcs_gym.files`.

Format ``hcs-gym/rl-policy``, version 1. The JSON header holds

* ``algo`` ("ppo", "sac", "td3") and ``network``: the SB3 class of the acting network, its activation,
  ``net_arch`` and constructor settings (:func:`agents.rl.network.describe_network`);
* ``observation_space`` / ``action_space``: shape and dtype of each Box (its ``low`` / ``high`` are
  the arrays ``observation_space/low`` ...); the actions are the rescaled ones in [-1, 1];
* ``action_rescaling``: the [-1, 1] range mapped onto HCSDriving-v0's physical action bounds (the
  arrays ``action_rescaling/low`` and ``/high``: [delta_rad, P_f_N]);
* ``action_repeat`` (physics steps per decision) and ``normalization`` (flags, clips and epsilon of the
  observation normalisation, whose statistics are the arrays ``normalization/...``);
* the training record (``env_config``, ``training``), ``env_id`` and ``package_version``.

The network's ``state_dict`` is stored as ``network/<name>`` float arrays. What is dropped: the
optimiser state, the critics of SAC and TD3 and their target networks, the replay buffer and SB3's
schedules - a policy file drives and is scored, it cannot be trained further (``train_rl``'s
``save_sb3_zip`` keeps SB3's own zip beside it for that).

:func:`read_policy_file` checks everything before it builds anything: the format, the spaces
(HCSDriving-v0's: Box (35,) observations, Box (2,) actions in [-1, 1]), the rescaling (the env's action
bounds), the normalisation, then the network (its settings against an allow-list and its weights'
names, shapes, dtypes and finiteness, :mod:`agents.rl.network`); anything amiss raises ValueError
naming the file.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy

import hcs_gym
from agents.rl.network import build_network, describe_network, load_network_arrays, network_arrays
from agents.rl.normalization import NormalizationState
from agents.rl.settings import check_algorithm
from agents.rl.vec_env import ACTION_HIGH, ACTION_LOW
from hcs_gym.checks import check_positive_int
from hcs_gym.env import action_space as physical_action_space
from hcs_gym.files import read_model_file, under_prefix, with_prefix, write_model_file
from hcs_gym.layout import OBS_SIZE
from hcs_gym.limits import check_steps

POLICY_FILE = "policy.npz"
POLICY_FORMAT = "hcs-gym/rl-policy"
POLICY_FORMAT_VERSION = 1
SB3_ZIP_FILE = "sb3_model.zip"
"""SB3's own zip beside the policy file, written only on request (pickle: for continuing training)."""
_SPACES = ("observation_space", "action_space")
_DTYPES = ("float32", "float64")
_REQUIRED = (*(f"{s}/{b}" for s in (*_SPACES, "action_rescaling") for b in ("low", "high")),)


@dataclass(frozen=True)
class PolicyParts:
    """What a policy file holds: the acting network and what :class:`agents.rl.RLPolicy` wraps it with."""

    algo: str
    network: BasePolicy
    normalization: NormalizationState
    action_repeat: int
    record: dict[str, Any]


def check_spaces(observation_space: Any, action_space: Any, source: str) -> None:
    """ValueError unless these are HCSDriving-v0's spaces: Box (35,) observations, Box (2,) actions in
    [-1, 1] (the rescaled physical actions)."""
    if not isinstance(observation_space, spaces.Box) or observation_space.shape != (OBS_SIZE,):
        raise ValueError(
            f"{source}: the model's observation space {observation_space} does not match HCSDriving-v0's "
            f"Box of shape ({OBS_SIZE},)"
        )
    if (
        not isinstance(action_space, spaces.Box)
        or action_space.shape != (2,)
        or not np.all(action_space.low == ACTION_LOW)
        or not np.all(action_space.high == ACTION_HIGH)
    ):
        raise ValueError(
            f"{source}: the model's action space {action_space} does not match HCSDriving-v0's rescaled "
            f"actions Box({ACTION_LOW}, {ACTION_HIGH}, (2,))"
        )


def write_policy_file(
    path: str | os.PathLike[str],
    algo: str,
    network: BasePolicy,
    normalization: NormalizationState,
    action_repeat: int,
    record: Mapping[str, Any],
) -> Path:
    """Write the policy file (module docstring) atomically; ``record`` is kept in the header."""
    physical = physical_action_space()
    normalization_meta, normalization_arrays = normalization.to_parts()
    header = {
        **record,
        "algo": algo,
        "network": describe_network(algo, network),
        **{name: _space_header(getattr(network, name)) for name in _SPACES},
        "action_rescaling": {"scaled_low": ACTION_LOW, "scaled_high": ACTION_HIGH},
        "action_repeat": int(action_repeat),
        "normalization": normalization_meta,
        "env_id": hcs_gym.ENV_ID,
        "package_version": hcs_gym.__version__,
    }
    arrays = {
        **with_prefix("network", network_arrays(network)),
        **{
            f"{name}/{bound}": getattr(getattr(network, name), bound)
            for name in _SPACES
            for bound in ("low", "high")
        },
        "action_rescaling/low": physical.low,
        "action_rescaling/high": physical.high,
        **with_prefix("normalization", normalization_arrays),
    }
    return write_model_file(path, POLICY_FORMAT, POLICY_FORMAT_VERSION, header, arrays)


def read_policy_file(path: str | os.PathLike[str]) -> PolicyParts:
    """The parts of a file written by :func:`write_policy_file`, checked (module docstring)."""
    source = str(path)
    header, arrays = read_model_file(
        path, POLICY_FORMAT, POLICY_FORMAT_VERSION, what="saved RL policy", required=_REQUIRED
    )
    try:
        algo = check_algorithm(header.get("algo"))
        action_repeat = check_steps(
            check_positive_int(header.get("action_repeat"), "action_repeat"), "action_repeat"
        )
    except ValueError as error:
        raise ValueError(f"{source}: {error}") from error
    observation_space, action_space = (_read_space(header, arrays, name, source) for name in _SPACES)
    check_spaces(observation_space, action_space, source)
    _check_rescaling(header.get("action_rescaling"), arrays, source)
    normalization = NormalizationState.from_parts(
        header.get("normalization"), under_prefix("normalization", arrays), source
    )
    weights = under_prefix("network", arrays)
    stored = sum(int(a.size) for a in weights.values())
    network = build_network(algo, header.get("network"), observation_space, action_space, stored, source)
    load_network_arrays(network, weights, source)
    return PolicyParts(algo, network, normalization, action_repeat, header)


def _space_header(space: spaces.Box) -> dict[str, Any]:
    return {"shape": list(space.shape), "dtype": str(space.dtype)}


def _read_space(
    header: Mapping[str, Any], arrays: Mapping[str, np.ndarray], name: str, source: str
) -> spaces.Box:
    """The Box ``name`` of the header, its bounds checked against the shape it claims."""
    meta = header.get(name)
    if (
        not isinstance(meta, dict)
        or meta.get("dtype") not in _DTYPES
        or not isinstance(meta.get("shape"), list)
    ):
        raise ValueError(f"{source}: damaged RL policy file ({name} must give a shape and a float dtype)")
    shape = tuple(meta["shape"])
    low, high = arrays[f"{name}/low"], arrays[f"{name}/high"]
    if low.shape != shape or high.shape != shape or low.dtype.kind != "f" or high.dtype.kind != "f":
        raise ValueError(f"{source}: damaged RL policy file ({name} bounds are not floats of shape {shape})")
    if np.any(np.isnan(low)) or np.any(np.isnan(high)) or np.any(low > high):
        raise ValueError(f"{source}: damaged RL policy file ({name} bounds are NaN or low > high)")
    dtype = np.dtype(meta["dtype"])
    return spaces.Box(low.astype(dtype), high.astype(dtype), shape, dtype)


def _check_rescaling(meta: Any, arrays: Mapping[str, np.ndarray], source: str) -> None:
    """ValueError unless the policy's [-1, 1] actions map onto HCSDriving-v0's physical bounds."""
    if meta != {"scaled_low": ACTION_LOW, "scaled_high": ACTION_HIGH}:
        raise ValueError(f"{source}: action rescaling {meta!r}, expected from [{ACTION_LOW}, {ACTION_HIGH}]")
    physical = physical_action_space()
    low, high = arrays["action_rescaling/low"], arrays["action_rescaling/high"]
    if (
        low.shape != physical.shape
        or high.shape != physical.shape
        or not (np.array_equal(low, physical.low) and np.array_equal(high, physical.high))
    ):
        raise ValueError(
            f"{source}: the policy's actions were rescaled to [{low}, {high}], HCSDriving-v0's action "
            f"bounds are [{physical.low}, {physical.high}] (delta_rad, P_f_N)"
        )
