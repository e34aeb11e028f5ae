"""The RL algorithms :func:`agents.rl.train_rl` offers and their tuned default settings.

The defaults are the settings ``experiments/rl_baselines.py`` tuned so that each algorithm completes
>= 90 % of unseen generated 2 km roads within 10 minutes of wall time on 2 cores (see the README's
"RL baselines" section for the measured curves). Everything here is plain data; nothing imports torch.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any, Literal

from hcs_gym.checks import check_positive_int

ALGORITHMS = ("ppo", "sac", "td3")
NORMALIZATIONS = ("fixed", "running", "none")
Normalization = Literal["fixed", "running", "none"]


@dataclass(frozen=True)
class AlgoSettings:
    """Everything that configures one algorithm's training, besides budget and seed.

    * ``n_envs``: cars simulated in parallel (one :class:`~agents.rl.vec_env.HCSVecEnv`);
    * ``action_repeat``: physics steps (of 0.02 s) per decision; the saved policy holds its action
      that long when it drives the plain 50 Hz env;
    * ``normalize_obs``: ``"fixed"`` (the physical scales of :mod:`agents.rl.normalization`),
      ``"running"`` (SB3 ``VecNormalize`` statistics, with reward normalisation) or ``"none"``;
    * ``reward_scale``: constant factor on rewards with ``"fixed"``/``"none"`` (``"running"``
      normalises rewards by their running return's standard deviation instead);
    * ``lateral_penalty_mps``: the env's reward option for training (progress minus
      ``lateral_penalty_mps * (offset / half width)^2`` per second; the env's default is 5);
    * ``learning_rate`` and ``linear_decay`` (anneal it linearly to 0 over the budget);
    * ``net_arch``: hidden layer sizes of the actor and the critic (SB3 ``policy_kwargs``);
    * ``policy_kwargs``: SB3 ``policy_kwargs`` besides ``net_arch`` (e.g. ``log_std_init``);
    * ``action_noise_std``: Gaussian exploration noise on the [-1, 1] actions of the off-policy
      algorithms (TD3 explores only through it; None: none);
    * ``algo_kwargs``: the SB3 constructor's other keyword arguments (``gamma``, ``n_steps``, ...).
    """

    n_envs: int
    action_repeat: int
    normalize_obs: Normalization
    reward_scale: float
    lateral_penalty_mps: float
    learning_rate: float
    linear_decay: bool
    net_arch: tuple[int, ...]
    policy_kwargs: Mapping[str, Any] = field(default_factory=dict)
    action_noise_std: float | None = None
    algo_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "policy_kwargs", MappingProxyType(dict(self.policy_kwargs)))
        object.__setattr__(self, "algo_kwargs", MappingProxyType(dict(self.algo_kwargs)))
        if "net_arch" in self.policy_kwargs:
            raise ValueError("give the hidden layers as net_arch, not inside policy_kwargs")
        object.__setattr__(self, "net_arch", tuple(int(n) for n in self.net_arch))
        check_positive_int(self.n_envs, "n_envs")
        check_positive_int(self.action_repeat, "action_repeat")
        check_normalization(self.normalize_obs)
        if not self.reward_scale > 0.0:
            raise ValueError(f"reward_scale must be > 0, got {self.reward_scale!r}")
        if not self.lateral_penalty_mps >= 0.0:
            raise ValueError(f"lateral_penalty_mps must be >= 0, got {self.lateral_penalty_mps!r}")
        if not self.learning_rate > 0.0:
            raise ValueError(f"learning_rate must be > 0, got {self.learning_rate!r}")
        if self.action_noise_std is not None and not self.action_noise_std > 0.0:
            raise ValueError(f"action_noise_std must be > 0 or None, got {self.action_noise_std!r}")
        if not self.net_arch or min(self.net_arch) < 1:
            raise ValueError(f"net_arch must list hidden layer sizes >= 1, got {self.net_arch!r}")

    @property
    def gamma(self) -> float:
        return float(self.algo_kwargs.get("gamma", 0.99))

    def with_overrides(self, **changes: Any) -> AlgoSettings:
        """A copy with the given fields replaced (None values are ignored); the entries of
        ``policy_kwargs`` and ``algo_kwargs`` merge into the current ones."""
        changes = {k: v for k, v in changes.items() if v is not None}
        for name in ("policy_kwargs", "algo_kwargs"):
            if name in changes:
                changes[name] = {**getattr(self, name), **changes[name]}
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_envs": self.n_envs,
            "action_repeat": self.action_repeat,
            "normalize_obs": self.normalize_obs,
            "reward_scale": self.reward_scale,
            "lateral_penalty_mps": self.lateral_penalty_mps,
            "learning_rate": self.learning_rate,
            "linear_decay": self.linear_decay,
            "net_arch": list(self.net_arch),
            "policy_kwargs": dict(self.policy_kwargs),
            "action_noise_std": self.action_noise_std,
            "algo_kwargs": dict(self.algo_kwargs),
        }


def check_algorithm(algo: Any) -> str:
    """The algorithm's name, or ValueError listing the known ones."""
    if not isinstance(algo, str) or algo.lower() not in ALGORITHMS:
        raise ValueError(f"unknown RL algorithm {algo!r}; choose one of {list(ALGORITHMS)}")
    return algo.lower()


def check_normalization(kind: Any) -> Normalization:
    if kind not in NORMALIZATIONS:
        raise ValueError(f"normalize_obs must be one of {list(NORMALIZATIONS)}, got {kind!r}")
    return kind


DEFAULTS: Mapping[str, AlgoSettings] = MappingProxyType(
    {
        "ppo": AlgoSettings(
            n_envs=32,
            action_repeat=5,
            normalize_obs="running",
            reward_scale=0.1,
            lateral_penalty_mps=20.0,
            learning_rate=3e-4,
            linear_decay=True,
            net_arch=(64, 64),
            algo_kwargs={
                "n_steps": 256,
                "batch_size": 256,
                "n_epochs": 10,
                "gamma": 0.995,
                "gae_lambda": 0.95,
            },
        ),
        "sac": AlgoSettings(
            n_envs=8,
            action_repeat=5,
            normalize_obs="fixed",
            reward_scale=0.1,
            lateral_penalty_mps=20.0,
            learning_rate=1e-3,
            linear_decay=False,
            net_arch=(64, 64),
            algo_kwargs={
                "gamma": 0.99,
                "batch_size": 256,
                "buffer_size": 300_000,
                "learning_starts": 5_000,
                "train_freq": 1,
                "gradient_steps": 1,
            },
        ),
        "td3": AlgoSettings(
            n_envs=8,
            action_repeat=5,
            normalize_obs="fixed",
            reward_scale=0.1,
            lateral_penalty_mps=20.0,
            learning_rate=1e-3,
            linear_decay=False,
            net_arch=(64, 64),
            action_noise_std=0.1,
            algo_kwargs={
                "gamma": 0.99,
                "batch_size": 256,
                "buffer_size": 300_000,
                "learning_starts": 5_000,
                "train_freq": 1,
                "gradient_steps": 1,
            },
        ),
    }
)
