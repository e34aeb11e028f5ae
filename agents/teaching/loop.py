"""The headless teaching loop of experiments: an apprentice, a coach and the advice schedule, no window.

The window's loop (:func:`hcs_gym.recording.session.drive_session` with a
:class:`~agents.teaching.coach.Coach`) draws every frame; experiments drive thousands of episodes, so
:func:`teach` steps the same :class:`~hcs_gym.recording.recorder.EpisodeRun` and the same coach hooks
(``start_run`` / ``after_step``) without drawing. Schedule (:func:`advice_scheduled`): the advice is
on for ``n_on`` episodes, then off for one, repeated. Each episode gives an :class:`EpisodeOutcome`:
completion, the skill criteria (:func:`hcs_gym.evaluation.skill_criteria`) and p of eq. (39)
(mean over the episode's windows of 50 symbols).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import hcs_gym
from agents.teaching.coach import Coach
from agents.teaching.runs import episode_of
from hcs_gym.evaluation import skill_criteria
from hcs_gym.evaluation.trajectory import Trajectory
from hcs_gym.recording import DriverInfo, EpisodeRun
from hcs_gym.recording.recorder import random_road_options


def advice_scheduled(episode: int, n_on: int) -> bool:
    """Whether the advice is on in ``episode`` (0-based): on for ``n_on`` episodes, off for one, repeated."""
    return (episode + 1) % (n_on + 1) != 0


@dataclass(frozen=True)
class EpisodeOutcome:
    """One teaching episode: its road, whether advice was on, how it ended, p and the skill criteria."""

    episode: int
    road_seed: int
    advice_on: bool
    completed: bool
    end_reason: str
    p_mean: float
    """Mean p of the episode's windows (NaN when it had no full window)."""
    p_values: list[float] = field(repr=False)
    criteria: dict[str, Any] = field(repr=False)


def teach(
    apprentice: Any,
    coach: Coach,
    *,
    n_episodes: int,
    n_on: int,
    road_seed: int,
    road_length_m: float = 2000.0,
    speed_mps: float = 20.0,
    no_advice: bool = False,
) -> list[EpisodeOutcome]:
    """Teach ``apprentice`` (which reads ``coach``'s advice) for ``n_episodes`` on the roads
    ``road_seed``, ``road_seed + 1``, ... on the schedule (module docstring); ``no_advice``: the
    advice is never shown (the no-teacher baseline; p is still measured against the coach's teacher)."""
    env = gym.make(hcs_gym.ENV_ID, speed_mps=speed_mps)
    driver = DriverInfo("apprentice", "scripted")
    outcomes = []
    try:
        for episode in range(n_episodes):
            seed = road_seed + episode
            on = advice_scheduled(episode, n_on) and not no_advice
            coach.set_advice(on)
            run = EpisodeRun(env, apprentice, random_road_options(seed, road_length_m), reset_seed=seed)
            coach.start_run(run, episode)
            while not run.done:
                run.step()
                coach.after_step(run)
            criteria = skill_criteria(Trajectory.from_episode(episode_of(run, driver, episode)))
            values = list(coach.monitor.values)
            outcomes.append(
                EpisodeOutcome(
                    episode,
                    seed,
                    on,
                    bool(criteria["completed"]),
                    str(run.end_reason),
                    float(np.mean(values)) if values else math.nan,
                    values,
                    criteria,
                )
            )
    finally:
        env.close()
    return outcomes
