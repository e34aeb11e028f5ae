"""Drive any SB3-style policy (an HCS model, a scripted driver) on given roads and keep its :class:`Run`s.

A model is compared with its driver on the same roads, from the same start, in the same env: a
:class:`Drive` carries the road, the reset options (start speed) and seed, and the ``gym.make``
keyword arguments of a recorded run (:func:`drives_like`), or of a seeded random road
(:func:`random_drives`, the roads ``hcs-gym record --road-seed S`` drives).

Each episode is played by the recorder's own loop (:class:`hcs_gym.recording.recorder.EpisodeRun`),
so a rollout's trajectory is built exactly like a recording's: the states x_k from o_k and the
command the env applied at step k (float32-cast and clipped). ``hcs_gym.evaluation.rollout`` drives
batches faster but keeps only commands and per-step infos, not the states v_xi, v_eta and yaw rate
that sigma compares. An unstable policy is a result, not an error: leaving the road is a run with
that end reason, and a non-finite command (NaN, inf) ends the run before it reaches the env, with
``hcs_gym.evaluation``'s end reason ``invalid_action``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hcs_gym.evaluation import INVALID_ACTION
from hcs_gym.layout import STATE_SLICE
from hcs_gym.similarity_study.runs import Run, RunGroups
from hcs_gym.similarity_study.table3 import model_label


@dataclass(frozen=True)
class Drive:
    """One episode to drive: reset options (``road`` and ``speed_mps``), reset seed, env kwargs."""

    reset_options: Mapping[str, Any]
    reset_seed: int | None = None
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)


def drives_like(runs: Sequence[Run]) -> list[Drive]:
    """The drives that repeat ``runs``' conditions: the same road, start speed and env."""
    return [
        Drive({**run.reset_options, "road": dict(run.road_spec)}, None, dict(run.env_kwargs)) for run in runs
    ]


def drives_on_new_roads(drives: Sequence[Drive], n_roads: int, road_seed: int) -> list[Drive]:
    """``n_roads`` drives on the seeded random roads ``road_seed ..``, drive k with the start speed,
    env and road length of ``drives[k % len(drives)]`` (a model judged away from the roads it was
    trained on, under the same conditions)."""
    from hcs_gym.recording.recorder import random_road_options
    from hcs_gym.road import resolve_road

    if not drives or n_roads < 1:
        raise ValueError(f"need at least one drive and one road, got {len(drives)} and {n_roads}")
    new = []
    for k in range(n_roads):
        like = drives[k % len(drives)]
        length_m = resolve_road(like.reset_options["road"]).length_m
        options = {**like.reset_options, **random_road_options(road_seed + k, length_m)}
        new.append(Drive(options, None, like.env_kwargs))
    return new


def random_drives(
    n_roads: int, road_seed: int, road_length_m: float = 2000.0, env_kwargs: Mapping[str, Any] | None = None
) -> list[Drive]:
    """Drives on the seeded random roads ``road_seed .. road_seed + n_roads - 1`` (as ``hcs-gym record``)."""
    from hcs_gym.recording.recorder import random_road_options

    if n_roads < 1:
        raise ValueError(f"the number of roads must be >= 1, got {n_roads}")
    if not (np.isfinite(road_length_m) and road_length_m > 0.0):
        raise ValueError(f"road length must be finite and > 0 m, got {road_length_m}")
    return [
        Drive(random_road_options(road_seed + k, road_length_m), road_seed + k, dict(env_kwargs or {}))
        for k in range(n_roads)
    ]


class _NonFiniteCommandError(Exception):
    """The policy returned a NaN or infinite command."""


class _FiniteCommands:
    """A policy whose non-finite commands raise :class:`_NonFiniteCommandError` instead of reaching
    the env (which would refuse them with a ValueError)."""

    def __init__(self, policy: Any) -> None:
        self.policy = policy

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        action, state = self.policy.predict(observation, state, episode_start, deterministic)
        with np.errstate(over="ignore", invalid="ignore"):
            finite = np.all(np.isfinite(np.asarray(action, dtype=np.float32)))
        if not finite:
            raise _NonFiniteCommandError
        return action, state


def roll_out(
    policy: Any, drives: Sequence[Drive], driver: str, name: str, progress: bool = True
) -> list[Run]:
    """The runs of ``policy`` on ``drives`` (deterministic ``predict``), attributed to ``driver``.

    ``name`` says what drove (e.g. ``stan's HCS model``); it is each run's ``source``.
    """
    import gymnasium as gym
    from tqdm.auto import tqdm

    import hcs_gym
    from hcs_gym.recording import DriverInfo
    from hcs_gym.recording.recorder import EpisodeRun

    if not hasattr(policy, "predict"):
        raise ValueError(f"{name}: a policy needs SB3's predict(observation, state, episode_start, ...)")
    guarded = _FiniteCommands(policy)
    runs = []
    for drive in tqdm(drives, desc=f"{name} rollouts", unit="road", disable=not progress):
        env = gym.make(hcs_gym.ENV_ID, **dict(drive.env_kwargs))
        try:
            episode = EpisodeRun(env, guarded, drive.reset_options, drive.reset_seed)
            end_reason = None
            try:
                while not episode.step():
                    pass
            except _NonFiniteCommandError:
                end_reason = INVALID_ACTION
            arrays = episode.arrays(truncate_unfinished=end_reason is not None)
            meta = episode.metadata(DriverInfo(driver, "model"), end_reason)
        finally:
            env.close()
        states = arrays.observations[:-1, STATE_SLICE]
        runs.append(Run.from_metadata(np.column_stack([states, arrays.actions]), meta, name))
    return runs


def model_drives(
    driver: str,
    references: RunGroups,
    held_out: RunGroups | None = None,
    n_roads: int | None = None,
    road_seed: int = 0,
    road_length_m: float = 2000.0,
) -> list[Drive]:
    """Where a driver's model is rolled out: ``n_roads`` seeded random roads from ``road_seed`` when
    given (in the env of the driver's recordings), else the roads of the driver's held-out runs when
    there are any (unseen roads), else those of its reference runs."""
    if driver not in references:
        raise ValueError(f"no reference recordings of driver {driver!r} (drivers: {list(references)})")
    if n_roads is not None:
        return random_drives(n_roads, road_seed, road_length_m, references[driver][0].env_kwargs)
    held_out = held_out or {}
    return drives_like(held_out[driver] if held_out.get(driver) else references[driver])


def model_rollouts(
    policies: Mapping[str, Any],
    references: RunGroups,
    held_out: RunGroups | None = None,
    *,
    n_roads: int | None = None,
    road_seed: int = 0,
    road_length_m: float = 2000.0,
    progress: bool = True,
) -> dict[str, list[Run]]:
    """driver -> the runs of that driver's model (``policies[driver]``, any SB3-style policy) on the
    roads :func:`model_drives` chooses; each run's source is ``"<driver>'s HCS model"``."""
    return {
        driver: roll_out(
            policy,
            model_drives(driver, references, held_out, n_roads, road_seed, road_length_m),
            driver,
            model_label(driver),
            progress,
        )
        for driver, policy in policies.items()
    }
