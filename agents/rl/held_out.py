"""Held-out roads and the quick check ``train_rl`` runs on them: completion rate and average speed.

Training roads are the env's seeded random roads, whose seeds are 63-bit hashes of the reset key and
episode index (:func:`hcs_gym.road.episode_seed`); held-out road i is ``random_road(900_000 + i)``
(2 km by default) - a seed block training never draws in practice. :func:`drive_roads` runs any
SB3-style policy once on each road with :mod:`hcs_gym.evaluation`'s batch driver, all roads as the
cars of one vector env at the env's own 50 Hz (an RL policy holds its decisions itself, see
:class:`agents.rl.policy.RLPolicy`), in this process - the periodic check during training should not
start worker processes on a 2-core machine - and keeps completion and average speed (the
evaluation's ``average_speed_mps``: progress along the median / time).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hcs_gym.evaluation import COMPLETED, EpisodeSpec, drive_batch, skill_criteria
from hcs_gym.road import Road, random_road

HELD_OUT_ROAD_SEED0 = 900_000
HELD_OUT_ROAD_LENGTH_M = 2000.0


def held_out_roads(n: int, length_m: float = HELD_OUT_ROAD_LENGTH_M) -> list[Road]:
    """The first ``n`` held-out generated roads (module docstring)."""
    return [random_road(HELD_OUT_ROAD_SEED0 + i, length_m=length_m) for i in range(n)]


@dataclass(frozen=True)
class RoadScores:
    """One episode per road: why it ended, and its average speed (progress along the median / time)."""

    end_reason: np.ndarray  # (n,) str
    average_speed_mps: np.ndarray  # (n,)

    @property
    def completion_rate(self) -> float:
        """Share of episodes that reached the road's end."""
        return float(np.mean(self.end_reason == COMPLETED))

    @property
    def average_speed(self) -> float:
        """Mean over the episodes of their average speed, m/s."""
        return float(np.mean(self.average_speed_mps))

    def end_counts(self) -> dict[str, int]:
        reasons, counts = np.unique(self.end_reason, return_counts=True)
        return {str(r): int(c) for r, c in zip(reasons, counts, strict=True)}


def drive_roads(
    policy: Any,
    roads: Sequence[Road],
    *,
    deterministic: bool = True,
    env_kwargs: Mapping[str, Any] | None = None,
) -> RoadScores:
    """One episode of ``policy`` on each road, all as the cars of one vector env in this process
    (:func:`hcs_gym.evaluation.drive_batch`; reset seed i for road i); ``env_kwargs``: the env's
    ``time_limit_s``, ``lateral_penalty_mps``, ``vehicle``."""
    if not roads:
        raise ValueError("drive_roads needs at least one road")
    episodes = [EpisodeSpec(road.spec, seed=i, road_index=i) for i, road in enumerate(roads)]
    trajectories = drive_batch(policy, episodes, env_kwargs, deterministic=deterministic, batched=True)
    return RoadScores(
        np.array([t.end_reason for t in trajectories]),
        np.array([skill_criteria(t)["average_speed_mps"] for t in trajectories]),
    )
