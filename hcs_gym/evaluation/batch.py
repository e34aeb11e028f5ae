"""Drive an SB3-style policy through a batch of episodes and keep each one's :class:`Trajectory`.

:func:`drive_batch` runs the episodes of one batch - each an :class:`EpisodeSpec` (road, reset seed,
start speed) - side by side in one :class:`~hcs_gym.vector_env.HCSDrivingVectorEnv`, one car per
episode, calling ``policy.predict`` once per step on the (n, 35) observations. The policy's ``state``
is carried between calls as SB3 does, and ``episode_start`` is True for every car on the first call
and False after. A car whose episode ended stays in the batch but its rows are no longer kept (the
vector env restarts it, its commands are replaced by zeros) until the last car ends.

Policies that do not take batches: with ``batched=None`` the first batched call is the probe - if
it raises or returns anything but (n, 2), the batch is driven again one car at a time with single
(35,) observations (a one-car vector env, which follows :class:`~hcs_gym.env.HCSDrivingEnv` bit for
bit). ``batched=True`` / ``False`` skips the probe. After the probe, exceptions from the policy are
not caught: they are bugs, not evaluation results.

A non-finite command (NaN, inf, or a value whose float32 cast overflows) ends that car's episode with
end reason ``"invalid_action"`` at the last valid state; the env never sees it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hcs_gym.evaluation.trajectory import INVALID_ACTION, Trajectory
from hcs_gym.layout import COMMAND_SLICE, DT_S
from hcs_gym.road import Road
from hcs_gym.vector_env import HCSDrivingVectorEnv

ENV_KWARGS = ("action_repeat", "time_limit_s", "lateral_penalty_mps", "vehicle")
"""The env keyword arguments evaluation passes through (roads and start speeds are per episode)."""

# columns of the per-step record: pose (3), the scalar infos, then the applied command (2)
_INFO_COLUMNS = (
    "arc_length_m",
    "lateral_offset_m",
    "speed_mps",
    "lat_accel_mps2",
    "lon_accel_mps2",
    "energy_J",
)
_POSE, _INFOS, _COMMAND = slice(0, 3), slice(3, 3 + len(_INFO_COLUMNS)), slice(9, 11)


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode to drive: the road (its spec), the reset seed, the start speed (None: the env's),
    and the index of the road in the list being evaluated."""

    road_spec: Mapping[str, Any]
    seed: int
    speed_mps: float | None = None
    road_index: int = 0


class _BatchRefusedError(Exception):
    """The policy did not accept the probe batch."""


def drive_batch(
    policy: Any,
    episodes: Sequence[EpisodeSpec],
    env_kwargs: Mapping[str, Any] | None = None,
    *,
    deterministic: bool = True,
    batched: bool | None = None,
) -> list[Trajectory]:
    """The trajectories of ``episodes`` (in order) driven by ``policy`` (module docstring)."""
    if not episodes:
        return []
    kwargs = dict(env_kwargs or {})
    if batched is not False:
        env = HCSDrivingVectorEnv(len(episodes), **kwargs)
        try:
            return _drive(policy, env, episodes, deterministic, single=False, probe=batched is None)
        except _BatchRefusedError:
            pass
    env = HCSDrivingVectorEnv(1, **kwargs)
    return [_drive(policy, env, [e], deterministic, single=True, probe=False)[0] for e in episodes]


def _drive(
    policy: Any,
    env: HCSDrivingVectorEnv,
    episodes: Sequence[EpisodeSpec],
    deterministic: bool,
    single: bool,
    probe: bool,
) -> list[Trajectory]:
    """Drive car i of ``env`` (as many cars as episodes) through episode i."""
    n = len(episodes)
    roads = [Road.from_spec(e.road_spec) for e in episodes]
    obs, first_rows = _reset_each(env, episodes, roads)
    rows = [first_rows]
    state: Any = None
    starting, going_on = np.ones(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_)
    active = np.ones(n, dtype=np.bool_)
    last_row = np.zeros(n, dtype=np.int64)  # each car's final row in ``rows``
    reasons: list[str] = [""] * n
    while active.any():
        actions, state = _predict(policy, obs, state, starting, deterministic, single, probe)
        probe, starting = False, going_on
        invalid = active & ~np.isfinite(actions).all(axis=1)
        if invalid.any():
            for i in np.flatnonzero(invalid):
                reasons[i], last_row[i] = INVALID_ACTION, len(rows) - 1
            active &= ~invalid
            if not active.any():
                break
        actions[~active] = 0.0
        obs, _, terminated, truncated, infos = env.step(actions)
        rows.append(_record(obs, infos))
        ended = active & (terminated | truncated)
        if ended.any():
            for i in np.flatnonzero(ended):
                reasons[i], last_row[i] = str(infos["end_reason"][i]), len(rows) - 1
            active &= ~ended
    record = np.stack(rows)  # (steps + 1, n, 11)
    dt_s = DT_S * env.config.action_repeat
    return [
        _trajectory(record[: last_row[i] + 1, i], roads[i], reasons[i], dt_s, episodes[i].seed)
        for i in range(n)
    ]


def _reset_each(
    env: HCSDrivingVectorEnv, episodes: Sequence[EpisodeSpec], roads: Sequence[Road]
) -> tuple[np.ndarray, np.ndarray]:
    """Reset car i onto episode i (one masked reset per car); the first observations and records."""
    n = len(episodes)
    obs = np.empty((n, env.single_observation_space.shape[0]), dtype=np.float32)
    first = np.empty((n, _COMMAND.stop))
    for i, (episode, road) in enumerate(zip(episodes, roads, strict=True)):
        mask = np.zeros(n, dtype=np.bool_)
        mask[i] = True
        options: dict[str, Any] = {"road": road, "reset_mask": mask}
        if episode.speed_mps is not None:
            options["speed_mps"] = episode.speed_mps
        seeds: list[int | None] = [None] * n
        seeds[i] = episode.seed
        o, infos = env.reset(seed=seeds, options=options)
        obs[i] = o[i]
        first[i] = _record(o, infos)[i]
    return obs, first


def _predict(
    policy: Any,
    obs: np.ndarray,
    state: Any,
    starting: np.ndarray,
    deterministic: bool,
    single: bool,
    probe: bool,
) -> tuple[np.ndarray, Any]:
    """The policy's (n, 2) float32 commands; raises _BatchRefusedError when the probe batch is refused."""
    n = obs.shape[0]
    try:
        action, state = policy.predict(
            obs[0] if single else obs, state=state, episode_start=starting, deterministic=deterministic
        )
    except Exception as error:  # the probe: a policy that cannot take a batch
        if probe:
            raise _BatchRefusedError from error
        raise
    with np.errstate(over="ignore", invalid="ignore"):
        commands = np.array(action, dtype=np.float32)
    expected = (2,) if single else (n, 2)
    if commands.shape != expected:
        if probe:
            raise _BatchRefusedError
        what = "a single observation" if single else f"a batch of {n} observations"
        raise ValueError(
            f"{type(policy).__name__}.predict returned an action of shape {commands.shape} for {what}; "
            f"expected {expected} = [delta_rad, P_f_N]"
        )
    return commands.reshape(n, 2), state


def _record(obs: np.ndarray, infos: Mapping[str, np.ndarray]) -> np.ndarray:
    """(n, 11) per-car record of one step: pose, the scalar infos, the applied command."""
    record = np.empty((obs.shape[0], _COMMAND.stop))
    record[:, _POSE] = infos["pose"]
    for column, key in enumerate(_INFO_COLUMNS, start=_INFOS.start):
        record[:, column] = infos[key]
    record[:, _COMMAND] = obs[:, COMMAND_SLICE]
    return record


def _trajectory(rows: np.ndarray, road: Road, end_reason: str, dt_s: float, seed: int) -> Trajectory:
    infos = dict(zip(_INFO_COLUMNS, rows[:, _INFOS].T, strict=True))
    return Trajectory(
        commands=rows[1:, _COMMAND],
        poses=rows[:, _POSE],
        curvature_per_m=road.curvature_at(infos["arc_length_m"]),
        end_reason=end_reason,
        dt_s=dt_s,
        road_spec=road.spec,
        seed=seed,
        **infos,
    )
