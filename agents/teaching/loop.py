"""The headless teaching loop of experiments: an apprentice, a coach and the advice schedule, no window.

The window's loop (:func:`hcs_gym.recording.session.drive_session` with a
:class:`~agents.teaching.coach.Coach`) draws every frame; experiments drive thousands of episodes, so
:func:`teach` steps the same :class:`~hcs_gym.recording.recorder.EpisodeRun` and the same coach hooks
(``start_run`` / ``after_step``) without drawing. Schedule (:func:`schedule`): the advice is on for
``n_on`` episodes, then off for one, repeated; an advice-off episode drives the road of the episode
before it again, so p with and without the advice compare on the same road (the article's test:
switch the advice off and watch p). Each episode gives an :class:`EpisodeOutcome`:
completion, the skill criteria (:func:`hcs_gym.evaluation.skill_criteria`) and p of eq. (39)
(mean over the episode's windows of 50 symbols).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import hcs_gym
from agents.teaching.coach import Coach
from agents.teaching.runs import episode_of
from hcs_gym.evaluation import skill_criteria
from hcs_gym.evaluation.trajectory import Trajectory
from hcs_gym.layout import DEFAULT_TIME_LIMIT_S
from hcs_gym.recording import DriverInfo, EpisodeRun
from hcs_gym.recording.recorder import random_road_options


def schedule(n_episodes: int, n_on: int, road_seed: int) -> tuple[list[int], list[bool]]:
    """The road seed and advice flag of every episode (module docstring)."""
    seeds, flags = [], []
    for episode in range(n_episodes):
        on = (episode + 1) % (n_on + 1) != 0
        seeds.append(road_seed + episode if on or not seeds else seeds[-1])
        flags.append(on)
    return seeds, flags


@dataclass(frozen=True)
class EpisodeOutcome:
    """One teaching episode: its road, whether advice was on, completion, p and the skill criteria
    (``criteria["end_reason"]``, ``["distance_m"]``, ...)."""

    episode: int
    road_seed: int
    advice_on: bool
    completed: bool
    p_mean: float
    """Mean p of the episode's windows (NaN when it had no full window)."""
    p_values: list[float] = field(repr=False)
    criteria: dict[str, Any] = field(repr=False)


def teach(
    apprentice: Any,
    coach: Coach,
    seeds: Sequence[int],
    advice: Sequence[bool],
    *,
    road_length_m: float = 2000.0,
    speed_mps: float = 20.0,
    time_limit_s: float = DEFAULT_TIME_LIMIT_S,
) -> list[EpisodeOutcome]:
    """One episode of ``apprentice`` (which reads ``coach``'s advice) per road seed, the advice shown
    where ``advice`` says (never: the no-teacher baseline, p still measured against the teacher)."""
    env = gym.make(hcs_gym.ENV_ID, speed_mps=speed_mps, time_limit_s=time_limit_s)
    driver = DriverInfo("apprentice", "scripted")
    outcomes = []
    try:
        for episode, (seed, on) in enumerate(zip(seeds, advice, strict=True)):
            coach.set_advice(on)
            run = EpisodeRun(env, apprentice, random_road_options(seed, road_length_m), reset_seed=seed)
            coach.start_run(run, episode)
            while not run.done:
                run.step()
                coach.after_step(run)
            criteria = skill_criteria(Trajectory.from_episode(episode_of(run, driver, episode)))
            values = list(coach.monitor.values)
            p_mean = float(np.mean(values)) if values else math.nan
            outcomes.append(
                EpisodeOutcome(episode, seed, on, bool(criteria["completed"]), p_mean, values, criteria)
            )
    finally:
        env.close()
    return outcomes
