"""How much each learner of ``hcs-gym compare`` may train, and how much driving scores it.

Two budgets (:data:`BUDGETS`):

* ``"full"`` - the README run: each preset's HCS model by the per-preset recipe
  (:mod:`agents.compare.recipes`: its representation and hidden units, trained on its shipped
  demonstrations - the models ``hcs-gym demo`` and ``experiments/hcs_fidelity.py`` train), its BC
  model on the same data sized to match, PPO and SAC with ``experiments/rl_baselines.py``'s budgets
  (1.2 M and 300 k samples: about 2.5 and 5 minutes of training on 2 cores) and the RL baselines'
  tuned settings (:data:`agents.rl.DEFAULTS`); criteria on 20 unseen 2 km roads and the evaluation
  README's s-curve grid (radii 10-160 m x start speeds 10-40 m/s); sigma on the roads of the held-out
  recordings (:mod:`agents.compare.scoring`).
* ``"tiny"`` - every step exercised in well under two minutes (the test's): one short perturbed
  demonstration recorded on the fly, one hidden unit, a few BC epochs, a few hundred RL samples with
  small networks; one short road, a 60 s time limit. Its models are not meant to drive well.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

from agents.rl.settings import check_algorithm
from hcs_gym.checks import check_non_negative_int, check_positive_int


@dataclass(frozen=True)
class Budget:
    """Training and scoring sizes of one comparison run (module docstring).

    * ``demonstration_episodes``, ``demonstration_road_m``: None - the recipe's shipped
      demonstrations (:func:`agents.compare.recipes.shipped_demonstrations`); else that many perturbed
      demonstrations of that length recorded per preset (:func:`agents.compare.recipes.demonstrations`);
    * ``hcs_hidden_units``, ``hcs_candidates``: the cascade network's size (None: the recipe's) and
      candidate pool;
    * ``bc_max_epochs``: the BC network's epoch cap (it stops early on its validation split);
    * ``rl_timesteps``: samples (decisions, all cars summed) per RL algorithm;
    * ``rl_options``: extra :func:`agents.rl.train_rl` keyword arguments per algorithm (``n_envs``,
      ``hyperparameters``; empty: the tuned defaults);
    * ``rl_eval_roads``: held-out roads of train_rl's periodic check (0: none);
    * ``n_roads``, ``road_length_m``: the unseen roads every policy is scored on (defaults of the CLI);
    * ``stability_radii_m``, ``stability_speeds_mps``: the s-curve grid of the stability maps;
    * ``env_kwargs``: options of every scoring env (e.g. a shorter ``time_limit_s``).
    """

    name: str
    demonstration_episodes: int | None
    demonstration_road_m: float
    hcs_hidden_units: int | None
    hcs_candidates: int
    bc_max_epochs: int
    rl_timesteps: Mapping[str, int]
    rl_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    rl_eval_roads: int = 20
    n_roads: int = 20
    road_length_m: float = 2000.0
    stability_radii_m: tuple[float, ...] = (10.0, 20.0, 40.0, 80.0, 160.0)
    stability_speeds_mps: tuple[float, ...] = (10.0, 20.0, 30.0, 40.0)
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("demonstration_episodes", "hcs_hidden_units"):
            if getattr(self, name) is not None:
                check_positive_int(getattr(self, name), f"budget {name}")
        for name in ("hcs_candidates", "bc_max_epochs", "n_roads"):
            check_positive_int(getattr(self, name), f"budget {name}")
        check_non_negative_int(self.rl_eval_roads, "budget rl_eval_roads")
        for name in ("demonstration_road_m", "road_length_m"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0.0 < value < float("inf")):
                raise ValueError(f"budget {name} must be finite and > 0 m, got {value!r}")
        timesteps = {
            check_algorithm(a): check_positive_int(n, f"{a} timesteps") for a, n in self.rl_timesteps.items()
        }
        object.__setattr__(self, "rl_timesteps", MappingProxyType(timesteps))
        options = {check_algorithm(a): MappingProxyType(dict(o)) for a, o in self.rl_options.items()}
        object.__setattr__(self, "rl_options", MappingProxyType(options))
        object.__setattr__(self, "env_kwargs", MappingProxyType(dict(self.env_kwargs)))
        object.__setattr__(self, "stability_radii_m", tuple(float(r) for r in self.stability_radii_m))
        object.__setattr__(self, "stability_speeds_mps", tuple(float(v) for v in self.stability_speeds_mps))

    def timesteps(self, algo: str) -> int:
        """The RL budget of ``algo`` (ValueError for an unknown algorithm or one this budget lacks)."""
        algo = check_algorithm(algo)
        if algo not in self.rl_timesteps:
            raise ValueError(
                f"budget {self.name!r} has no timesteps for {algo} (it has {list(self.rl_timesteps)})"
            )
        return self.rl_timesteps[algo]

    def with_timesteps(self, timesteps: int) -> Budget:
        """A copy giving every RL algorithm ``timesteps`` samples (ValueError when <= 0)."""
        n = check_positive_int(timesteps, "timesteps")
        return replace(self, rl_timesteps={a: n for a in self.rl_timesteps})


_TINY_RL_NET = {"net_arch": (16, 16)}
BUDGETS: Mapping[str, Budget] = MappingProxyType(
    {
        "full": Budget(
            name="full",
            demonstration_episodes=None,
            demonstration_road_m=2000.0,
            hcs_hidden_units=None,
            hcs_candidates=8,
            bc_max_epochs=300,
            rl_timesteps={"ppo": 1_200_000, "sac": 300_000, "td3": 300_000},
        ),
        "tiny": Budget(
            name="tiny",
            demonstration_episodes=1,
            demonstration_road_m=400.0,
            hcs_hidden_units=1,
            hcs_candidates=2,
            bc_max_epochs=3,
            rl_timesteps={"ppo": 256, "sac": 200, "td3": 200},
            rl_options={
                "ppo": {
                    "n_envs": 4,
                    "hyperparameters": {"n_steps": 64, "batch_size": 64, "n_epochs": 1, **_TINY_RL_NET},
                },
                "sac": {
                    "n_envs": 2,
                    "hyperparameters": {"learning_starts": 100, "batch_size": 32, **_TINY_RL_NET},
                },
                "td3": {
                    "n_envs": 2,
                    "hyperparameters": {"learning_starts": 100, "batch_size": 32, **_TINY_RL_NET},
                },
            },
            rl_eval_roads=0,
            n_roads=1,
            road_length_m=300.0,
            stability_radii_m=(20.0, 80.0),
            stability_speeds_mps=(15.0,),
            env_kwargs={"time_limit_s": 60.0},
        ),
    }
)


def budget_named(name: str | Budget) -> Budget:
    """A :class:`Budget` itself, or the one of :data:`BUDGETS` called ``name`` (ValueError otherwise)."""
    if isinstance(name, Budget):
        return name
    if name not in BUDGETS:
        raise ValueError(f"unknown budget {name!r}; choose one of {list(BUDGETS)}")
    return BUDGETS[name]
