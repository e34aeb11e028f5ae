"""Open-loop replay: a recorded episode's commands applied again on its rebuilt road.

The simulation is deterministic and the stored commands are exactly the float32 commands the env
applied, so the replayed states, observations and poses equal the recorded ones bit for bit — for a
person's drive as for a scripted one. Any difference means the recording, the road spec or the
simulator changed; :func:`replay_episode` reports the largest one of each kind. Only the env
hcs-gym registers, with arguments it takes, is ever made (:func:`~hcs_gym.recording.schema.check_env_spec`).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

import hcs_gym  # noqa: F401  (registers HCSDriving-v0)
from hcs_gym.layout import STATE_SLICE
from hcs_gym.recording.loader import Episode, load
from hcs_gym.recording.recorder import StepWatcher
from hcs_gym.recording.schema import check_env_spec


@dataclass(frozen=True)
class ReplayReport:
    """Largest absolute differences between a replay and its recording (0.0 when exact)."""

    index: int
    driver: str
    n_steps: int
    end_reason: str | None
    max_state_diff: float
    """Over the states x_0..x_T (v_xi m/s, v_eta m/s, theta_dot rad/s)."""
    max_observation_diff: float
    """Over all 35 observation values o_0..o_T (mixed units)."""
    max_pose_diff: float
    """Over the world poses (x_m, y_m, psi_rad)."""

    @property
    def exact(self) -> bool:
        """Whether the replay reproduced the recording bit for bit."""
        return self.max_observation_diff == 0.0 and self.max_pose_diff == 0.0


def _max_abs_diff(replayed: np.ndarray, recorded: np.ndarray) -> float:
    if replayed.shape != recorded.shape:
        return float("inf")
    diff = np.abs(replayed.astype(np.float64) - recorded.astype(np.float64))
    return float("inf") if np.isnan(diff).any() else float(diff.max(initial=0.0))


def replay_episode(
    episode: Episode, render: bool = False, on_step: StepWatcher | None = None
) -> ReplayReport:
    """Rebuild the env and road of ``episode``, apply its commands, compare (``render``: in a window).

    ``on_step(env, info, command)`` is called after the reset (``command`` None) and after each step.
    ValueError naming the episode's file if its env is not hcs-gym's or it was imported from a log."""
    meta = episode.metadata
    check_env_spec(meta, str(episode.source))
    env = gym.make(meta.env_id, render_mode="human" if render else None, **meta.env_kwargs)
    try:
        observation, info = env.reset(
            seed=meta.reset_seed, options={"road": meta.road_spec, **meta.reset_options}
        )
        observations, poses = [observation], [info["pose"]]
        if on_step is not None:
            on_step(env, info, None)
        for command in episode.commands:
            observation, _, _, _, info = env.step(command)
            observations.append(observation)
            poses.append(info["pose"])
            if on_step is not None:
                on_step(env, info, command)
    finally:
        env.close()
    replayed = np.array(observations)
    return ReplayReport(
        index=episode.index,
        driver=meta.driver,
        n_steps=episode.n_steps,
        end_reason=meta.end_reason,
        max_state_diff=_max_abs_diff(replayed[:, STATE_SLICE], episode.observations[:, STATE_SLICE]),
        max_observation_diff=_max_abs_diff(replayed, episode.observations),
        max_pose_diff=_max_abs_diff(np.array(poses), episode.poses),
    )


def replay(
    path: str | os.PathLike[str], episodes: Iterable[int] | None = None, render: bool = False
) -> list[ReplayReport]:
    """Replay the episodes (all, or the given indices) of the dataset at ``path``.

    ValueError ``"PATH has no episodes"`` for a dataset holding none (nothing to compare)."""
    loaded = load(path, episodes)
    if not loaded:
        raise ValueError(f"{path} has no episodes" if episodes is None else "episodes: no index given")
    return [replay_episode(episode, render) for episode in loaded]
