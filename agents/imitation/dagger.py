"""Expert relabelling of model-visited states (DAgger, Ross, Gordon & Bagnell 2011) for HCS agents.

A cascade model that sees its own past commands drifts in closed loop into states its driver never
visited (see :mod:`agents.imitation.hcs`). When the driver is a program (a scripted preset), it can be asked
what it would have done there: the model drives the demonstrations' roads, a *shadow* copy of the
driver rides along, and every step is stored with the model's command as the applied one and the
driver's as the intended one - the same layout as a perturbed recording, so
:meth:`~hcs_gym.representation.InputRepresentation.training_pairs` trains on it unchanged.

The driver's internal state is kept consistent the way a perturbed recording keeps it: the shadow
driver is stepped on every observation the car really produced (its delay buffer holds what it
would have perceived), and it holds and smooths *its own* decisions (its command memory is its
intended command, as when the recorder perturbs the applied command), its motor noise keyed by
the episode's first observation as when it drives. Its decisions therefore depend on the
model-visited states only, never on the model's commands directly.

Each round rolls the current model out on the roads, relabels, and refits a fresh network on the
demonstrations plus every relabelled rollout so far (aggregation).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from agents.imitation.demonstrations import EpisodeSource, load_episodes
from agents.imitation.policy import COMMAND_HIGH, COMMAND_LOW
from hcs_gym.checks import check_non_negative_int
from hcs_gym.layout import COMMAND_SLICE
from hcs_gym.recording.recorder import Policy
from hcs_gym.representation import EpisodeLike, InputRepresentation


class Learner(Policy, Protocol):
    """What DAgger trains: an eq. (11) policy (:class:`agents.imitation.hcs.HCSAgent`,
    :class:`agents.imitation.bc.BCAgent`)."""

    representation: InputRepresentation
    training_: dict[str, Any]

    def fit(self, episodes: Any, validation: Any = None) -> Any: ...


@dataclass(frozen=True)
class ShadowedRollout:
    """One model rollout with the driver's commands: ``observations`` (T + 1, 35), ``commands``
    (T, 2) applied by the model, ``intended_commands`` (T, 2) the shadow driver's; ``end_reason``."""

    observations: np.ndarray
    commands: np.ndarray
    intended_commands: np.ndarray
    end_reason: str
    metadata: None = None


@dataclass(frozen=True)
class RoadStart:
    """A road (``Road.spec``) and the start speed (m/s) of one rollout."""

    road_spec: dict[str, Any]
    speed_mps: float


def road_starts(episodes: Sequence[EpisodeLike]) -> list[RoadStart]:
    """The roads and start speeds of recorded episodes (from their metadata)."""
    starts = []
    for episode in episodes:
        metadata = getattr(episode, "metadata", None)
        if metadata is None or metadata.road_spec is None:
            raise ValueError("DAgger rollouts need recorded episodes whose metadata names the road")
        speed = float(metadata.reset_options.get("speed_mps", metadata.initial_state["state"][1]))
        starts.append(RoadStart(metadata.road_spec, speed))
    return starts


def shadowed_rollouts(
    policy: Policy, expert: Policy, starts: Sequence[RoadStart], env_kwargs: dict[str, Any] | None = None
) -> list[ShadowedRollout]:
    """Drive ``policy`` once on every road (one car each, batched in the vector env) while ``expert``
    shadows it; each rollout ends where the env ends it (road end, off road, spin-out, time limit)."""
    from hcs_gym.vector_env import HCSDrivingVectorEnv

    n = len(starts)
    if n == 0:
        raise ValueError("no roads to roll out on")
    env = HCSDrivingVectorEnv(n, **dict(env_kwargs or {}))
    observation = np.empty((n, env.single_observation_space.shape[0]), dtype=np.float32)
    for i, start in enumerate(starts):
        mask = np.arange(n) == i
        options = {"road": start.road_spec, "speed_mps": start.speed_mps, "reset_mask": mask}
        first, _ = env.reset(options=options)
        observation[i] = first[i]
    observations, applied, intended = [observation], [], []
    live = np.ones(n, dtype=bool)
    length = np.zeros(n, dtype=np.int64)
    reasons = np.full(n, "", dtype=object)
    policy_state: Any = None
    expert_state: Any = None
    while live.any():
        action, policy_state = policy.predict(observation, policy_state, None)
        wanted, expert_state = expert.predict(observation, expert_state, None)
        action = np.clip(np.asarray(action, dtype=np.float32), COMMAND_LOW, COMMAND_HIGH).astype(np.float32)
        observation, _, terminated, truncated, info = env.step(action)
        applied.append(action)
        intended.append(np.asarray(wanted, dtype=np.float32))
        observations.append(observation)
        length[live] += 1
        ended = live & (terminated | truncated)
        if ended.any():
            reasons[ended] = info["end_reason"][ended]
        live &= ~ended
    obs, acts, wants = np.stack(observations), np.stack(applied), np.stack(intended)
    rollouts = []
    for i in range(n):
        steps = int(length[i])
        if not np.array_equal(obs[1 : steps + 1, i, COMMAND_SLICE], acts[:steps, i]):
            raise RuntimeError("the env applied other commands than the policy's (clipping mismatch)")
        rollouts.append(
            ShadowedRollout(obs[: steps + 1, i], acts[:steps, i], wants[:steps, i], str(reasons[i]))
        )
    return rollouts


def dagger(
    agent: Learner,
    expert: Policy,
    episodes: EpisodeSource | Iterable[EpisodeSource],
    rounds: int = 1,
    validation: EpisodeSource | Iterable[EpisodeSource] | None = None,
    extra_starts: Sequence[RoadStart] = (),
) -> tuple[Learner, list[list[ShadowedRollout]]]:
    """Fit ``agent`` on ``episodes``, then ``rounds`` times: roll it out on the demonstrations' roads
    (and ``extra_starts``) with ``expert`` shadowing, and refit on everything gathered.

    ``expert`` must be the driver of the demonstrations (for a scripted preset:
    ``agents.scripted.preset(name, seed=noise_seed)``). Returns the agent and each round's rollouts.
    Rollouts too short for the representation are kept out of training (they still show in the
    returned list).
    """
    check_non_negative_int(rounds, "rounds")
    demonstrations = load_episodes(episodes)
    starts = [*road_starts(demonstrations), *extra_starts]
    agent.fit(demonstrations, validation)
    gathered: list[EpisodeLike] = []
    history: list[list[ShadowedRollout]] = []
    needed = agent.representation.history_steps + agent.representation.target_offset + 1
    for _ in range(rounds):
        rollouts = shadowed_rollouts(agent, expert, starts)
        history.append(rollouts)
        gathered.extend(r for r in rollouts if r.commands.shape[0] >= needed)
        agent.fit([*demonstrations, *gathered], validation)
    agent.training_["dagger_rounds"] = rounds
    agent.training_["dagger_rollout_ends"] = [[r.end_reason for r in rollouts] for rollouts in history]
    return agent, history


def expert_for(episodes: Sequence[EpisodeLike]) -> Policy:
    """The scripted driver that recorded ``episodes`` (same preset parameters and noise seed)."""
    from agents.scripted import DriverParams, HumanLikeDriver

    drivers = {
        (e.metadata.driver_kind, repr(sorted(e.metadata.driver_params.items())), e.metadata.noise_seed)
        for e in episodes
    }
    if len(drivers) != 1:
        raise ValueError(f"DAgger needs episodes of one driver, got {len(drivers)} different drivers")
    first = episodes[0].metadata
    if first.driver_kind != "scripted":
        raise ValueError(
            f"DAgger relabels with a scripted driver, but {first.driver!r} is {first.driver_kind}"
        )
    return HumanLikeDriver(DriverParams(**first.driver_params), seed=first.noise_seed or 0)
