"""Drive several models on the same roads at once: the 2 q perturbed models of an SPSA iteration.

Locally, every (model, road) episode is one car of ONE :class:`~hcs_gym.vector_env.HCSDrivingVectorEnv`
(:func:`hcs_gym.evaluation.drive_batch`): :class:`PolicyBank` hands each model the observations of
its own cars, so the models share one batched simulation step. With ``use_ray`` each model's episodes
are one Ray task (:func:`hcs_gym.distributed.run_tasks`, in the session the caller opened: a local
instance or a cluster); a task that fails after its retry gives no rows for its model.

Each episode starts on the road's median at the env's speed, reset seed 0; the result per model is
the list of its episodes' skill-criteria rows (:func:`hcs_gym.evaluation.skill_criteria`), in road
order, or None when its task failed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hcs_gym.evaluation import EpisodeSpec, drive_batch, skill_criteria
from hcs_gym.evaluation.parallel import episode_specs, resolve_env_kwargs
from hcs_gym.layout import OBS_SIZE

RESET_SEED = 0
"""Reset seed of every episode (the policies are deterministic; the env draws nothing else)."""


class PolicyBank:
    """Several SB3-style policies driving one batch of cars: car i by ``policies[owners[i]]``.

    ``predict`` takes (n, 35) batches only; its ``state`` is the list of the policies' own states."""

    def __init__(self, policies: Sequence[Any], owners: Sequence[int]) -> None:
        self.policies = list(policies)
        owners = np.asarray(owners, dtype=np.int64)
        if owners.ndim != 1 or (owners.size and (owners.min() < 0 or owners.max() >= len(self.policies))):
            raise ValueError(f"owners must index the {len(self.policies)} policies, got {owners.tolist()}")
        self.rows = [np.flatnonzero(owners == k) for k in range(len(self.policies))]
        self.n_cars = owners.size

    def predict(
        self,
        observation: np.ndarray,
        state: list[Any] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, list[Any]]:
        """(n, 2) float32 commands for (n, 35) observations, every policy on its own cars."""
        obs = np.asarray(observation, dtype=np.float32)
        if obs.shape != (self.n_cars, OBS_SIZE):
            raise ValueError(f"PolicyBank drives {self.n_cars} cars: observation must be ({self.n_cars}, "
                             f"{OBS_SIZE}), got {obs.shape}")  # fmt: skip
        states = [None] * len(self.policies) if state is None else list(state)
        actions = np.zeros((self.n_cars, 2), dtype=np.float32)
        for k, (policy, rows) in enumerate(zip(self.policies, self.rows, strict=True)):
            if rows.size == 0:
                continue
            starts = None if episode_start is None else np.asarray(episode_start)[rows]
            action, states[k] = policy.predict(
                obs[rows], state=states[k], episode_start=starts, deterministic=deterministic
            )
            actions[rows] = action
        return actions, states


def episodes_on(roads: Sequence[Any], env_kwargs: Mapping[str, Any] | None = None) -> list[EpisodeSpec]:
    """One episode per road (validated, ValueError naming the road), reset seed :data:`RESET_SEED`."""
    return episode_specs(list(roads), [RESET_SEED], [None], resolve_env_kwargs(env_kwargs)[1])


def drive_models_here(
    models: Sequence[Any], episodes: Sequence[EpisodeSpec], env_kwargs: Mapping[str, Any] | None = None
) -> list[list[dict[str, Any]]]:
    """Every model on every episode in one vector env; the criteria rows per model (module docstring)."""
    if not models:
        return []
    owners = [k for k in range(len(models)) for _ in episodes]
    specs = [e for _ in models for e in episodes]
    trajectories = drive_batch(PolicyBank(models, owners), specs, env_kwargs, batched=True)
    rows = [skill_criteria(t) for t in trajectories]
    n = len(episodes)
    return [rows[k * n : (k + 1) * n] for k in range(len(models))]


def _drive_one(item: tuple[Any, Sequence[EpisodeSpec], Mapping[str, Any] | None]) -> list[dict[str, Any]]:
    """One Ray task: one model on the episodes."""
    model, episodes, env_kwargs = item
    return drive_models_here([model], episodes, env_kwargs)[0]


def drive_models(
    models: Sequence[Any],
    episodes: Sequence[EpisodeSpec],
    env_kwargs: Mapping[str, Any] | None = None,
    *,
    use_ray: bool = False,
) -> list[list[dict[str, Any]] | None]:
    """The criteria rows of every model on ``episodes`` (module docstring): one vector env here, or one
    Ray task per model with ``use_ray`` (None for a model whose task failed)."""
    if not use_ray:
        return list(drive_models_here(models, episodes, env_kwargs))
    from hcs_gym.distributed import run_tasks

    outcomes = run_tasks(_drive_one, [(model, list(episodes), env_kwargs) for model in models], retries=1)
    return [outcome.value if outcome.ok else None for outcome in outcomes]
