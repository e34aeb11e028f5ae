"""The acting network of a PPO, SAC or TD3 model: described as JSON, its weights as named arrays, rebuilt.

A policy acts through one torch module of SB3 (:func:`acting_network`): PPO's whole
``ActorCriticPolicy`` (mean, ``log_std`` and value head), SAC's and TD3's actor
(``stable_baselines3.sac.policies.Actor``, ``stable_baselines3.td3.policies.Actor``; the critics and
the target networks are only needed to train). :func:`describe_network` gives what rebuilds it - the
class, the activation's name and the constructor's plain settings (``net_arch``, ``use_sde``,
``log_std_init``, ...) - and :func:`network_arrays` its ``state_dict`` as float arrays.
:func:`build_network` rebuilds the module from a description read off a file, after checking every
setting against an allow-list and the weights the file holds against what the ``net_arch`` needs
(nothing is allocated from a size the file merely claims), and :func:`load_network_arrays` loads the
arrays with torch's ``load_state_dict`` after checking names, shapes, dtypes and finiteness. No
pickle, no ``torch.load``.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.sac.policies import Actor as SACActor
from stable_baselines3.td3.policies import Actor as TD3Actor

from agents.rl.settings import check_algorithm
from hcs_gym.checks import is_integer

NETWORK_CLASSES: Mapping[str, type[BasePolicy]] = {
    "ppo": ActorCriticPolicy,
    "sac": SACActor,
    "td3": TD3Actor,
}
"""algo -> the SB3 module its policy acts through."""
ACTIVATIONS = ("Tanh", "ReLU", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus", "Identity")
"""The ``torch.nn`` activations a saved network may name."""
_FLAG, _NUMBER = "flag", "number"
_SETTINGS: Mapping[str, Mapping[str, str]] = {
    "ppo": {
        "use_sde": _FLAG,
        "log_std_init": _NUMBER,
        "full_std": _FLAG,
        "use_expln": _FLAG,
        "squash_output": _FLAG,
        "ortho_init": _FLAG,
        "share_features_extractor": _FLAG,
        "normalize_images": _FLAG,
    },
    "sac": {
        "use_sde": _FLAG,
        "log_std_init": _NUMBER,
        "full_std": _FLAG,
        "use_expln": _FLAG,
        "clip_mean": _NUMBER,
        "normalize_images": _FLAG,
    },
    "td3": {"normalize_images": _FLAG},
}
"""algo -> the constructor settings (besides ``net_arch`` and the activation) a description may hold."""
_NOT_SAVED = {"observation_space", "action_space", "lr_schedule", "optimizer_class", "optimizer_kwargs"}
_NOT_SAVED |= {"features_extractor", "features_dim", "features_extractor_class", "features_extractor_kwargs"}


def algorithm_class(algo: str) -> type[BaseAlgorithm]:
    """The SB3 class of ``algo`` ("ppo", "sac", "td3")."""
    from stable_baselines3 import PPO, SAC, TD3

    return {"ppo": PPO, "sac": SAC, "td3": TD3}[check_algorithm(algo)]


def acting_network(model: BaseAlgorithm | BasePolicy, source: str = "model") -> tuple[str, BasePolicy]:
    """(algo, module) a PPO, SAC or TD3 model - or that module itself - acts through (module
    docstring); ValueError for anything else, such as a policy with its own features extractor."""
    if isinstance(model, BaseAlgorithm):
        algos = [a for a in NETWORK_CLASSES if type(model) is algorithm_class(a)]
        if not algos:
            raise ValueError(
                f"{source}: a {type(model).__name__} model; hcs-gym's RL policies are PPO, SAC, TD3"
            )
        network = model.policy if algos[0] == "ppo" else model.policy.actor
    else:
        network = model
    found = [a for a, cls in NETWORK_CLASSES.items() if type(network) is cls]
    if not found:
        raise ValueError(
            f"{source}: {type(network).__name__} is not a network hcs-gym saves "
            f"(PPO's ActorCriticPolicy, SAC's or TD3's actor)"
        )
    if type(network.features_extractor) is not FlattenExtractor:
        raise ValueError(
            f"{source}: the network's features extractor is not SB3's FlattenExtractor (MlpPolicy)"
        )
    return found[0], network


def describe_network(algo: str, network: BasePolicy) -> dict[str, Any]:
    """JSON-able description that :func:`build_network` rebuilds ``network`` from: ``class``,
    ``activation``, ``net_arch`` and ``settings``."""
    parameters = dict(network._get_constructor_parameters())
    activation_fn = parameters.pop("activation_fn")
    activation = activation_fn.__name__
    if activation not in ACTIVATIONS or activation_fn is not getattr(torch.nn, activation):
        raise ValueError(f"cannot save a network with activation {activation}; savable: {list(ACTIVATIONS)}")
    net_arch = parameters.pop("net_arch")
    settings = {k: v for k, v in parameters.items() if k not in _NOT_SAVED and v is not None}
    unknown = sorted(set(settings) - set(_SETTINGS[algo]))
    if unknown:
        raise ValueError(f"cannot save a {algo.upper()} network with settings {unknown}")
    return {
        "class": f"{NETWORK_CLASSES[algo].__module__}.{NETWORK_CLASSES[algo].__qualname__}",
        "activation": activation,
        "net_arch": net_arch,
        "settings": {k: bool(v) if _SETTINGS[algo][k] == _FLAG else float(v) for k, v in settings.items()},
    }


def network_arrays(network: BasePolicy) -> dict[str, np.ndarray]:
    """The network's ``state_dict`` as numpy arrays (copies), named as torch names them."""
    return {name: tensor.detach().cpu().numpy().copy() for name, tensor in network.state_dict().items()}


def build_network(
    algo: str,
    description: Any,
    observation_space: spaces.Box,
    action_space: spaces.Box,
    stored_weights: int,
    source: str,
) -> BasePolicy:
    """A fresh ``algo`` network from a :func:`describe_network` description read off ``source``, which
    holds ``stored_weights`` numbers of weights; ValueError naming ``source`` for a foreign class, an
    unknown activation or setting, or a ``net_arch`` that needs more weights than the file holds."""
    if not isinstance(description, dict):
        raise ValueError(f"{source}: damaged RL policy file (its network description is not an object)")
    cls = NETWORK_CLASSES[algo]
    expected = f"{cls.__module__}.{cls.__qualname__}"
    if description.get("class") != expected:
        raise ValueError(
            f"{source}: network class {description.get('class')!r}; a {algo.upper()} policy is {expected}"
        )
    activation = description.get("activation")
    if activation not in ACTIVATIONS:
        raise ValueError(f"{source}: unknown activation {activation!r}; known: {list(ACTIVATIONS)}")
    net_arch = _check_net_arch(algo, description.get("net_arch"), source)
    settings = description.get("settings")
    if not isinstance(settings, dict) or set(settings) - set(_SETTINGS[algo]):
        raise ValueError(
            f"{source}: network settings must be some of {sorted(_SETTINGS[algo])}, got {settings!r}"
        )
    for name, value in settings.items():
        flag = _SETTINGS[algo][name] == _FLAG
        if isinstance(value, bool) != flag or not isinstance(value, bool | int | float):
            raise ValueError(
                f"{source}: network setting {name} must be a {_SETTINGS[algo][name]}, got {value!r}"
            )
    needed = _least_weights(algo, net_arch, observation_space.shape[0], action_space.shape[0])
    if needed > stored_weights:
        raise ValueError(
            f"{source}: net_arch {net_arch} needs at least {needed} weights, the file holds {stored_weights}"
        )
    kwargs = {"net_arch": net_arch, "activation_fn": getattr(torch.nn, activation), **settings}
    if algo == "ppo":
        return ActorCriticPolicy(
            observation_space, action_space, zero_schedule, **{**kwargs, "ortho_init": False}
        )
    extractor = FlattenExtractor(observation_space)
    return cls(
        observation_space,
        action_space,
        features_extractor=extractor,
        features_dim=extractor.features_dim,
        **kwargs,
    )


def load_network_arrays(network: BasePolicy, arrays: Mapping[str, np.ndarray], source: str) -> None:
    """Load ``arrays`` into ``network`` (torch's ``load_state_dict``) after checking that they are
    exactly its entries, each of its shape and dtype and finite; ValueError naming ``source`` else."""
    wanted = network.state_dict()
    missing, unexpected = sorted(set(wanted) - set(arrays)), sorted(set(arrays) - set(wanted))
    if missing or unexpected:
        raise ValueError(
            f"{source}: the network's weights do not fit the network its header describes "
            f"(missing {missing}, unexpected {unexpected})"
        )
    tensors = {}
    for name, target in wanted.items():
        array = arrays[name]
        expected_dtype = torch.empty(0, dtype=target.dtype).numpy().dtype
        if array.shape != tuple(target.shape) or array.dtype != expected_dtype:
            raise ValueError(
                f"{source}: network weight {name} is {array.dtype} of shape {array.shape}, the network "
                f"its header describes needs {expected_dtype} of shape {tuple(target.shape)}"
            )
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{source}: network weight {name} is not finite")
        tensors[name] = torch.from_numpy(np.ascontiguousarray(array))
    network.load_state_dict(tensors, strict=True)
    network.set_training_mode(False)


def _check_net_arch(algo: str, net_arch: Any, source: str) -> list[int] | dict[str, list[int]]:
    def layers(value: Any) -> bool:
        return isinstance(value, list) and all(is_integer(n) and n >= 1 for n in value)

    if layers(net_arch):
        return [int(n) for n in net_arch]
    pair = algo == "ppo" and isinstance(net_arch, dict) and set(net_arch) == {"pi", "vf"}
    if pair and layers(net_arch["pi"]) and layers(net_arch["vf"]):
        return {k: [int(n) for n in v] for k, v in net_arch.items()}
    raise ValueError(f"{source}: net_arch must list hidden layer sizes >= 1, got {net_arch!r}")


def _least_weights(
    algo: str, net_arch: list[int] | dict[str, list[int]], n_inputs: int, n_actions: int
) -> int:
    """A lower bound on the weights of ``algo``'s network with these hidden layers (its linear layers'
    weights and biases, heads included)."""

    def chain(sizes: list[int], n_out: int) -> int:
        widths = [n_inputs, *sizes, n_out]
        return sum((a + 1) * b for a, b in itertools.pairwise(widths))

    if algo != "ppo":
        return chain(list(net_arch), n_actions)  # type: ignore[arg-type]
    arch = net_arch if isinstance(net_arch, dict) else {"pi": net_arch, "vf": net_arch}
    return chain(arch["pi"], n_actions) + chain(arch["vf"], 1)


def zero_schedule(_progress_remaining: float) -> float:
    """A learning-rate schedule for networks that only act (0 throughout)."""
    return 0.0
