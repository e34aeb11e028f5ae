"""Drive several models on the same roads at once: the 2 q perturbed models of an SPSA iteration.

Locally, every (model, road) episode is one car of ONE :class:`~hcs_gym.vector_env.HCSDrivingVectorEnv`
(:func:`hcs_gym.evaluation.drive_batch`) driven by a :class:`ModelBank`, so the models share one
batched simulation step and one representation history. With ``use_ray`` each model's episodes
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

from agents.imitation.hcs import HCSAgent
from agents.imitation.policy import DecisionSchedule, DecisionState, hold_small_steering
from hcs_gym.evaluation import EpisodeSpec, drive_batch, skill_criteria
from hcs_gym.evaluation.parallel import episode_specs, resolve_env_kwargs
from hcs_gym.layout import OBS_SIZE

RESET_SEED = 0
"""Reset seed of every episode (the policies are deterministic; the env draws nothing else)."""


class ModelBank:
    """Several HCS models of one representation driving one batch of cars: car i by
    ``models[owners[i]]`` - SB3's ``predict`` on (n, 35) batches, bit for bit each model's own.

    The representation's history and decision timing are kept once for all cars
    (:class:`agents.imitation.policy.DecisionSchedule`); each model's network then decides for its own
    cars, and when the models differ in their output weights only (the ``output`` scope), the hidden
    units are computed once for all of them."""

    def __init__(self, models: Sequence[HCSAgent], owners: Sequence[int]) -> None:
        self.models = list(models)
        if not self.models:
            raise ValueError("a model bank needs at least one model")
        representation = self.models[0].representation
        if any(m.representation != representation for m in self.models):
            raise ValueError("the models of a bank must share one input representation")
        self.schedule = DecisionSchedule(representation)
        self.owners = np.asarray(owners, dtype=np.int64)
        if self.owners.ndim != 1 or (
            self.owners.size and (self.owners.min() < 0 or self.owners.max() >= len(self.models))
        ):
            raise ValueError(f"owners must index the {len(self.models)} models, got {self.owners.tolist()}")
        self.rows = [np.flatnonzero(self.owners == k) for k in range(len(self.models))]
        regressors = [m._check_fitted() for m in self.models]
        first = regressors[0]
        self.shared_hidden = all(
            r.input_scaler_ is first.input_scaler_
            and r.output_scaler_ is first.output_scaler_
            and len(r.network_.hidden_weights) == len(first.network_.hidden_weights)
            and all(
                np.array_equal(a, b)
                for a, b in zip(r.network_.hidden_weights, first.network_.hidden_weights, strict=True)
            )
            for r in regressors
        )

    def _decide(self, X: np.ndarray, owners: np.ndarray) -> np.ndarray:
        """Commands (m, 2) for input vectors X of cars owned by ``owners`` (m,)."""
        commands = np.empty((X.shape[0], 2))
        if self.shared_hidden:
            first = self.models[0].regressor_
            features = first.network_.features(first.input_scaler_.transform(X))
        for k, model in enumerate(self.models):
            rows = np.flatnonzero(owners == k)
            if rows.size == 0:
                continue
            if self.shared_hidden:
                outputs = features[rows] @ model.regressor_.network_.output_weights.T
                commands[rows] = first.output_scaler_.inverse(outputs)
            else:
                commands[rows] = model.predict_commands(X[rows])
        return commands

    def predict(
        self,
        observation: np.ndarray,
        state: DecisionState | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, DecisionState]:
        """(n, 2) float32 commands for (n, 35) observations, and the new state."""
        del deterministic
        obs = np.asarray(observation, dtype=np.float32)
        if obs.shape != (self.owners.size, OBS_SIZE):
            raise ValueError(
                f"the bank drives {self.owners.size} cars: observation must be "
                f"({self.owners.size}, {OBS_SIZE}), got {obs.shape}"
            )
        # the step of this observation in each car's episode, as DecisionSchedule.predict counts it
        steps = np.zeros(self.owners.size, np.int64) if state is None else state.history.steps.copy()
        if episode_start is not None:
            steps[np.asarray(episode_start, dtype=bool).reshape(-1)] = 0
        deciding = self.owners[steps % self.schedule.representation.tau == 0]
        action, state = self.schedule.predict(lambda X: self._decide(X, deciding), obs, state, episode_start)
        for model, rows in zip(self.models, self.rows, strict=True):
            action[rows] = hold_small_steering(action[rows], obs[rows], model.steer_deadband_rad_)
        return action, state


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
    trajectories = drive_batch(ModelBank(models, owners), specs, env_kwargs, batched=True)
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
